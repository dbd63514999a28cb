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
//!   model's head order and Ψ), as the model's `loss::Targets`; [`table_targets_exact`] also takes the
//!   samples' scenes, where a compact table's EC verdict is undecided and the entry is simulated again;
//! - the trainer: [`Adam`] (its state saved and restored), [`config`] (the training TOML,
//!   [`TrainConfig`]), [`data`] (the validation split, each step's batch from the seed and the step
//!   alone, the `il` target), [`frames`] (the [`Frames`] trait a renderer implements; [`LearnedPlanner`],
//!   a model as a `ztrs_eval::Planner`), [`step`] (one update) and [`mod@train`] (the run: inputs checked
//!   against the table's hashes, a loader thread, `log.jsonl`, validations through the evaluation
//!   protocol, checkpoints with the optimiser state, `--resume` bit for bit, the stop on a non-finite
//!   loss). docs/training.md has the design and the measurements; [`summary`] (a run folder's
//!   `summary.json`, [`RunSummary`], with the rule-based [`baselines`] on the same validation scenes).
//!
//! A run's records ([`Method`], [`LogRow`] and its rows, [`Outcome`], [`RunSummary`], [`Baseline`],
//! `data::SignalCensus`) are `ztrs_eval::run`'s types, re-exported here at their old paths, so that
//! the documents that read them do not link candle; the trainer writes them, one type both ways.
//!
//! What it does not do: render sensors (the caller's [`Frames`]), draw curves or write the run's
//! summaries (`ztrs-agent`'s `train` does), or build datasets, vocabularies and reward tables.

mod adam;
mod batch;
pub mod config;
pub mod data;
mod error;
pub mod frames;
mod method;
mod objective;
mod previous;
mod psi;
pub mod step;
pub mod summary;
pub mod train;

pub use adam::{Adam, AdamConfig, grad_norm};
pub use batch::{head_metric, table_targets, table_targets_exact};
pub use config::TrainConfig;
pub use error::{Error, Mismatch, Result};
pub use frames::{Frames, LearnedPlanner};
pub use method::{Method, PolicyLoss, PolicyTargets, policy_loss, validate_method};
pub use objective::{Objective, objective};
pub use previous::chosen_series;
pub use psi::{ec_violations, psi};
pub use summary::{Baseline, RunSummary, baselines};
pub use train::{Inputs, LogRow, Observer, Outcome, train};
pub use ztrs_vocab::rng::SplitMix64;

#[cfg(test)]
mod tests;
