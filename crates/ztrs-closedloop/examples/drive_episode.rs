//! Drives short closed-loop episodes with the constant-velocity planner of `ztrs-eval` and prints how
//! each ended, its route completion and its HD-Score (route completion × the mean per-plan score).
//!
//! The recording is the synthetic road of `ztrs_scene::synthetic` (the ego at 10 m/s behind a lead
//! car at the same speed). The first episode drives it as recorded, with the other vehicles reacting
//! (IDM); the second stops the lead car 30 m ahead, where keeping the speed ends in a collision.
//!
//! Run it with `cargo run -p ztrs-closedloop --example drive_episode`.

use ztrs_closedloop::{ClosedLoopConfig, Driver, End, EpisodeResult, run_episode};
use ztrs_eval::{ConstantVelocity, IdmTraffic, Traffic};
use ztrs_scene::TICK_S;
use ztrs_scene::synthetic::{recorded_car, road_key, road_recording};

fn show(title: &str, episode: &EpisodeResult) {
    println!("{title}: {}", episode.id);
    println!(
        "  end {:?} after {} ticks ({:.1} s), {} plans",
        episode.end,
        episode.ticks,
        episode.ticks as f64 * TICK_S,
        episode.key_frames.len()
    );
    println!(
        "  route completion {:.3}, HD-Score {:.3}",
        episode.route_completion, episode.hd_score
    );
    println!(
        "  per-plan means: NC {:.3}, DAC {:.3}, TTC {:.3}, comfort {:.3}",
        episode.nc, episode.dac, episode.ttc, episode.comfort
    );
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 8 s episodes, a new plan every 0.5 s, reactive vehicles.
    let config = ClosedLoopConfig {
        duration_s: 8.0,
        traffic: Traffic::Idm(IdmTraffic::default()),
        ..ClosedLoopConfig::default()
    };
    // The recorded ego's sample at 5 s (tick 50) is where the episodes start.
    let key = road_key(50);
    let planner = ConstantVelocity;

    let recording = road_recording();
    let free = run_episode(&recording, &key, Driver::Plan(&planner), &config)?;
    show("constant velocity, road as recorded", &free);
    // Behind a lead at its own speed, keeping the speed drives the whole 8 s, a plan every 0.5 s, and
    // completes the route as the recorded ego did.
    assert_eq!(free.end, End::Completed);
    assert!((free.ticks as f64 * TICK_S - config.duration_s).abs() < 1e-9);
    assert_eq!(free.key_frames.len(), 16, "8 s re-planned every 0.5 s");
    assert!(free.route_completion > 0.95 && free.hd_score > 0.9);

    // The same road with the lead car standing 30 m ahead of the ego's box centre.
    let mut blocked = road_recording();
    if let Some(lead) = blocked.objects.iter_mut().find(|o| o.id == "lead") {
        *lead = recorded_car("lead", 130.0, 0.0, 0.0, 200);
    }
    let crash = run_episode(&blocked, &key, Driver::Plan(&planner), &config)?;
    show("constant velocity, lead standing", &crash);
    // With the lead standing, keeping the speed runs into it, at fault, early: less of the route
    // and a lower HD-Score.
    assert!(
        matches!(&crash.end, End::Collision { with, at_fault: true, .. } if with == "lead"),
        "expected an at-fault collision with the lead, got {:?}",
        crash.end
    );
    assert!(crash.ticks < free.ticks);
    assert!(crash.route_completion < free.route_completion && crash.hd_score < free.hd_score);
    Ok(())
}
