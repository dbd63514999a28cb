//! Loads the shipped EPO checkpoint as a planner, exactly as `cargo xtask eval-planner model` does:
//! the camera it was trained with (recorded in the checkpoint), drawn at its input size by
//! `ztrs-render`, feeds the model, whose fused selection picks one vocabulary entry. The scene is the
//! small synthetic road of `ztrs-scene`; the example checks that the plan is one of the checkpoint's
//! 1,024 entries, 40 poses long, and leads forward along the road, then prints where it ends.
//!
//! Run it with `cargo run -p ztrs-agent --example shipped_model_plans`.

use std::path::{Path, PathBuf};
use ztrs_agent::SensorFrames;
use ztrs_agent::planners::{Selection, learned, load_model};

/// The first ancestor of this crate's folder that holds `data-fixtures/`.
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let checkpoint = repository_root()?.join("data-fixtures/models/ztrs-cpu-epo.safetensors");
    let model = load_model(&checkpoint, None)?;
    // No sensor file given: the camera settings the checkpoint records.
    let frames = SensorFrames::for_checkpoint(None, &checkpoint, model.config())?;
    let planner = learned(&model, &frames, &checkpoint, None, Selection::Fused)?;

    let scene = ztrs_scene::synthetic::road_scene();
    let (entry, poses) = planner.choose(&scene)?;
    assert!(entry < 1024, "entry {entry} of a 1,024-entry vocabulary");
    assert_eq!(poses.len(), 40, "a 4 s plan at 0.1 s");
    let end = poses[poses.len() - 1];
    assert!(
        end.x > 0.0,
        "the plan leads forward: it ends at x = {:.1} m",
        end.x
    );
    println!(
        "scene {}: entry {entry} of {}, ends {:.1} m ahead and {:.1} m to the left",
        scene.id,
        model.vocabulary().len(),
        end.x,
        end.y
    );
    Ok(())
}
