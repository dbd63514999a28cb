//! `cargo xtask bench model --torch`: the same network and loss in PyTorch
//! (`crates/ztrs-bench/scripts/model_vs_torch.{sh,py}`, which makes its own venv with torch from PyPI).
//!
//! 1. Check: a model of the config (seed 0, the first N vocabulary rows) is saved with `Model::save` under
//!    `target/torch-bench/check-<pid>/model.safetensors`, beside `inputs.safetensors`: a batch of
//!    [`CHECK_BATCH`] pseudo-random frames, statuses and targets (NC / DDC sub-scores in {0, 0.5, 1}),
//!    the (N, 280) tokenizer features, and candle's policy and score logits, loss (total, policy term,
//!    per head) and the gradient of every weight (`grad.<name>`). The script loads our checkpoint into
//!    its twin, recomputes everything and prints the largest differences; beyond [`TOLERANCE`] this is
//!    an error (the timing of another model would mean nothing). The folder is removed on success.
//! 2. Timing: the script's `torch_train_step_ms_b16` at the same config, batch and thread count (candle's
//!    pool), then `candle_over_torch` = candle's `train_step_ms_b16` / torch's.

use anyhow::{Context, Result, bail, ensure};
use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use ztrs_model::loss::{Targets, ztrs_loss};
use ztrs_model::tokenizer::{FEATURES, vocabulary_features};
use ztrs_model::{Model, ModelConfig, STATUS_DIM};
use ztrs_vocab::Vocabulary;

/// The script that makes the venv and runs `model_vs_torch.py`.
pub(crate) const SCRIPT: &str = "crates/ztrs-bench/scripts/model_vs_torch.sh";
/// The batch of the check.
const CHECK_BATCH: usize = 2;
/// Largest accepted |torch − candle| of the logits, the loss and the gradients (relative to the largest
/// gradient for the latter).
const TOLERANCE: f64 = 1e-3;

/// `n` values uniform in [0, 1) from `seed`, 24 bits each (the check's inputs, reproducible).
fn uniform(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ztrs_vocab::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
        .collect()
}

fn scalar(t: &Tensor) -> Result<Tensor> {
    Ok(t.reshape(1)?)
}

/// Writes the check folder (module doc) for `config` and the first N rows of `full`.
fn write_check(config: &ModelConfig, full: &Vocabulary, dir: &Path) -> Result<f64> {
    let device = Device::Cpu;
    let n = config.vocab_size;
    let vocab = Vocabulary::new(full.trajectories()[..n].to_vec())?;
    let model = Model::new(config, &vocab, 0, &device)?;
    model.save(&dir.join("model.safetensors"))?;
    let b = CHECK_BATCH;
    let i = &config.input;
    let image = Tensor::from_vec(
        uniform(b * i.channels * i.height * i.width, 1),
        (b, i.channels, i.height, i.width),
        &device,
    )?;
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
            .with_context(|| format!("no gradient for {name}"))?;
        let _ = tensors.insert(format!("grad.{name}"), grad.clone());
    }
    let path = dir.join("inputs.safetensors");
    candle_core::safetensors::save(&tensors, &path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(f64::from(
        loss.total.to_dtype(DType::F32)?.to_scalar::<f32>()?,
    ))
}

/// Runs the script with `args`; its stdout (the figures) is echoed and returned, its stderr (venv
/// creation, Python errors) passes through.
fn script(args: &[&str]) -> Result<String> {
    ensure!(
        Path::new(SCRIPT).is_file(),
        "{SCRIPT} is missing (run from the repository root)"
    );
    let output = Command::new("bash")
        .arg(SCRIPT)
        .args(args)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("cannot run bash {SCRIPT}"))?;
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    print!("{stdout}");
    if !output.status.success() {
        bail!(
            "bash {SCRIPT} {} failed ({}); its errors are above",
            args.join(" "),
            output.status
        );
    }
    Ok(stdout)
}

/// The number after `key:` on the line that starts with it.
fn figure(stdout: &str, key: &str) -> Result<f64> {
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .with_context(|| format!("{SCRIPT} printed no `{key}:` line"))?;
    let value = line.split_whitespace().next().unwrap_or_default();
    value
        .parse()
        .with_context(|| format!("{SCRIPT}: `{key}: {value}` is not a number"))
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| PathBuf::from("target"), PathBuf::from)
}

/// The torch check and timing for `config_path` (module doc); `candle_ms` is candle's
/// `train_step_ms_b16`.
pub(crate) fn run(
    config_path: &Path,
    vocab_path: &Path,
    repeats: usize,
    candle_ms: f64,
) -> Result<()> {
    ensure!(
        Path::new(SCRIPT).is_file(),
        "{SCRIPT} is missing (run from the repository root)"
    );
    let config = ModelConfig::from_toml_file(config_path)?;
    let full = Vocabulary::load_npy(vocab_path)?;
    ensure!(
        full.len() >= config.vocab_size,
        "{}: {} rows, the config wants N = {}",
        vocab_path.display(),
        full.len(),
        config.vocab_size
    );
    let dir = target_dir()
        .join("torch-bench")
        .join(format!("check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let candle_loss = write_check(&config, &full, &dir)?;
    let config_arg = config_path.to_string_lossy();
    let dir_arg = dir.to_string_lossy();
    let checked = script(&["--config", &config_arg, "--check", &dir_arg])?;
    let torch_loss = figure(&checked, "torch_loss")?;
    let worst = [
        figure(&checked, "torch_vs_candle_max_abs_policy")?,
        figure(&checked, "torch_vs_candle_max_abs_scores")?,
        (torch_loss - candle_loss).abs(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let grad_rel = figure(&checked, "torch_vs_candle_max_rel_grad")?;
    ensure!(
        worst <= TOLERANCE && grad_rel <= TOLERANCE,
        "the PyTorch twin differs from candle (largest output difference {worst:.3e}, gradient \
         difference {grad_rel:.3e} of the largest gradient; tolerance {TOLERANCE:e}): its timing would \
         not be of the same model; the inputs are kept in {}",
        dir.display()
    );
    std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
    let threads = candle_core::utils::get_num_threads().to_string();
    let repeats = repeats.max(1).to_string();
    let vocab_arg = vocab_path.to_string_lossy();
    let timed = script(&[
        "--config",
        &config_arg,
        "--vocab",
        &vocab_arg,
        "--threads",
        &threads,
        "--repeats",
        &repeats,
    ])?;
    let torch_ms = figure(&timed, "torch_train_step_ms_b16")?;
    ensure!(torch_ms > 0.0, "torch_train_step_ms_b16 is {torch_ms}");
    println!("candle_over_torch: {:.2}", candle_ms / torch_ms);
    Ok(())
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
    }

    #[test]
    fn uniform_is_reproducible_and_in_range() {
        let a = uniform(1000, 7);
        assert_eq!(a, uniform(1000, 7));
        assert!(a.iter().all(|v| (0.0..1.0).contains(v)));
        assert_ne!(a, uniform(1000, 8));
    }
}
