//! Unit tests of the scene model and the dataset file.

use super::*;
use std::sync::Arc;

fn ego_state(x: f64) -> EgoState {
    EgoState {
        pose: Pose::new(x, 0.0, 0.0),
        vx: 5.0,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    }
}

fn scene(id: &str, map: &Arc<Map>) -> Scene {
    let frames = (0..NUM_FRAMES)
        .map(|k| {
            Some(AgentState {
                x: 20.0 + k as f64,
                y: 0.0,
                heading: 0.0,
                vx: 10.0,
                vy: 0.0,
            })
        })
        .collect();
    Scene {
        id: id.to_string(),
        source: SceneSource {
            file: "test".into(),
            group: "test".into(),
            ego_object_id: Some("7".into()),
            t0_s: 2.0,
            lights_scorable: true,
        },
        map: Arc::clone(map),
        route: Route {
            lane_ids: vec!["lane".into()],
            centerline: vec![[0.0, 0.0], [100.0, 0.0]],
        },
        ego: Ego {
            vehicle: VehicleParameters::pacifica(),
            current: ego_state(0.0),
            history: (0..4)
                .map(|i| TimedEgoState {
                    t: -1.5 + 0.5 * i as f64,
                    state: ego_state(-7.5 + 2.5 * i as f64),
                })
                .collect(),
            recorded_future: None,
            command: DrivingCommand::Straight,
        },
        agents: vec![Agent {
            id: "a".into(),
            class: AgentClass::Vehicle,
            length: 4.5,
            width: 1.8,
            frames,
        }],
        traffic_lights: vec![TrafficLight {
            lane_connector_id: "lane".into(),
            states: vec![LightState::Green; NUM_FRAMES],
        }],
        reference_plan: None,
    }
}

fn map() -> Arc<Map> {
    Arc::new(Map {
        name: "m".into(),
        polygons: vec![MapPolygon {
            id: "rb".into(),
            layer: MapLayer::Roadblock,
            exterior: vec![[0.0, -2.0], [100.0, -2.0], [100.0, 2.0], [0.0, 2.0]],
            holes: vec![],
        }],
        lanes: vec![],
        stop_lines: vec![],
    })
}

#[test]
fn pacifica_corners_follow_the_spec() {
    let vehicle = VehicleParameters::pacifica();
    assert!((vehicle.rear_axle_to_center() - 1.461).abs() < 1e-12);
    let corners = vehicle.corners(&Pose::new(0.0, 0.0, 0.0));
    // FL, RL, RR, FR.
    let expected = [
        [4.049, 1.1485],
        [-1.127, 1.1485],
        [-1.127, -1.1485],
        [4.049, -1.1485],
    ];
    for (c, e) in corners.iter().zip(expected) {
        assert!(
            (c[0] - e[0]).abs() < 1e-12 && (c[1] - e[1]).abs() < 1e-12,
            "{c:?} vs {e:?}"
        );
    }
}

#[test]
fn angle_wraps_match_numpy_and_nuplan() {
    use std::f64::consts::PI;
    assert!((normalize_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
    assert_eq!(principal_value(PI), -PI);
    assert!((principal_value(-4.56) - (-4.56 + 2.0 * PI)).abs() < 1e-12);
}

#[test]
fn dataset_round_trips_and_shares_maps() {
    let shared = map();
    let mut dataset = Dataset::new();
    for i in 0..3 {
        let previous = scene(&format!("s{i}/prev"), &shared);
        dataset
            .push(DatasetEntry {
                scene: scene(&format!("s{i}"), &shared),
                previous: Some(previous),
            })
            .unwrap();
    }
    assert_eq!(dataset.n_maps(), 1);
    let dir = std::env::temp_dir().join(format!("ztrs-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("d.ztrs");
    dataset.save(&path).unwrap();
    let loaded = Dataset::load(&path).unwrap();
    assert_eq!(loaded, dataset);
    assert_eq!(
        loaded.n_maps(),
        1,
        "maps are stored once and shared again after loading"
    );
    assert_eq!(loaded.previous(1).map(|s| s.id.as_str()), Some("s1/prev"));
    assert_eq!(loaded.get("s2").map(|s| s.id.as_str()), Some("s2"));
    assert_eq!(
        loaded.content_hash().unwrap(),
        dataset.content_hash().unwrap()
    );

    let bytes = std::fs::read(&path).unwrap();
    let truncated = Dataset::from_bytes(&bytes[..bytes.len() - 10], &path).unwrap_err();
    assert!(matches!(truncated, Error::Corrupt { .. }), "{truncated}");
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 1;
    assert!(matches!(
        Dataset::from_bytes(&flipped, &path).unwrap_err(),
        Error::Corrupt { .. }
    ));
    let mut version = bytes.clone();
    version[8] = 99;
    assert!(matches!(
        Dataset::from_bytes(&version, &path).unwrap_err(),
        Error::Version { found: 99, .. }
    ));
    assert!(matches!(
        Dataset::from_bytes(b"not a dataset", &path).unwrap_err(),
        Error::BadMagic { .. }
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_scenes_are_refused_with_the_field() {
    let mut dataset = Dataset::new();
    let mut bad = scene("bad", &map());
    bad.agents[0].frames[3] = Some(AgentState {
        x: f64::NAN,
        y: 0.0,
        heading: 0.0,
        vx: 0.0,
        vy: 0.0,
    });
    let err = dataset
        .push(DatasetEntry {
            scene: bad,
            previous: None,
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "scene bad: field `agents[a].frames[3]`: non-finite, or beyond the physical range (|position| <= 1e8 m, |heading| <= 1e3 rad, |speed|, |acceleration| <= 1e3, |time from t0| <= 3600 s)"
    );
    let ok = scene("ok", &map());
    dataset
        .push(DatasetEntry {
            scene: ok.clone(),
            previous: None,
        })
        .unwrap();
    assert!(matches!(
        dataset.push(DatasetEntry {
            scene: ok,
            previous: None
        }),
        Err(Error::DuplicateId(_))
    ));
}

/// Finite but absurd numbers are refused like non-finite ones, naming the field: they would overflow
/// the metric's geometry (an ego at 1e300 m scored DAC 0 everywhere; a route point at -1e300 m gave
/// progress NaN).
#[test]
fn numbers_beyond_the_physical_range_are_refused() {
    let map = map();
    let good = scene("s", &map);
    good.validate().unwrap();
    type Edit = Box<dyn Fn(&mut Scene)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("ego.current", Box::new(|s| s.ego.current.pose.x = 1e300)),
        ("ego.current", Box::new(|s| s.ego.current.vx = 1e5)),
        (
            "ego.current",
            Box::new(|s| s.ego.current.pose.heading = -1e12),
        ),
        (
            "route.centerline",
            Box::new(|s| s.route.centerline[1][1] = -1e300),
        ),
        (
            "agents[a].frames[3]",
            Box::new(|s| s.agents[0].frames[3].as_mut().unwrap().heading = -1e300),
        ),
        (
            "agents[a].length/width",
            Box::new(|s| s.agents[0].length = 1e9),
        ),
    ];
    for (field, edit) in cases {
        let mut bad = good.clone();
        edit(&mut bad);
        match bad.validate() {
            Err(Error::InvalidScene {
                field: f, reason, ..
            }) => {
                assert_eq!(f, field);
                assert!(
                    reason.contains("range") || reason.contains("1e3"),
                    "{reason}"
                );
            }
            other => panic!("{field}: {other:?}"),
        }
    }
    // Within the range everything still validates: a UTM northing, a heading of a few turns.
    let mut far = good.clone();
    far.ego.current.pose.y = 5.6e6;
    far.ego.current.pose.heading = 20.0;
    far.validate().unwrap();
}

#[test]
fn the_scene_before_t0_has_the_ego_and_agents_where_they_were_and_no_future() {
    let scene = crate::synthetic::road_scene();
    let car = &scene.agents[0];
    let s = car.frames[0].unwrap();
    let past = vec![crate::PastAgents {
        seconds_before_t0: 0.5,
        boxes: vec![crate::PastBox {
            id: car.id.clone(),
            class: car.class,
            corners: crate::box_corners(s.x - 1.5, s.y - 0.5, s.heading, car.length, car.width),
        }],
    }];
    let before = crate::scene_before(&scene, &past, 0.5).unwrap();
    let then = scene
        .ego
        .history
        .iter()
        .find(|h| (h.t + 0.5).abs() < 1e-9)
        .unwrap();
    assert_eq!(before.ego.current, then.state);
    assert!(before.ego.history.iter().all(|h| h.t < then.t));
    assert!(before.ego.recorded_future.is_none() && before.reference_plan.is_none());
    let moved = before.agents[0].frames[0].unwrap();
    assert!((moved.x - (s.x - 1.5)).abs() < 1e-9 && (moved.y - (s.y - 0.5)).abs() < 1e-9);
    assert!((moved.heading - s.heading).abs() < 1e-9);
    assert!(before.agents[0].frames[1..].iter().all(Option::is_none));
    // Agents not seen then are absent; no history state then: none.
    assert!(
        before.agents[1..]
            .iter()
            .all(|a| a.frames.iter().all(Option::is_none))
    );
    assert!(crate::scene_before(&scene, &past, 7.0).is_none());
}
