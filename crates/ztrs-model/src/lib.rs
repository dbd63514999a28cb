//! The ZTRS trajectory scorer (../shared/specs/ztrs-model.md sections 1, 3 and 7 are the contract).
//!
//! In this crate now:
//! - [`ModelConfig`]: the network's sizes (TOML, `xtask/configs/model/{paper,cpu,tiny}.toml`), validated;
//! - [`tokenizer`]: the 280-D per-trajectory features the trajectory tokenizer embeds (spec 1.3,
//!   the reference's constants);
//! - [`select`]: the reference's selection of one vocabulary row from the policy and scoring-head logits
//!   (spec 3), with the top-k candidates and their fused scores;
//! - [`net`]: the network in candle ([`Model`]: backbone, trajectory tokens, decoder, policy and the 8
//!   scoring heads), weights drawn from a seed.
//!
//! - checkpoints ([`Model::save`], [`Model::load`]): safetensors files that carry the config (TOML), the
//!   vocabulary and its content hash, so that a checkpoint is self-contained; loaded with
//!   [`Weights::Constant`] a model builds no autograd graph and computes the vocabulary tokens once.
//!
//! - [`ego_status`]: a scene's ego-status input vector (command one-hot, vx, vy, ax, ay), raw or scaled
//!   ([`ego_status_with`]);
//! - [`scene_tokens`]: the `scene` input, a scene at t0 as agent and map tokens in the ego frame.
//!
//! - [`loss`]: the ZTRS objective (EPO over the whole vocabulary with the clamped per-sample advantage,
//!   plus the weighted stable BCE of the 8 scoring heads).
//!
//! - [`ops`]: the fused CPU kernels the network runs on (LayerNorm, softmax, bias + ReLU, multi-head
//!   attention, channels-last convolution as patches × gemm), each with a hand-written backward, AVX2
//!   chosen at run time, and the candle-primitive composition as the non-CPU path and the tests'
//!   reference.
//!
//! Measured by `cargo xtask bench model` (with `--torch`, against the same network in PyTorch);
//! docs/model.md has the figures, how the `cpu` config was sized, and the profile.
//!
//! What this crate does not do: render sensors (its image input is a plain `channels × height × width`
//! tensor, `ztrs-render` makes it; the scene tokens are numbers read off the scene, no picture), score
//! trajectories with the metric, or read reward tables.

mod checkpoint;
pub mod config;
mod error;
pub mod loss;
pub mod net;
pub mod ops;
mod params;
pub mod scene_tokens;
pub mod select;
mod status;
pub mod tokenizer;

pub use checkpoint::{
    FORMAT as CHECKPOINT_FORMAT, checkpoint_metadata, read_safetensors, write_safetensors,
};
pub use config::{
    BackboneConfig, InputConfig, InputKind, ModelConfig, SceneInputConfig, StatusConfig,
    StatusEntry,
};
pub use error::{Error, Result};
pub use net::{Model, Outputs, Plan, PlanCandidate, SCORE_HEADS, STATUS_DIM, Selection, Weights};
pub use status::{ego_status, ego_status_with};

#[cfg(test)]
mod tests;
