//! The EPDMS metric (NAVSIM v2's Extended PDM Score), faithful to the reference implementation.
//!
//! Pipeline for one scene and a batch of planned trajectories (shared/specs/epdms.md; the contract is
//! shared/conformance/README.md):
//! 1. [`simulation`]: a plan (40 poses at 0.1 s in the ego rear-axle frame) is composed into 41 global
//!    reference poses and tracked by the LQR controller and the kinematic bicycle model into 41
//!    simulated [`State`]s.
//! 2. [`metrics`]: the scene is prepared once ([`metrics::PreparedScene`]: map polygons by layer, agent
//!    boxes per frame after log-replay removal, red-light polygons (none when the scene's
//!    `lights_scorable` is false: synthetic cycles are not scored), the route centre line); each
//!    simulated trajectory gets NC, DAC, DDC, TLC, TTC, LK and its raw progress.
//! 3. [`comfort`]: HC (history comfort, Savitzky–Golay features over history + simulation) and EC (two
//!    frames' comfort, in the aggregator's and in ZTRS's variant).
//! 4. [`score`]: EP in evaluation and reward-generation mode, the aggregates, and the batch API.
//!
//! [`conformance`] computes, with the same scorer and formulas, every output a case of the conformance
//! suite expects (`ztrs_conformance`'s typed cases in, its typed outputs out), so that
//! `ztrs_conformance::check::run` can compare them with the reference's.
//!
//! Geometry is exact f64 with hand-written broad phases, not parry2d: the f32 build that was measured
//! (parry2d-f64 is its f64 build, not measured yet) can only propose candidates and, measured
//! as the broad phase on real scenes, 4.4× slower for map points and 0.5–1.6 % slower per batch for
//! agents; [`metrics`] gives the numbers and how to rerun them.
//!
//! What this crate does not do: read files (callers pass `ztrs_scene::Scene`s and read cases through
//! `ztrs-conformance`), compare with the reference's outputs (that is `ztrs_conformance::check`), plan (PDM-Closed is
//! `ztrs-planner`), store rewards or know anything about the learned model.

mod error;
mod state;

pub mod comfort;
pub mod conformance;
pub mod metrics;
pub mod score;
pub mod simulation;
mod subscore;

pub use error::{Error, Result};
pub use state::{DT, NUM_STATES, SimulatedStates, State};
pub use subscore::SubScore;
