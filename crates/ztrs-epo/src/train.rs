//! The training run: inputs checked against each other, the split, a loader thread that renders the
//! next batches while the network computes, the steps, `log.jsonl`, validations through the evaluation
//! protocol (`ztrs-eval`, EC from the model's own plan on the previous frame), checkpoints with the
//! optimiser state, `best.safetensors`, `--resume`, and the stop on a non-finite loss.
//!
//! Files under the run folder:
//! - `log.jsonl`: one `{"kind":"train",…}` row per logging interval (`step`, `epoch`, `loss`,
//!   `policy_loss`, `head_loss`, `reward_chosen`, `grad_norm`, `samples_per_s`; interval means) and one
//!   `{"kind":"validation",…}` row per validation (`val_epdms`, `val_scenes`, `val_<sub-score>`);
//!   the rows and the run's [`Outcome`] are `ztrs_eval::run`'s types, re-exported here;
//! - `checkpoints/step-<n>.safetensors` (a `ztrs-model` checkpoint) and `step-<n>.optim.safetensors`
//!   beside it (Adam's moments; in its metadata the step, the best validation so far and the settings
//!   a resumed run must share), written in that order, each to a temporary file then renamed, so that a
//!   checkpoint counts only once its optimiser file exists;
//! - `best.safetensors`: the weights of the best `val_epdms` so far.
//!
//! Every step's batch and sampling follow from the seed and the step number alone, and a checkpoint
//! holds everything else, so a resumed run gives the weights of an uninterrupted one bit for bit.

use crate::adam::{Adam, AdamConfig};
use crate::config::TrainConfig;
use crate::data::{Split, human_entry, signal_census, split, step_batch, step_rng};
use crate::error::{Error, Result};
use crate::frames::{Frames, LearnedPlanner, render_batch, to_tensors};
use crate::step::{StepBatch, StepReport, train_step};
use candle_core::Device;
use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_eval::{EvalOptions, FitCheck};
use ztrs_model::{Model, ModelConfig, Weights};
use ztrs_planner::PdmClosedConfig;
use ztrs_rewards::RewardTable;
use ztrs_scene::{Dataset, Scene};
use ztrs_vocab::Vocabulary;

pub use ztrs_eval::run::{LogRow, Outcome, TrainRow, ValidationRow};

/// The format tag of an optimiser-state file.
pub const OPTIMIZER_FORMAT: &str = "ztrs-optimizer-v1";

/// What a run trains on. `model.vocab_size` must be the vocabulary's length.
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    /// The dataset the table was scored on.
    pub dataset: &'a Dataset,
    /// Its name in reports (the file path).
    pub dataset_name: &'a str,
    /// The reward table.
    pub table: &'a RewardTable,
    /// The vocabulary the table was scored with.
    pub vocabulary: &'a Vocabulary,
    /// The network.
    pub model: &'a ModelConfig,
    /// The renderer.
    pub frames: &'a dyn Frames,
    /// PDM-Closed, for validation frames without a reference plan.
    pub reference: &'a PdmClosedConfig,
}

/// Hooks for progress displays.
pub trait Observer {
    /// Before the first step of this invocation (`first` is 1 unless resumed).
    fn start(&mut self, _first: usize, _total: usize) {}
    /// After every step.
    fn step(&mut self, _step: usize, _report: &StepReport) {}
    /// After every row written to the log.
    fn row(&mut self, _row: &LogRow) {}
    /// Before a validation of `_scenes` scenes.
    fn validating(&mut self, _step: usize, _scenes: usize) {}
    /// After a checkpoint is complete.
    fn checkpoint(&mut self, _path: &Path) {}
}

/// An observer that shows nothing.
pub struct Quiet;

impl Observer for Quiet {}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Refuses a table, vocabulary, dataset or model config that do not belong together.
///
/// # Errors
/// [`Error::Mismatch`] naming the config file, the field and both values.
pub fn check_inputs(config_path: &Path, inputs: &Inputs<'_>) -> Result<()> {
    let header = inputs.table.header();
    let mismatch = |field: &str, found: String, expected: String, hint: &str| {
        Error::Mismatch(Box::new(crate::error::Mismatch {
            config: config_path.to_path_buf(),
            table: inputs.table.path().to_path_buf(),
            field: field.into(),
            found,
            expected,
            hint: hint.into(),
        }))
    };
    if header.shard.is_some() {
        return Err(mismatch(
            "shard",
            "a shard".into(),
            "a whole table".into(),
            "join the shards first (cargo xtask merge-rewards)",
        ));
    }
    let vocabulary_hash = inputs.vocabulary.content_hash().to_string();
    if header.vocabulary_hash != vocabulary_hash {
        return Err(mismatch(
            "data.vocabulary (hash)",
            header.vocabulary_hash.clone(),
            vocabulary_hash,
            "the table was scored with another vocabulary; point data.vocabulary at the one it was built with, or rebuild the table (cargo xtask precompute-rewards)",
        ));
    }
    let dataset_hash = inputs.dataset.content_hash()?;
    if header.dataset_hash != dataset_hash {
        return Err(mismatch(
            "data.dataset (hash)",
            header.dataset_hash.clone(),
            dataset_hash,
            "the table was scored on another dataset; point data.dataset at it, or rebuild the table",
        ));
    }
    if inputs.model.vocab_size != inputs.vocabulary.len() {
        return Err(mismatch(
            "data.model (vocab_size)",
            inputs.model.vocab_size.to_string(),
            inputs.vocabulary.len().to_string(),
            "the network scores every vocabulary entry",
        ));
    }
    let shape = inputs.frames.shape();
    let takes = inputs.model.input_shape();
    if shape != takes {
        return Err(mismatch(
            "data.sensor (frame shape)",
            format!("{shape:?}"),
            format!("{takes:?}"),
            "the renderer must draw frames of the model's input size",
        ));
    }
    Ok(())
}

/// The checkpoint files of step `step`.
pub fn checkpoint_paths(out: &Path, step: usize) -> (PathBuf, PathBuf) {
    let dir = out.join("checkpoints");
    (
        dir.join(format!("step-{step}.safetensors")),
        dir.join(format!("step-{step}.optim.safetensors")),
    )
}

/// The complete checkpoints under `out` (those whose optimiser file exists), by step.
///
/// # Errors
/// [`Error::Io`] when the folder cannot be listed.
pub fn checkpoints(out: &Path) -> Result<Vec<usize>> {
    let dir = out.join("checkpoints");
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut steps = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(io(&dir))? {
        let name = entry.map_err(io(&dir))?.file_name();
        let name = name.to_string_lossy();
        if let Some(n) = name
            .strip_prefix("step-")
            .and_then(|r| r.strip_suffix(".optim.safetensors"))
            .and_then(|n| n.parse::<usize>().ok())
            && checkpoint_paths(out, n).0.exists()
        {
            steps.push(n);
        }
    }
    steps.sort_unstable();
    Ok(steps)
}

/// What a checkpoint's optimiser file says besides the moments.
struct Saved {
    adam_steps: u64,
    resume_key: String,
    best: Option<(usize, f64)>,
}

fn save_optimizer(path: &Path, step: usize, adam: &Adam, saved: &Saved) -> Result<()> {
    let (tensors, adam_steps) = adam.state();
    let mut metadata = HashMap::from([
        ("ztrs.format".to_string(), OPTIMIZER_FORMAT.to_string()),
        ("ztrs.step".to_string(), step.to_string()),
        ("ztrs.adam_steps".to_string(), adam_steps.to_string()),
        ("ztrs.resume_key".to_string(), saved.resume_key.clone()),
    ]);
    if let Some((best_step, best)) = saved.best {
        metadata.insert("ztrs.best_step".into(), best_step.to_string());
        // Exact round trip: the bits of the f64.
        metadata.insert("ztrs.best_bits".into(), best.to_bits().to_string());
    }
    Ok(ztrs_model::write_safetensors(path, &tensors, metadata)?)
}

fn load_optimizer(path: &Path, config: &AdamConfig, model: &Model) -> Result<(Adam, Saved)> {
    let bad = |reason: String| Error::Checkpoint {
        path: path.to_path_buf(),
        reason,
    };
    let (tensors, meta) = ztrs_model::read_safetensors(path, model.device())?;
    let get = |key: &str| {
        meta.get(key)
            .cloned()
            .ok_or_else(|| bad(format!("metadata {key} is missing")))
    };
    if get("ztrs.format")? != OPTIMIZER_FORMAT {
        return Err(bad(format!("not a {OPTIMIZER_FORMAT} file")));
    }
    let number = |key: &str| -> Result<u64> {
        get(key)?
            .parse()
            .map_err(|e| bad(format!("metadata {key}: {e}")))
    };
    let adam_steps = number("ztrs.adam_steps")?;
    let best = match (meta.get("ztrs.best_step"), meta.get("ztrs.best_bits")) {
        (Some(_), Some(_)) => Some((
            number("ztrs.best_step")? as usize,
            f64::from_bits(number("ztrs.best_bits")?),
        )),
        _ => None,
    };
    let adam = Adam::from_state(config, model.vars(), &tensors, adam_steps)
        .map_err(|e| bad(e.to_string()))?;
    Ok((
        adam,
        Saved {
            adam_steps,
            resume_key: get("ztrs.resume_key")?,
            best,
        },
    ))
}

/// The rows of an existing `log.jsonl`.
///
/// # Errors
/// [`Error::Io`]; [`Error::Log`] naming the line.
pub fn read_log(path: &Path) -> Result<Vec<LogRow>> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    ztrs_eval::run::parse_log(&text, path).map_err(|e| match e {
        ztrs_eval::Error::Line {
            path, line, reason, ..
        } => Error::Log { path, line, reason },
        other => Error::from(other),
    })
}

/// The log, appended row by row (each row flushed as written).
struct Log {
    path: PathBuf,
    file: std::fs::File,
    rows: Vec<LogRow>,
}

impl Log {
    /// Opens the log keeping the rows up to `keep_until` (a resume), or starting empty.
    fn open(path: &Path, keep_until: Option<usize>) -> Result<Self> {
        let rows = match keep_until {
            Some(step) if path.exists() => {
                let mut rows = read_log(path)?;
                rows.retain(|r| r.step() <= step);
                rows
            }
            _ => Vec::new(),
        };
        let mut text = String::new();
        for row in &rows {
            text.push_str(&serde_json::to_string(row).map_err(|e| Error::Log {
                path: path.to_path_buf(),
                line: 0,
                reason: e.to_string(),
            })?);
            text.push('\n');
        }
        ztrs_scene::write_atomically(path, text.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io(path))?;
        Ok(Log {
            path: path.to_path_buf(),
            file,
            rows,
        })
    }

    fn push(&mut self, row: LogRow) -> Result<()> {
        let mut line = serde_json::to_string(&row).map_err(|e| Error::Log {
            path: self.path.clone(),
            line: self.rows.len() + 1,
            reason: e.to_string(),
        })?;
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(io(&self.path))?;
        self.rows.push(row);
        Ok(())
    }
}

/// A batch rendered by the loader thread.
struct Loaded {
    step: usize,
    samples: Vec<usize>,
    pixels: Vec<f32>,
    status: Vec<f32>,
    previous_rows: Vec<Option<usize>>,
    previous_pixels: Vec<f32>,
    previous_status: Vec<f32>,
    seconds: f64,
}

fn load(
    inputs: &Inputs<'_>,
    split: &Split,
    config: &TrainConfig,
    step: usize,
    needs_previous: bool,
) -> Result<Loaded> {
    let start = Instant::now();
    let samples: Vec<usize> = step_batch(
        &split.train,
        config.schedule.seed,
        step,
        config.schedule.batch_size,
    )
    .into_iter()
    .map(|(i, _)| i)
    .collect();
    let entries = inputs.dataset.entries();
    let scenes: Vec<&Scene> = samples.iter().map(|&i| &entries[i].scene).collect();
    let status_config = inputs.model.status.as_ref();
    let (pixels, mut status) = render_batch(inputs.frames, &scenes, status_config)?;
    if let Some(augment) = &config.augment {
        augment.drop_status(config.schedule.seed, step, &samples, &mut status);
    }
    let mut previous_rows = Vec::with_capacity(samples.len());
    let mut previous: Vec<&Scene> = Vec::new();
    for &i in &samples {
        match (&entries[i].previous, needs_previous) {
            (Some(p), true) => {
                previous_rows.push(Some(previous.len()));
                previous.push(p);
            }
            _ => previous_rows.push(None),
        }
    }
    let (previous_pixels, previous_status) = render_batch(inputs.frames, &previous, status_config)?;
    Ok(Loaded {
        step,
        samples,
        pixels,
        status,
        previous_rows,
        previous_pixels,
        previous_status,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// `model` scored by the evaluation protocol on the scenes `indices` of the dataset.
fn score_scenes(
    model: &Model,
    inputs: &Inputs<'_>,
    indices: &[usize],
) -> Result<ztrs_eval::Report> {
    let planner = LearnedPlanner::new("ztrs", model, inputs.frames)?;
    let entries = inputs.dataset.entries();
    let chosen: Vec<_> = indices.iter().map(|&i| &entries[i]).collect();
    let options = EvalOptions {
        reference_config: inputs.reference,
        group: None,
        traffic: ztrs_eval::Traffic::LogReplay,
    };
    let evaluation =
        ztrs_eval::evaluate_entries(&planner, &chosen, inputs.dataset_name, &options, &|| {})?;
    Ok(evaluation.report)
}

/// The final weights on as many training scenes as are validated, spread evenly over the training
/// split ([`ztrs_eval::FitCheck`]).
fn fit_check(model: &Model, inputs: &Inputs<'_>, split: &Split, step: usize) -> Result<FitCheck> {
    let chosen = ztrs_scene::stats::spread(&split.train, split.validation.len());
    let report = score_scenes(model, inputs, &chosen)?;
    Ok(FitCheck {
        step,
        scenes: report.scenes,
        epdms: report.epdms,
    })
}

/// Validates `model` on the validation scenes.
fn validate(
    model: &Model,
    inputs: &Inputs<'_>,
    split: &Split,
    step: usize,
    epoch: f64,
) -> Result<ValidationRow> {
    let report = score_scenes(model, inputs, &split.validation)?;
    Ok(ValidationRow {
        step,
        epoch,
        val_epdms: report.epdms,
        val_scenes: report.scenes,
        sub_scores: report
            .metrics
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(k, &v)| (format!("val_{k}"), v))
            .collect(),
    })
}

/// Means of the step reports of one logging interval.
#[derive(Default)]
struct Interval {
    steps: usize,
    samples: usize,
    loss: f64,
    policy_loss: f64,
    head_loss: f64,
    reward_chosen: f64,
    grad_norm: f64,
    start: Option<Instant>,
}

impl Interval {
    fn add(&mut self, report: &StepReport, samples: usize) {
        self.steps += 1;
        self.samples += samples;
        self.loss += report.loss;
        self.policy_loss += report.policy_loss;
        self.head_loss += report.head_loss;
        self.reward_chosen += report.reward_chosen;
        self.grad_norm += report.grad_norm;
    }

    fn row(&self, step: usize, epoch: f64) -> TrainRow {
        let n = self.steps.max(1) as f64;
        let seconds = self.start.map_or(0.0, |s| s.elapsed().as_secs_f64());
        TrainRow {
            step,
            epoch,
            loss: self.loss / n,
            policy_loss: self.policy_loss / n,
            head_loss: self.head_loss / n,
            reward_chosen: self.reward_chosen / n,
            grad_norm: self.grad_norm / n,
            samples_per_s: if seconds > 0.0 {
                self.samples as f64 / seconds
            } else {
                0.0
            },
        }
    }
}

/// Trains under `config` into `out` (module doc); with `resume`, continues from the last complete
/// checkpoint there (from scratch when there is none).
///
/// # Errors
/// [`Error::Mismatch`] (inputs that do not belong together), [`Error::Config`] (a run folder in use
/// without `resume`, a resumed run of other settings), [`Error::Stopped`] (a non-finite loss or
/// gradient: the step, the batch's scene ids and the last good checkpoint), and the errors of the
/// table, the renderer, the model and the evaluation.
pub fn train(
    config_path: &Path,
    config: &TrainConfig,
    inputs: &Inputs<'_>,
    out: &Path,
    resume: bool,
    observer: &mut dyn Observer,
) -> Result<Outcome> {
    let started = Instant::now();
    config.validate(config_path)?;
    check_inputs(config_path, inputs)?;
    let mut split = split(inputs.dataset, &config.validation)?;
    if split.train.is_empty() || split.validation.is_empty() {
        return Err(Error::Config {
            field: format!("{}: validation.fraction", config_path.display()),
            reason: format!(
                "{} training and {} validation scenes of {}; both must be at least 1",
                split.train.len(),
                split.validation.len(),
                inputs.dataset.len()
            ),
        });
    }
    let blocks: Vec<usize> = inputs
        .dataset
        .scenes()
        .map(|s| {
            inputs.table.position(&s.id).ok_or_else(|| Error::Input {
                what: "rewards".into(),
                reason: format!(
                    "{}: no row for scene {}",
                    inputs.table.path().display(),
                    s.id
                ),
            })
        })
        .collect::<Result<_>>()?;
    let (signal, informative) = signal_census(inputs.table, &blocks, &split.train)
        .map_err(|e| Error::Rewards(Box::new(e)))?;
    if config.data.informative_only {
        if informative.is_empty() {
            return Err(Error::Config {
                field: format!("{}: data.informative_only", config_path.display()),
                reason: format!(
                    "every one of the {} training scenes has a constant reward",
                    split.train.len()
                ),
            });
        }
        split.train = informative;
    }
    let human: Vec<Option<usize>> = if matches!(config.method, crate::Method::Il) {
        inputs
            .dataset
            .scenes()
            .map(|s| human_entry(s, inputs.vocabulary))
            .collect()
    } else {
        vec![None; inputs.dataset.len()]
    };
    let total = config.total_steps(split.train.len());
    let epoch_of =
        |step: usize| (step * config.schedule.batch_size) as f64 / split.train.len() as f64;
    let resume_key = config.resume_key()?;
    let device = Device::Cpu;
    std::fs::create_dir_all(out.join("checkpoints")).map_err(io(out))?;
    let existing = checkpoints(out)?;
    let log_path = out.join("log.jsonl");
    if !resume && (!existing.is_empty() || log_path.exists()) {
        return Err(Error::Config {
            field: format!("--out {}", out.display()),
            reason: "holds a training run already (log.jsonl, checkpoints/); pass --resume to continue it, or choose another folder".into(),
        });
    }
    let (model, mut adam, first, mut best) = match existing.last() {
        Some(&step) if resume => {
            let (weights, optim) = checkpoint_paths(out, step);
            let model = Model::load(&weights, Weights::Trainable, &device)?;
            if model.config() != inputs.model
                || model.vocabulary().content_hash() != inputs.vocabulary.content_hash()
            {
                return Err(Error::Checkpoint {
                    path: weights,
                    reason: "another model config or vocabulary than this run's".into(),
                });
            }
            let (adam, saved) = load_optimizer(&optim, &config.optimizer, &model)?;
            if saved.resume_key != resume_key {
                return Err(Error::Config {
                    field: format!("{}", config_path.display()),
                    reason: format!(
                        "differs from the run in {} (method, optimizer, schedule other than steps, or validation); only the step count may change on --resume",
                        out.display()
                    ),
                });
            }
            if saved.adam_steps != step as u64 {
                return Err(Error::Checkpoint {
                    path: optim,
                    reason: format!("{} optimiser steps at step {step}", saved.adam_steps),
                });
            }
            (model, adam, step + 1, saved.best)
        }
        _ => {
            let model = Model::new(
                inputs.model,
                inputs.vocabulary,
                config.schedule.seed,
                &device,
            )?;
            let adam = Adam::new(&config.optimizer, model.vars())?;
            (model, adam, 1, None)
        }
    };
    // GRPO's KL reference: the initial weights (a function of the seed, so the same after --resume).
    let reference = if config.method.needs_reference() {
        Some(
            Model::new(
                inputs.model,
                inputs.vocabulary,
                config.schedule.seed,
                &device,
            )?
            .to_constant()?,
        )
    } else {
        None
    };
    let mut log = Log::open(&log_path, (first > 1).then_some(first - 1))?;
    observer.start(first, total);
    let mut written = Vec::new();
    let metadata = inputs.frames.metadata();
    let mut last_good = existing
        .last()
        .filter(|_| resume)
        .map(|&s| checkpoint_paths(out, s).0);
    let save_best =
        |model: &Model, row: &ValidationRow, best: &mut Option<(usize, f64)>| -> Result<()> {
            if best.is_none_or(|(_, b)| row.val_epdms > b) {
                *best = Some((row.step, row.val_epdms));
                model.save_with(&out.join("best.safetensors"), &metadata)?;
            }
            Ok(())
        };
    if first == 1 && config.schedule.validate_at_start {
        observer.validating(0, split.validation.len());
        let row = validate(&model, inputs, &split, 0, 0.0)?;
        save_best(&model, &row, &mut best)?;
        observer.row(&LogRow::Validation(row.clone()));
        log.push(LogRow::Validation(row))?;
    }
    let needs_previous = config.method.lambda() > 0.0;
    let shape = inputs.frames.shape();
    let mut loader_seconds = 0.0;
    let mut samples_done = 0usize;
    let mut fit = None;
    let loop_start = Instant::now();
    std::thread::scope(|scope| -> Result<()> {
        let (sender, receiver) = std::sync::mpsc::sync_channel::<Result<Loaded>>(2);
        let split_ref = &split;
        scope.spawn(move || {
            for step in first..=total {
                let loaded = load(inputs, split_ref, config, step, needs_previous);
                let failed = loaded.is_err();
                if sender.send(loaded).is_err() || failed {
                    break;
                }
            }
        });
        let mut interval = Interval {
            start: Some(Instant::now()),
            ..Interval::default()
        };
        for step in first..=total {
            let loaded = receiver.recv().map_err(|_| Error::Input {
                what: "loader".into(),
                reason: "the loader thread stopped".into(),
            })??;
            debug_assert_eq!(loaded.step, step);
            loader_seconds += loaded.seconds;
            let entries = inputs.dataset.entries();
            let (image, status) = to_tensors(shape, loaded.pixels, loaded.status, &device)?;
            let (previous_image, previous_status) = if loaded.previous_status.is_empty() {
                (None, None)
            } else {
                let (i, s) = to_tensors(
                    shape,
                    loaded.previous_pixels,
                    loaded.previous_status,
                    &device,
                )?;
                (Some(i), Some(s))
            };
            let batch = StepBatch {
                blocks: loaded.samples.iter().map(|&i| blocks[i]).collect(),
                scenes: loaded.samples.iter().map(|&i| &entries[i].scene).collect(),
                image,
                status,
                previous: loaded
                    .samples
                    .iter()
                    .zip(&loaded.previous_rows)
                    .map(|(&i, row)| row.and_then(|r| entries[i].previous.as_ref().map(|p| (p, r))))
                    .collect(),
                previous_image,
                previous_status,
                human: loaded.samples.iter().map(|&i| human[i]).collect(),
            };
            let mut rng = step_rng(config.schedule.seed, step);
            let report = match train_step(
                &model,
                reference.as_ref(),
                &mut adam,
                &config.method,
                inputs.table,
                &batch,
                &mut rng,
            ) {
                Ok(report) => report,
                Err(Error::NonFinite { what, value }) => {
                    return Err(Error::Stopped {
                        step,
                        reason: format!("non-finite {what} ({value})"),
                        scenes: loaded
                            .samples
                            .iter()
                            .map(|&i| entries[i].scene.id.clone())
                            .collect(),
                        last_checkpoint: last_good.clone(),
                    });
                }
                Err(e) => return Err(e),
            };
            samples_done += loaded.samples.len();
            interval.add(&report, loaded.samples.len());
            observer.step(step, &report);
            let epoch = epoch_of(step);
            if step % config.schedule.log_every == 0 || step == total {
                let row = LogRow::Train(interval.row(step, epoch));
                observer.row(&row);
                log.push(row)?;
                interval = Interval {
                    start: Some(Instant::now()),
                    ..Interval::default()
                };
            }
            if step == total {
                fit = Some(fit_check(&model, inputs, &split, step)?);
            }
            if step % config.schedule.validate_every == 0 || step == total {
                observer.validating(step, split.validation.len());
                let row = validate(&model, inputs, &split, step, epoch)?;
                save_best(&model, &row, &mut best)?;
                let row = LogRow::Validation(row);
                observer.row(&row);
                log.push(row)?;
            }
            if step % config.schedule.checkpoint_every == 0 || step == total {
                let (weights, optim) = checkpoint_paths(out, step);
                model.save_with(&weights, &metadata)?;
                save_optimizer(
                    &optim,
                    step,
                    &adam,
                    &Saved {
                        adam_steps: adam.steps(),
                        resume_key: resume_key.clone(),
                        best,
                    },
                )?;
                observer.checkpoint(&weights);
                last_good = Some(weights.clone());
                written.push(weights);
            }
        }
        Ok(())
    })?;
    let loop_seconds = loop_start.elapsed().as_secs_f64();
    Ok(Outcome {
        total_steps: total,
        first_step: first,
        train_scenes: split.train.len(),
        validation_scenes: split.validation.len(),
        signal: Some(signal),
        rows: log.rows,
        best,
        fit,
        checkpoints: written,
        seconds: started.elapsed().as_secs_f64(),
        samples_per_s: if loop_seconds > 0.0 {
            samples_done as f64 / loop_seconds
        } else {
            0.0
        },
        loader_samples_per_s: if loader_seconds > 0.0 {
            samples_done as f64 / loader_seconds
        } else {
            0.0
        },
    })
}
