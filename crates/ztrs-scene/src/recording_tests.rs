//! Unit tests of recordings, cuts and the dataset file's recording entries.

use super::*;
use std::path::Path;
use std::sync::Arc;

fn lane(id: &str, y: f64, x0: f64, x1: f64) -> Lane {
    Lane {
        id: id.into(),
        is_connector: false,
        roadblock_id: "rb".into(),
        centerline: vec![[x0, y], [x1, y]],
        left_boundary: vec![[x0, y + 1.75], [x1, y + 1.75]],
        right_boundary: vec![[x0, y - 1.75], [x1, y - 1.75]],
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(10.0),
        turn: TurnDirection::Unknown,
        synthetic: false,
    }
}

fn map() -> Arc<Map> {
    Arc::new(Map {
        name: "road".into(),
        polygons: vec![MapPolygon {
            id: "rb".into(),
            layer: MapLayer::Roadblock,
            exterior: vec![[0.0, -2.0], [400.0, -2.0], [400.0, 2.0], [0.0, 2.0]],
            holes: vec![],
        }],
        lanes: vec![lane("a", 0.0, 0.0, 200.0), lane("b", 0.0, 200.0, 400.0)],
        stop_lines: vec![],
    })
}

/// A car driving along x at 10 m/s from tick `first` for `ticks` ticks, starting at `x0`.
fn car(id: &str, first: i64, ticks: usize, x0: f64, y: f64) -> RecordedObject {
    RecordedObject {
        id: id.into(),
        kind: "car".into(),
        class: AgentClass::Vehicle,
        length: 4.0,
        width: 1.8,
        first_tick: first,
        states: (0..ticks)
            .map(|k| ObjectState {
                x: x0 + k as f64,
                y,
                heading: 0.0,
                speed: 10.0,
                acceleration: 0.5,
                yaw_rate: 0.01,
            })
            .collect(),
        gaps: vec![],
    }
}

fn recording() -> Recording {
    Recording {
        name: "rec".into(),
        source: RecordingSource {
            file: "data/rec.xml".into(),
            group: "sumo".into(),
            lights_scorable: true,
        },
        map: map(),
        cut: CutSettings {
            vehicle: VehicleParameters::pacifica(),
            ego_alignment: EgoAlignment::FrontBumper,
            agent_radius_m: 50.0,
        },
        objects: vec![
            car("ego", 0, 100, 10.0, 0.0),
            // Ahead of the ego within the radius.
            car("near", 10, 100, 40.0, 0.0),
            // Far away the whole time.
            car("far", 0, 100, 300.0, 0.0),
            // Appears only after the horizon of t0 = 20.
            car("late", 70, 20, 20.0, 0.0),
        ],
        lights: vec![LightTimeline::from_ticks(
            "a".into(),
            0,
            (0..100).map(|t| {
                if t < 40 {
                    LightState::Red
                } else {
                    LightState::Green
                }
            }),
        )],
    }
}

fn frame(id: &str, t0: i64) -> FrameKey {
    FrameKey {
        id: id.into(),
        t0_tick: t0,
        route: RouteKey {
            chain: vec![0, 1],
            lanes: vec![0, 1],
        },
        command: DrivingCommand::Straight,
    }
}

fn key(t0: i64) -> SceneKey {
    SceneKey {
        ego: 0,
        scene: frame(&format!("rec/ego/t{t0}"), t0),
        previous: Some(frame(&format!("rec/ego/t{t0}/prev"), t0 - PREVIOUS_TICKS)),
    }
}

#[test]
fn a_cut_follows_the_rules_of_the_module_doc() {
    let rec = recording();
    let scene = rec.cut(0, &frame("s", 20)).unwrap();
    scene.validate().unwrap();
    // Ego: front bumpers aligned, so the rear axle is front_length - length/2 behind the box centre.
    let back = VehicleParameters::pacifica().front_length - 2.0;
    assert_eq!(scene.ego.current.pose, Pose::new(30.0 - back, 0.0, 0.0));
    assert_eq!((scene.ego.current.vx, scene.ego.current.ax), (10.0, 0.5));
    assert_eq!(scene.ego.current.ay, 10.0 * 0.01);
    let history_t: Vec<f64> = scene.ego.history.iter().map(|h| h.t).collect();
    assert_eq!(history_t, [-1.5, -1.0, -0.5, 0.0]);
    assert_eq!(scene.ego.history[3].state, scene.ego.current);
    let future = scene.ego.recorded_future.as_ref().unwrap();
    assert_eq!(future.len(), 40);
    assert_eq!(future[39].state.pose.x, 70.0 - back);
    // Agents: only the near car; absent frames before its first tick.
    let ids: Vec<&str> = scene.agents.iter().map(|a| a.id.as_str()).collect();
    assert_eq!(ids, ["near"]);
    let near = &scene.agents[0];
    assert_eq!(near.frames.len(), NUM_FRAMES);
    let s = near.frames[0].unwrap();
    assert_eq!((s.x, s.vx, s.vy), (50.0, 10.0, 0.0));
    // Lights: red up to tick 39, green from 40 (frame 20 of a t0 = 20 cut).
    let states = &scene.traffic_lights[0].states;
    assert!(states[..20].iter().all(|s| *s == LightState::Red));
    assert!(states[20..].iter().all(|s| *s == LightState::Green));
    // Route: the chain's centre lines joined without the repeated point, the lanes by id.
    assert_eq!(
        scene.route.centerline,
        vec![[0.0, 0.0], [200.0, 0.0], [400.0, 0.0]]
    );
    assert_eq!(scene.route.lane_ids, ["a", "b"]);
    assert_eq!(scene.source.t0_s, 2.0);
    assert_eq!(scene.source.ego_object_id.as_deref(), Some("ego"));
    assert_eq!(scene.source.file, "data/rec.xml");
    assert!(scene.reference_plan.is_none());

    // Centre alignment puts the box centres together.
    let mut centred = recording();
    centred.cut.ego_alignment = EgoAlignment::Center;
    let scene = centred.cut(0, &frame("c", 20)).unwrap();
    let c = VehicleParameters::pacifica().rear_axle_to_center();
    assert_eq!(scene.ego.current.pose.x, 30.0 - c);
}

#[test]
fn cuts_that_do_not_fit_are_errors_naming_the_field() {
    let rec = recording();
    let err = |ego: u32, key: FrameKey| match rec.cut(ego, &key) {
        Err(Error::InvalidScene { field, .. }) => field,
        other => panic!("expected an error, got {other:?}"),
    };
    // History before the track starts, future past its end.
    assert_eq!(err(0, frame("s", 10)), "ego.history");
    assert_eq!(err(0, frame("s", 80)), "ego.recorded_future");
    assert_eq!(err(9, frame("s", 20)), "ego");
    let mut bad_route = frame("s", 20);
    bad_route.route.chain.push(7);
    assert_eq!(err(0, bad_route), "route");
}

#[test]
fn tracks_and_light_timelines_answer_by_tick() {
    let mut object = car("x", 5, 10, 0.0, 0.0);
    assert_eq!((object.first_tick, object.last_tick()), (5, 14));
    assert!(object.at(4).is_none() && object.at(15).is_none());
    assert_eq!(object.at(7).unwrap().x, 2.0);
    object.gaps = vec![(8, 11)];
    assert!(object.covers_without_gap(5, 8));
    assert!(object.covers_without_gap(11, 14));
    assert!(!object.covers_without_gap(7, 9));
    assert!(!object.covers_without_gap(4, 8));

    let light = LightTimeline::from_ticks(
        "c".into(),
        10,
        [
            LightState::Green,
            LightState::Green,
            LightState::Yellow,
            LightState::Red,
            LightState::Red,
        ],
    );
    assert_eq!(
        light.changes,
        [
            (10, LightState::Green),
            (12, LightState::Yellow),
            (13, LightState::Red)
        ]
    );
    assert_eq!(light.state_at(9), LightState::Unknown);
    assert_eq!(light.state_at(11), LightState::Green);
    assert_eq!(light.state_at(100), LightState::Red);
}

#[test]
fn datasets_store_recordings_once_and_cut_the_same_scenes_on_load() {
    let rec = Arc::new(recording());
    let mut dataset = Dataset::new();
    dataset
        .push_recording(Arc::clone(&rec), vec![key(20), key(40)])
        .unwrap();
    // A standalone snapshot beside it.
    let mut snapshot = rec.cut(0, &frame("snapshot", 30)).unwrap();
    snapshot.map = map();
    dataset
        .push(DatasetEntry {
            scene: snapshot,
            previous: None,
        })
        .unwrap();
    let plan: Vec<Pose> = (0..41).map(|k| Pose::new(k as f64, 0.0, 0.0)).collect();
    dataset
        .set_reference_plan(1, Frame::Previous, Some(plan.clone()))
        .unwrap();
    assert_eq!(dataset.len(), 3);
    assert_eq!(dataset.recordings().len(), 1);
    assert!(matches!(
        dataset.origin(0),
        Some(EntryOrigin::Recording { recording: 0, .. })
    ));
    assert_eq!(dataset.origin(2), Some(&EntryOrigin::Standalone));
    assert_eq!(dataset.n_maps(), 2);

    let dir = std::env::temp_dir().join(format!("ztrs-scene-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("d.ztrs");
    dataset.save(&path).unwrap();
    let loaded = Dataset::load(&path).unwrap();
    assert_eq!(loaded, dataset);
    assert_eq!(loaded.previous(1).unwrap().reference_plan, Some(plan));
    assert_eq!(
        loaded.scenes_digest().unwrap(),
        dataset.scenes_digest().unwrap()
    );
    // The same bytes for any number of threads.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| Dataset::load(&path).unwrap());
    assert_eq!(one, loaded);
    assert_eq!(one.content_hash().unwrap(), dataset.content_hash().unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_keys_and_recordings_are_refused_and_nothing_is_added() {
    let rec = Arc::new(recording());
    let mut dataset = Dataset::new();
    let err = dataset
        .push_recording(Arc::clone(&rec), vec![key(20), key(95)])
        .unwrap_err();
    assert!(matches!(err, Error::InvalidScene { .. }), "{err}");
    assert!(dataset.is_empty() && dataset.recordings().is_empty());
    let err = dataset
        .push_recording(Arc::clone(&rec), vec![key(20), key(20)])
        .unwrap_err();
    assert!(matches!(err, Error::DuplicateId(_)), "{err}");
    assert!(dataset.is_empty());

    let mut broken = recording();
    broken.objects[1].states[3].x = f64::NAN;
    let err = dataset
        .push_recording(Arc::new(broken), vec![key(20)])
        .unwrap_err();
    assert!(
        matches!(err, Error::InvalidRecording { ref field, .. } if field.contains("objects[1]")),
        "{err}"
    );
    let err = dataset
        .set_reference_plan(0, Frame::Sample, None)
        .unwrap_err();
    assert!(matches!(err, Error::InvalidScene { .. }));

    // A file whose entry names a recording that is not there is corrupt, not a panic.
    dataset.push_recording(rec, vec![key(20)]).unwrap();
    let dir = std::env::temp_dir().join(format!("ztrs-scene-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("d.ztrs");
    dataset.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(Dataset::from_bytes(&bytes, Path::new("d.ztrs")).is_ok());
    let mut truncated = bytes.clone();
    truncated.truncate(bytes.len() - 10);
    assert!(matches!(
        Dataset::from_bytes(&truncated, Path::new("d.ztrs")),
        Err(Error::Corrupt { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_empty_edit_cuts_what_a_plain_cut_cuts() {
    let rec = crate::synthetic::road_recording();
    let key = crate::synthetic::road_key(50);
    let edit = RecordingEdit::default();
    assert_eq!(
        rec.cut_pair(&key).unwrap(),
        rec.cut_pair_with(&key, Some(&edit)).unwrap()
    );
}

#[test]
fn an_edit_adds_hides_and_may_name_a_synthetic_ego() {
    let rec = crate::synthetic::road_recording();
    let key = crate::synthetic::road_key(50);
    let mut added = crate::synthetic::recorded_car("x", 140.0, 0.0, 0.0, 120);
    added.first_tick = 20;
    let edit = RecordingEdit {
        added: vec![added.clone()],
        hidden: vec![1],
        synthetic_ego: false,
        note: "n".into(),
    };
    let (scene, previous) = rec.cut_pair_with(&key, Some(&edit)).unwrap();
    let ids: Vec<&str> = scene.agents.iter().map(|a| a.id.as_str()).collect();
    assert_eq!(ids, ["beside", "x"]);
    assert!(previous.unwrap().agents.iter().any(|a| a.id == "x"));
    let objects: Vec<(usize, &str)> = rec
        .objects_with(Some(&edit))
        .map(|(i, o)| (i, o.id.as_str()))
        .collect();
    assert_eq!(objects, [(0, "ego"), (2, "beside"), (3, "x")]);

    // The added object as the ego, the recorded ego hidden: no recorded future.
    let synthetic = RecordingEdit {
        added: vec![added],
        hidden: vec![0],
        synthetic_ego: true,
        note: String::new(),
    };
    let mut key3 = key.clone();
    key3.ego = 3;
    let (scene, _) = rec.cut_pair_with(&key3, Some(&synthetic)).unwrap();
    assert_eq!(scene.ego.recorded_future, None);
    assert_eq!(scene.source.ego_object_id.as_deref(), Some("x"));
    assert!(scene.agents.iter().all(|a| a.id != "ego" && a.id != "x"));
    assert_eq!(scene.ego.current.vx, 0.0);
}

#[test]
fn a_bad_edit_is_refused_naming_the_field() {
    let rec = crate::synthetic::road_recording();
    let key = crate::synthetic::road_key(50);
    let taken = RecordingEdit {
        added: vec![crate::synthetic::recorded_car("lead", 0.0, 0.0, 1.0, 10)],
        ..RecordingEdit::default()
    };
    let e = rec
        .cut_pair_with(&key, Some(&taken))
        .unwrap_err()
        .to_string();
    assert!(e.contains("edit.added[0].id") && e.contains("taken"), "{e}");
    let hidden = RecordingEdit {
        hidden: vec![9],
        ..RecordingEdit::default()
    };
    let e = rec
        .cut_pair_with(&key, Some(&hidden))
        .unwrap_err()
        .to_string();
    assert!(e.contains("edit.hidden[0]"), "{e}");
    let mut nan = crate::synthetic::recorded_car("n", 0.0, 0.0, 1.0, 10);
    nan.states[3].x = f64::NAN;
    let e = rec
        .cut_pair_with(
            &key,
            Some(&RecordingEdit {
                added: vec![nan],
                ..RecordingEdit::default()
            }),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("edit.added[0] (n).states[3]"), "{e}");
}

#[test]
fn edited_entries_round_trip_and_only_they_raise_the_version() {
    let rec = Arc::new(crate::synthetic::road_recording());
    let mut plain = Dataset::new();
    plain
        .push_recording(Arc::clone(&rec), vec![crate::synthetic::road_key(50)])
        .unwrap();
    assert_eq!(plain.format_version(), 2);
    let mut edited = plain.clone();
    let r = edited.add_recording(Arc::clone(&rec)).unwrap();
    assert_eq!(r, 0, "the same recording is not stored twice");
    let mut key = crate::synthetic::road_key(60);
    key.scene.id = "edited".into();
    key.previous.as_mut().unwrap().id = "edited/prev".into();
    edited
        .push_edited(
            r,
            key.clone(),
            RecordingEdit {
                hidden: vec![1],
                note: "kept".into(),
                ..RecordingEdit::default()
            },
        )
        .unwrap();
    assert_eq!(edited.format_version(), DATASET_FORMAT_VERSION);
    assert!(
        edited
            .push_edited(r, key, RecordingEdit::default())
            .is_err()
    );
    let dir = std::env::temp_dir().join(format!("ztrs-edit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, dataset, version) in [("plain", &plain, 2u32), ("edited", &edited, 3)] {
        let path = dir.join(name);
        dataset.save(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()),
            version
        );
        let back = Dataset::load(&path).unwrap();
        assert_eq!(&back, dataset);
    }
    let back = Dataset::load(&dir.join("edited")).unwrap();
    let Some(EntryOrigin::Recording { edit: Some(e), .. }) = back.origin(1) else {
        panic!("the edit is kept");
    };
    assert_eq!(e.note, "kept");
    assert!(
        back.entries()[1]
            .scene
            .agents
            .iter()
            .all(|a| a.id != "lead")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
