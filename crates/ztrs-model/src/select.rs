//! Trajectory selection (../shared/specs/ztrs-model.md 3): the reference's fixed log-linear fusion of the
//! policy and the scoring heads.
//!
//! score(a) = 0.05·log softmax(policy)_a + 0.5·(log σ(TLC_a) + log σ(NC_a) + log σ(DAC_a) +
//! log σ(DDC_a)) plus 8·log(5·σ(TTC_a) + 5·σ(EP_a) + 5·σ(LK_a)); the plan is the vocabulary row of the
//! largest score (the first on a tie). The HC head is not used (nor is EC), as in the reference.
//!
//! Arithmetic in f64 with stable forms (log σ(x) = −softplus(−x), log-sum-exp with the maximum taken
//! out), so no logit overflows.

use crate::error::{Error, Result};

/// Weight of the policy's log-probability.
pub const POLICY_WEIGHT: f64 = 0.05;
/// Weight of each of log σ(TLC), log σ(NC), log σ(DAC), log σ(DDC).
pub const MULTIPLIER_WEIGHT: f64 = 0.5;
/// Weight of the log of the weighted sum.
pub const SUM_WEIGHT: f64 = 8.0;
/// The coefficient of σ(TTC), σ(EP) and σ(LK) in the weighted sum.
pub const SUM_COEFFICIENT: f64 = 5.0;

/// The logits a selection reads, one value per vocabulary entry each.
#[derive(Clone, Copy, Debug)]
pub struct HeadLogits<'a> {
    /// Policy logits.
    pub policy: &'a [f32],
    /// No at-fault collision.
    pub nc: &'a [f32],
    /// Drivable-area compliance.
    pub dac: &'a [f32],
    /// Driving-direction compliance.
    pub ddc: &'a [f32],
    /// Traffic-light compliance.
    pub tlc: &'a [f32],
    /// Time to collision within bound.
    pub ttc: &'a [f32],
    /// Ego progress.
    pub ep: &'a [f32],
    /// Lane keeping.
    pub lk: &'a [f32],
}

/// One candidate of a selection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The vocabulary row.
    pub index: usize,
    /// Its fused score.
    pub score: f64,
}

/// log σ(x), stable for any finite x.
pub fn log_sigmoid(x: f64) -> f64 {
    // log σ(x) = −log(1 + e^(−x)) = min(x, 0) − log(1 + e^(−|x|)).
    x.min(0.0) - (-x.abs()).exp().ln_1p()
}

/// The fused score of every candidate.
///
/// # Errors
/// [`Error::Input`] when the slices differ in length, are empty, or hold a non-finite value.
pub fn fused_scores(logits: &HeadLogits<'_>) -> Result<Vec<f64>> {
    let n = logits.policy.len();
    let heads = [
        ("policy", logits.policy),
        ("nc", logits.nc),
        ("dac", logits.dac),
        ("ddc", logits.ddc),
        ("tlc", logits.tlc),
        ("ttc", logits.ttc),
        ("ep", logits.ep),
        ("lk", logits.lk),
    ];
    if n == 0 {
        return Err(Error::Input {
            what: "policy logits".into(),
            reason: "no candidate".into(),
        });
    }
    for (name, values) in heads {
        if values.len() != n {
            return Err(Error::Input {
                what: format!("{name} logits"),
                reason: format!("{} values for {n} candidates", values.len()),
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::Input {
                what: format!("{name} logits"),
                reason: format!("value {i} is not finite"),
            });
        }
    }
    let max = logits
        .policy
        .iter()
        .map(|&v| f64::from(v))
        .fold(f64::NEG_INFINITY, f64::max);
    let log_z = max
        + logits
            .policy
            .iter()
            .map(|&v| (f64::from(v) - max).exp())
            .sum::<f64>()
            .ln();
    Ok((0..n)
        .map(|a| {
            let l = |s: &[f32]| f64::from(s[a]);
            let log_pi = l(logits.policy) - log_z;
            let multipliers = log_sigmoid(l(logits.tlc))
                + log_sigmoid(l(logits.nc))
                + log_sigmoid(l(logits.dac))
                + log_sigmoid(l(logits.ddc));
            // log(5σ(TTC) + 5σ(EP) + 5σ(LK)) as log 5 + log-sum-exp of the three log σ.
            let terms = [l(logits.ttc), l(logits.ep), l(logits.lk)].map(log_sigmoid);
            let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let log_sum = SUM_COEFFICIENT.ln()
                + top
                + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln();
            POLICY_WEIGHT * log_pi + MULTIPLIER_WEIGHT * multipliers + SUM_WEIGHT * log_sum
        })
        .collect())
}

/// The `k` best candidates by fused score, best first (ties: the lower index first); the first is the
/// plan.
///
/// # Errors
/// As [`fused_scores`].
pub fn select(logits: &HeadLogits<'_>, k: usize) -> Result<Vec<Candidate>> {
    let scores = fused_scores(logits)?;
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    Ok(order
        .into_iter()
        .take(k.max(1))
        .map(|index| Candidate {
            index,
            score: scores[index],
        })
        .collect())
}
