//! Tests on the hand-made road (`ztrs_scene::synthetic::road_recording`): the human reproduces its
//! recording, constant velocity into a standing car collides and ends the episode, IDM vehicles brake
//! for the ego, a zero re-planning interval is refused, and the result does not depend on the threads.

use super::*;
use ztrs_eval::{ConstantVelocity, IdmTraffic, PdmClosed};
use ztrs_scene::synthetic::{recorded_car, road_key, road_recording};

/// Plans to stand still.
struct Stop;

impl Planner for Stop {
    fn name(&self) -> &str {
        "stop"
    }

    fn plan(
        &self,
        _scene: &Scene,
        _reference: Option<&[Pose]>,
    ) -> ztrs_eval::Result<Option<Vec<Pose>>> {
        Ok(Some(vec![Pose::new(0.0, 0.0, 0.0); 40]))
    }
}

fn config(traffic: Traffic) -> ClosedLoopConfig {
    ClosedLoopConfig {
        duration_s: 8.0,
        traffic,
        ..ClosedLoopConfig::default()
    }
}

#[test]
fn the_human_on_log_replay_reproduces_the_recording() {
    let rec = road_recording();
    let key = road_key(50);
    for traffic in [Traffic::LogReplay, Traffic::Idm(IdmTraffic::default())] {
        let e = run_episode(&rec, &key, Driver::LogReplay, &config(traffic)).unwrap();
        assert_eq!(e.end, End::Completed);
        assert_eq!(e.route_completion, 1.0);
        assert_eq!(e.ticks, 80);
        for (k, p) in e.path.iter().enumerate() {
            let recorded = rec.ego_state(&rec.objects[0], 50 + k as i64).unwrap().pose;
            assert!((p.x - recorded.x).abs() < 1e-9 && (p.y - recorded.y).abs() < 1e-9);
        }
        assert_eq!(e.key_frames.len(), 16);
        assert!(e.key_frames.iter().all(|k| k.score.nc == 1.0));
    }
}

#[test]
fn constant_velocity_into_a_standing_car_collides_and_the_episode_ends() {
    let mut rec = road_recording();
    // The lead stands 30 m ahead of the ego's box centre.
    rec.objects[1] = recorded_car("lead", 130.0, 0.0, 0.0, 200);
    let e = run_episode(
        &rec,
        &road_key(50),
        Driver::Plan(&ConstantVelocity),
        &config(Traffic::LogReplay),
    )
    .unwrap();
    let End::Collision { with, at_fault, .. } = &e.end else {
        panic!("{:?}", e.end);
    };
    assert_eq!((with.as_str(), *at_fault), ("lead", true));
    assert!(
        e.ticks < 40,
        "it ends at the collision, {} ticks in",
        e.ticks
    );
    assert!(e.key_frames.iter().any(|k| k.score.nc == 0.0));
    // PDM-Closed stops behind it.
    let pdm = PdmClosed::new(ztrs_planner::PdmClosedConfig::navsim());
    let e = run_episode(
        &rec,
        &road_key(50),
        Driver::Plan(&pdm),
        &config(Traffic::LogReplay),
    )
    .unwrap();
    assert_eq!(e.end, End::Completed, "{:?}", e.end);
    assert!(e.route_completion < 0.5);
}

#[test]
fn idm_vehicles_brake_for_a_stopping_ego() {
    let mut rec = road_recording();
    // A car 45 m behind the ego at the same speed; the ego stops.
    rec.objects[2] = recorded_car("behind", 5.0, 0.0, 10.0, 200);
    let log = run_episode(
        &rec,
        &road_key(50),
        Driver::Plan(&Stop),
        &config(Traffic::LogReplay),
    )
    .unwrap();
    let End::Collision { with, at_fault, .. } = &log.end else {
        panic!(
            "in log replay the car behind drives into the ego: {:?}",
            log.end
        );
    };
    assert_eq!((with.as_str(), *at_fault), ("behind", false));
    let idm = run_episode(
        &rec,
        &road_key(50),
        Driver::Plan(&Stop),
        &config(Traffic::Idm(IdmTraffic::default())),
    )
    .unwrap();
    assert!(
        !matches!(idm.end, End::Collision { .. }),
        "IDM brakes behind the ego: {:?}",
        idm.end
    );
}

#[test]
fn a_zero_replanning_interval_or_duration_is_refused() {
    let rec = road_recording();
    for bad in [
        ClosedLoopConfig {
            replan_s: 0.0,
            ..ClosedLoopConfig::default()
        },
        ClosedLoopConfig {
            duration_s: 0.0,
            ..ClosedLoopConfig::default()
        },
        ClosedLoopConfig {
            replan_s: 0.25,
            ..ClosedLoopConfig::default()
        },
    ] {
        let e = run_episode(&rec, &road_key(50), Driver::Plan(&Stop), &bad).unwrap_err();
        assert!(matches!(e, Error::Config { .. }), "{e}");
    }
}

#[test]
fn episodes_are_the_same_for_any_thread_count() {
    let rec = road_recording();
    let keys: Vec<SceneKey> = [50, 60, 70, 80].map(road_key).to_vec();
    let episodes: Vec<(&Recording, &SceneKey)> = keys.iter().map(|k| (&rec, k)).collect();
    let pdm = PdmClosed::new(ztrs_planner::PdmClosedConfig::navsim());
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                run_episodes(
                    &episodes,
                    Driver::Plan(&pdm),
                    &config(Traffic::Idm(IdmTraffic::default())),
                    &|| {},
                )
                .unwrap()
            })
    };
    assert_eq!(run(1), run(2));
    let report = ClosedLoopReport::new("pdm", "road", "idm", &run(2));
    assert_eq!(report.overall.episodes, 4);
    assert!(report.overall.hd_score > 0.0 && report.overall.hd_score <= 1.0);
}
