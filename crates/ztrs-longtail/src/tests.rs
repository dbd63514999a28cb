//! Tests of the long-tail generator on a hand-made road (`ztrs_scene::synthetic::road_recording`):
//! every kind placed where its rule says, never overlapping at t0, the same for a seed; the stopped car
//! stops PDM-Closed and not the recorded human; the stage-1 → stage-2 mapping.

use super::*;
use std::path::Path;
use ztrs_eval::{EvalOptions, Human, PdmClosed, Planner, Traffic, evaluate};
use ztrs_scene::synthetic::{ROAD_HEADING, ROAD_ORIGIN, road_key, road_recording};
use ztrs_scene::{AgentClass, Scene};

fn base() -> Dataset {
    let mut d = Dataset::new();
    d.push_recording(
        Arc::new(road_recording()),
        vec![road_key(50), road_key(60), road_key(70)],
    )
    .unwrap();
    d
}

fn config(kind: &str) -> LongtailConfig {
    let text = format!(
        "[scenes]\nmin_ego_speed_mps = 3.0\nmax_hidden = 4\nstride = 1\nmax_scenes = 0\n\
         [mix]\n{kind} = 1.0\n\
         [stage2]\nanchor = \"reference\"\nlateral_m = [-0.5, 0.0, 0.5]\nheading_deg = [-4.0, 4.0]\n\
         speed_factor = [0.9, 1.1]\n"
    );
    LongtailConfig::from_toml(&text, Path::new("<test>")).unwrap()
}

fn make(kind: &str, seed: u64) -> Generated {
    generate(
        &base(),
        &[0, 1, 2],
        &config(kind),
        &PdmClosedConfig::navsim(),
        seed,
        &|| {},
    )
    .unwrap()
}

/// (s along the road, d to its left) of a global point.
fn road(p: [f64; 2]) -> (f64, f64) {
    let (sin, cos) = ROAD_HEADING.sin_cos();
    let (dx, dy) = (p[0] - ROAD_ORIGIN[0], p[1] - ROAD_ORIGIN[1]);
    (dx * cos + dy * sin, -dx * sin + dy * cos)
}

fn inserted<'a>(scene: &'a Scene, prefix: &str) -> Vec<&'a ztrs_scene::Agent> {
    scene
        .agents
        .iter()
        .filter(|a| a.id.starts_with(prefix))
        .collect()
}

fn stage1(g: &Generated) -> Vec<&Scene> {
    g.dataset
        .scenes()
        .filter(|s| !s.id.contains("/s2-"))
        .collect()
}

#[test]
fn every_kind_is_placed_where_its_rule_says() {
    for kind in Kind::ALL {
        let g = make(kind.name(), 7);
        assert_eq!(
            g.summary.made.get(kind.name()),
            Some(&3),
            "{kind:?}: {:?}",
            g.summary
        );
        for scene in stage1(&g) {
            let ego = road([scene.ego.current.pose.x, scene.ego.current.pose.y]);
            let front = ego.0 + scene.ego.vehicle.front_length;
            let v = scene.ego.current.vx;
            let objects = inserted(scene, "lt-");
            let at = |a: &ztrs_scene::Agent, k: usize| {
                let s = a.frames[k].unwrap();
                road([s.x, s.y])
            };
            match kind {
                Kind::StoppedVehicle | Kind::Debris => {
                    let o = objects[0];
                    let (s, d) = at(o, 0);
                    assert!(d.abs() < 1e-6, "in the ego lane");
                    assert!(
                        s - o.length / 2.0 - front >= v * v / 8.0 + 2.0 - 1e-6,
                        "room to stop"
                    );
                    assert_eq!(at(o, 40), (s, d), "it stands");
                    let class = if kind == Kind::Debris {
                        AgentClass::GenericObject
                    } else {
                        AgentClass::Vehicle
                    };
                    assert_eq!(o.class, class);
                }
                Kind::Pedestrian => {
                    let o = objects[0];
                    assert_eq!(o.class, AgentClass::Pedestrian);
                    let (s0, d0) = at(o, 0);
                    assert!(s0 > front && d0.abs() > 1.0, "beside the lane ahead at t0");
                    let crosses = (0..41).any(|k| at(o, k).1.abs() < 0.2);
                    assert!(crosses, "it crosses the ego lane within 4 s");
                }
                Kind::CutIn => {
                    let o = objects[0];
                    let (s0, d0) = at(o, 0);
                    assert!((d0 + 3.5).abs() < 1e-6, "starts in the right lane: {d0}");
                    assert!(s0 > ego.0, "ahead of the ego");
                    assert!(at(o, 40).1.abs() < 0.05, "ends in the ego lane");
                }
                Kind::HardBrake => {
                    let o = objects[0];
                    let speed = |k: usize| {
                        let s = o.frames[k].unwrap();
                        s.vx.hypot(s.vy)
                    };
                    assert!((speed(0) - v).abs() < 1e-6, "at the ego's speed at t0");
                    assert!(speed(40) < 0.01, "stopped at 4 s");
                    assert!(at(o, 0).1.abs() < 1e-6);
                }
                Kind::OncomingOvertake => {
                    assert_eq!(objects.len(), 2);
                    let (parked, passing) = (objects[0], objects[1]);
                    assert!(
                        (at(parked, 0).1 - 3.5).abs() < 1e-6,
                        "parked in the oncoming lane"
                    );
                    assert!(
                        at(passing, 0).0 > at(parked, 0).0,
                        "the passing car comes from beyond"
                    );
                    let min_d = (0..41)
                        .map(|k| at(passing, k).1)
                        .fold(f64::INFINITY, f64::min);
                    assert!(min_d < 1.0, "it swerves into the ego lane: {min_d}");
                    let heading = passing.frames[0].unwrap().heading;
                    assert!(ztrs_scene::normalize_angle(heading - ROAD_HEADING).abs() > 3.0);
                }
            }
            // Never overlapping at t0, and feasible.
            for o in &objects {
                let s = o.frames[0].unwrap();
                for other in scene.agents.iter().filter(|a| a.id != o.id) {
                    if let Some(Some(t)) = other.frames.first() {
                        assert!(!ztrs_scene::boxes_overlap(
                            (s.x, s.y, s.heading, o.length, o.width),
                            (t.x, t.y, t.heading, other.length, other.width)
                        ));
                    }
                }
            }
        }
        // Every stage-2 scene has a synthetic ego without a recorded future and no recorded ego.
        for scene in g.dataset.scenes().filter(|s| s.id.contains("/s2-")) {
            assert!(scene.ego.recorded_future.is_none());
            assert!(scene.agents.iter().all(|a| a.id != "ego"));
            assert!(!inserted(scene, "lt-").is_empty(), "the hazard stays");
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_dataset_and_another_seed_another() {
    let a = make("stopped-vehicle", 3);
    let b = make("stopped-vehicle", 3);
    assert_eq!(a.dataset, b.dataset);
    assert_eq!(a.summary, b.summary);
    let c = make("stopped-vehicle", 4);
    assert_ne!(a.dataset, c.dataset);
    // The thread count does not matter.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let d = pool.install(|| make("stopped-vehicle", 3));
    assert_eq!(a.dataset, d.dataset);
}

#[test]
fn a_planner_that_stops_for_the_stopped_car_scores_nc_1_and_the_human_0() {
    let g = make("stopped-vehicle", 7);
    let stage1_only = {
        let mut d = Dataset::new();
        let r = d
            .add_recording(Arc::clone(&g.dataset.recordings()[0]))
            .unwrap();
        for i in 0..g.dataset.len() {
            if let Some(EntryOrigin::Recording {
                key,
                edit: Some(edit),
                ..
            }) = g.dataset.origin(i)
                && !key.scene.id.contains("/s2-")
            {
                d.push_edited(r, key.clone(), (**edit).clone()).unwrap();
            }
        }
        d
    };
    let planner_config = PdmClosedConfig::navsim();
    let options = EvalOptions {
        reference_config: &planner_config,
        group: None,
        traffic: Traffic::LogReplay,
    };
    let pdm = PdmClosed::new(planner_config.clone());
    let planners: [(&dyn Planner, f64); 2] = [(&Human, 0.0), (&pdm, 1.0)];
    for (planner, nc) in planners {
        let e = evaluate(planner, &stage1_only, "lt", &options).unwrap();
        assert_eq!(e.rows.len(), 3);
        for row in &e.rows {
            assert_eq!(row.nc, nc, "{} on {}", planner.name(), row.id);
        }
    }
}

#[test]
fn the_records_give_back_the_two_stage_groups() {
    let g = make("cut-in", 1);
    let groups = two_stage_groups(&g.dataset).unwrap();
    assert_eq!(groups.len(), 3);
    for group in &groups {
        assert_eq!(group.kind, "cut-in");
        assert!(!group.stage2.is_empty() && group.stage2.len() <= 12);
        let parent = &g.dataset.entries()[group.stage1].scene.id;
        for &i in &group.stage2 {
            let record = LongtailRecord::of(&g.dataset, i).unwrap().unwrap();
            assert_eq!(record.parent.as_ref(), Some(parent));
            assert_eq!(record.stage, Stage::Stage2);
            assert!(record.perturbation.is_some());
        }
    }
    let made: usize = g.summary.stage2.values().sum();
    assert_eq!(made, groups.iter().map(|g| g.stage2.len()).sum::<usize>());
    // A record of another version, or an edit whose note is not a record, is an error naming the scene.
    let mut other = Dataset::new();
    let r = other
        .add_recording(Arc::clone(&g.dataset.recordings()[0]))
        .unwrap();
    let Some(EntryOrigin::Recording {
        key,
        edit: Some(edit),
        ..
    }) = g.dataset.origin(0)
    else {
        panic!("an edited entry");
    };
    let mut edit = (**edit).clone();
    edit.note = edit.note.replace("\"version\":1", "\"version\":9");
    other.push_edited(r, key.clone(), edit).unwrap();
    let e = two_stage_groups(&other).unwrap_err().to_string();
    assert!(e.contains(&key.scene.id) && e.contains("version 9"), "{e}");
    // Saved and loaded, the dataset keeps its records.
    let path = std::env::temp_dir().join(format!("ztrs-longtail-{}.ztrs", std::process::id()));
    g.dataset.save(&path).unwrap();
    let back = Dataset::load(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(two_stage_groups(&back).unwrap(), groups);
}

#[test]
fn a_slow_ego_and_a_missing_lane_are_counted_skips() {
    let mut c = config("oncoming-overtake");
    c.scenes.min_ego_speed_mps = 20.0;
    let g = generate(
        &base(),
        &[0, 1, 2],
        &c,
        &PdmClosedConfig::navsim(),
        0,
        &|| {},
    )
    .unwrap();
    assert_eq!(g.dataset.len(), 0);
    assert_eq!(
        g.summary.skipped["oncoming-overtake"][Skip::EgoTooSlow.name()],
        3
    );
    let bad = LongtailConfig::from_toml("[scenes]\nstride = 0\n", Path::new("x.toml"));
    assert!(bad.is_err());
}

#[test]
fn the_config_is_read_and_checked_naming_the_file_and_the_field() {
    let path = ztrs_testkit::repo_root().join("xtask/configs/longtail.toml");
    let config = LongtailConfig::load(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(LongtailConfig::from_toml(&text, &path).unwrap(), config);
    let origin = Path::new("x.toml");
    let zero = text.replace("stride = 1", "stride = 0");
    assert_ne!(zero, text);
    assert!(matches!(
        LongtailConfig::from_toml(&zero, origin),
        Err(Error::Config { path, field, .. }) if path == origin && field == "scenes.stride"
    ));
    let unknown = text.replace("stride = 1", "strde = 1");
    match LongtailConfig::from_toml(&unknown, origin) {
        Err(Error::Scene(ztrs_scene::Error::Document { path, reason })) => {
            assert_eq!(path, origin);
            assert!(reason.contains("unknown field `strde`"), "{reason}");
        }
        other => panic!("expected a document error, got {other:?}"),
    }
}
