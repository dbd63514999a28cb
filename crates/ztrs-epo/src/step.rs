//! One optimiser step on one batch (spec section 2): the vocabulary tokens, computed once for both passes;
//! for `epo` with λ > 0, the no-gradient pass of the current weights on the previous frames (tokens
//! detached, its outputs only read; a_{t−1} = their fused-score choice, `Model::choose`),
//! tracked in the previous frame ([`crate::chosen_series`]); the targets from the reward table
//! ([`crate::table_targets`], Ψ with the EC penalty); the method's objective on the current frames; a
//! refusal of a non-finite loss or gradient before anything changes; backward and an Adam update.

use crate::adam::{Adam, grad_norm};
use crate::batch::table_targets_exact;
use crate::error::{Error, Result};
use crate::method::Method;
use crate::objective::objective;
use crate::previous::chosen_series;
use candle_core::Tensor;
use ztrs_epdms::comfort::ComfortSeries;
use ztrs_model::loss::HEAD_WEIGHTS;
use ztrs_model::{Model, Outputs};
use ztrs_rewards::{Metric, RewardTable};
use ztrs_scene::Scene;
use ztrs_vocab::rng::SplitMix64;

/// One batch, ready for the network.
#[derive(Debug)]
pub struct StepBatch<'a> {
    /// The table blocks of the samples.
    pub blocks: Vec<usize>,
    /// The samples' scenes (a compact table's undecided EC verdicts are simulated again in them).
    pub scenes: Vec<&'a Scene>,
    /// (B, C, H, W) current frames.
    pub image: Tensor,
    /// (B, 8) current ego statuses.
    pub status: Tensor,
    /// Per sample, its previous frame's scene and its row in `previous_image`, if it has one.
    pub previous: Vec<Option<(&'a Scene, usize)>>,
    /// (P, C, H, W) previous frames of the samples that have one (`None` when none has, or when the
    /// method does not look at them).
    pub previous_image: Option<Tensor>,
    /// (P, 8) their ego statuses.
    pub previous_status: Option<Tensor>,
    /// Per sample, the entry nearest its recorded human future (for `il`).
    pub human: Vec<Option<usize>>,
}

/// What one step did (scalars as f64).
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// The whole objective.
    pub loss: f64,
    /// The method's policy loss.
    pub policy_loss: f64,
    /// Σ_h w_h · BCE_h.
    pub head_loss: f64,
    /// Mean table reward of the entry the network chose on the current frames (before the update).
    pub reward_chosen: f64,
    /// √(Σ g²) before the update.
    pub grad_norm: f64,
    /// The chosen entries.
    pub chosen: Vec<usize>,
    /// How many samples had an a_{t−1}.
    pub with_previous: usize,
    /// Entries whose EC verdict the compact table left undecided and that were simulated again
    /// (always 0 for the other comfort encodings).
    pub comfort_recomputed: usize,
}

/// The a_{t−1} comfort series of each sample (module doc); all `None` when the method has λ = 0.
///
/// # Errors
/// The model's errors; [`Error::Input`] for an inconsistent batch.
fn previous_series(
    model: &Model,
    tokens: &Tensor,
    method: &Method,
    batch: &StepBatch<'_>,
) -> Result<Vec<Option<ComfortSeries>>> {
    let none = vec![None; batch.blocks.len()];
    if method.lambda() == 0.0 {
        return Ok(none);
    }
    let (Some(image), Some(status)) = (&batch.previous_image, &batch.previous_status) else {
        return Ok(none);
    };
    // The current weights' vocabulary tokens, detached: no gradient flows through this pass.
    let outputs = model.forward_with_tokens(&tokens.detach(), image, status)?;
    check_finite(&outputs, "previous-frame logits")?;
    let chosen = Model::choose(&outputs)?;
    let vocabulary = model.vocabulary();
    batch
        .previous
        .iter()
        .map(|p| {
            let Some((scene, row)) = p else {
                return Ok(None);
            };
            let k = *chosen.get(*row).ok_or_else(|| Error::Input {
                what: "previous".into(),
                reason: format!("row {row} of {} previous frames", chosen.len()),
            })?;
            let local = vocabulary.poses(k).ok_or_else(|| Error::Input {
                what: "previous".into(),
                reason: format!("entry {k} of {}", vocabulary.len()),
            })?;
            chosen_series(scene, &local).map(Some)
        })
        .collect()
}

/// [`Error::NonFinite`] when a logit is NaN or infinite (or so large that their sum is).
fn check_finite(outputs: &Outputs, what: &str) -> Result<()> {
    for t in [&outputs.policy, &outputs.scores] {
        let sum = scalar(&t.detach().sum_all()?)?;
        if !sum.is_finite() {
            return Err(Error::NonFinite {
                what: what.into(),
                value: sum,
            });
        }
    }
    Ok(())
}

fn scalar(t: &Tensor) -> Result<f64> {
    Ok(f64::from(
        t.to_dtype(candle_core::DType::F32)?.to_scalar::<f32>()?,
    ))
}

/// One step of `method` on `batch` (module doc), sampling from `rng`; `reference` is the reference
/// policy of `grpo` with a KL penalty (constant weights).
///
/// # Errors
/// [`Error::NonFinite`] (nothing changed: the weights and the optimiser are as before); the table's,
/// the model's and the method's errors.
pub fn train_step(
    model: &Model,
    reference: Option<&Model>,
    adam: &mut Adam,
    method: &Method,
    table: &RewardTable,
    batch: &StepBatch<'_>,
    rng: &mut SplitMix64,
) -> Result<StepReport> {
    // The vocabulary tokens depend on the weights only: computed once for both passes of the step.
    let tokens = model.vocabulary_tokens()?;
    let previous = previous_series(model, &tokens, method, batch)?;
    let with_previous = previous.iter().filter(|p| p.is_some()).count();
    let vocabulary = model.vocabulary();
    let exact = |s: usize, k: usize| -> Result<ComfortSeries> {
        let (Some(scene), Some(entry)) = (batch.scenes.get(s), vocabulary.poses(k)) else {
            return Err(Error::Input {
                what: "exact comfort series".into(),
                reason: format!(
                    "sample {s} entry {k}: {} scenes, {} entries",
                    batch.scenes.len(),
                    vocabulary.len()
                ),
            });
        };
        Ok(ztrs_rewards::compute::entry_comfort(scene, &entry)?)
    };
    let (targets, comfort_recomputed) = table_targets_exact(
        table,
        &batch.blocks,
        &previous,
        method.lambda() as f32,
        model.device(),
        &exact,
    )?;
    let outputs = model.forward_with_tokens(&tokens, &batch.image, &batch.status)?;
    check_finite(&outputs, "logits")?;
    let chosen = Model::choose(&outputs)?;
    let mut reward_chosen = 0.0;
    for (&block, &k) in batch.blocks.iter().zip(&chosen) {
        reward_chosen += table
            .scene(block)?
            .value(Metric::Reward, k)
            .unwrap_or(f64::NAN);
    }
    reward_chosen /= batch.blocks.len().max(1) as f64;
    let reference_logits = match (method.needs_reference(), reference) {
        (true, Some(r)) => Some(r.forward(&batch.image, &batch.status)?.policy),
        (true, None) => {
            return Err(Error::Input {
                what: "reference".into(),
                reason: format!("{} needs a reference model", method.name()),
            });
        }
        (false, _) => None,
    };
    let objective = objective(
        method,
        &outputs,
        &targets,
        Some(&batch.human),
        reference_logits.as_ref(),
        rng,
    )?;
    let loss = scalar(&objective.total)?;
    let policy_loss = scalar(&objective.policy)?;
    let mut head_loss = 0.0;
    for (bce, w) in objective.heads.iter().zip(HEAD_WEIGHTS) {
        head_loss += w * scalar(bce)?;
    }
    if !loss.is_finite() {
        return Err(Error::NonFinite {
            what: "loss".into(),
            value: loss,
        });
    }
    let grads = objective.total.backward()?;
    let norm = grad_norm(model.vars(), &grads)?;
    if !norm.is_finite() {
        return Err(Error::NonFinite {
            what: "gradient norm".into(),
            value: norm,
        });
    }
    adam.step(model.vars(), &grads)?;
    Ok(StepReport {
        loss,
        policy_loss,
        head_loss,
        reward_chosen,
        grad_norm: norm,
        chosen,
        with_previous,
        comfort_recomputed,
    })
}
