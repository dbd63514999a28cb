//! `bench model --torch`: the same network and loss in PyTorch ([`SCRIPT`], beside
//! `model_vs_torch.py`; it makes its own venv with torch from PyPI).
//!
//! 1. Check: a model of the config (seed 0, the first N vocabulary rows) is saved with `Model::save`
//!    under `<work>/check-<pid>/model.safetensors`, beside `inputs.safetensors`: a batch of
//!    [`CHECK_BATCH`] pseudo-random frames, statuses and targets (NC / DDC sub-scores in {0, 0.5, 1}),
//!    the (N, 280) tokenizer features, and candle's policy and score logits, loss (total, policy
//!    term, per head) and the gradient of every weight (`grad.<name>`). The script loads our
//!    checkpoint into its twin, recomputes everything and prints the largest differences; beyond
//!    [`TOLERANCE`] this is an error (the timing of another model would mean nothing). The folder is
//!    removed on success.
//! 2. Timing: the script's `torch_train_step_ms_b16` at the same config, batch and thread count
//!    (candle's pool), then `candle_over_torch` = candle's `train_step_ms_b16` / torch's.
//!
//! The script's standard output (its figures) is passed to the caller's `echo` as each run ends; its
//! standard error (venv creation, Python errors) goes to this process's.

use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use ztrs_model::loss::{Targets, ztrs_loss};
use ztrs_model::tokenizer::{FEATURES, vocabulary_features};
use ztrs_model::{Model, ModelConfig, STATUS_DIM};
use ztrs_vocab::Vocabulary;

/// The script that makes the venv and runs `model_vs_torch.py`, relative to the repository root (the
/// working folder of the run).
pub const SCRIPT: &str = "crates/ztrs-bench/scripts/model_vs_torch.sh";
/// The batch of the check.
pub const CHECK_BATCH: usize = 2;
/// Largest accepted |torch − candle| of the logits, the loss and the gradients (relative to the
/// largest gradient for the latter).
pub const TOLERANCE: f64 = 1e-3;

/// What to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The model config (TOML; the script reads it too).
    pub config: PathBuf,
    /// The vocabulary (its first N rows are the model's).
    pub vocab: PathBuf,
    /// Timed repetitions of the script's step.
    pub repeats: usize,
    /// The folder of the check's files (`check-<pid>` in it; `target/torch-bench` from the driver).
    pub work: PathBuf,
    /// candle's `train_step_ms_b16` at the same config ([`crate::model::Report::train_step_ms`]).
    pub candle_ms: f64,
}

/// The comparison's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// candle's loss on the check batch.
    pub candle_loss: f64,
    /// The script's loss on it.
    pub torch_loss: f64,
    /// The script's `torch_train_step_ms_b16`.
    pub torch_ms: f64,
    /// candle's `train_step_ms_b16`.
    pub candle_ms: f64,
}

impl Report {
    /// candle's step time over torch's.
    pub fn candle_over_torch(&self) -> f64 {
        self.candle_ms / self.torch_ms
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "candle_over_torch: {:.2}", self.candle_over_torch())
    }
}

/// `n` values uniform in [0, 1) from `seed`, 24 bits each (the check's inputs, reproducible).
pub fn uniform(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ztrs_vocab::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
        .collect()
}

fn scalar(t: &Tensor) -> Result<Tensor> {
    Ok(t.reshape(1)?)
}

/// Writes the check folder (module doc) for `config` and the first N rows of `full`; returns candle's
/// loss.
///
/// # Errors
/// The model's and candle's errors; [`Error::Io`] when the inputs cannot be written.
pub fn write_check(config: &ModelConfig, full: &Vocabulary, dir: &Path) -> Result<f64> {
    let device = Device::Cpu;
    let n = config.vocab_size;
    let vocab = Vocabulary::new(full.trajectories()[..n].to_vec())?;
    let model = Model::new(config, &vocab, 0, &device)?;
    model.save(&dir.join("model.safetensors"))?;
    let b = CHECK_BATCH;
    let [c, h, w] = config.input_shape();
    let mut pixels = uniform(b * c * h * w, 1);
    if config.input.kind == ztrs_model::InputKind::Scene {
        // Sample i has its first 1 + (7 i mod tokens) rows real (flag 1), the rest padding of zeros.
        for (i, sample) in pixels.chunks_mut(h * w).enumerate() {
            let real = 1 + (7 * i) % h;
            for (t, row) in sample.chunks_mut(w).enumerate() {
                if t < real {
                    row[w - 1] = 1.0;
                } else {
                    row.fill(0.0);
                }
            }
        }
    }
    let image = Tensor::from_vec(pixels, (b, c, h, w), &device)?;
    let status =
        ((Tensor::from_vec(uniform(b * STATUS_DIM, 2), (b, STATUS_DIM), &device)? * 4.0)? - 2.0)?;
    // Sub-scores in {0, 0.5, 1} (the NC / DDC threshold matters), Ψ uniform.
    let sub_scores =
        ((Tensor::from_vec(uniform(b * n * 8, 3), (b, n, 8), &device)? * 3.0)?.floor()? * 0.5)?;
    let psi = Tensor::from_vec(uniform(b * n, 4), (b, n), &device)?;
    let out = model.forward(&image, &status)?;
    let targets = Targets {
        sub_scores: sub_scores.clone(),
        psi: psi.clone(),
    };
    let loss = ztrs_loss(&out, &targets)?;
    let grads = loss.total.backward()?;
    let mut tensors: HashMap<String, Tensor> = HashMap::from([
        ("image".into(), image),
        ("status".into(), status),
        ("sub_scores".into(), sub_scores),
        ("psi".into(), psi),
        (
            "features".into(),
            Tensor::from_vec(vocabulary_features(&vocab), (n, FEATURES), &device)?,
        ),
        ("policy".into(), out.policy.clone()),
        ("scores".into(), out.scores.clone()),
        ("loss".into(), scalar(&loss.total)?),
        ("loss_policy".into(), scalar(&loss.policy)?),
        ("loss_heads".into(), Tensor::stack(&loss.heads, 0)?),
    ]);
    for (name, var) in model.vars() {
        let grad = grads
            .get(var.as_tensor())
            .ok_or_else(|| Error::input(format!("weight {name}"), "no gradient"))?;
        let _ = tensors.insert(format!("grad.{name}"), grad.clone());
    }
    let path = dir.join("inputs.safetensors");
    candle_core::safetensors::save(&tensors, &path).map_err(|e| Error::Io {
        path: path.clone(),
        source: std::io::Error::other(e.to_string()),
    })?;
    Ok(f64::from(
        loss.total.to_dtype(DType::F32)?.to_scalar::<f32>()?,
    ))
}

fn script_error(reason: impl Into<String>) -> Error {
    Error::Script {
        script: SCRIPT.to_string(),
        reason: reason.into(),
    }
}

/// Runs the script with `args`; its stdout (the figures) is passed to `echo` and returned, its stderr
/// (venv creation, Python errors) passes through.
fn script(args: &[&str], echo: &mut dyn Write) -> Result<String> {
    if !Path::new(SCRIPT).is_file() {
        return Err(script_error("missing (run from the repository root)"));
    }
    let output = Command::new("bash")
        .arg(SCRIPT)
        .args(args)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| script_error(format!("cannot run it with bash: {e}")))?;
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    echo.write_all(stdout.as_bytes())
        .and_then(|()| echo.flush())
        .map_err(|e| script_error(format!("cannot pass its output on: {e}")))?;
    if !output.status.success() {
        return Err(script_error(format!(
            "bash {SCRIPT} {} failed ({}); its errors are above",
            args.join(" "),
            output.status
        )));
    }
    Ok(stdout)
}

/// The number after `key:` on the line of `stdout` that starts with it.
///
/// # Errors
/// [`Error::Script`] when there is no such line or its value is not a number.
pub fn figure(stdout: &str, key: &str) -> Result<f64> {
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .ok_or_else(|| script_error(format!("printed no `{key}:` line")))?;
    let value = line.split_whitespace().next().unwrap_or_default();
    value
        .parse()
        .map_err(|_| script_error(format!("`{key}: {value}` is not a number")))
}

/// The torch check and timing (module doc).
///
/// # Errors
/// [`Error::Script`] when the script is missing, fails or prints no figure; [`Error::TorchDiffers`]
/// beyond [`TOLERANCE`]; [`Error::Input`] for a vocabulary shorter than N or a non-positive torch
/// time; the model's and the check folder's errors.
pub fn run(options: &Options, echo: &mut dyn Write) -> Result<Report> {
    if !Path::new(SCRIPT).is_file() {
        return Err(script_error("missing (run from the repository root)"));
    }
    let config = &ModelConfig::from_toml_file(&options.config)?;
    let full = Vocabulary::load_npy(&options.vocab)?;
    if full.len() < config.vocab_size {
        return Err(Error::input(
            options.vocab.display().to_string(),
            format!(
                "{} rows, the config wants N = {}",
                full.len(),
                config.vocab_size
            ),
        ));
    }
    let dir = options.work.join(format!("check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    let candle_loss = write_check(config, &full, &dir)?;
    let config_arg = options.config.to_string_lossy();
    let dir_arg = dir.to_string_lossy();
    let checked = script(&["--config", &config_arg, "--check", &dir_arg], echo)?;
    let torch_loss = figure(&checked, "torch_loss")?;
    let output = [
        figure(&checked, "torch_vs_candle_max_abs_policy")?,
        figure(&checked, "torch_vs_candle_max_abs_scores")?,
        (torch_loss - candle_loss).abs(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let gradient = figure(&checked, "torch_vs_candle_max_rel_grad")?;
    if output > TOLERANCE || gradient > TOLERANCE {
        return Err(Error::TorchDiffers {
            output,
            gradient,
            tolerance: TOLERANCE,
            kept: dir,
        });
    }
    std::fs::remove_dir_all(&dir).map_err(Error::io(&dir))?;
    let threads = candle_core::utils::get_num_threads().to_string();
    let repeats = options.repeats.max(1).to_string();
    let vocab_arg = options.vocab.to_string_lossy();
    let timed = script(
        &[
            "--config",
            &config_arg,
            "--vocab",
            &vocab_arg,
            "--threads",
            &threads,
            "--repeats",
            &repeats,
        ],
        echo,
    )?;
    let torch_ms = figure(&timed, "torch_train_step_ms_b16")?;
    if torch_ms <= 0.0 {
        return Err(script_error(format!(
            "torch_train_step_ms_b16 is {torch_ms}"
        )));
    }
    Ok(Report {
        candle_loss,
        torch_loss,
        torch_ms,
        candle_ms: options.candle_ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_are_read_from_the_script_output() {
        let out = "torch 2.5  threads 2\ntorch_train_step_ms_b16: 812  (forwards 300 ms)\n\
                   torch_loss: 1.25  candle_loss: 1.5\n";
        assert!((figure(out, "torch_train_step_ms_b16").unwrap() - 812.0).abs() < 1e-9);
        assert!((figure(out, "torch_loss").unwrap() - 1.25).abs() < 1e-9);
        assert!(figure(out, "candle_over_torch").is_err());
        let error = figure("torch_loss: nan?\n", "torch_loss").unwrap_err();
        assert!(error.to_string().contains("is not a number"), "{error}");
    }

    #[test]
    fn uniform_is_reproducible_and_in_range() {
        let a = uniform(1000, 7);
        assert_eq!(a, uniform(1000, 7));
        assert!(a.iter().all(|v| (0.0..1.0).contains(v)));
        assert_ne!(a, uniform(1000, 8));
    }

    #[test]
    fn the_report_prints_the_ratio() {
        let report = Report {
            candle_loss: 1.0,
            torch_loss: 1.0,
            torch_ms: 63.0,
            candle_ms: 160.0,
        };
        assert_eq!(report.to_string(), "candle_over_torch: 2.54\n");
    }
}
