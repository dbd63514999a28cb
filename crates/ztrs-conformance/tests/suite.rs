//! The reader on the whole suite of `data-fixtures/conformance` (every case parses and validates, counts
//! per format), gzipped and plain files read the same, and broken cases give errors naming the file and
//! the field.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use expect_test::expect;
use serde_json::Value;
use std::path::PathBuf;
use ztrs_conformance::{Case, Error, Proposal, read_case, read_ec_case, read_scene_case};

fn suite() -> PathBuf {
    ztrs_testkit::fixture("conformance")
}

fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "ztrs-conformance-suite-{test}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fixture_json(relative: &str) -> Value {
    let text = ztrs_scene::files::read_text(&suite().join(relative)).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn every_case_of_the_suite_reads_and_validates() {
    let files = ztrs_conformance::list_cases(&[suite()]).unwrap();
    assert!(files.windows(2).all(|w| w[0] < w[1]), "sorted");
    let (mut scene, mut ec, mut proposals, mut ec_proposals) = (0, 0, 0, 0);
    let mut full_vocabulary = 0;
    for path in &files {
        match read_case(path).unwrap() {
            Case::Scene(case) => {
                scene += 1;
                proposals += case.proposals.len();
                if case.case_id.contains("fullvocab") {
                    full_vocabulary += case.proposals.len();
                }
                assert_eq!(case.expected.proposals.len(), case.proposals.len());
                let name = path.file_name().unwrap().to_string_lossy();
                assert_eq!(name, format!("{}.json.gz", case.case_id));
                let scene = case.to_scene(path).unwrap();
                assert_eq!(scene.id, case.case_id);
                let (_, expected) = case.proposal(case.proposals.len() - 1).unwrap();
                assert_eq!(expected.sub_scores.get("nc"), Some(expected.sub_scores.nc));
            }
            Case::Ec(case) => {
                ec += 1;
                ec_proposals += case.current.proposals.len();
                assert!(case.expected.aggregator(15).is_some());
                assert!(case.expected.ztrs(16).is_none());
            }
        }
    }
    // The suite's size, a snapshot: update it with the suite (`UPDATE_EXPECT=1 cargo test -p
    // ztrs-conformance --test suite`), and the diff is the review.
    let counts = format!(
        "scene cases {scene}, proposals {proposals} ({full_vocabulary} in the full-vocabulary case)\n\
         EC cases {ec}, proposals {ec_proposals}\n\
         cases {}, proposals {}\n",
        scene + ec,
        proposals + ec_proposals
    );
    expect![[r#"
        scene cases 148, proposals 12895 (8192 in the full-vocabulary case)
        EC cases 30, proposals 480
        cases 178, proposals 13375
    "#]]
    .assert_eq(&counts);
}

#[test]
fn values_are_bit_exact() {
    let case = read_scene_case(&suite().join("epdms/v_carpark_hole_1109.json.gz")).unwrap();
    // Compared with serde_json's own (float_roundtrip) parse of the same text.
    let json = fixture_json("epdms/v_carpark_hole_1109.json.gz");
    let listed = &json["expected"]["simulated_states"]["states"][1];
    for (k, row) in case.expected.simulated_states.states[1].iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            assert_eq!(v.to_bits(), listed[k][j].as_f64().unwrap().to_bits());
        }
    }
    let ep = &json["expected"]["proposals"]["ep_gen_gt"];
    for (i, v) in case.expected.proposals.ep_gen_gt.iter().enumerate() {
        assert_eq!(v.to_bits(), ep[i].as_f64().unwrap().to_bits());
    }
    // Shortest round-trip decimals parse to the float Rust's own parser gives.
    let text =
        ztrs_scene::files::read_text(&suite().join("epdms/v_carpark_hole_1109.json.gz")).unwrap();
    let needle = "\"progress_raw\":[";
    let at = text.find(needle).unwrap() + needle.len();
    let first: f64 = text[at..]
        .split([',', ']'])
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_eq!(
        first.to_bits(),
        case.expected.proposals.progress_raw[0].to_bits()
    );
}

#[test]
fn gzipped_and_plain_files_read_the_same() {
    let dir = temp_dir("plain");
    for relative in [
        "epdms/v_intersection_red_1091.json.gz",
        "epdms-ec/v_ec_cruise_2000.json.gz",
    ] {
        let gz = suite().join(relative);
        if !gz.exists() {
            continue;
        }
        let text = ztrs_scene::files::read_text(&gz).unwrap();
        let plain = dir.join("case.json");
        std::fs::write(&plain, text).unwrap();
        assert_eq!(read_case(&plain).unwrap(), read_case(&gz).unwrap());
    }
    let plain_scene = {
        let gz = suite().join("epdms/v_intersection_red_1091.json.gz");
        let plain = dir.join("v_intersection_red_1091.json");
        std::fs::write(&plain, ztrs_scene::files::read_text(&gz).unwrap()).unwrap();
        let mut scene = ztrs_conformance::read_case_scene(&plain).unwrap();
        scene.source.file = gz.display().to_string();
        (scene, ztrs_conformance::read_case_scene(&gz).unwrap())
    };
    assert_eq!(plain_scene.0, plain_scene.1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes the edited fixture and reads it back.
fn broken(test: &str, relative: &str, edit: impl FnOnce(&mut Value)) -> (PathBuf, Error) {
    let dir = temp_dir(test);
    let path = dir.join("broken.json");
    let mut json = fixture_json(relative);
    edit(&mut json);
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    let err = read_case(&path).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(err.to_string().contains("broken.json"), "{err}");
    (path, err)
}

fn json_field(err: &Error) -> (&str, &str) {
    match err {
        Error::Json { field, message, .. } => (field.as_str(), message.as_str()),
        other => panic!("expected Error::Json, got {other}"),
    }
}

fn invalid_field(err: &Error) -> (&str, &str, &str) {
    match err {
        Error::Invalid {
            element,
            field,
            reason,
            ..
        } => (element.as_str(), field.as_str(), reason.as_str()),
        other => panic!("expected Error::Invalid, got {other}"),
    }
}

const SCENE: &str = "epdms/v_intersection_red_1091.json.gz";

fn ec_case_name() -> String {
    let files = ztrs_conformance::list_cases(&[suite().join("epdms-ec")]).unwrap();
    let name = files[0].file_name().unwrap().to_string_lossy().into_owned();
    format!("epdms-ec/{name}")
}

#[test]
fn a_missing_field_names_its_object() {
    let (_, err) = broken("missing", SCENE, |j| {
        let _ = j["expected"]["proposals"]
            .as_object_mut()
            .unwrap()
            .remove("ttc_time_idx");
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.expected.proposals");
    assert!(message.contains("`ttc_time_idx`"), "{message}");

    let (_, err) = broken("missing-ec", &ec_case_name(), |j| {
        let _ = j["previous"].as_object_mut().unwrap().remove("plan");
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.previous");
    assert!(message.contains("`plan`"), "{message}");
}

#[test]
fn a_wrong_type_names_the_value() {
    let (_, err) = broken("type", SCENE, |j| {
        j["expected"]["proposals"]["nc"][3] = "one".into();
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.expected.proposals.nc[3]");
    assert!(message.contains("invalid type"), "{message}");

    let (_, err) = broken("type-row", SCENE, |j| {
        let _ = j["expected"]["reference_plan"]["simulated_states"][7]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.expected.reference_plan.simulated_states[7]");
    assert!(message.contains("invalid length 10"), "{message}");

    let (_, err) = broken("unknown-key", SCENE, |j| {
        j["expected"]["reference_plan"]["hc_margin"] = 1.0.into();
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.expected.reference_plan.hc_margin");
    assert!(message.contains("unknown field"), "{message}");

    let (_, err) = broken("proposal", SCENE, |j| {
        j["proposals"][2] = serde_json::json!({"vocab_index": 4, "id": "both"});
    });
    // A value refused after it was read is reported where the parser stopped (here the next element).
    let (field, message) = json_field(&err);
    assert!(field.starts_with("$.proposals["), "{field}");
    assert!(message.contains("either"), "{message}");
}

#[test]
fn wrong_counts_name_element_and_field() {
    let (_, err) = broken("frames", SCENE, |j| {
        let _ = j["expected"]["simulated_states"]["states"][1]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    assert_eq!(
        invalid_field(&err),
        (
            "expected.simulated_states",
            "states[1]",
            "expected 41 entries, found 40"
        )
    );

    let (_, err) = broken("column", SCENE, |j| {
        let _ = j["expected"]["proposals"]["hc_margins"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let (element, field, _) = invalid_field(&err);
    assert_eq!((element, field), ("expected.proposals", "hc_margins"));

    let (_, err) = broken("history", SCENE, |j| {
        let _ = j["expected"]["hc_history_states"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let (element, field, _) = invalid_field(&err);
    assert_eq!((element, field), ("expected", "hc_history_states"));

    let (_, err) = broken("hand-made", SCENE, |j| {
        let proposals = j["proposals"].as_array_mut().unwrap();
        let hand_made = proposals
            .iter_mut()
            .find(|p| p.get("poses").is_some())
            .unwrap();
        let _ = hand_made["poses"].as_array_mut().unwrap().pop();
    });
    let (element, field, reason) = invalid_field(&err);
    assert!(element.starts_with("proposals["), "{element}");
    assert_eq!((field, reason), ("poses", "expected 40 entries, found 39"));

    let (_, err) = broken("ec-states", &ec_case_name(), |j| {
        let _ = j["expected"]["current_simulated_states"][4]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    assert_eq!(
        invalid_field(&err),
        (
            "expected",
            "current_simulated_states[4]",
            "expected 41 entries, found 40"
        )
    );

    let (_, err) = broken("ec-ztrs", &ec_case_name(), |j| {
        let _ = j["expected"]["ztrs_variant"]["rms_jerk"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let (element, field, _) = invalid_field(&err);
    assert_eq!((element, field), ("expected.ztrs_variant", "rms_jerk"));
}

#[test]
fn formats_are_told_apart() {
    let ec = suite().join(ec_case_name());
    let err = read_scene_case(&ec).unwrap_err();
    let (element, field, reason) = invalid_field(&err);
    assert_eq!((element, field), ("case file", "format"));
    assert!(reason.contains("holds no scene"), "{reason}");
    assert!(read_ec_case(&suite().join(SCENE)).is_err());
    let case = read_ec_case(&ec).unwrap();
    assert!(matches!(
        case.previous.plan,
        Proposal::Vocabulary { .. } | Proposal::HandMade { .. }
    ));

    let (_, err) = broken("format", SCENE, |j| j["format"] = "epdms-case-v2".into());
    let (_, field, reason) = invalid_field(&err);
    assert_eq!(field, "format");
    assert!(reason.contains("\"epdms-case-v2\""), "{reason}");

    let missing = suite().join("nowhere");
    assert!(matches!(
        ztrs_conformance::list_cases(&[missing]).unwrap_err(),
        Error::File(ztrs_scene::Error::Io { .. })
    ));
}

#[test]
fn an_empty_proposal_list_is_refused() {
    let (_, err) = broken("empty", SCENE, |j| {
        j["proposals"] = serde_json::json!([]);
        for (_, v) in j["expected"]["proposals"].as_object_mut().unwrap() {
            *v = serde_json::json!([]);
        }
        j["expected"]["simulated_states"] =
            serde_json::json!({"proposal_indices": [], "states": []});
    });
    let (_, field, reason) = invalid_field(&err);
    assert_eq!(field, "proposals");
    assert!(reason.contains("empty"), "{reason}");
    let (_, err) = broken("empty-ec", &ec_case_name(), |j| {
        j["current"]["proposals"] = serde_json::json!([]);
    });
    let (_, field, _) = invalid_field(&err);
    assert_eq!(field, "current.proposals");
}

#[test]
fn an_array_longer_than_its_fixed_length_is_named() {
    let (_, err) = broken("long-array", SCENE, |j| {
        j["agents"][0]["frames"][3]
            .as_array_mut()
            .unwrap()
            .push(Value::from(1.0));
    });
    let (field, message) = json_field(&err);
    assert_eq!(field, "$.agents[0].frames[3]");
    assert!(
        message.contains("more than 5 elements") && message.contains("element 5 is one too many"),
        "{message}"
    );
}
