//! Exhaustive Policy Optimization (../shared/specs/ztrs-model.md section 2) and the baselines the paper
//! compares it with, as losses over the scorer's outputs.
//!
//! In this crate now:
//! - [`Method`]: `epo` (the whole vocabulary at once, the clamped per-sample advantage of Ψ),
//!   `reinforce` (one sampled action per scene, the reward normalised over the batch), `grpo` (k sampled
//!   actions per scene, group-normalised advantage, clipped ratio), `il` (cross-entropy to the entry
//!   nearest the recorded human future) and `il-argmax` (cross-entropy to argmax Ψ);
//! - [`policy_loss`]: a method's loss on a batch of policy logits, sampling with an explicit seeded
//!   [`SplitMix64`] (the workspace's one generator, from `ztrs-vocab`);
//! - [`objective`]: a method's whole objective, its policy loss plus the scoring heads' weighted BCE
//!   (`ztrs_model::loss`, the same for every method; for `epo` it equals `ztrs_loss`);
//! - [`psi`]: Ψ = reward − λ·1[EC violated against a_{t−1}] ([`ec_violations`], the ZTRS variant of EC
//!   in `ztrs-epdms`);
//! - [`chosen_series`]: a_{t−1}'s comfort series, the chosen entry tracked in the previous frame as the
//!   reward table tracks every entry;
//! - [`table_targets`]: a batch's targets read from an open reward table (the 8 sub-scores in the
//!   model's head order and Ψ), as the model's `loss::Targets`.
//!
//! What it does not do: open reward tables or read datasets, render sensors, or run the training loop
//! (`cargo xtask train`).

mod batch;
mod error;
mod method;
mod objective;
mod previous;
mod psi;

pub use batch::table_targets;
pub use error::{Error, Result};
pub use method::{Method, PolicyLoss, PolicyTargets, policy_loss};
pub use objective::{Objective, objective};
pub use previous::chosen_series;
pub use psi::{ec_violations, psi};
pub use ztrs_vocab::rng::SplitMix64;

#[cfg(test)]
mod tests;
