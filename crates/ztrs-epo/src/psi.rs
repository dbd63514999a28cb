//! Ψ, the reward the policy maximises (spec 2.3): the table's EPDMS of each vocabulary entry, less λ
//! where the entry would break extended comfort against a_{t−1}, the trajectory the current network
//! chose on the frame 0.5 s earlier.

use crate::error::{Error, Result};
use ztrs_epdms::comfort::{ComfortSeries, extended_comfort_from_series};

/// For each candidate, whether it breaks extended comfort against `previous` (the ZTRS variant of EC:
/// the four comfort series of `previous` from its 0.5 s step on against the candidate's first steps,
/// RMS of each difference within its bound).
pub fn ec_violations(previous: &ComfortSeries, candidates: &[ComfortSeries]) -> Vec<bool> {
    candidates
        .iter()
        .map(|c| !extended_comfort_from_series(previous, c).comfortable)
        .collect()
}

/// Ψ = reward − λ · 1{violation}, entry by entry.
///
/// # Errors
/// [`Error::Input`] when the lengths differ, λ is negative or not finite, or a reward is not finite.
pub fn psi(reward: &[f32], violations: &[bool], lambda: f32) -> Result<Vec<f32>> {
    if reward.len() != violations.len() {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!(
                "{} rewards but {} EC verdicts",
                reward.len(),
                violations.len()
            ),
        });
    }
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!("lambda {lambda}; expected a finite value >= 0"),
        });
    }
    if let Some(i) = reward.iter().position(|r| !r.is_finite()) {
        return Err(Error::Input {
            what: "psi".into(),
            reason: format!("reward of entry {i} is {}", reward[i]),
        });
    }
    Ok(reward
        .iter()
        .zip(violations)
        .map(|(&r, &v)| if v { r - lambda } else { r })
        .collect())
}
