//! The policy-learning methods (a `method` table in the training TOML) and their losses on a batch of
//! policy logits (B, N).
//!
//! - `epo`: L = −(1/B) Σ_b Σ_a A_{b,a} · π_{b,a}, A the per-sample clamped z-score of Ψ over the
//!   vocabulary (`ztrs_model::loss::advantage`); probabilities, not log-probabilities.
//! - `reinforce`: one action a_b ~ π(·|s_b) per scene; A_b = (Ψ_{b,a_b} − mean_b) / (std_b + 1e−7) over the
//!   batch (population std); L = −(1/B) Σ_b A_b · log π(a_b|s_b).
//! - `grpo`: k actions per scene (with replacement); A = (Ψ − group mean) / (group std + 1e−7); with the
//!   ratio r = π / π_old against the detached current policy (one update per batch, so r = 1 and only
//!   its gradient counts), L = −mean min(r·A, clip(r, 1 − ε, 1 + ε)·A), plus β·KL(π ‖ π_ref) at the
//!   sampled actions (the k3 estimator) when `kl` = β > 0, π_ref the reference policy (the trainer's
//!   initial weights); no KL term by default.
//! - `il`: cross-entropy to the entry nearest the recorded human future (the caller's index; samples
//!   without a recorded future are left out of the mean).
//! - `il-argmax`: cross-entropy to argmax_a Ψ (ties: the lowest index).
//!
//! [`Method`] itself is `ztrs_eval::run::Method`, re-exported: a run's `summary.json` names it and its
//! readers do not link candle; [`validate_method`] checks its ranges.

use crate::error::{Error, Result};
use candle_core::{D, DType, Tensor};
use ztrs_model::loss::advantage;
use ztrs_model::ops::softmax_last;
use ztrs_vocab::rng::SplitMix64;

pub use ztrs_eval::run::Method;

/// Added to a standard deviation before dividing by it.
const STD_EPS: f64 = 1e-7;

/// Checks a method's settings (the ranges the type itself does not hold).
///
/// # Errors
/// [`Error::Method`] naming the field.
pub fn validate_method(method: &Method) -> Result<()> {
    let fail = |field: &str, reason: String| {
        Err(Error::Method {
            field: field.into(),
            reason,
        })
    };
    match method {
        Method::Epo { lambda } if !(lambda.is_finite() && *lambda >= 0.0) => fail(
            "epo.lambda",
            format!("{lambda}; expected a finite value >= 0"),
        ),
        Method::Grpo { samples, .. } if !(1..=32).contains(samples) => {
            fail("grpo.samples", format!("{samples}; expected 1 to 32"))
        }
        Method::Grpo { clip, .. } if !(clip.is_finite() && *clip > 0.0 && *clip < 1.0) => {
            fail("grpo.clip", format!("{clip}; expected a value in (0, 1)"))
        }
        Method::Grpo { kl, .. } if !(kl.is_finite() && *kl >= 0.0) => {
            fail("grpo.kl", format!("{kl}; expected a finite value >= 0"))
        }
        _ => Ok(()),
    }
}

/// What a batch's policy loss is computed against.
#[derive(Clone, Copy, Debug)]
pub struct PolicyTargets<'a> {
    /// (B, N): Ψ of every entry ([`crate::psi`]); no gradient flows through it.
    pub psi: &'a Tensor,
    /// For `il`: each sample's vocabulary entry nearest the recorded human future (`None` for a sample
    /// without one: it takes no part in the cross-entropy).
    pub human: Option<&'a [Option<usize>]>,
    /// For `grpo` with `kl` > 0: (B, N) logits of the reference policy (no gradient).
    pub reference: Option<&'a Tensor>,
}

/// A method's loss on one batch.
#[derive(Clone, Debug)]
pub struct PolicyLoss {
    /// The scalar loss.
    pub loss: Tensor,
    /// The actions the loss was taken on, per sample: the sampled ones (`reinforce`, `grpo`), the
    /// target (`il`, `il-argmax`; none for a sample without a human future), none for `epo` (every entry).
    pub actions: Vec<Vec<usize>>,
}

/// The loss of `method` on policy logits (B, N) (module doc), sampling from `rng`.
///
/// # Errors
/// [`Error::Input`] for targets that do not fit the logits, a missing or out-of-range human index, or
/// non-finite Ψ; [`Error::Method`] for invalid settings; candle errors.
pub fn policy_loss(
    method: &Method,
    logits: &Tensor,
    targets: &PolicyTargets<'_>,
    rng: &mut SplitMix64,
) -> Result<PolicyLoss> {
    validate_method(method)?;
    let (b, n) = logits.dims2()?;
    if targets.psi.dims() != [b, n] {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!("{:?} for logits of ({b}, {n})", targets.psi.dims()),
        });
    }
    let psi: Vec<Vec<f32>> = targets.psi.to_dtype(DType::F32)?.to_vec2()?;
    if let Some((i, _)) = psi
        .iter()
        .enumerate()
        .find(|(_, row)| row.iter().any(|v| !v.is_finite()))
    {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!("sample {i} has a non-finite value"),
        });
    }
    match method {
        Method::Epo { .. } => {
            let a = advantage(targets.psi)?;
            let pi = softmax_last(logits)?;
            let loss = ((a * pi)?.sum_all()? * (-1.0 / b as f64))?;
            Ok(PolicyLoss {
                loss,
                actions: vec![Vec::new(); b],
            })
        }
        Method::Il | Method::IlArgmax => {
            let target: Vec<Option<usize>> = match (method, targets.human) {
                (Method::Il, Some(human)) => {
                    if human.len() != b {
                        return Err(Error::Input {
                            what: "human".into(),
                            reason: format!("{} indices for a batch of {b}", human.len()),
                        });
                    }
                    if let Some(i) = human.iter().flatten().find(|&&i| i >= n) {
                        return Err(Error::Input {
                            what: "human".into(),
                            reason: format!("index {i} outside the vocabulary of {n}"),
                        });
                    }
                    human.to_vec()
                }
                (Method::Il, None) => {
                    return Err(Error::Input {
                        what: "human".into(),
                        reason: "the il method needs each sample's nearest-to-human entry".into(),
                    });
                }
                _ => psi.iter().map(|row| Some(argmax(row))).collect(),
            };
            let actions: Vec<Vec<usize>> =
                target.iter().map(|t| t.iter().copied().collect()).collect();
            // Samples without a recorded human future take no part (their rows are left out).
            let rows: Vec<u32> = (0..b as u32)
                .filter(|&i| target[i as usize].is_some())
                .collect();
            let loss = if rows.is_empty() {
                (logits.sum_all()? * 0.0)?
            } else {
                let kept: Vec<Vec<usize>> =
                    rows.iter().map(|&i| actions[i as usize].clone()).collect();
                let index = Tensor::from_vec(rows.clone(), rows.len(), logits.device())?;
                let logp = log_probabilities(&logits.index_select(&index, 0)?, &kept)?;
                (logp.mean_all()? * -1.0)?
            };
            Ok(PolicyLoss { loss, actions })
        }
        Method::Reinforce | Method::Grpo { .. } => {
            let k = match method {
                Method::Grpo { samples, .. } => *samples,
                _ => 1,
            };
            let pi: Vec<Vec<f32>> = softmax_last(&logits.detach())?.to_vec2()?;
            let actions: Vec<Vec<usize>> = pi
                .iter()
                .map(|p| (0..k).map(|_| categorical(rng, p)).collect())
                .collect();
            let rewards: Vec<Vec<f64>> = actions
                .iter()
                .zip(&psi)
                .map(|(acts, row)| acts.iter().map(|&a| f64::from(row[a])).collect())
                .collect();
            let adv: Vec<f32> = match method {
                Method::Grpo { .. } => rewards.iter().flat_map(|g| normalised(g)).collect(),
                _ => normalised(&rewards.iter().map(|g| g[0]).collect::<Vec<_>>()),
            };
            let adv = Tensor::from_vec(adv, (b, k), logits.device())?;
            let logp = log_probabilities(logits, &actions)?;
            let loss = match method {
                Method::Grpo { clip, kl, .. } => {
                    let ratio = (&logp - logp.detach())?.exp()?;
                    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip)?;
                    let surrogate = (ratio * &adv)?.minimum(&(clipped * &adv)?)?.mean_all()?;
                    let mut loss = (surrogate * -1.0)?;
                    if *kl > 0.0 {
                        let reference = targets.reference.ok_or_else(|| Error::Input {
                            what: "reference".into(),
                            reason: "grpo with kl > 0 needs the reference policy's logits".into(),
                        })?;
                        if reference.dims() != [b, n] {
                            return Err(Error::Input {
                                what: "reference".into(),
                                reason: format!("{:?} for logits of ({b}, {n})", reference.dims()),
                            });
                        }
                        // The k3 estimator of KL(π ‖ π_ref) at the sampled actions:
                        // e^(log π_ref − log π) − (log π_ref − log π) − 1 ≥ 0.
                        let delta = (log_probabilities(&reference.detach(), &actions)? - &logp)?;
                        let k3 = ((delta.exp()? - &delta)? - 1.0)?.mean_all()?;
                        loss = (loss + (k3 * *kl)?)?;
                    }
                    loss
                }
                _ => ((logp * adv)?.mean_all()? * -1.0)?,
            };
            Ok(PolicyLoss { loss, actions })
        }
    }
}

/// log π(a | s) of each sample's `actions` (B, k), with gradient.
fn log_probabilities(logits: &Tensor, actions: &[Vec<usize>]) -> Result<Tensor> {
    let k = actions.first().map_or(0, Vec::len);
    let index: Vec<u32> = actions
        .iter()
        .flat_map(|a| a.iter().map(|&i| i as u32))
        .collect();
    let index = Tensor::from_vec(index, (actions.len(), k), logits.device())?;
    let logp = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    Ok(logp.gather(&index, 1)?)
}

/// (x − mean) / (population std + 1e−7); all zeros for fewer than 2 values.
fn normalised(x: &[f64]) -> Vec<f32> {
    if x.len() < 2 {
        return vec![0.0; x.len()];
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
    x.iter()
        .map(|v| ((v - mean) / (std + STD_EPS)) as f32)
        .collect()
}

/// An index drawn with probability proportional to `weights` (non-negative, not all zero); the last
/// positive index when rounding leaves the draw past the total.
fn categorical(rng: &mut SplitMix64, weights: &[f32]) -> usize {
    let total: f64 = weights.iter().map(|&w| f64::from(w.max(0.0))).sum();
    let mut u = rng.next_f64() * total;
    let mut last = 0;
    for (i, &w) in weights.iter().enumerate() {
        let w = f64::from(w.max(0.0));
        if w > 0.0 {
            last = i;
            if u < w {
                return i;
            }
            u -= w;
        }
    }
    last
}

/// The first index of the largest value.
fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = i;
        }
    }
    best
}
