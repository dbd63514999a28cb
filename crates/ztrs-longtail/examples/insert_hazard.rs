//! Inserts one hazard, a stopped car in the ego's lane, into a recorded scene and prints what was
//! made: the stage-1 scene with its record (what was inserted, what was hidden, the drawn parameters),
//! where the new car stands, where PDM-Closed's reference plan now ends, and the stage-2 follow-ups.
//! It asserts what it prints: one stopped car, standing ahead in the ego's lane, the hidden objects
//! gone from the scene, PDM-Closed's plan ending behind the car, and one follow-up per configured
//! start.
//!
//! The recording is the small synthetic road of `ztrs_scene::synthetic` (an 800 m straight road, the
//! ego at 10 m/s, a lead car 60 m ahead and one car in the lane to the right); any dataset of recorded
//! scenes with previous frames works the same way.
//!
//! Run it with `cargo run -p ztrs-longtail --example insert_hazard`.

use std::path::Path;
use std::sync::Arc;
use ztrs_longtail::{Kind, LongtailConfig, LongtailRecord, generate, two_stage_groups};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::Dataset;
use ztrs_scene::synthetic::{road_key, road_recording};

/// Only stopped vehicles, and four follow-up starts (two headings by two speeds).
const CONFIG: &str = r#"
[scenes]
min_ego_speed_mps = 3.0
max_hidden = 4
stride = 1
max_scenes = 0

[mix]
stopped-vehicle = 1.0

[stage2]
anchor = "reference"
lateral_m = [0.0]
heading_deg = [-4.0, 4.0]
speed_factor = [0.9, 1.1]
"#;

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The base: one sample of the recording at 5 s (tick 50), with its previous frame.
    let mut base = Dataset::new();
    base.push_recording(Arc::new(road_recording()), vec![road_key(50)])?;
    let config = LongtailConfig::from_toml(CONFIG, Path::new("<insert_hazard example>"))?;

    let made = generate(&base, &[0], &config, &PdmClosedConfig::navsim(), 7, &|| {})?;
    println!(
        "tried {} base scene(s): stage-1 {:?}, stage-2 {:?}, skipped {:?}",
        made.summary.tried, made.summary.made, made.summary.stage2, made.summary.skipped
    );
    // One base scene, one stopped car, a follow-up per stage-2 perturbation (2 headings × 2 speeds).
    let counts = |n| std::collections::BTreeMap::from([("stopped-vehicle".to_string(), n)]);
    assert_eq!(made.summary.tried, 1);
    assert_eq!(made.summary.made, counts(1));
    assert_eq!(made.summary.stage2, counts(4));

    let groups = two_stage_groups(&made.dataset)?;
    assert_eq!(groups.len(), 1, "one stage-1 scene");
    for group in groups {
        let scene = &made.dataset.entries()[group.stage1].scene;
        let record = LongtailRecord::of(&made.dataset, group.stage1)?
            .ok_or("a stage-1 entry without its long-tail record")?;
        println!("stage 1: {} (made from {})", scene.id, record.base_scene);
        println!(
            "  kind {}, inserted {:?}, hidden {:?}",
            record.kind.name(),
            record.inserted,
            record.hidden
        );
        let parameters: Vec<String> = record
            .parameters
            .iter()
            .map(|(name, value)| format!("{name} {value:.2}"))
            .collect();
        println!("  drawn parameters: {}", parameters.join(", "));
        // The record says what the scene holds: the inserted car is in it, the hidden objects not.
        assert_eq!(record.kind, Kind::StoppedVehicle);
        assert_eq!(record.inserted.len(), 1);
        let present = |id: &String| scene.agents.iter().any(|a| &a.id == id);
        assert!(record.inserted.iter().all(present));
        assert!(!record.hidden.iter().any(present));

        // Where the inserted objects stand at t0, in the ego's frame.
        let ego = &scene.ego.current.pose;
        let mut car_rear = f64::NAN;
        for agent in scene
            .agents
            .iter()
            .filter(|a| record.inserted.contains(&a.id))
        {
            let Some(Some(t0)) = agent.frames.first() else {
                continue;
            };
            // Rounded to 0.1 m (and + 0.0, so that a tiny negative offset prints as 0.0).
            let [ahead, left] = ego
                .to_local([t0.x, t0.y])
                .map(|v| (v * 10.0).round() / 10.0 + 0.0);
            println!(
                "  {} ({:?}, {:.1} x {:.1} m): centre {ahead:.1} m ahead of the rear axle, {left:.1} m left, {:.1} m/s",
                agent.id,
                agent.class,
                agent.length,
                agent.width,
                t0.vx.hypot(t0.vy)
            );
            // Standing, ahead, in the ego's lane.
            assert!(t0.vx.hypot(t0.vy) < 0.1 && ahead > 0.0 && left.abs() < 1.0);
            car_rear = ahead - agent.length / 2.0;
        }
        // The reference plan is stored as global poses; PDM-Closed planned it on the new scene.
        if let Some(end) = scene.reference_plan.as_ref().and_then(|plan| plan.last()) {
            let end = ego.to_local_pose(end);
            println!(
                "  PDM-Closed's plan ends {:.1} m ahead after 4 s (the recorded ego drove 40 m)",
                end.x
            );
            // PDM-Closed, planned again on the new scene, stops behind the car.
            let front = end.x + scene.ego.vehicle.front_length;
            assert!(
                front < car_rear,
                "front bumper at {front:.1} m, the car from {car_rear:.1} m"
            );
        } else {
            return Err("the stage-1 scene has no reference plan".into());
        }
        println!("  {} follow-up scene(s) 4 s later:", group.stage2.len());
        let mut perturbations = Vec::new();
        for &i in &group.stage2 {
            let follow = &made.dataset.entries()[i].scene;
            let record = LongtailRecord::of(&made.dataset, i)?;
            // [left offset m, heading change rad, speed factor] around PDM-Closed's end point.
            let Some([left, heading, speed]) = record.and_then(|r| r.perturbation) else {
                continue;
            };
            println!(
                "    {}: ego at {:.1} m/s (offset {left:.1} m, heading {:+.0} deg, speed x{speed})",
                follow.id,
                follow.ego.current.vx,
                heading.to_degrees()
            );
            perturbations.push(format!("{left} {:+.0} x{speed}", heading.to_degrees()));
        }
        // Every stage-2 start of the config, once: lateral 0 m, heading ±4°, speed × 0.9 or 1.1.
        perturbations.sort();
        assert_eq!(
            perturbations,
            ["0 +4 x0.9", "0 +4 x1.1", "0 -4 x0.9", "0 -4 x1.1"]
        );
    }
    Ok(())
}
