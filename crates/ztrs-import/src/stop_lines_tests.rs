//! Tests of the stop-line rule and table.

use super::*;
use std::path::PathBuf;

fn rule() -> StopLineRule {
    StopLineRule {
        percentile: 0.95,
        margin_m: 0.5,
        max_shift_m: 3.0,
        min_stops_per_approach: 3,
        min_stops_per_map: 4,
        stops: StopSettings::sind_evidence(),
    }
}

fn evidence(file: &str, geometry: &str, stops: &[(&str, f64)]) -> FileEvidence {
    FileEvidence {
        file: file.into(),
        map_name: "junction".into(),
        geometry: geometry.into(),
        approaches: vec!["a".into(), "b".into(), "c".into(), "quiet".into()],
        red_stops: stops.iter().map(|(l, p)| (l.to_string(), *p)).collect(),
    }
}

#[test]
fn shifts_come_from_the_approach_or_the_pooled_stops_and_stay_bounded() {
    // Approach a: 5 stops over two files (p95 of 0..=1.0 in steps of 0.25 is 0.95 -> 1.45 m); b: 1 stop
    // (too few: pooled); c: 3 stops far past the line (p95 3.9 + 0.5 -> capped at 3 m); quiet: none
    // (pooled). Another map with 2 stops gets no entry.
    let files = [
        evidence(
            "f2",
            "g1",
            &[("a", 0.5), ("a", 0.75), ("a", 1.0), ("b", 9.0)],
        ),
        evidence(
            "f1",
            "g1",
            &[("a", 0.0), ("a", 0.25), ("c", 3.0), ("c", 4.0), ("c", 3.5)],
        ),
        evidence("f3", "g2", &[("a", 0.0), ("a", 1.0)]),
    ];
    let table = StopLineTable::build(&rule(), &files);
    assert_eq!(table.maps.len(), 1, "g2 has fewer than min_stops_per_map");
    let map = &table.maps[0];
    assert_eq!(
        (map.geometry.as_str(), map.files, map.red_stops),
        ("g1", 2, 9)
    );
    // Pooled: 0, .25, .5, .75, 1, 3, 3.5, 4, 9 -> p95 at rank 7.6 = 4 + 0.6 * 5 = 7 -> capped 3.
    assert_eq!(map.pooled_percentile_m, 7.0);
    assert_eq!(map.pooled_shift_m, 3.0);
    let get = |lane: &str| map.approaches.iter().find(|a| a.lane == lane).unwrap();
    assert_eq!(get("a").red_stops, 5);
    assert_eq!(get("a").percentile_m, Some(0.95));
    assert_eq!(
        (get("a").shift_m, get("a").source),
        (1.45, ShiftSource::Approach)
    );
    assert_eq!((get("b").shift_m, get("b").source), (3.0, ShiftSource::Map));
    assert_eq!(
        (get("c").shift_m, get("c").source),
        (3.0, ShiftSource::Approach)
    );
    assert_eq!(
        (get("quiet").red_stops, get("quiet").percentile_m),
        (0, None)
    );
    assert_eq!(map.shift_m("quiet"), Some(3.0));
    assert_eq!(map.shift_m("nowhere"), None);
    // The order of the evidence does not matter.
    let mut reversed = files.clone();
    reversed.reverse();
    assert_eq!(StopLineTable::build(&rule(), &reversed), table);
}

#[test]
fn a_line_never_moves_backwards() {
    let files = [evidence(
        "f",
        "g",
        &[("a", -5.0), ("a", -4.0), ("a", -3.0), ("a", -2.5)],
    )];
    let table = StopLineTable::build(&rule(), &files);
    assert_eq!(table.maps[0].shift_m("a"), Some(0.0));
}

#[test]
fn the_table_survives_toml_and_bad_tables_name_the_field() {
    let files = [evidence(
        "f",
        "g",
        &[("a", 0.1), ("a", 0.2), ("a", 0.3), ("b", 1.0)],
    )];
    let table = StopLineTable::build(&rule(), &files);
    let text = table.to_toml_string("made by a test\nsecond line").unwrap();
    assert!(text.starts_with("# made by a test\n# second line\n"));
    let path = PathBuf::from("stop-lines.toml");
    assert_eq!(StopLineTable::from_toml_str(&text, &path).unwrap(), table);

    let field_of = |text: &str| match StopLineTable::from_toml_str(text, &path) {
        Err(Error::Config { field, path: p, .. }) => {
            assert_eq!(p, path);
            field
        }
        other => panic!("expected a config error, got {other:?}"),
    };
    let too_far = text.replace("shift_m = 0.79", "shift_m = 3.5");
    assert_ne!(too_far, text);
    assert_eq!(field_of(&too_far), "maps[0].approaches[0].shift_m");
    let mut twice = table.clone();
    twice.maps.push(twice.maps[0].clone());
    assert_eq!(
        field_of(&twice.to_toml_string("").unwrap()),
        "maps[1].geometry"
    );
    let bad_rule = text.replace("percentile = 0.95", "percentile = 1.5");
    assert_eq!(field_of(&bad_rule), "rule.percentile");
    let bad_stops = text.replace("min_stop_s = 1.0", "min_stop_s = -1.0");
    assert_eq!(field_of(&bad_stops), "rule.stops.min_stop_s");
    // Not a table of known keys: the document error names the file and the missing field.
    match StopLineTable::from_toml_str("[rule]\npercentile = 0.9\n", &path) {
        Err(Error::File(ztrs_scene::Error::Document { path: p, reason })) => {
            assert_eq!(p, path);
            assert!(reason.contains("missing field"), "{reason}");
        }
        other => panic!("expected a document error, got {other:?}"),
    }
}

#[test]
fn the_digest_ignores_lane_order_and_millimetres() {
    let lane = |id: &str, x: f64| Lane {
        id: id.into(),
        is_connector: false,
        roadblock_id: "r".into(),
        centerline: vec![[x, 0.0], [x + 10.0, 0.0]],
        left_boundary: vec![],
        right_boundary: vec![],
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: None,
        turn: ztrs_scene::TurnDirection::Unknown,
        synthetic: false,
    };
    let a = geometry_digest(&[lane("1", 0.0), lane("2", 5.0)]);
    assert_eq!(a, geometry_digest(&[lane("2", 5.0), lane("1", 0.001)]));
    assert_ne!(a, geometry_digest(&[lane("1", 0.0), lane("2", 5.02)]));
    assert_eq!(a.len(), 16);
}

/// `measure` over the fixtures: the rule file is read (a bad one refused), the header names the rule
/// file and the file count, `check` accepts the text it made and refuses another, and an input without
/// CommonRoad files is an error.
#[test]
fn measure_makes_a_table_that_checks() {
    let root = ztrs_testkit::repo_root();
    let dir = std::env::temp_dir().join(format!("ztrs-stop-lines-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let rule_text =
        std::fs::read_to_string(root.join("xtask/configs/stop-line-rule.toml")).unwrap();
    // Few stops suffice, so that the fixture's SinD map gets an entry.
    let rule_path = dir.join("few.toml");
    std::fs::write(
        &rule_path,
        rule_text
            .replace("min_stops_per_map = 30", "min_stops_per_map = 1")
            .replace("min_stops_per_approach = 30", "min_stops_per_approach = 1"),
    )
    .unwrap();
    let options = MeasureOptions {
        commonroad: vec![root.join("data-fixtures/commonroad")],
        rule: rule_path,
        config: root.join("xtask/configs/import.toml"),
    };
    let measured = measure(&options, &ztrs_scene::Silent).unwrap();
    assert_eq!(measured.files, 5);
    assert!(
        measured
            .toml
            .starts_with("# Stop-line table: one shift (m)")
            && measured.toml.contains("from 5 CommonRoad files")
            && measured.toml.contains("change the rule in few.toml")
            && measured.toml.contains("fewer than 1 red stops"),
        "{}",
        measured.toml
    );
    assert_eq!(measured.table.maps.len(), 1, "the SinD map");
    let summary = measured.to_string();
    let map = &measured.table.maps[0];
    assert!(summary.starts_with(&format!("map {} ({}, 1 files): ", map.geometry, map.name)));
    assert!(summary.contains("| approach | red stops | quantile (m) | shift (m) | from |\n"));

    let written = dir.join("table.toml");
    std::fs::write(&written, &measured.toml).unwrap();
    measured.check(&written).unwrap();
    std::fs::write(
        &written,
        measured.toml.replace("# Stop-line", "# stop-line"),
    )
    .unwrap();
    let stale = measured.check(&written).unwrap_err();
    assert!(
        matches!(&stale, Error::Stale { path } if *path == written),
        "{stale}"
    );
    assert!(
        stale
            .to_string()
            .contains("regenerate it with `cargo xtask stop-lines` (without")
    );

    let empty = MeasureOptions {
        commonroad: vec![dir.join("empty")],
        ..options.clone()
    };
    let error = measure(&empty, &ztrs_scene::Silent).unwrap_err();
    assert!(matches!(error, Error::NoFiles { .. }), "{error}");
    let bad_rule = dir.join("bad.toml");
    std::fs::write(&bad_rule, "[rules]\npercentile = 0.9\n").unwrap();
    let error = StopLineRule::from_toml_file(&bad_rule).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with(&bad_rule.display().to_string()),
        "{error}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_empty_table_says_so() {
    let measured = MeasuredTable {
        files: 0,
        table: StopLineTable::build(&rule(), &[]),
        toml: String::new(),
    };
    assert_eq!(
        measured.to_string(),
        "no map has enough red stops: the table is empty\n"
    );
}
