//! The ZTRS training objective (../shared/specs/ztrs-model.md 2.2, 2.4, 2.5): Exhaustive Policy
//! Optimization over the whole vocabulary plus weighted BCE for the 8 scoring heads.
//!
//! - Advantage, per sample over the N candidates: A = (Ψ − mean Ψ) / (std Ψ + 1e−7) with the unbiased
//!   (N − 1) std, clamped to [−3, 3]. Ψ is given by the caller (the reward table's `pdm_score` minus
//!   λ · 1[EC violation]); it carries no gradient.
//! - Policy loss: L_rl = −(1/B) Σ_b Σ_a A_{b,a} · π_{b,a} with π = softmax over N of the policy logits —
//!   probabilities, not log-probabilities (the exhaustive expectation of the advantage).
//! - Head losses: binary cross-entropy with logits in the stable form relu(x) − x·t + log(1 + e^−|x|),
//!   mean over B × N, against the table's sub-scores (NC and DDC with 0.5 → 0, EP as a soft target), with
//!   the weights of [`HEAD_WEIGHTS`].
//! - Total: L = L_rl + Σ_h w_h · BCE_h.

use crate::error::{Error, Result};
use crate::net::{Outputs, SCORE_HEADS};
use candle_core::{D, Tensor};

/// Weight of each scoring head's BCE, in [`SCORE_HEADS`] order (NC, DAC, TTC, EP, DDC, LK, TLC, HC).
pub const HEAD_WEIGHTS: [f64; 8] = [3.0, 3.0, 4.0, 2.0, 1.0, 2.0, 3.0, 1.0];
/// The advantage is clamped to ±this.
pub const ADVANTAGE_CLAMP: f64 = 3.0;
/// Added to the standard deviation of Ψ.
pub const ADVANTAGE_EPS: f64 = 1e-7;

/// The targets of one batch.
#[derive(Clone, Debug)]
pub struct Targets {
    /// (B, N, 8): the reward table's sub-scores in [`SCORE_HEADS`] order, as stored (NC and DDC in
    /// {0, 0.5, 1}).
    pub sub_scores: Tensor,
    /// (B, N): Ψ, the reward the policy maximises.
    pub psi: Tensor,
}

/// The loss and its parts (each a scalar tensor).
#[derive(Clone, Debug)]
pub struct Loss {
    /// L_rl + Σ w_h BCE_h.
    pub total: Tensor,
    /// L_rl.
    pub policy: Tensor,
    /// BCE_h per head (unweighted), in [`SCORE_HEADS`] order.
    pub heads: Vec<Tensor>,
}

/// The per-sample advantage of Ψ (B, N) (module doc); no gradient flows through it.
///
/// # Errors
/// [`Error::Input`] when N < 2; candle errors.
pub fn advantage(psi: &Tensor) -> Result<Tensor> {
    let psi = psi.detach();
    let n = psi.dim(D::Minus1)?;
    if n < 2 {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!("{n} candidates; the advantage needs at least 2"),
        });
    }
    let mean = psi.mean_keepdim(D::Minus1)?;
    let centred = psi.broadcast_sub(&mean)?;
    let std = (centred.sqr()?.sum_keepdim(D::Minus1)? / (n - 1) as f64)?.sqrt()?;
    let a = centred.broadcast_div(&(std + ADVANTAGE_EPS)?)?;
    Ok(a.clamp(-ADVANTAGE_CLAMP, ADVANTAGE_CLAMP)?)
}

/// Stable binary cross-entropy with logits, mean over every element.
///
/// # Errors
/// candle errors (shapes).
pub fn bce_with_logits(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    // e^−|x| is in (0, 1], so log(1 + e^−|x|) is well conditioned in f32.
    let softplus = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    let loss = ((logits.relu()? - (logits * targets)?)? + softplus)?;
    Ok(loss.mean_all()?)
}

/// The ZTRS loss of `outputs` against `targets` (module doc).
///
/// # Errors
/// [`Error::Input`] for shapes that do not fit the outputs; candle errors.
pub fn ztrs_loss(outputs: &Outputs, targets: &Targets) -> Result<Loss> {
    let b = check_targets(outputs, targets)?;
    let a = advantage(&targets.psi)?;
    let pi = crate::ops::softmax_last(&outputs.policy)?;
    let policy = ((a * pi)?.sum_all()? * (-1.0 / b as f64))?;
    let mut total = policy.clone();
    let heads = head_losses(outputs, targets)?;
    for (bce, &w) in heads.iter().zip(&HEAD_WEIGHTS) {
        total = (total + (bce * w)?)?;
    }
    Ok(Loss {
        total,
        policy,
        heads,
    })
}

/// The unweighted BCE of each scoring head, in [`SCORE_HEADS`] order (weights: [`HEAD_WEIGHTS`]);
/// the part of the objective every policy-learning method shares.
///
/// # Errors
/// As [`ztrs_loss`].
pub fn head_losses(outputs: &Outputs, targets: &Targets) -> Result<Vec<Tensor>> {
    check_targets(outputs, targets)?;
    let mut heads = Vec::with_capacity(SCORE_HEADS.len());
    for (h, &name) in SCORE_HEADS.iter().enumerate() {
        let logits = outputs.scores.narrow(D::Minus1, h, 1)?.squeeze(D::Minus1)?;
        let t = targets
            .sub_scores
            .narrow(D::Minus1, h, 1)?
            .squeeze(D::Minus1)?
            .detach();
        // NC and DDC are three-valued in the table (0.5: a lesser violation); the heads learn 1 vs not 1.
        let t = if name == "nc" || name == "ddc" {
            t.ge(0.75)?.to_dtype(t.dtype())?
        } else {
            t
        };
        heads.push(bce_with_logits(&logits, &t)?);
    }
    Ok(heads)
}

/// The batch size, once the targets are found to fit the outputs.
fn check_targets(outputs: &Outputs, targets: &Targets) -> Result<usize> {
    let (b, n) = outputs.policy.dims2()?;
    if targets.psi.dims() != [b, n] || targets.sub_scores.dims() != [b, n, SCORE_HEADS.len()] {
        return Err(Error::Input {
            what: "targets".into(),
            reason: format!(
                "psi {:?} and sub_scores {:?} for outputs of (B, N) = ({b}, {n})",
                targets.psi.dims(),
                targets.sub_scores.dims()
            ),
        });
    }
    Ok(b)
}

#[cfg(test)]
#[path = "loss_tests.rs"]
mod tests;
