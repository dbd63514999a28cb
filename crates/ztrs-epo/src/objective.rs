//! A method's whole training objective (spec 2.5): its policy loss plus the weighted BCE of the 8
//! scoring heads, which every method trains the same way.

use crate::error::Result;
use crate::method::{Method, PolicyTargets, policy_loss};
use candle_core::Tensor;
use ztrs_model::Outputs;
use ztrs_model::loss::{HEAD_WEIGHTS, Targets, head_losses};
use ztrs_vocab::rng::SplitMix64;

/// The objective of one batch and its parts (scalar tensors).
#[derive(Clone, Debug)]
pub struct Objective {
    /// policy + Σ_h w_h · BCE_h.
    pub total: Tensor,
    /// The method's policy loss.
    pub policy: Tensor,
    /// BCE_h per head (unweighted), in `ztrs_model::SCORE_HEADS` order.
    pub heads: Vec<Tensor>,
    /// The actions the policy loss was taken on ([`crate::PolicyLoss::actions`]).
    pub actions: Vec<Vec<usize>>,
}

/// The objective of `method` on a batch's `outputs` against `targets` (Ψ in `targets.psi`); `human` is
/// each sample's entry nearest the recorded human future (if it has one), needed by `il` only;
/// `reference` the reference policy's logits, needed by `grpo` with a KL penalty only. For `epo` it is
/// `ztrs_model::loss::ztrs_loss`, term for term.
///
/// # Errors
/// As [`policy_loss`] and `head_losses`.
pub fn objective(
    method: &Method,
    outputs: &Outputs,
    targets: &Targets,
    human: Option<&[Option<usize>]>,
    reference: Option<&Tensor>,
    rng: &mut SplitMix64,
) -> Result<Objective> {
    let policy = policy_loss(
        method,
        &outputs.policy,
        &PolicyTargets {
            psi: &targets.psi,
            human,
            reference,
        },
        rng,
    )?;
    let heads = head_losses(outputs, targets)?;
    let mut total = policy.loss.clone();
    for (bce, &w) in heads.iter().zip(&HEAD_WEIGHTS) {
        total = (total + (bce * w)?)?;
    }
    Ok(Objective {
        total,
        policy: policy.loss,
        heads,
        actions: policy.actions,
    })
}
