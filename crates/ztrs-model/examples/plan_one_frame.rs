//! Loads the shipped `cpu` checkpoint (data-fixtures/models/ztrs-cpu-epo.safetensors: weights, config
//! and vocabulary in one file), builds the two inputs of one frame and prints the plan the reference's
//! fused selection picks: its vocabulary row, the scoring heads' predicted sub-scores and its end point.
//!
//! The camera image is a flat picture (sky above, grey road below) of the size the checkpoint was
//! trained on: this crate does not render, `ztrs-render` does. The ego status comes from the small
//! synthetic scene of `ztrs-scene`. It asserts what it prints: the plan is the chosen vocabulary row,
//! the chosen candidate comes first among the best three, and the heads' outputs are probabilities.
//!
//! Run it with `cargo run -p ztrs-model --example plan_one_frame`.

use candle_core::{Device, Tensor};
use std::path::{Path, PathBuf};
use ztrs_model::{Model, SCORE_HEADS, STATUS_DIM, Weights, checkpoint_metadata, ego_status};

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
    let path = repository_root()?.join("data-fixtures/models/ztrs-cpu-epo.safetensors");
    let device = Device::Cpu;

    // Constant weights: no autograd graph, and the vocabulary tokens are computed once.
    let model = Model::load(&path, Weights::Constant, &device)?;
    let input = &model.config().input;
    let [c, h, w] = model.config().input_shape();
    let metadata = checkpoint_metadata(&path)?;
    println!(
        "checkpoint: {} entries, {:?} input {c} x {h} x {w}, camera settings stored: {}",
        model.vocabulary().len(),
        input.kind,
        metadata.contains_key("ztrs.sensor"),
    );
    // The trainer stored the camera settings the checkpoint was trained with.
    assert!(metadata.contains_key("ztrs.sensor"));

    // The image, (1, C, H, W) in [0, 1]: the top 40 % of the rows sky blue, the rest road grey.
    let sky = [0.55f32, 0.70, 0.90];
    let road = [0.35f32, 0.35, 0.35];
    let mut pixels = Vec::with_capacity(c * h * w);
    for channel in 0..c {
        for row in 0..h {
            let colour = if row * 10 < h * 4 { sky } else { road };
            let value = colour[channel % 3];
            pixels.extend(std::iter::repeat_n(value, w));
        }
    }
    let image = Tensor::from_vec(pixels, (1, c, h, w), &device)?;

    // The ego status, (1, 8): the command one-hot, then vx, vy, ax, ay of the ego at t0.
    let scene = ztrs_scene::synthetic::road_scene();
    let status: [f32; STATUS_DIM] = ego_status(&scene);
    assert_eq!(status[..4].iter().sum::<f32>(), 1.0, "a one-hot command");
    assert_eq!(status[4], scene.ego.current.vx as f32);
    let status = Tensor::from_slice(&status, (1, STATUS_DIM), &device)?;
    println!(
        "ego status of {}: {:?}",
        scene.id,
        status.to_vec2::<f32>()?[0]
    );

    // The plan and its 3 best candidates (the chosen one first).
    let plan = model.plan(&image, &status, 3)?;
    let best = plan.top.first().ok_or("the plan has no candidate")?;
    println!(
        "chosen entry {} (fused score {:.3}, policy probability {:.4})",
        plan.index, best.score, best.policy_probability
    );
    let sub_scores: Vec<String> = SCORE_HEADS
        .iter()
        .zip(best.probabilities)
        .map(|(head, p)| format!("{head} {p:.3}"))
        .collect();
    println!("  predicted sub-scores: {}", sub_scores.join(", "));
    let [x, y, heading] = plan.trajectory[plan.trajectory.len() - 1];
    println!(
        "  end point at 4 s: x {x:.2} m, y {y:.2} m, heading {heading:.3} rad (rear-axle frame)"
    );
    for (rank, candidate) in plan.top.iter().enumerate().skip(1) {
        println!(
            "runner-up {rank}: entry {} (fused score {:.3})",
            candidate.index, candidate.score
        );
    }

    // The plan is the chosen vocabulary row; the best three come best first, the chosen one first.
    let row = model.vocabulary().trajectories().get(plan.index);
    assert_eq!(
        row,
        Some(&plan.trajectory),
        "the plan is vocabulary row {}",
        plan.index
    );
    assert_eq!(plan.top.len(), 3);
    assert_eq!(best.index, plan.index);
    assert!(plan.top.windows(2).all(|w| w[0].score >= w[1].score));
    for candidate in &plan.top {
        let unit = |p: f64| (0.0..=1.0).contains(&p);
        assert!(
            unit(candidate.policy_probability) && candidate.probabilities.iter().all(|&p| unit(p))
        );
    }
    Ok(())
}
