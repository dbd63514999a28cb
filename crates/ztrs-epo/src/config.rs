//! The training configuration (`xtask/configs/train/*.toml`), read with unknown keys refused and
//! checked into typed settings (`ztrs_scene::files::parse_config`). Paths are as written (relative to
//! the working directory).
//!
//! ```toml
//! [data]
//! dataset = "out/pipeline/dataset.ztrs"     # a dataset file (`cargo xtask import`)
//! vocabulary = "out/pipeline/vocab.npy"     # the vocabulary the table was scored with
//! rewards = "out/pipeline/rewards.rwd"      # its reward table (`cargo xtask precompute-rewards`)
//! model = "xtask/configs/model/tiny.toml"   # the network (its vocab_size is the vocabulary's length)
//! sensor = "xtask/configs/sensor.toml"      # the camera (views rescaled to the model's input)
//! planner = "xtask/configs/pdm-closed.toml" # PDM-Closed, for frames without a reference plan
//! prepare = "fixtures"                      # optional: build the three inputs from data-fixtures/
//!
//! [method]                                  # ztrs_epo::Method
//! name = "epo"
//! lambda = 0.2
//!
//! [optimizer]                               # ztrs_epo::AdamConfig
//! lr = 2e-4
//!
//! [schedule]
//! seed = 0
//! steps = 120            # or epochs = 3 (one of the two)
//! batch_size = 8
//! log_every = 5
//! validate_every = 40    # and once before the first step unless validate_at_start = false
//! checkpoint_every = 60  # a multiple of log_every; the last step is always checkpointed
//!
//! [validation]
//! fraction = 0.2         # of the dataset held out
//! by = "file"            # "file": whole source files (no scene of a held-out drive is trained on), "scene"
//! max_scenes = 64        # optional cap: the first ones in dataset order, or evenly spread with
//! pick = "spread"
//! # or: by = "listed", groups = ["ngsim"], files = ["CHN_SIND-7281_"] (no fraction): those are held out
//! # or: by = "split", split = "xtask/configs/splits/real.toml": train on its train part, validate on
//! #     its select part, never see its test part
//! ```
//!
//! A config may start from another: `base = "real-epo.toml"` (relative to the file's folder) takes
//! every setting of that file, and the variant's own settings replace those they name, key by key
//! within a table, except `[method]`, which the variant replaces whole (a method's keys depend on its
//! name). Bases may chain (at most 8 deep).

use crate::adam::AdamConfig;
use crate::error::{Error, Result};
use crate::method::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use ztrs_scene::files;

/// A whole training configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The inputs.
    pub data: DataConfig,
    /// The policy-learning method.
    pub method: Method,
    /// Adam.
    #[serde(default)]
    pub optimizer: AdamConfig,
    /// Steps, batches, intervals.
    pub schedule: Schedule,
    /// The held-out scenes.
    pub validation: ValidationConfig,
    /// Training-time perturbations of the inputs; absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub augment: Option<Augment>,
}

/// Training-time perturbations (never at validation or evaluation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Augment {
    /// The probability that a training sample's ego kinematics (vx, vy, ax, ay of its status) are set
    /// to 0, so that the network cannot lean on them alone (PlanTF's state dropout); the command stays.
    /// Drawn per sample from the schedule's seed, the step and the sample, so a resumed run draws the
    /// same.
    pub status_dropout: f64,
}

impl Augment {
    /// Applies the dropout to the statuses (`samples.len()` rows of 8) of step `step`'s batch.
    pub fn drop_status(&self, seed: u64, step: usize, samples: &[usize], status: &mut [f32]) {
        for (row, &sample) in status.chunks_mut(ztrs_model::STATUS_DIM).zip(samples) {
            let mut rng = ztrs_scene::rng::SplitMix64::new(
                seed ^ 0x5eed_d209_0000_0000 ^ ((step as u64) << 24) ^ sample as u64,
            );
            if rng.next_f64() < self.status_dropout {
                row[4..].fill(0.0);
            }
        }
    }
}

/// Where the inputs are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// The dataset file.
    pub dataset: PathBuf,
    /// The vocabulary (`.npy`).
    pub vocabulary: PathBuf,
    /// The reward table.
    pub rewards: PathBuf,
    /// The model config (TOML).
    pub model: PathBuf,
    /// The sensor config (TOML).
    pub sensor: PathBuf,
    /// The PDM-Closed config (TOML).
    pub planner: PathBuf,
    /// Build missing inputs from the embedded fixtures (the driver's job).
    #[serde(default)]
    pub prepare: Option<Prepare>,
    /// Train only on the scenes whose reward differs between vocabulary entries (the others, where the
    /// human filter made every reward 1 or every entry scores the same, give EPO no gradient). The
    /// validation split is unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub informative_only: bool,
}

/// How missing inputs are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Prepare {
    /// Import data-fixtures/, plan the reference plans, build a k-means vocabulary and score the table,
    /// as `cargo xtask pipeline` does.
    Fixtures,
}

/// How long, in what batches, and how often to log, validate and checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Seeds the weights, the data order and the methods' sampling.
    pub seed: u64,
    /// Optimiser steps (or [`Schedule::epochs`]).
    #[serde(default)]
    pub steps: Option<usize>,
    /// Passes over the training scenes (or [`Schedule::steps`]).
    #[serde(default)]
    pub epochs: Option<usize>,
    /// Scenes per step.
    pub batch_size: usize,
    /// Steps per `log.jsonl` row.
    pub log_every: usize,
    /// Steps between validations.
    pub validate_every: usize,
    /// Whether to validate the initial weights (step 0).
    #[serde(default = "yes")]
    pub validate_at_start: bool,
    /// Steps between checkpoints.
    pub checkpoint_every: usize,
}

fn yes() -> bool {
    true
}

/// Which scenes are held out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationConfig {
    /// The share held out, in (0, 1) (`by = "file"` or `"scene"`).
    #[serde(default)]
    pub fraction: Option<f64>,
    /// The unit of the split.
    pub by: SplitBy,
    /// `by = "listed"`: scenes of these data groups are held out (`ngsim`, ...).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<String>,
    /// `by = "listed"`: scenes whose source file name contains one of these are held out (a recording's
    /// prefix, `CHN_SIND-7281_`, holds out every file of it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<String>,
    /// `by = "split"`: the split file (`xtask/configs/splits/*.toml`, `ztrs_eval::Split`): its `train`
    /// part is trained on, its `select` part validated on, its `test` part never touched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<PathBuf>,
    /// At most this many validation scenes ([`ValidationConfig::pick`] says which).
    #[serde(default)]
    pub max_scenes: Option<usize>,
    /// Which scenes `max_scenes` keeps.
    #[serde(default, skip_serializing_if = "Pick::is_first")]
    pub pick: Pick,
}

/// Which validation scenes a cap keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pick {
    /// The first ones in dataset order.
    #[default]
    First,
    /// Evenly spaced over the held-out scenes in dataset order (every group and recording keeps its
    /// share).
    Spread,
}

impl Pick {
    fn is_first(&self) -> bool {
        *self == Pick::First
    }
}

/// The unit of the validation split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplitBy {
    /// Whole source files (by a hash of the file name).
    File,
    /// Single scenes (by a hash of the scene id).
    Scene,
    /// The groups and files listed in the config, decided before training.
    Listed,
    /// The parts of a split file (`split`), owned by the evaluation.
    Split,
}

/// How many `base` files a config may chain through.
const MAX_BASE_DEPTH: usize = 8;

/// `table` (the file at `path`) with its `base` (if any) read first and overridden by it (module doc).
fn resolved_table(mut table: toml::Table, path: &Path, depth: usize) -> Result<toml::Table> {
    let Some(base) = table.remove("base") else {
        return Ok(table);
    };
    let Some(name) = base.as_str() else {
        return Err(config_error(
            path,
            "base",
            format!("{base}; expected the path of another train config, as a string"),
        ));
    };
    if depth >= MAX_BASE_DEPTH {
        return Err(config_error(
            path,
            "base",
            format!("{name}: more than {MAX_BASE_DEPTH} bases deep (a cycle?)"),
        ));
    }
    let base_path = path.parent().unwrap_or(Path::new("")).join(name);
    let base = files::read_toml(&base_path)?;
    let mut merged = resolved_table(base, &base_path, depth + 1)?;
    for (key, value) in table {
        merge_value(&mut merged, key, value);
    }
    Ok(merged)
}

/// Puts `value` at `key` of `into`: tables merge key by key (but `method` is replaced whole), anything
/// else replaces.
fn merge_value(into: &mut toml::Table, key: String, value: toml::Value) {
    match (into.get_mut(&key), value) {
        (Some(toml::Value::Table(old)), toml::Value::Table(new)) if key != "method" => {
            for (k, v) in new {
                merge_value(old, k, v);
            }
        }
        (_, value) => {
            into.insert(key, value);
        }
    }
}

fn config_error(path: &Path, field: &str, reason: String) -> Error {
    Error::Config {
        field: format!("{}: {field}", path.display()),
        reason,
    }
}

impl files::Config for TrainConfig {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        TrainConfig::validate(self, path)
    }
}

impl TrainConfig {
    /// Reads and checks a config file (and its bases).
    ///
    /// # Errors
    /// [`Error::Scene`] when the file or a base cannot be read or is not a config of known keys (file,
    /// key, and line where it has one); [`Error::Config`] naming the file and the field of a bad value
    /// or `base`.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Self::from_toml_str(&files::read_text(path)?, path)
    }

    /// Reads and checks a config from text (`path` names it in errors, and a `base` is found relative
    /// to its folder).
    ///
    /// # Errors
    /// As [`TrainConfig::from_toml_file`].
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        let table: toml::Table = files::parse_toml(text, path)?;
        if table.contains_key("base") {
            files::config_from_table(resolved_table(table, path, 0)?, path)
        } else {
            // Without a base the text is read directly, so that errors carry its line and column.
            files::parse_config(text, path)
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::Config`] naming the file and the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        crate::method::validate_method(&self.method).map_err(|e| match e {
            Error::Method { field, reason } => {
                config_error(path, &format!("method.{field}"), reason)
            }
            other => other,
        })?;
        self.optimizer.validate().map_err(|e| match e {
            Error::Config { field, reason } => config_error(path, &field, reason),
            other => other,
        })?;
        if let Some(augment) = &self.augment
            && !(0.0..=1.0).contains(&augment.status_dropout)
        {
            return Err(config_error(
                path,
                "augment.status_dropout",
                "expected a probability from 0 to 1".into(),
            ));
        }
        let s = &self.schedule;
        match (s.steps, s.epochs) {
            (Some(0), _) | (_, Some(0)) => {
                return Err(config_error(
                    path,
                    "schedule",
                    "steps or epochs of 0".into(),
                ));
            }
            (Some(_), None) | (None, Some(_)) => {}
            _ => {
                return Err(config_error(
                    path,
                    "schedule",
                    "give exactly one of steps and epochs".into(),
                ));
            }
        }
        for (field, value) in [
            ("batch_size", s.batch_size),
            ("log_every", s.log_every),
            ("validate_every", s.validate_every),
            ("checkpoint_every", s.checkpoint_every),
        ] {
            if value == 0 {
                return Err(config_error(
                    path,
                    &format!("schedule.{field}"),
                    "0; expected at least 1".into(),
                ));
            }
        }
        if !s.checkpoint_every.is_multiple_of(s.log_every) {
            return Err(config_error(
                path,
                "schedule.checkpoint_every",
                format!(
                    "{}; expected a multiple of log_every ({}), so that a resumed run logs the same rows",
                    s.checkpoint_every, s.log_every
                ),
            ));
        }
        let v = &self.validation;
        if (v.by == SplitBy::Split) != v.split.is_some() {
            return Err(config_error(
                path,
                "validation.split",
                "a split file goes with by = \"split\", and by = \"split\" needs one".into(),
            ));
        }
        match (v.by, v.fraction) {
            (SplitBy::Split, None) => {
                if !(v.groups.is_empty() && v.files.is_empty()) {
                    return Err(config_error(
                        path,
                        "validation",
                        "groups and files go with by = \"listed\", not with a split file".into(),
                    ));
                }
            }
            (SplitBy::Split, Some(_)) => {
                return Err(config_error(
                    path,
                    "validation.fraction",
                    "not used with by = \"split\" (the split file decides)".into(),
                ));
            }
            (SplitBy::Listed, None) => {
                if v.groups.is_empty() && v.files.is_empty() {
                    return Err(config_error(
                        path,
                        "validation",
                        "by = \"listed\" needs groups or files to hold out".into(),
                    ));
                }
            }
            (SplitBy::Listed, Some(_)) => {
                return Err(config_error(
                    path,
                    "validation.fraction",
                    "not used with by = \"listed\" (the lists decide)".into(),
                ));
            }
            (_, Some(f)) if f > 0.0 && f < 1.0 => {
                if !(v.groups.is_empty() && v.files.is_empty()) {
                    return Err(config_error(
                        path,
                        "validation",
                        "groups and files go with by = \"listed\"".into(),
                    ));
                }
            }
            (_, Some(f)) => {
                return Err(config_error(
                    path,
                    "validation.fraction",
                    format!("{f}; expected a value in (0, 1)"),
                ));
            }
            (_, None) => {
                return Err(config_error(
                    path,
                    "validation.fraction",
                    "missing; by = \"file\" and \"scene\" hold out this share".into(),
                ));
            }
        }
        if v.max_scenes == Some(0) {
            return Err(config_error(
                path,
                "validation.max_scenes",
                "0; expected at least 1 (or leave it out)".into(),
            ));
        }
        Ok(())
    }

    /// The number of optimiser steps for `train_scenes` training scenes.
    pub fn total_steps(&self, train_scenes: usize) -> usize {
        let s = &self.schedule;
        match (s.steps, s.epochs) {
            (Some(steps), _) => steps,
            (None, Some(epochs)) => (epochs * train_scenes).div_ceil(s.batch_size).max(1),
            (None, None) => 1,
        }
    }

    /// The settings a resumed run must share with the run it continues: everything but the step count
    /// and the paths (a run may be extended, and its inputs moved), as canonical JSON.
    ///
    /// # Errors
    /// [`Error::Config`] if it cannot be encoded.
    pub fn resume_key(&self) -> Result<String> {
        let mut key = self.clone();
        key.schedule.steps = None;
        key.schedule.epochs = None;
        key.data = DataConfig {
            dataset: PathBuf::new(),
            vocabulary: PathBuf::new(),
            rewards: PathBuf::new(),
            model: PathBuf::new(),
            sensor: PathBuf::new(),
            planner: PathBuf::new(),
            prepare: None,
            informative_only: self.data.informative_only,
        };
        serde_json::to_string(&key).map_err(|e| Error::Config {
            field: "config".into(),
            reason: e.to_string(),
        })
    }
}
