//! `cargo xtask bench model`: the ZTRS scorer on this machine (`ztrs-model`).
//!
//! - `inference_fps_8192`: batch 1, the full 8192-entry vocabulary, constant weights: a camera frame of a
//!   real fixture scene rendered (`ztrs-render`, `xtask/configs/sensor.toml`, its views resized to the
//!   model's input when that differs), turned into a tensor and planned (`Model::plan`), per second.
//! - `train_step_ms_b16`: batch 16 at the config's N (the first N vocabulary rows): forward on the current
//!   frames, a forward on the previous frames whose result is only read (as the trainer's no-gradient
//!   pass for a_{t−1}), the ZTRS loss (`ztrs_model::loss`) with synthetic targets of the real shapes,
//!   backward and an Adam step (lr 2e-4, no weight decay).
//!
//! - With `--torch` ([`crate::bench_torch`]): the same network and loss in PyTorch
//!   (`crates/ztrs-bench/scripts/model_vs_torch.sh`, its own venv with torch from PyPI) checked against
//!   candle's outputs on our checkpoint (`torch_vs_candle_max_abs_policy`, `..._scores`, `torch_loss`),
//!   its `torch_train_step_ms_b16` at the same config, batch and threads, and `candle_over_torch`.
//!
//! `main` runs it under the glibc malloc setting `MALLOC_TUNABLES` (candle allocates per op;
//! ../shared/specs/rust-stack.md 2.3), and the bench prints the `GLIBC_TUNABLES` in force; the gemm
//! `x86-v4` kernels are built in (AVX-512, used only where the CPU has it). Figures: docs/model.md.

use anyhow::{Result, ensure};
use candle_core::{DType, Device, Tensor};
use candle_nn::Optimizer;
use std::path::Path;
use std::time::Instant;
use ztrs_model::loss::{Targets, ztrs_loss};
use ztrs_model::{Model, ModelConfig, STATUS_DIM, Weights};
use ztrs_render::CameraRenderer;
use ztrs_scene::Scene;
use ztrs_vocab::Vocabulary;

/// The camera frames and statuses of `scenes` as a batch.
fn batch(camera: &CameraRenderer, scenes: &[&Scene], device: &Device) -> Result<(Tensor, Tensor)> {
    let mut pixels = Vec::new();
    let mut status = Vec::new();
    let mut shape = [0usize; 3];
    for scene in scenes {
        let frame = camera.render(scene)?;
        shape = frame.shape();
        pixels.extend(frame.to_f32());
        status.extend(ztrs_model::ego_status(scene));
    }
    let b = scenes.len();
    Ok((
        Tensor::from_vec(pixels, (b, shape[0], shape[1], shape[2]), device)?,
        Tensor::from_vec(status, (b, STATUS_DIM), device)?,
    ))
}

/// Prints the figures; returns `train_step_ms_b16`.
pub(crate) fn run(config_path: &Path, vocab_path: &Path, repeats: usize) -> Result<f64> {
    let device = Device::Cpu;
    let config = ModelConfig::from_toml_file(config_path)?;
    let camera =
        crate::sensor::camera_for_model(Path::new(crate::sensor::DEFAULT_CONFIG), &config)?;
    let full = Vocabulary::load_npy(vocab_path)?;
    // Real scenes: the fixtures.
    let import = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(Path::new(
        "xtask/configs/import.toml",
    ))?;
    let (dataset, _) = crate::import::import(
        &[Path::new("data-fixtures/commonroad").into()],
        &[],
        &import,
        false,
    )?;
    ensure!(dataset.len() >= 16, "fewer than 16 fixture scenes");
    let scenes: Vec<&Scene> = dataset.scenes().collect();

    // Inference at 8192 with constant weights.
    let mut inference = config.clone();
    inference.vocab_size = full.len();
    let trained = Model::new(&inference, &full, 0, &device)?;
    let path = std::env::temp_dir().join(format!(
        "ztrs-bench-model-{}.safetensors",
        std::process::id()
    ));
    trained.save(&path)?;
    drop(trained);
    let model = Model::load(&path, Weights::Constant, &device)?;
    let _ = std::fs::remove_file(&path);
    let (image, status) = batch(&camera, &scenes[..1], &device)?;
    let _ = model.plan(&image, &status, 5)?; // warm-up (and the cached vocabulary tokens)
    let frames = repeats.max(1) * 4;
    let start = Instant::now();
    for k in 0..frames {
        let scene = scenes[k % scenes.len()];
        let (image, status) = batch(&camera, &[scene], &device)?;
        let plan = model.plan(&image, &status, 5)?;
        std::hint::black_box(plan.index);
    }
    let fps = frames as f64 / start.elapsed().as_secs_f64();
    drop(model);

    // A training step at the config's N, batch 16.
    let vocab = Vocabulary::new(full.trajectories()[..config.vocab_size].to_vec())?;
    let model = Model::new(&config, &vocab, 0, &device)?;
    let mut adam = candle_nn::AdamW::new(
        model.vars().values().cloned().collect(),
        candle_nn::ParamsAdamW {
            lr: 2e-4,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let n = config.vocab_size;
    let b = 16;
    let (image, status) = batch(&camera, &scenes[..b], &device)?;
    let (previous, previous_status) =
        batch(&camera, &scenes[b.min(scenes.len() - b)..][..b], &device)?;
    let targets = Targets {
        sub_scores: Tensor::full(1.0f32, (b, n, 8), &device)?,
        psi: (Tensor::arange(0u32, (b * n) as u32, &device)?
            .to_dtype(DType::F32)?
            .reshape((b, n))?
            / (b * n) as f64)?,
    };
    let mut best = f64::INFINITY;
    let mut parts = (0.0, 0.0, 0.0);
    for _ in 0..repeats.max(1) + 1 {
        let start = Instant::now();
        let prev = model.forward(&previous, &previous_status)?;
        std::hint::black_box(prev.policy.flatten_all()?.argmax(0)?.to_scalar::<u32>()?);
        drop(prev);
        let out = model.forward(&image, &status)?;
        let loss = ztrs_loss(&out, &targets)?;
        let forward = start.elapsed().as_secs_f64();
        let grads = loss.total.backward()?;
        let backward = start.elapsed().as_secs_f64() - forward;
        adam.step(&grads)?;
        let total = start.elapsed().as_secs_f64();
        if total < best {
            best = total;
            parts = (forward, backward, total - forward - backward);
        }
    }
    println!(
        "malloc: GLIBC_TUNABLES={}",
        std::env::var("GLIBC_TUNABLES").unwrap_or_else(|_| "(unset)".into())
    );
    println!(
        "config: {}  d {}  N {} (inference 8192)  decoder self-attention {}",
        config_path.display(),
        config.d_model,
        config.vocab_size,
        config.decoder_self_attention
    );
    println!("inference_fps_8192: {fps:.2}");
    println!(
        "train_step_ms_b16: {:.0}  (forwards incl. the previous frame {:.0} ms, backward {:.0} ms, Adam {:.0} ms)",
        best * 1e3,
        parts.0 * 1e3,
        parts.1 * 1e3,
        parts.2 * 1e3
    );
    Ok(best * 1e3)
}
