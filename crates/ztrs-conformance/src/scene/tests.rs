//! Tests of the case → scene conversion (moved from the importer; same scenes, same errors) and of the
//! readers' errors on broken cases.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::case::SceneCase;
use crate::suite::{read_case_scene, scenes_in_dir};
use crate::{Error, Result};
use serde_json::Value;
use std::path::PathBuf;
use ztrs_scene::{
    AgentClass, DrivingCommand, LightState, MapLayer, NUM_FRAMES, Pose, Scene, VehicleParameters,
};

fn fixture(name: &str) -> PathBuf {
    ztrs_testkit::fixture(format!("conformance/epdms/{name}.json.gz"))
}

fn fixture_json(name: &str) -> Value {
    serde_json::from_str(&fixture_text(name)).unwrap()
}

fn fixture_text(name: &str) -> String {
    ztrs_scene::files::read_text(&fixture(name)).unwrap()
}

/// A fresh temporary folder for one test.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "ztrs-conformance-scene-{test}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fixture_case(name: &str) -> SceneCase {
    crate::read_scene_case(&fixture(name)).unwrap()
}

fn assert_counts_match(scene: &Scene, case: &SceneCase) {
    assert_eq!(scene.id, case.case_id);
    assert_eq!(scene.map.polygons.len(), case.map.polygons.len());
    assert_eq!(scene.agents.len(), case.agents.len());
    assert_eq!(scene.traffic_lights.len(), case.traffic_lights.len());
    assert_eq!(scene.route.lane_ids, case.route_lane_ids);
    assert_eq!(scene.route.centerline, case.centerline);
    assert_eq!(scene.ego.history.len(), 4);
    assert_eq!(
        scene.reference_plan.as_ref().map(Vec::len),
        Some(NUM_FRAMES)
    );
    for (agent, raw) in scene.agents.iter().zip(&case.agents) {
        assert_eq!(agent.id, raw.id);
        assert_eq!(agent.class.navsim_name(), raw.kind);
        let present = raw.frames.iter().flatten().count();
        assert_eq!(agent.frames.iter().flatten().count(), present);
    }
    for (polygon, raw) in scene.map.polygons.iter().zip(&case.map.polygons) {
        assert_eq!(polygon.id, raw.id);
        assert_eq!(polygon.layer.navsim_name(), raw.kind);
        assert_eq!(polygon.exterior.len(), raw.ring.len());
        assert_eq!(polygon.holes.len(), raw.holes.len());
    }
}

#[test]
fn carpark_case_imports_with_its_hole() {
    let path = fixture("v_carpark_hole_1109");
    let scene = read_case_scene(&path).unwrap();
    assert_counts_match(&scene, &fixture_case("v_carpark_hole_1109"));

    assert_eq!(scene.id, "v_carpark_hole_1109");
    assert_eq!(scene.map.name, "v_carpark_hole_1109");
    assert_eq!(scene.source.file, path.display().to_string());
    assert_eq!(scene.source.group, "conformance");
    assert_eq!(scene.source.ego_object_id, None);
    assert!(scene.source.lights_scorable);
    assert!(scene.map.lanes.is_empty() && scene.map.stop_lines.is_empty());
    assert_eq!(scene.ego.vehicle, VehicleParameters::pacifica());
    assert_eq!(scene.ego.command, DrivingCommand::Unknown);
    assert_eq!(scene.ego.recorded_future, None);

    // Values checked by hand against the JSON.
    let carpark = scene.map.polygon("CP0").unwrap();
    assert_eq!(carpark.layer, MapLayer::Carpark);
    assert_eq!(carpark.exterior.len(), 4);
    assert_eq!(carpark.holes.len(), 1);
    assert_eq!(carpark.holes[0].len(), 4);
    assert_eq!(scene.route.lane_ids, ["E0L0"]);
    let lead = &scene.agents[0];
    assert_eq!(
        (lead.id.as_str(), lead.class),
        ("lead_stopped_1", AgentClass::Vehicle)
    );
    let s = lead.frames[0].unwrap();
    assert_eq!(
        [s.x, s.y, s.heading, s.vx, s.vy],
        [669884.414054, 4100173.076289, -0.611348, 0.0, 0.0]
    );
    let ego = scene.ego.current;
    assert_eq!(
        [ego.pose.x, ego.pose.y, ego.pose.heading],
        [669867.161709, 4100185.499418, -0.611348]
    );
    assert_eq!([ego.vx, ego.vy, ego.ax, ego.ay], [5.165003, 0.0, 0.0, 0.0]);
    let times: Vec<f64> = scene.ego.history.iter().map(|h| h.t).collect();
    assert_eq!(times, [-1.5, -1.0, -0.5, 0.0]);
    assert_eq!(scene.ego.history[3].state, ego);
    assert_eq!(scene.ego.history[0].state.pose.x, 669860.817471);
    let plan = scene.reference_plan.as_ref().unwrap();
    assert_eq!(plan[0], ego.pose);
    assert_eq!(plan[40], Pose::new(669895.446633, 4100168.066511, -0.50027));
}

#[test]
fn red_lights_map_to_red_and_green() {
    let scene = read_case_scene(&fixture("v_intersection_red_1091")).unwrap();
    let case = fixture_case("v_intersection_red_1091");
    assert_counts_match(&scene, &case);
    for (light, raw) in scene.traffic_lights.iter().zip(&case.traffic_lights) {
        assert_eq!(light.lane_connector_id, raw.lane_connector_id);
        let states: Vec<LightState> = raw
            .red
            .iter()
            .map(|&r| {
                if r {
                    LightState::Red
                } else {
                    LightState::Green
                }
            })
            .collect();
        assert_eq!(light.states, states);
    }
    // By hand: the ego's own connector is red throughout; the south approach is green.
    assert_eq!(scene.route.lane_ids, ["W_in0", "W_Cstraight0", "E_out0"]);
    let light = |id: &str| {
        scene
            .traffic_lights
            .iter()
            .find(|l| l.lane_connector_id == id)
            .unwrap()
    };
    assert!(light("W_Cstraight0").states.iter().all(|s| s.is_red()));
    assert!(
        light("S_Cstraight0")
            .states
            .iter()
            .all(|&s| s == LightState::Green)
    );
    assert_eq!(
        scene.map.polygon("W_Cstraight0").unwrap().layer,
        MapLayer::LaneConnector
    );
    let ped = &scene.agents[0];
    assert_eq!(
        (ped.id.as_str(), ped.class),
        ("ped_1", AgentClass::Pedestrian)
    );
    assert_eq!(ped.frames[0].unwrap().x, 9.270373);
}

#[test]
fn directory_import_counts_and_skips() {
    let dir = temp_dir("dir");
    for name in ["v_carpark_hole_1109", "v_intersection_red_1091"] {
        let _ = std::fs::copy(fixture(name), dir.join(format!("{name}.json.gz"))).unwrap();
    }
    std::fs::write(
        dir.join("a_ec.json"),
        r#"{"case_id": "v_ec_1", "format": "epdms-ec-case-v1"}"#,
    )
    .unwrap();
    std::fs::write(dir.join("notes.txt"), "not a case").unwrap();
    let report = scenes_in_dir(&dir).unwrap();
    let scenes = &report.scenes;
    let ids: Vec<&str> = scenes.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["v_carpark_hole_1109", "v_intersection_red_1091"]);
    assert_eq!((report.files, report.scenes.len()), (3, 2));
    assert_eq!(report.skipped.len(), 1);
    assert!(report.skipped[0].path.ends_with("a_ec.json"));
    assert!(
        report.skipped[0].detail.contains("epdms-ec-case-v1"),
        "{:?}",
        report.skipped
    );

    // The same case twice (once plain, once gzipped) is refused.
    std::fs::write(dir.join("z.json"), fixture_text("v_carpark_hole_1109")).unwrap();
    let err = scenes_in_dir(&dir).unwrap_err();
    assert!(
        matches!(&err, Error::Invalid { field, .. } if field == "case_id"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn malformed_json_reports_the_line() {
    let dir = temp_dir("malformed");
    let path = dir.join("bad.json");
    std::fs::write(
        &path,
        "{\n  \"format\": \"epdms-case-v1\",\n  \"case_id\": \"x\",,\n}\n",
    )
    .unwrap();
    let err = read_case_scene(&path).unwrap_err();
    assert!(matches!(err, Error::Json { line: 3, .. }), "{err}");
    assert!(err.to_string().contains("bad.json:3:"), "{err}");

    // Valid JSON with a key missing: a shape error, also with a position.
    let mut json = fixture_json("v_carpark_hole_1109");
    let _ = json.as_object_mut().unwrap().remove("ego");
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    let err = read_case_scene(&path).unwrap_err();
    assert!(
        matches!(&err, Error::Json { line, message, .. } if *line > 1 && message.contains("`ego`")),
        "{err}"
    );

    // A top-level array is not a case.
    std::fs::write(&path, "[1, 2]").unwrap();
    assert!(matches!(
        read_case_scene(&path).unwrap_err(),
        Error::Json { line: 1, .. }
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn write_modified(test: &str, edit: impl FnOnce(&mut Value)) -> (PathBuf, Result<Scene>) {
    let dir = temp_dir(test);
    let path = dir.join("case.json");
    let mut json = fixture_json("v_intersection_red_1091");
    edit(&mut json);
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let result = read_case_scene(&path);
    std::fs::remove_dir_all(&dir).unwrap();
    (path, result)
}

fn expect_invalid(result: Result<Scene>, want_element: &str, want_field: &str) -> String {
    match result {
        Err(err @ Error::Invalid { .. }) => {
            let Error::Invalid { element, field, .. } = &err else {
                unreachable!()
            };
            assert_eq!(
                (element.as_str(), field.as_str()),
                (want_element, want_field),
                "{err}"
            );
            err.to_string()
        }
        other => panic!("expected Error::Invalid, got {other:?}"),
    }
}

#[test]
fn wrong_frame_count_names_the_agent_and_field() {
    let (_, result) = write_modified("frames", |json| {
        let _ = json["agents"][0]["frames"].as_array_mut().unwrap().pop();
    });
    let message = expect_invalid(result, "agent ped_1", "frames");
    assert!(
        message.contains("expected 41 entries, found 40"),
        "{message}"
    );

    let (_, result) = write_modified("red", |json| {
        json["traffic_lights"][2]["red"]
            .as_array_mut()
            .unwrap()
            .push(Value::Bool(true));
    });
    let _ = expect_invalid(result, "traffic light W_Cright0", "red");

    let (_, result) = write_modified("plan", |json| {
        let _ = json["reference_plan"]["poses"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let _ = expect_invalid(result, "reference_plan", "poses");
}

#[test]
fn unknown_types_and_dangling_ids_are_refused() {
    let (_, result) = write_modified("agent-type", |json| {
        json["agents"][0]["type"] = "UNICORN".into()
    });
    let message = expect_invalid(result, "agent ped_1", "type");
    assert!(message.contains("\"UNICORN\""), "{message}");

    let (_, result) = write_modified("polygon-type", |json| {
        json["map"]["polygons"][0]["type"] = "LAWN".into()
    });
    let id = fixture_json("v_intersection_red_1091")["map"]["polygons"][0]["id"]
        .as_str()
        .unwrap()
        .to_string();
    let _ = expect_invalid(result, &format!("polygon {id}"), "type");

    let (_, result) = write_modified("route", |json| {
        json["route_lane_ids"]
            .as_array_mut()
            .unwrap()
            .push("nowhere".into());
    });
    let _ = expect_invalid(result, "case v_intersection_red_1091", "route_lane_ids");

    let (_, result) = write_modified("vehicle", |json| json["vehicle"]["length"] = 5.0.into());
    let _ = expect_invalid(result, "vehicle", "length");

    let (_, result) = write_modified("history", |json| json["history"][1]["t"] = (-0.9).into());
    let _ = expect_invalid(result, "history[1]", "t");
}

#[test]
fn non_finite_values_are_refused() {
    // JSON cannot spell NaN, so the parsed case is edited before the scene is built.
    let path = fixture("v_intersection_red_1091");
    let parse =
        || serde_json::from_str::<SceneCase>(&fixture_text("v_intersection_red_1091")).unwrap();
    let mut raw = parse();
    if let Some(Some(frame)) = raw.agents[0].frames.get_mut(7) {
        frame[0] = f64::NAN;
    }
    let _ = expect_invalid(raw.to_scene(&path), "agent ped_1", "frames[7]");
    let mut raw = parse();
    raw.ego.vx = f64::INFINITY;
    let _ = expect_invalid(raw.to_scene(&path), "ego", "vx");
    let mut raw = parse();
    raw.map.polygons[0].ring[1][1] = f64::NAN;
    let id = raw.map.polygons[0].id.clone();
    let _ = expect_invalid(raw.to_scene(&path), &format!("polygon {id}"), "ring[1]");
}

#[test]
fn ec_and_unknown_formats_are_refused_clearly() {
    let dir = temp_dir("format");
    let path = dir.join("v_ec_100.json");
    std::fs::write(
        &path,
        r#"{"format": "epdms-ec-case-v1", "case_id": "v_ec_100", "previous": {}}"#,
    )
    .unwrap();
    let message = expect_invalid(read_case_scene(&path), "case file", "format");
    assert!(
        message.contains("\"epdms-ec-case-v1\"") && message.contains("expected \"epdms-case-v1\""),
        "{message}"
    );

    std::fs::write(&path, r#"{"format": "epdms-case-v9"}"#).unwrap();
    let message = expect_invalid(read_case_scene(&path), "case file", "format");
    assert!(message.contains("found \"epdms-case-v9\""), "{message}");

    std::fs::write(&path, r#"{"case_id": "x"}"#).unwrap();
    let _ = expect_invalid(read_case_scene(&path), "case file", "format");
    std::fs::remove_dir_all(&dir).unwrap();
}
