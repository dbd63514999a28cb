//! `bench model`: the ZTRS scorer (`ztrs-model`) on this machine, on the CPU.
//!
//! - `inference_fps_8192`: batch 1, the full vocabulary (8192 entries), constant weights: the input of
//!   a real scene drawn (the model's sensor, `ztrs_agent::sensor::SensorFrames`: the camera at the
//!   model's input size, the BEV, or the scene tokens with their past read from the recording), turned
//!   into a tensor and planned (`Model::plan`), per second.
//! - `train_step_ms_b16`: batch 16 at the config's N (the first N vocabulary rows): forward on the
//!   current frames, a forward on the previous frames whose result is only read (as the trainer's
//!   no-gradient pass for a_{t−1}), the ZTRS loss (`ztrs_model::loss`) with synthetic targets of the
//!   real shapes, backward and an Adam step (lr 2e-4, no weight decay).
//!
//! The caller runs it under the glibc malloc setting it reports ([`Options::malloc`]; candle
//! allocates per op, ../shared/specs/rust-stack.md 2.3). Figures: docs/model.md.

use crate::{Error, Result, Scenes};
use candle_core::{DType, Device, Tensor};
use candle_nn::Optimizer;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;
use ztrs_agent::sensor::SensorFrames;
use ztrs_model::loss::{Targets, ztrs_loss};
use ztrs_model::{Model, ModelConfig, Weights};
use ztrs_scene::{Progress, Scene};
use ztrs_vocab::Vocabulary;

/// The training step's batch.
pub const BATCH: usize = 16;

/// What to measure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The scenes whose frames are drawn (the repository's CommonRoad fixtures from the driver).
    pub scenes: Scenes,
    /// The model config (TOML).
    pub config: PathBuf,
    /// The sensor settings whose camera draws the frames (resized to the model's input).
    pub sensor_config: PathBuf,
    /// The full vocabulary (inference plans over all of it; training takes its first N rows).
    pub vocab: PathBuf,
    /// Timed repetitions: the training step is timed `repeats + 1` times, inference `4 × repeats`
    /// frames.
    pub repeats: usize,
    /// Where the inference model's checkpoint is written for a moment (a file
    /// `ztrs-bench-model-<pid>.safetensors` in it, removed once loaded).
    pub scratch: PathBuf,
    /// The `GLIBC_TUNABLES` in force (printed; `None` when unset).
    pub malloc: Option<String>,
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The `GLIBC_TUNABLES` in force.
    pub malloc: Option<String>,
    /// The model config's file.
    pub config_path: PathBuf,
    /// Its model width.
    pub d_model: usize,
    /// Its N (training).
    pub vocab_size: usize,
    /// Whether its decoder has self-attention.
    pub decoder_self_attention: bool,
    /// Inference frames per second at the full vocabulary.
    pub inference_fps: f64,
    /// The best training step, seconds.
    pub train_step_s: f64,
    /// Of that step: the two forwards and the loss, the backward, Adam; seconds.
    pub parts_s: [f64; 3],
}

impl Report {
    /// `train_step_ms_b16`.
    pub fn train_step_ms(&self) -> f64 {
        self.train_step_s * 1e3
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "malloc: GLIBC_TUNABLES={}",
            self.malloc.as_deref().unwrap_or("(unset)")
        )?;
        writeln!(
            f,
            "config: {}  d {}  N {} (inference 8192)  decoder self-attention {}",
            self.config_path.display(),
            self.d_model,
            self.vocab_size,
            self.decoder_self_attention
        )?;
        writeln!(f, "inference_fps_8192: {:.2}", self.inference_fps)?;
        writeln!(
            f,
            "train_step_ms_b16: {:.0}  (forwards incl. the previous frame {:.0} ms, backward {:.0} ms, Adam {:.0} ms)",
            self.train_step_s * 1e3,
            self.parts_s[0] * 1e3,
            self.parts_s[1] * 1e3,
            self.parts_s[2] * 1e3
        )
    }
}

/// The model's input frames and statuses of `scenes` as a batch.
///
/// # Errors
/// [`Error::Epo`] when a frame cannot be drawn or the tensors do not fit.
pub fn batch(
    frames: &SensorFrames<'_>,
    config: &ModelConfig,
    scenes: &[&Scene],
    device: &Device,
) -> Result<(Tensor, Tensor)> {
    Ok(ztrs_epo::frames::input_tensors(
        frames,
        scenes,
        config.status.as_ref(),
        device,
    )?)
}

/// Measures inference and the training step on the scenes (at least [`BATCH`]); `progress` sees
/// their import.
///
/// # Errors
/// As [`Scenes::load`]; [`Error::Input`] with fewer than [`BATCH`] scenes; [`Error::Agent`] when the sensor config has no
/// camera of the model's input; the config, vocabulary, model or checkpoint errors of the layers;
/// [`Error::Candle`] from the tensor operations.
pub fn run(options: &Options, progress: &dyn Progress) -> Result<Report> {
    let config = ModelConfig::from_toml_file(&options.config)?;
    let full = Vocabulary::load_npy(&options.vocab)?;
    let dataset = options.scenes.load(progress)?;
    if dataset.len() < BATCH {
        return Err(Error::input(
            "bench model",
            format!("fewer than {BATCH} scenes ({})", dataset.len()),
        ));
    }
    let frames = &SensorFrames::for_model(&options.sensor_config, &config)?.with_past_of(&dataset);
    let scenes: Vec<&Scene> = dataset.scenes().collect();
    let inference_fps = inference(frames, &scenes, &full, &config, options)?;
    let (train_step_s, parts_s) = train_step(frames, &scenes, &full, &config, options)?;
    Ok(Report {
        malloc: options.malloc.clone(),
        config_path: options.config.clone(),
        d_model: config.d_model,
        vocab_size: config.vocab_size,
        decoder_self_attention: config.decoder_self_attention,
        inference_fps,
        train_step_s,
        parts_s,
    })
}

/// Inference frames per second at the full vocabulary with constant weights (saved and loaded, as a
/// planner loads a checkpoint).
fn inference(
    frames: &SensorFrames<'_>,
    scenes: &[&Scene],
    full: &Vocabulary,
    config: &ModelConfig,
    options: &Options,
) -> Result<f64> {
    let device = Device::Cpu;
    let mut inference = config.clone();
    inference.vocab_size = full.len();
    let trained = Model::new(&inference, full, 0, &device)?;
    let path = options.scratch.join(format!(
        "ztrs-bench-model-{}.safetensors",
        std::process::id()
    ));
    trained.save(&path)?;
    drop(trained);
    let model = Model::load(&path, Weights::Constant, &device);
    let _ = std::fs::remove_file(&path);
    let model = model?;
    let (image, status) = batch(frames, config, &scenes[..1], &device)?;
    let _ = model.plan(&image, &status, 5)?; // warm-up (and the cached vocabulary tokens)
    let count = options.repeats.max(1) * 4;
    let start = Instant::now();
    for k in 0..count {
        let scene = scenes[k % scenes.len()];
        let (image, status) = batch(frames, config, &[scene], &device)?;
        let plan = model.plan(&image, &status, 5)?;
        std::hint::black_box(plan.index);
    }
    Ok(count as f64 / start.elapsed().as_secs_f64())
}

/// The best of `repeats + 1` training steps at the config's N and batch [`BATCH`], and its parts.
fn train_step(
    frames: &SensorFrames<'_>,
    scenes: &[&Scene],
    full: &Vocabulary,
    config: &ModelConfig,
    options: &Options,
) -> Result<(f64, [f64; 3])> {
    let device = Device::Cpu;
    let n = config.vocab_size;
    if full.len() < n {
        return Err(Error::input(
            options.vocab.display().to_string(),
            format!("{} rows, the config wants N = {n}", full.len()),
        ));
    }
    let vocab = Vocabulary::new(full.trajectories()[..n].to_vec())?;
    let model = Model::new(config, &vocab, 0, &device)?;
    let mut adam = candle_nn::AdamW::new(
        model.vars().values().cloned().collect(),
        candle_nn::ParamsAdamW {
            lr: 2e-4,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let b = BATCH;
    let (image, status) = batch(frames, config, &scenes[..b], &device)?;
    let (previous, previous_status) = batch(
        frames,
        config,
        &scenes[b.min(scenes.len() - b)..][..b],
        &device,
    )?;
    let targets = Targets {
        sub_scores: Tensor::full(1.0f32, (b, n, 8), &device)?,
        psi: (Tensor::arange(0u32, (b * n) as u32, &device)?
            .to_dtype(DType::F32)?
            .reshape((b, n))?
            / (b * n) as f64)?,
    };
    let mut best = f64::INFINITY;
    let mut parts = [0.0; 3];
    for _ in 0..options.repeats.max(1) + 1 {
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
            parts = [forward, backward, total - forward - backward];
        }
    }
    Ok((best, parts))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_stacks_the_frames_and_statuses() {
        let root = crate::repository();
        let import = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(
            &root.join("xtask/configs/import.toml"),
        )
        .unwrap();
        let file = ztrs_import::commonroad::import_file(
            &crate::fixtures().join("commonroad/ngsim/USA_Peach-4_4_T-1.xml.gz"),
            &import,
        )
        .unwrap();
        let mut dataset = ztrs_scene::Dataset::new();
        dataset.push_cut(file.cut).unwrap();
        let config =
            ModelConfig::from_toml_file(&root.join("xtask/configs/model/cpu.toml")).unwrap();
        let frames =
            SensorFrames::for_model(&root.join("xtask/configs/sensor.toml"), &config).unwrap();
        let scenes: Vec<&Scene> = dataset.scenes().take(2).collect();
        let (image, status) = batch(&frames, &config, &scenes, &Device::Cpu).unwrap();
        let [c, h, w] = config.input_shape();
        assert_eq!(image.dims(), [2, c, h, w]);
        assert_eq!(status.dims(), [2, ztrs_model::STATUS_DIM]);
        let first = status.get(0).unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(first, ztrs_model::ego_status(scenes[0]).to_vec());
    }

    #[test]
    fn the_report_prints_the_figures_docs_model_md_quotes() {
        let report = Report {
            malloc: None,
            config_path: "xtask/configs/model/tiny.toml".into(),
            d_model: 32,
            vocab_size: 64,
            decoder_self_attention: true,
            inference_fps: 0.5,
            train_step_s: 0.16,
            parts_s: [0.1, 0.05, 0.01],
        };
        assert_eq!(report.train_step_ms(), 160.0);
        assert_eq!(
            report.to_string(),
            "malloc: GLIBC_TUNABLES=(unset)\n\
             config: xtask/configs/model/tiny.toml  d 32  N 64 (inference 8192)  decoder self-attention true\n\
             inference_fps_8192: 0.50\n\
             train_step_ms_b16: 160  (forwards incl. the previous frame 100 ms, backward 50 ms, Adam 10 ms)\n"
        );
    }
}
