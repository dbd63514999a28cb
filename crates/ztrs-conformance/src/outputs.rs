//! What a metric computes for a case, in the shape of the case's expected outputs (README section 3
//! for scene cases, section 4 for EC cases), and the [`Metric`] trait through which
//! [`check::run`](crate::check::run) asks a metric for them. This crate computes nothing: the metric of
//! this workspace is `ztrs-epdms` (`ztrs_epdms::conformance::CaseScorer`).

use crate::case::{EcCase, EcValues, HC_CHECKS, SceneCase, StateRow};
use ztrs_scene::Scene;

/// Our outputs for a scene case's reference plan, scored as proposal 0 (README 3.2).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceOutputs {
    /// The seven discrete sub-scores by key (`nc`, `dac`, `ddc`, `tlc`, `ttc`, `lk`, `hc`: the names
    /// [`ExpectedSubScores::get`](crate::ExpectedSubScores::get) knows), in the order they are
    /// compared.
    pub sub_scores: Vec<(&'static str, f64)>,
    /// Progress along the route centre line, metres.
    pub progress_raw: f64,
    /// `progress_raw × multiplier`, the EP normaliser of the proposals.
    pub masked_progress: f64,
    /// NC·DAC·DDC·TLC.
    pub multiplier: f64,
    /// EP in reward-generation mode (against itself).
    pub ep_gen_gt: f64,
    /// The aggregate with that EP.
    pub pdm_score_gen_gt: f64,
    /// HC's six checks.
    pub hc_checks: [bool; HC_CHECKS],
    /// The 41 simulated states.
    pub simulated_states: Vec<StateRow>,
}

/// Our outputs for one proposal of a scene case (README 3.1).
#[derive(Clone, Debug, PartialEq)]
pub struct ProposalOutputs {
    /// The proposal's label ([`Proposal::label`](crate::Proposal::label)), used in mismatch lines.
    pub label: String,
    /// The seven discrete sub-scores by key, as in [`ReferenceOutputs::sub_scores`].
    pub sub_scores: Vec<(&'static str, f64)>,
    /// EP in evaluation mode against the reference plan's masked progress.
    pub ep_eval: f64,
    /// EP in reward-generation mode.
    pub ep_gen_gt: f64,
    /// The aggregate with `ep_eval`.
    pub pdm_score_eval: f64,
    /// The aggregate with `ep_gen_gt`.
    pub pdm_score_gen_gt: f64,
    /// NC·DAC·DDC·TLC.
    pub multiplier: f64,
    /// Progress along the route centre line, metres.
    pub progress_raw: f64,
    /// First step of an at-fault collision.
    pub collision_time_idx: Option<usize>,
    /// First step of a TTC violation.
    pub ttc_time_idx: Option<usize>,
    /// HC's six checks.
    pub hc_checks: [bool; HC_CHECKS],
    /// HC's six margins (compared where the case lists them).
    pub hc_margins: [f64; HC_CHECKS],
    /// The 41 simulated states (compared where the case lists them).
    pub simulated_states: Vec<StateRow>,
}

/// Our outputs for a scene case.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneOutputs {
    /// The reference plan's.
    pub reference: ReferenceOutputs,
    /// The 14 HC history states made from the ego's history.
    pub hc_history_states: Vec<StateRow>,
    /// One per proposal, in the case's order.
    pub proposals: Vec<ProposalOutputs>,
}

/// Our outputs for one current-frame proposal of an EC case.
#[derive(Clone, Debug, PartialEq)]
pub struct EcProposalOutputs {
    /// The proposal's label.
    pub label: String,
    /// Its 41 simulated states from the current ego state.
    pub simulated_states: Vec<StateRow>,
    /// EC against the previous frame in the aggregator's variant (`ec` 0 or 1, the RMS values).
    pub aggregator: EcValues,
    /// EC in the ZTRS variant.
    pub ztrs: EcValues,
}

/// Our outputs for an EC case.
#[derive(Clone, Debug, PartialEq)]
pub struct EcOutputs {
    /// The previous frame's plan simulated again from the previous ego state (a check of the
    /// simulator against the case's previous states).
    pub previous_simulated_states: Vec<StateRow>,
    /// One per current proposal, in the case's order.
    pub proposals: Vec<EcProposalOutputs>,
}

/// A metric that can be checked against the suite: it computes our outputs of a case.
pub trait Metric {
    /// What the metric refuses (boxed into [`Error::Metric`](crate::Error::Metric) with the file).
    type Error: std::error::Error + Send + Sync + 'static;

    /// The outputs for a scene case; `scene` is the case's own ([`SceneCase::to_scene`]).
    ///
    /// # Errors
    /// Whatever the metric refuses (a proposal it cannot resolve, a scene it cannot score).
    fn scene_outputs(
        &self,
        case: &SceneCase,
        scene: &Scene,
    ) -> std::result::Result<SceneOutputs, Self::Error>;

    /// The outputs for an EC case.
    ///
    /// # Errors
    /// Whatever the metric refuses.
    fn ec_outputs(&self, case: &EcCase) -> std::result::Result<EcOutputs, Self::Error>;
}
