//! Tests of the CommonRoad importer on the fixtures (SinD, NGSIM 2018b and 2020a, SUMO) and on small
//! hand-written documents for the rules and the bad-input cases.

use super::*;
use std::path::PathBuf;
use ztrs_scene::{LightState, Scene, TurnDirection};

fn fixture(rel: &str) -> PathBuf {
    ztrs_testkit::fixture("commonroad").join(rel)
}

fn config() -> CommonRoadConfig {
    let path = ztrs_testkit::repo_root().join("xtask/configs/import.toml");
    CommonRoadConfig::from_toml_file(&path).expect("the checked-in import config is valid")
}

const SIND: &str = "sind/CHN_SIND-8021_1_T-75.cr.xml.gz";

fn scene<'a>(import: &'a FileImport, id: &str) -> &'a Scene {
    import
        .entries()
        .iter()
        .map(|e| &e.scene)
        .find(|s| s.id == id)
        .unwrap_or_else(|| panic!("no scene {id}"))
}

#[test]
fn sind_is_read_at_its_real_half_second_step() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    assert_eq!(import.dt_s, 0.5);
    assert_eq!(import.group, "sind");
    assert_eq!(import.format_version, "2020a");
    assert_eq!(import.report.scenes, import.entries().len());
    assert!(import.report.scenes >= 15, "{:?}", import.report);
    // Car 10008 stands at the kerb of an exit lane for the whole recording: parked, not an ego.
    assert!(
        import
            .report
            .skips
            .iter()
            .any(|s| s.element == "obstacle 10008" && s.reason == "parked-off-lane")
    );
    assert!(
        import
            .entries()
            .iter()
            .all(|e| e.scene.source.ego_object_id.as_deref() != Some("10008"))
    );
    for entry in import.entries() {
        let scene = &entry.scene;
        let ego = scene.source.ego_object_id.as_deref().unwrap();
        assert!(
            scene.agents.iter().all(|a| a.id != ego),
            "{}: the ego is removed from the agents",
            scene.id
        );
        assert!(!scene.agents.is_empty());
        assert!(scene.source.lights_scorable);
        assert_eq!(scene.ego.history.len(), 4);
        assert_eq!(scene.ego.recorded_future.as_ref().map(Vec::len), Some(40));
        assert!(!scene.route.lane_ids.is_empty() && scene.route.centerline.len() >= 2);
    }
}

#[test]
fn a_known_agent_is_where_the_file_says_at_10_hz() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let scene = scene(&import, "CHN_SIND-8021_1_T-75/ego-10009/t4.5");
    let moto = scene.agents.iter().find(|a| a.id == "10001").unwrap();
    assert_eq!(moto.class, ztrs_scene::AgentClass::Vehicle);
    // File step 10 (5.0 s) is frame 5 of a scene at t0 = 4.5 s: x 19.7687, y 31.4806, heading 2.0932,
    // speed 2.597.
    let s = moto.frames[5].unwrap();
    assert!(
        (s.x - 19.7687).abs() < 1e-9
            && (s.y - 31.4806).abs() < 1e-9
            && (s.heading - 2.0932).abs() < 1e-9
    );
    assert!((s.vx.hypot(s.vy) - 2.597).abs() < 1e-9);
    // Frame 8 (5.3 s) lies 60 % of the way to step 11 (19.2978, 32.9014).
    let s = moto.frames[8].unwrap();
    assert!((s.x - (19.7687 + 0.6 * (19.2978 - 19.7687))).abs() < 1e-9);
    assert!((s.y - (31.4806 + 0.6 * (32.9014 - 31.4806))).abs() < 1e-9);
    // Its last step is 14 (7.0 s = frame 25): absent afterwards.
    assert!(moto.frames[25].is_some() && moto.frames[26].is_none());
    // A pedestrian circle becomes a square box of the diameter.
    let ped = scene.agents.iter().find(|a| a.id == "10613").unwrap();
    assert_eq!(ped.class, ztrs_scene::AgentClass::Pedestrian);
    assert_eq!(ped.length, ped.width);
}

#[test]
fn the_ego_box_shares_the_recorded_front_bumper() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let scene = scene(&import, "CHN_SIND-8021_1_T-75/ego-10009/t4.5");
    let text = ztrs_scene::files::read_text(&fixture(SIND)).unwrap();
    let mut report = ImportReport::default();
    let raw = xml::parse(&text, &fixture(SIND), &config().envelope, &mut report).unwrap();
    let car = raw.obstacles.iter().find(|o| o.id == "10009").unwrap();
    let state = car.states.iter().find(|s| s.step == 9).unwrap(); // 4.5 s
    let pose = scene.ego.current.pose;
    let back = 4.049 - car.length / 2.0;
    assert!((pose.x - (state.x - back * state.heading.cos())).abs() < 1e-9);
    assert!((pose.y - (state.y - back * state.heading.sin())).abs() < 1e-9);
    assert!((scene.ego.current.vx - state.velocity.unwrap()).abs() < 1e-9);
    assert_eq!(scene.ego.current.vy, 0.0);
}

#[test]
fn every_sample_has_its_previous_frame_half_a_second_earlier() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    for entry in import.entries() {
        let previous = entry.previous.as_ref().unwrap();
        assert!((entry.scene.source.t0_s - previous.source.t0_s - 0.5).abs() < 1e-9);
        assert_eq!(
            previous.source.ego_object_id,
            entry.scene.source.ego_object_id
        );
        // The previous frame's t0 state is this frame's history at −0.5 s.
        assert_eq!(previous.ego.current, entry.scene.ego.history[2].state);
        assert!(std::sync::Arc::ptr_eq(&previous.map, &entry.scene.map));
    }
}

#[test]
fn recorded_light_turns_yellow_at_step_19() {
    // Light 105 is green for 19 steps, yellow for 6, then red; it governs the connectors after
    // lanelets 18 and 19. Step 19 is 9.5 s (the raw SinD log: 9.68 s).
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let governed = ["45", "46", "37", "38", "39", "41", "24"];
    let mut checked = 0;
    for scene in import.entries().iter().map(|e| &e.scene) {
        let t0_tick = (scene.source.t0_s * 10.0).round() as i64;
        if !(56..=95).contains(&t0_tick) {
            continue;
        }
        for light in scene
            .traffic_lights
            .iter()
            .filter(|l| governed.contains(&l.lane_connector_id.as_str()))
        {
            let switch = (95 - t0_tick) as usize; // the frame at 9.5 s
            assert!(
                light.states[..switch]
                    .iter()
                    .all(|s| *s == LightState::Green),
                "{}",
                scene.id
            );
            assert_eq!(light.states[switch], LightState::Yellow, "{}", scene.id);
            let red = switch + 30; // 6 yellow steps of 0.5 s
            if red < light.states.len() {
                assert_eq!(light.states[red], LightState::Red);
                assert!(light.states[red].is_red() && !light.states[switch].is_red());
            }
            checked += 1;
        }
    }
    assert!(checked > 0, "some scene sees light 105 change");
}

#[test]
fn sind_right_turns_are_not_governed_by_the_signal() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let scene = &import.entries()[0].scene;
    for light in &scene.traffic_lights {
        let lane = scene.map.lane(&light.lane_connector_id).unwrap();
        assert!(lane.is_connector);
        assert_ne!(lane.turn, ztrs_scene::TurnDirection::Right);
    }
    let mut with_right = config();
    with_right.ignore_lights_on_right_turns.clear();
    let import = import_file(&fixture(SIND), &with_right).unwrap();
    let lights = &import.entries()[0].scene.traffic_lights;
    assert!(lights.len() > scene.traffic_lights.len());
}

#[test]
fn routes_hold_only_the_connectors_between_the_roadblocks_driven() {
    // Ego 10018 drives straight north through the junction at t0 = 20 s. Its route must not pick up
    // the crossing or merging connectors it passes over (their lights are red then).
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let s = scene(&import, "CHN_SIND-8021_1_T-75/ego-10018/t20.0");
    let connectors: Vec<&str> = s
        .route
        .lane_ids
        .iter()
        .filter(|id| s.map.lane(id).is_some_and(|l| l.is_connector))
        .map(String::as_str)
        .collect();
    assert!(!connectors.is_empty());
    let groups: std::collections::BTreeSet<&str> = connectors
        .iter()
        .map(|id| s.map.lane(id).map_or("", |l| l.roadblock_id.as_str()))
        .collect();
    assert_eq!(groups.len(), 1, "one roadblock connector: {groups:?}");
    for light in &s.traffic_lights {
        if s.route.lane_ids.contains(&light.lane_connector_id) {
            assert_ne!(
                light.states[0],
                LightState::Red,
                "{}",
                light.lane_connector_id
            );
        }
    }
    // Connector groups are named by the roadblocks they join.
    let group = groups.iter().next().copied().unwrap_or_default();
    assert!(
        group.starts_with("connectors:roadblock:") && group.contains(">roadblock:"),
        "{group}"
    );
}

#[test]
fn ngsim_2018b_and_2020a_both_import() {
    let old = import_file(&fixture("ngsim/USA_Peach-4_4_T-1.xml.gz"), &config()).unwrap();
    let new = import_file(&fixture("ngsim/USA_Peach-4_8_T-1.xml.gz"), &config()).unwrap();
    assert_eq!(old.format_version, "2018b");
    assert_eq!(new.format_version, "2020a");
    for import in [&old, &new] {
        assert_eq!(import.group, "ngsim");
        assert_eq!(import.dt_s, 0.1);
        assert!(import.report.scenes > 0);
        assert!(
            import
                .entries()
                .iter()
                .all(|e| !e.scene.source.lights_scorable)
        );
    }
    assert!(
        new.entries()
            .iter()
            .any(|e| !e.scene.traffic_lights.is_empty()),
        "2020a NGSIM has synthetic lights"
    );
    let freeway = import_file(&fixture("ngsim/USA_US101-16_1_T-1.xml.gz"), &config()).unwrap();
    assert!(freeway.report.scenes > 0);
    let speeds: Vec<f64> = freeway
        .entries()
        .iter()
        .map(|e| e.scene.ego.current.vx)
        .collect();
    assert!(speeds.iter().all(|v| v.is_finite() && *v >= 0.0));
}

#[test]
fn projected_coordinates_of_millions_of_metres_stay_exact() {
    let import = import_file(&fixture("sumo/DEU_Muc-17_1_T-1.xml.gz"), &config()).unwrap();
    assert_eq!(import.group, "sumo");
    assert!(import.report.scenes > 0);
    let pose = import.entries()[0].scene.ego.current.pose;
    assert!(pose.x.abs().max(pose.y.abs()) > 1e6, "{pose:?}");
    for scene in import.entries().iter().map(|e| &e.scene) {
        assert!(scene.ego.current.pose.heading.abs() <= std::f64::consts::PI);
        scene.validate().unwrap();
    }
}

#[test]
fn gzipped_and_plain_files_give_the_same_scenes() {
    let gz = fixture(SIND);
    let dir = std::env::temp_dir().join(format!("ztrs-import-plain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plain = dir.join("CHN_SIND-8021_1_T-75.cr.xml");
    std::fs::write(&plain, ztrs_scene::files::read_text(&gz).unwrap()).unwrap();
    let a = import_file(&gz, &config()).unwrap();
    let b = import_file(&plain, &config()).unwrap();
    assert_eq!(a.entries().len(), b.entries().len());
    for (x, y) in a.entries().iter().zip(b.entries()) {
        let mut y = y.scene.clone();
        y.source.file = x.scene.source.file.clone();
        assert_eq!(x.scene, y);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 2020a document: two lanelets in a row along +x (each 100 m, 3.5 m wide) and the given obstacles.
fn document(obstacles: &str, extra: &str) -> String {
    let bound = |x0: f64, y: f64| {
        (0..=4)
            .map(|i| format!("<point><x>{}</x><y>{y}</y></point>", x0 + 25.0 * i as f64))
            .collect::<String>()
    };
    format!(
        r#"<commonRoad timeStepSize="0.1" commonRoadVersion="2020a" benchmarkID="TEST-1" source="test">
  <lanelet id="1"><leftBound>{}</leftBound><rightBound>{}</rightBound><successor ref="2"/></lanelet>
  <lanelet id="2"><leftBound>{}</leftBound><rightBound>{}</rightBound><predecessor ref="1"/></lanelet>
  {extra}
  {obstacles}
</commonRoad>"#,
        bound(0.0, 1.75),
        bound(0.0, -1.75),
        bound(100.0, 1.75),
        bound(100.0, -1.75),
    )
}

/// A car along y = 0 from x = `x0` at `v` m/s, states at steps 0..=n.
fn car(id: &str, x0: f64, v: f64, n: usize) -> String {
    let state = |k: usize| {
        format!(
            "<time><exact>{k}</exact></time><position><point><x>{}</x><y>0.0</y></point></position>\
             <orientation><exact>0.0</exact></orientation><velocity><exact>{v}</exact></velocity>",
            x0 + v * 0.1 * k as f64
        )
    };
    let trajectory: String = (1..=n)
        .map(|k| format!("<state>{}</state>", state(k)))
        .collect();
    format!(
        r#"<dynamicObstacle id="{id}"><type>car</type><shape><rectangle><length>4.0</length><width>1.8</width></rectangle></shape>
        <initialState>{}</initialState><trajectory>{trajectory}</trajectory></dynamicObstacle>"#,
        state(0)
    )
}

fn import_text(text: &str) -> Result<FileImport> {
    import_str(text, Path::new("test.xml"), &config())
}

#[test]
fn a_straight_road_gives_samples_every_two_seconds() {
    let import = import_text(&document(
        &(car("7", 5.0, 10.0, 80) + &car("8", 40.0, 8.0, 30)),
        "",
    ))
    .unwrap();
    // Car 7 is present 8.0 s: t0 = 2.0 s and 4.0 s. Car 8 is too short to be an ego.
    let ids: Vec<&str> = import
        .entries()
        .iter()
        .map(|e| e.scene.id.as_str())
        .collect();
    assert_eq!(ids, ["TEST-1/ego-7/t2.0", "TEST-1/ego-7/t4.0"]);
    assert_eq!(import.report.egos, 1);
    assert_eq!(import.report.skipped.get("ego-too-short"), Some(&1));
    let scene = &import.entries()[0].scene;
    assert_eq!(scene.ego.command, ztrs_scene::DrivingCommand::Straight);
    assert!((scene.ego.current.vx - 10.0).abs() < 1e-9 && scene.ego.current.ax.abs() < 1e-9);
    // Front bumper at 5 + 20 + 2 = 27 m: rear axle at 27 − 4.049.
    assert!((scene.ego.current.pose.x - (27.0 - 4.049)).abs() < 1e-9);
    let mut lanes = scene.route.lane_ids.clone();
    lanes.sort();
    assert_eq!(
        lanes,
        ["1", "2", "2~ext"],
        "the route follows the road and its extension"
    );
    let other = scene.agents.iter().find(|a| a.id == "8").unwrap();
    assert!((other.frames[0].unwrap().x - (40.0 + 8.0 * 2.0)).abs() < 1e-9);
    assert!(other.frames[11].is_none(), "car 8 ends at 3.0 s = frame 10");
    // Map: two lanes and the extension of the second; lanes in a row are separate roadblocks (the
    // extension joins its predecessor's).
    let layers: Vec<_> = scene.map.polygons.iter().map(|p| p.layer).collect();
    assert_eq!(
        layers
            .iter()
            .filter(|l| **l == ztrs_scene::MapLayer::Lane)
            .count(),
        3
    );
    assert_eq!(
        layers
            .iter()
            .filter(|l| **l == ztrs_scene::MapLayer::Roadblock)
            .count(),
        2
    );
    let extension = scene.map.lane("2~ext").unwrap();
    assert!(
        extension.synthetic && extension.roadblock_id == scene.map.lane("2").unwrap().roadblock_id
    );
}

#[test]
fn malformed_xml_names_the_line() {
    let text = document(&car("7", 5.0, 10.0, 80), "").replacen("</lanelet>", "</lanelot>", 1);
    match import_text(&text) {
        Err(Error::Xml { line, .. }) => assert_eq!(line, 2),
        other => panic!("expected an XML error, got {:?}", other.err()),
    }
}

#[test]
fn unusable_items_are_counted_skips_with_the_element() {
    let bad_lanelet = r#"<lanelet id="9"><leftBound><point><x>0</x><y>5</y></point></leftBound>
        <rightBound><point><x>0</x><y>9</y></point><point><x>5</x><y>9</y></point></rightBound></lanelet>"#;
    let nan_lanelet = r#"<lanelet id="10"><leftBound><point><x>abc</x><y>5</y></point><point><x>1</x><y>5</y></point></leftBound>
        <rightBound><point><x>0</x><y>9</y></point><point><x>5</x><y>9</y></point></rightBound></lanelet>"#;
    let no_states = r#"<dynamicObstacle id="20"><type>car</type><shape><rectangle><length>4</length><width>2</width></rectangle></shape></dynamicObstacle>"#;
    let nan_state = car("21", 0.0, 5.0, 10)
        .replacen("<x>0</x>", "<x>NaN</x>", 1)
        .replacen("<exact>5</exact>", "<exact>NaN</exact>", 1);
    let unknown = "<weather>rain</weather>";
    let odd_type = car("22", 0.0, 5.0, 10).replace("<type>car</type>", "<type>hovercraft</type>");
    let extra = format!("{bad_lanelet}{nan_lanelet}{no_states}{nan_state}{unknown}{odd_type}");
    let import = import_text(&document(&car("7", 5.0, 10.0, 80), &extra)).unwrap();
    let reasons: Vec<(&str, &str)> = import
        .report
        .skips
        .iter()
        .map(|s| (s.element.as_str(), s.reason.as_str()))
        .collect();
    assert!(
        reasons.contains(&("lanelet 9", "lanelet-too-few-points")),
        "{reasons:?}"
    );
    assert!(
        reasons.contains(&("lanelet 10", "lanelet-bad-point")),
        "{reasons:?}"
    );
    assert!(
        reasons.contains(&("dynamicObstacle 20", "obstacle-without-states")),
        "{reasons:?}"
    );
    assert!(
        reasons.contains(&("dynamicObstacle 21", "obstacle-bad-state")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(e, r)| e.starts_with("<weather>") && *r == "unknown-element"),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(e, r)| e.starts_with("obstacle 22") && *r == "obstacle-unknown-type"),
        "{reasons:?}"
    );
    let detail = &import
        .report
        .skips
        .iter()
        .find(|s| s.element == "lanelet 10")
        .unwrap()
        .detail;
    assert!(detail.contains("`abc` is not a number"), "{detail}");
    // The good car still gives its samples.
    assert_eq!(import.report.scenes, 2);
}

#[test]
fn unusable_files_are_errors_naming_the_field() {
    let text = document("", "").replace("2020a", "2017a");
    match import_text(&text) {
        Err(Error::Invalid { field, .. }) => assert_eq!(field, "commonRoadVersion"),
        other => panic!("{:?}", other.err()),
    }
    let text = document("", "").replace(r#"timeStepSize="0.1""#, r#"timeStepSize="-1""#);
    assert!(
        matches!(import_text(&text), Err(Error::Invalid { field, .. }) if field == "timeStepSize")
    );
    assert!(matches!(import_text("<html/>"), Err(Error::Invalid { field, .. }) if field == "root"));
    assert!(matches!(
        import_file(Path::new("/no/such/file.xml"), &config()),
        Err(Error::File(ztrs_scene::Error::Io { .. }))
    ));
}

#[test]
fn the_config_is_validated() {
    let base = std::fs::read_to_string(ztrs_testkit::repo_root().join("xtask/configs/import.toml"))
        .unwrap();
    let path = Path::new("import.toml");
    let bad = base.replace("t0_spacing_s = 2.0", "t0_spacing_s = 0.05");
    assert!(
        matches!(CommonRoadConfig::from_toml_str(&bad, path), Err(Error::Config { field, .. }) if field == "commonroad.t0_spacing_s")
    );
    let unknown = base.replace("[commonroad]", "[commonroad]\nsurprise = 1");
    let err = CommonRoadConfig::from_toml_str(&unknown, path)
        .unwrap_err()
        .to_string();
    assert!(err.contains("surprise"), "{err}");
    let groups = base.replace(r#"["sind"]"#, r#"["mars"]"#);
    assert!(CommonRoadConfig::from_toml_str(&groups, path).is_err());
}

/// Two lanelets in a row with a slit of `gap` metres between them.
fn slit_document(gap: f64) -> String {
    let bound = |x0: f64, y: f64| {
        (0..=4)
            .map(|i| format!("<point><x>{}</x><y>{y}</y></point>", x0 + 25.0 * i as f64))
            .collect::<String>()
    };
    format!(
        r#"<commonRoad timeStepSize="0.1" commonRoadVersion="2020a" benchmarkID="SLIT" source="test">
  <lanelet id="1"><leftBound>{}</leftBound><rightBound>{}</rightBound><successor ref="2"/></lanelet>
  <lanelet id="2"><leftBound>{}</leftBound><rightBound>{}</rightBound><predecessor ref="1"/></lanelet>
  {}
</commonRoad>"#,
        bound(0.0, 1.75),
        bound(0.0, -1.75),
        bound(100.0 + gap, 1.75),
        bound(100.0 + gap, -1.75),
        car("7", 5.0, 10.0, 80)
    )
}

fn inside(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let mut j = ring.len() - 1;
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[j]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn drivable_at(map: &ztrs_scene::Map, p: [f64; 2]) -> bool {
    map.polygons
        .iter()
        .filter(|poly| poly.layer.is_drivable())
        .any(|poly| inside(&poly.exterior, p))
}

#[test]
fn slits_narrower_than_the_setting_are_filled() {
    let narrow = import_text(&slit_document(0.5)).unwrap();
    let scene = &narrow.entries()[0].scene;
    assert!(
        scene
            .map
            .polygons
            .iter()
            .any(|p| p.id.starts_with("gap-fill#"))
    );
    assert!(drivable_at(&scene.map, [100.25, 0.0]) && drivable_at(&scene.map, [100.25, 1.5]));
    assert!(
        !drivable_at(&scene.map, [100.25, 1.9]),
        "the road's outer edge does not move"
    );
    let wide = import_text(&slit_document(3.0)).unwrap();
    assert!(
        !drivable_at(&wide.entries()[0].scene.map, [101.5, 0.0]),
        "a 3 m gap is not a slit"
    );
    let mut off = config();
    off.fill_gaps_narrower_than_m = 0.0;
    let unfilled = import_str(&slit_document(0.5), Path::new("t.xml"), &off).unwrap();
    assert!(!drivable_at(
        &unfilled.entries()[0].scene.map,
        [100.25, 0.0]
    ));
}

/// SinD lists connector 29 (a right turn of about −92°) as both a left and a right successor of its
/// incoming lane; its centre line decides, so it is a right turn and, in SinD, ungoverned by the light.
#[test]
fn a_connector_listed_under_two_turns_takes_the_turn_of_its_centre_line() {
    let import = import_file(&fixture(SIND), &config()).unwrap();
    let map = &import.recording().map;
    let lane = map.lane("29").expect("connector 29 in the SinD map");
    assert!(lane.is_connector);
    assert_eq!(lane.turn, TurnDirection::Right);
    assert!(
        import
            .recording()
            .lights
            .iter()
            .all(|l| l.lane_connector_id != "29"),
        "a SinD right turn has no light"
    );
    // Every connector of the map has a known turn.
    let unknown: Vec<&str> = map
        .lanes
        .iter()
        .filter(|l| l.is_connector && l.turn == TurnDirection::Unknown)
        .map(|l| l.id.as_str())
        .collect();
    assert!(unknown.is_empty(), "{unknown:?}");
}

fn length(line: &[[f64; 2]]) -> f64 {
    line.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// The point `s` metres along `line`.
fn point_at(line: &[[f64; 2]], s: f64) -> [f64; 2] {
    let mut walked = 0.0;
    for w in line.windows(2) {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if walked + len >= s && len > 0.0 {
            let t = (s - walked) / len;
            return [
                w[0][0] + (w[1][0] - w[0][0]) * t,
                w[0][1] + (w[1][1] - w[0][1]) * t,
            ];
        }
        walked += len;
    }
    line[line.len() - 1]
}

#[test]
fn the_stop_line_table_moves_the_connector_starts_of_a_sind_approach() {
    use crate::stop_lines::{ShiftSource, file_evidence, geometry_digest};
    let with_table = config();
    let table = with_table
        .stop_lines
        .clone()
        .expect("import.toml names a stop-line table");
    let mut without = with_table.clone();
    without.stop_lines = None;
    let plain = import_file(&fixture(SIND), &without).unwrap();
    let moved = import_file(&fixture(SIND), &with_table).unwrap();
    let (before, after) = (&plain.recording().map, &moved.recording().map);

    // The fixture's intersection is the one the table was measured on (236 SinD files), and its approach
    // 11 has enough red stops of its own: p95 0.18 m + 0.5 m.
    let entry = table
        .map(&geometry_digest(&before.lanes))
        .expect("the SinD intersection is in the checked-in table");
    assert_eq!(entry.files, 236);
    let approach = entry.approaches.iter().find(|a| a.lane == "11").unwrap();
    assert_eq!(approach.source, ShiftSource::Approach);
    assert!(approach.red_stops >= table.rule.min_stops_per_approach);
    let p95 = approach.percentile_m.unwrap();
    assert_eq!(approach.shift_m, ((p95 + 0.5) * 100.0).round() / 100.0);
    assert_eq!(approach.shift_m, 0.68);
    let shift = approach.shift_m;
    assert_eq!(moved.report.stop_lines_moved, entry.approaches.len());
    assert_eq!(plain.report.stop_lines_moved, 0);

    // The lane gains the shift, each of its connectors loses it, and they still meet.
    let lane = |map: &ztrs_scene::Map, id: &str| map.lane(id).unwrap().clone();
    let (lane_before, lane_after) = (lane(before, "11"), lane(after, "11"));
    assert!(
        (length(&lane_after.centerline) - length(&lane_before.centerline) - shift).abs() < 1e-6
    );
    let connectors: Vec<String> = lane_before
        .successors
        .iter()
        .filter(|s| before.lane(s).is_some_and(|l| l.is_connector))
        .cloned()
        .collect();
    assert!(connectors.contains(&"35".to_string()), "{connectors:?}");
    let end = lane_after.centerline[lane_after.centerline.len() - 1];
    for id in &connectors {
        let (c_before, c_after) = (lane(before, id), lane(after, id));
        assert!((length(&c_before.centerline) - length(&c_after.centerline) - shift).abs() < 1e-6);
        let start = c_after.centerline[0];
        let expected = point_at(&c_before.centerline, shift);
        assert!((start[0] - expected[0]).hypot(start[1] - expected[1]) < 1e-9);
        // Turning connectors start beside the lane's new end by centimetres (shift² / 2R).
        assert!(
            (start[0] - end[0]).hypot(start[1] - end[1]) < 0.05,
            "connector {id}"
        );
        // The red-light polygon no longer covers the first metres; the drivable area still does.
        let old_start = c_before.centerline[0];
        let just_in = point_at(&c_before.centerline, 0.5 * shift);
        let red = &after.polygon(id).unwrap().exterior;
        assert!(
            !inside(red, just_in),
            "connector {id}: {just_in:?} is no longer in it"
        );
        assert!(inside(red, point_at(&c_before.centerline, shift + 0.2)));
        assert!(inside(&before.polygon(id).unwrap().exterior, just_in));
        assert!(drivable_at(after, just_in) && drivable_at(after, old_start));
    }
    // Intersections are made from the connectors the file gives: the drivable area is unchanged there.
    let intersections = |map: &ztrs_scene::Map| {
        map.polygons
            .iter()
            .filter(|p| p.layer == ztrs_scene::MapLayer::Intersection)
            .cloned()
            .collect::<Vec<_>>()
    };
    assert_eq!(intersections(before), intersections(after));
    // Lanes that are not approaches keep their geometry.
    for l in &before.lanes {
        let touched = entry.shift_m(&l.id).is_some()
            || l.predecessors.iter().any(|p| entry.shift_m(p).is_some());
        if !touched {
            assert_eq!(Some(l), after.lane(&l.id), "lane {}", l.id);
        }
    }

    // The fixture's red stop at approach 11 (car 10012 waits 1.37 m before the file's line) is measured
    // the same on the plain import and sits `shift` further from the moved line.
    let rule = &table.rule;
    let stop_of = |import: &FileImport| {
        let evidence = file_evidence(import.recording(), rule).unwrap();
        assert_eq!(evidence.red_stops.len(), 1, "{evidence:?}");
        evidence.red_stops[0].clone()
    };
    let (lane_id, position) = stop_of(&plain);
    assert_eq!(lane_id, "11");
    assert!((position + 1.37).abs() < 0.005, "{position}");
    let (_, moved_position) = stop_of(&moved);
    assert!((position - moved_position - shift).abs() < 1e-6);
}

/// Finite but absurd numbers are refused where they are read, with the element, the field and the
/// envelope setting: a map point skips its lanelet, a state or a size skips its obstacle, a header
/// fails the file. The sane car of the file still gives its samples.
#[test]
fn numbers_outside_the_envelope_are_refused_where_they_are_read() {
    let far_lanelet = r#"<lanelet id="9"><leftBound><point><x>1e200</x><y>5</y></point><point><x>1</x><y>5</y></point></leftBound>
        <rightBound><point><x>0</x><y>9</y></point><point><x>5</x><y>9</y></point></rightBound></lanelet>"#;
    let far_state = car("21", 0.0, 5.0, 10).replacen("<x>0.5</x>", "<x>1e300</x>", 1);
    let late =
        car("22", 0.0, 5.0, 10).replacen("<exact>3</exact></time>", "<exact>1e9</exact></time>", 1);
    let negative =
        car("23", 0.0, 5.0, 10).replacen("<exact>0</exact></time>", "<exact>-4</exact></time>", 1);
    let huge = car("24", 0.0, 5.0, 10).replacen("<length>4.0</length>", "<length>1e9</length>", 1);
    let fast = car("25", 0.0, 5.0, 10).replacen(
        "<exact>5</exact></velocity>",
        "<exact>1e5</exact></velocity>",
        1,
    );
    let spun = car("26", 0.0, 5.0, 10).replacen(
        "<exact>0.0</exact></orientation>",
        "<exact>1e12</exact></orientation>",
        1,
    );
    for (what, needle) in [
        (&far_state, "1e300"),
        (&late, "1e9"),
        (&negative, "-4"),
        (&huge, "1e9"),
        (&fast, "1e5"),
        (&spun, "1e12"),
    ] {
        assert!(what.contains(needle), "the mutation of {needle} took");
    }
    let racing_lanelet = r#"<lanelet id="11"><leftBound><point><x>0</x><y>25</y></point><point><x>5</x><y>25</y></point></leftBound>
        <rightBound><point><x>0</x><y>20</y></point><point><x>5</x><y>20</y></point></rightBound><speedLimit>1e20</speedLimit></lanelet>"#;
    let extra =
        format!("{far_lanelet}{racing_lanelet}{far_state}{late}{negative}{huge}{fast}{spun}");
    let import = import_text(&document(&car("7", 5.0, 10.0, 80), &extra)).unwrap();
    let skip = |element: &str| {
        import
            .report
            .skips
            .iter()
            .find(|s| s.element == element)
            .unwrap_or_else(|| panic!("{element} not skipped: {:?}", import.report.skips))
    };
    for (element, reason, words) in [
        ("lanelet 9", "lanelet-bad-point", "max_abs_coordinate_m"),
        ("lanelet 11", "bad-speed-limit", "max_speed_mps"),
        (
            "dynamicObstacle 21",
            "obstacle-bad-state",
            "max_abs_coordinate_m",
        ),
        ("dynamicObstacle 22", "obstacle-bad-state", "max_time_step"),
        ("dynamicObstacle 23", "obstacle-bad-state", "negative"),
        (
            "dynamicObstacle 24",
            "obstacle-bad-shape",
            "max_object_size_m",
        ),
        ("dynamicObstacle 25", "obstacle-bad-state", "max_speed_mps"),
        (
            "dynamicObstacle 26",
            "obstacle-bad-state",
            "max_abs_orientation_rad",
        ),
    ] {
        let s = skip(element);
        assert_eq!(s.reason, reason, "{element}");
        assert!(s.detail.contains(words), "{element}: {}", s.detail);
    }
    assert!(!import.entries().is_empty(), "car 7 still gives samples");
    assert!(
        import.entries().iter().all(|e| e
            .scene
            .agents
            .iter()
            .all(|a| a.id == "7" || a.id.parse::<u32>().is_ok_and(|n| n < 21))),
        "no refused obstacle reaches a scene"
    );
    // The longest recording the envelope allows (a state at its last time step) imports in bounded
    // time and with a bounded report.
    let long = car("30", 0.0, 5.0, 10).replacen(
        "<exact>10</exact></time>",
        "<exact>1000000</exact></time>",
        1,
    );
    assert!(long.contains("1000000"));
    let started = std::time::Instant::now();
    let import = import_text(&document(&(car("7", 5.0, 10.0, 80) + &long), "")).unwrap();
    assert!(
        started.elapsed().as_secs_f64() < 10.0,
        "{:?}",
        started.elapsed()
    );
    assert!(
        import.report.skips.len() < 100_000,
        "{} skips",
        import.report.skips.len()
    );
    // A header outside the envelope fails the file, naming the field.
    let slow_clock = document(&car("7", 5.0, 10.0, 80), "").replacen(
        "timeStepSize=\"0.1\"",
        "timeStepSize=\"1e9\"",
        1,
    );
    match import_text(&slow_clock) {
        Err(Error::Invalid { field, reason, .. }) => {
            assert_eq!(field, "timeStepSize");
            assert!(reason.contains("max_time_step_size_s"), "{reason}");
        }
        other => panic!("expected a refusal, got {:?}", other.err()),
    }
}

/// Structural faults are counted skips with their reasons, not silently accepted: a duplicate lanelet
/// or obstacle id (the first is kept), an obstacle id equal to a lanelet id, a reference to a lanelet
/// the file does not have (the reference is dropped), two different states at one time step.
#[test]
fn structural_faults_are_counted_skips() {
    let twin_lanelet = r#"<lanelet id="2"><leftBound><point><x>0</x><y>50</y></point><point><x>5</x><y>50</y></point></leftBound>
        <rightBound><point><x>0</x><y>45</y></point><point><x>5</x><y>45</y></point></rightBound></lanelet>"#;
    let dangling = r#"<lanelet id="3"><leftBound><point><x>0</x><y>80</y></point><point><x>5</x><y>80</y></point></leftBound>
        <rightBound><point><x>0</x><y>75</y></point><point><x>5</x><y>75</y></point></rightBound><successor ref="99"/><adjacentLeft ref="98" drivingDir="same"/></lanelet>"#;
    let extra = format!("{twin_lanelet}{dangling}");
    let twice_at_two =
        car("8", 40.0, 8.0, 30).replacen("<exact>3</exact></time>", "<exact>2</exact></time>", 1);
    let obstacles = car("7", 5.0, 10.0, 80)
        + &car("7", 40.0, 8.0, 30)
        + &car("1", 60.0, 8.0, 30)
        + &twice_at_two;
    let import = import_text(&document(&obstacles, &extra)).unwrap();
    let reasons: Vec<(&str, &str)> = import
        .report
        .skips
        .iter()
        .map(|s| (s.element.as_str(), s.reason.as_str()))
        .collect();
    for want in [
        ("lanelet 2", "lanelet-duplicate-id"),
        ("lanelet 3", "lanelet-missing-reference"),
        ("obstacle 7", "obstacle-duplicate-id"),
        ("obstacle 1", "obstacle-id-conflict"),
        ("dynamicObstacle 8", "obstacle-bad-state"),
    ] {
        assert!(reasons.contains(&want), "{want:?} not in {reasons:?}");
    }
    assert_eq!(
        import.report.skipped.get("lanelet-missing-reference"),
        Some(&2),
        "successor 99 and adjacentLeft 98"
    );
    // The first car 7 is kept and still gives its samples on the first lanelet 2.
    assert!(
        import
            .entries()
            .iter()
            .any(|e| e.scene.id == "TEST-1/ego-7/t2.0")
    );
}
