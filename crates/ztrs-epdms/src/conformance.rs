//! The metric's outputs for the cases of the conformance suite (shared/conformance/README.md): every
//! quantity a case's expected outputs hold, computed with this crate's scorer and formulas, for
//! `ztrs_conformance::check` to compare ([`CaseScorer`] is this crate's [`ztrs_conformance::Metric`]).
//!
//! - A scene case: the proposals and the case's reference plan scored in one batch in reward-generation
//!   mode without the human filter ([`Scorer::score_batch_with_scene_reference`]), states kept; EP in
//!   evaluation mode ([`ego_progress`]) against the reference's masked progress and its aggregate
//!   ([`pdm_score`]); the HC history states ([`history_states`]).
//! - An EC case: the previous plan simulated again from the previous ego state, each current proposal
//!   simulated from the current one, and EC in both variants ([`extended_comfort`],
//!   [`extended_comfort_ztrs`]) against the case's previous states.
//!
//! `vocab_index` proposals are resolved by the caller's lookup (a vocabulary's `poses`); this module
//! reads nothing.

use crate::comfort::{extended_comfort, extended_comfort_ztrs, history_states};
use crate::score::{
    HumanFilter, ProgressMode, ScoreConfig, Scorer, TrajectoryScore, ego_progress, pdm_score,
};
use crate::simulation::{compose_plan, simulate};
use crate::{DT, Error, Result, SimulatedStates, State, SubScore};
use ztrs_conformance::case::PLAN_POSES;
use ztrs_conformance::{
    EcCase, EcOutputs, EcProposalOutputs, EcValues, Proposal, ProposalOutputs, ReferenceOutputs,
    SceneCase, SceneOutputs, StateRow,
};
use ztrs_scene::{Pose, Scene};

/// A vocabulary lookup: entry `index`'s 40 local poses, `None` past its end.
pub type VocabularyLookup<'a> = &'a dyn Fn(usize) -> Option<[Pose; PLAN_POSES]>;

/// The metric as `ztrs_conformance`'s [`Metric`](ztrs_conformance::Metric): the outputs of
/// [`scene_outputs`] and [`ec_outputs`] with one vocabulary.
#[derive(Clone, Copy)]
pub struct CaseScorer<'a> {
    vocabulary: VocabularyLookup<'a>,
}

impl<'a> CaseScorer<'a> {
    /// A scorer that resolves `vocab_index` proposals through `vocabulary`.
    pub fn new(vocabulary: VocabularyLookup<'a>) -> Self {
        CaseScorer { vocabulary }
    }
}

impl ztrs_conformance::Metric for CaseScorer<'_> {
    type Error = Error;

    fn scene_outputs(&self, case: &SceneCase, scene: &Scene) -> Result<SceneOutputs> {
        scene_outputs(case, scene, self.vocabulary)
    }

    fn ec_outputs(&self, case: &EcCase) -> Result<EcOutputs> {
        ec_outputs(case, self.vocabulary)
    }
}

/// A proposal's label and its 40 local poses.
fn plan(proposal: &Proposal, vocabulary: VocabularyLookup<'_>) -> Result<(String, Vec<Pose>)> {
    let label = proposal.label();
    match proposal.poses(vocabulary) {
        Some(poses) => Ok((label, poses)),
        None => Err(Error::UnknownProposal { label }),
    }
}

/// The discrete sub-scores of a trajectory by key: every single-frame sub-metric but EP (which has two
/// modes and is compared as `ep_eval` / `ep_gen_gt`), in [`SubScore::SINGLE_FRAME`] order.
fn discrete_sub_scores(score: &TrajectoryScore) -> Vec<(&'static str, f64)> {
    SubScore::SINGLE_FRAME
        .into_iter()
        .filter(|s| *s != SubScore::Ep)
        .filter_map(|s| Some((s.key(), s.of(score)?)))
        .collect()
}

/// States as rows.
fn rows(states: &[State]) -> Vec<StateRow> {
    states.iter().map(State::to_array).collect()
}

/// 41 state rows as simulated states (missing rows stay at the default state).
fn simulated_states(rows: &[StateRow]) -> SimulatedStates {
    let mut out = [State::default(); crate::NUM_STATES];
    for (state, row) in out.iter_mut().zip(rows) {
        *state = State::from_array(*row);
    }
    out
}

/// Our outputs for a scene case: `scene` is the case's own (`SceneCase::to_scene`), whose reference
/// plan is the case's PDM-Closed plan and the EP normaliser.
///
/// # Errors
/// [`Error::UnknownProposal`] for a `vocab_index` past the vocabulary; the scorer's errors.
pub fn scene_outputs(
    case: &SceneCase,
    scene: &Scene,
    vocabulary: VocabularyLookup<'_>,
) -> Result<SceneOutputs> {
    let plans: Vec<(String, Vec<Pose>)> = case
        .proposals
        .iter()
        .map(|p| plan(p, vocabulary))
        .collect::<Result<_>>()?;
    let scorer = Scorer::new(scene)?;
    let config = ScoreConfig {
        progress_mode: ProgressMode::RewardGeneration,
        human_filter: HumanFilter::Off,
        keep_states: true,
        keep_comfort_series: false,
    };
    let refs: Vec<&[Pose]> = plans.iter().map(|(_, p)| p.as_slice()).collect();
    let batch = scorer.score_batch_with_scene_reference(&refs, &config)?;
    let (Some(reference_states), Some(proposal_states)) =
        (&batch.reference_states, &batch.proposal_states)
    else {
        return Err(Error::InvalidScene {
            scene_id: scene.id.clone(),
            field: "simulated_states".into(),
            reason: "the scorer kept no states".into(),
        });
    };
    let r = &batch.reference;
    let masked_0 = r.masked_progress();
    let reference = ReferenceOutputs {
        sub_scores: discrete_sub_scores(r),
        progress_raw: r.progress_raw,
        masked_progress: masked_0,
        multiplier: r.multiplier,
        ep_gen_gt: r.ep,
        pdm_score_gen_gt: r.pdm_score,
        hc_checks: r.history_comfort.checks,
        simulated_states: rows(reference_states),
    };
    let proposals = batch
        .proposals
        .iter()
        .zip(proposal_states)
        .zip(plans)
        .map(|((score, states), (label, _))| {
            let ep_eval = ego_progress(
                ProgressMode::Evaluation,
                score.progress_raw,
                score.multiplier,
                masked_0,
            );
            ProposalOutputs {
                label,
                sub_scores: discrete_sub_scores(score),
                ep_eval,
                ep_gen_gt: score.ep,
                pdm_score_eval: pdm_score(score.multiplier, ep_eval, score.ttc, score.lk, score.hc),
                pdm_score_gen_gt: score.pdm_score,
                multiplier: score.multiplier,
                progress_raw: score.progress_raw,
                collision_time_idx: score.collision_time_idx,
                ttc_time_idx: score.ttc_time_idx,
                hc_checks: score.history_comfort.checks,
                hc_margins: score.history_comfort.margins,
                simulated_states: rows(states),
            }
        })
        .collect();
    Ok(SceneOutputs {
        reference,
        hc_history_states: rows(&history_states(&scene.ego.history)),
        proposals,
    })
}

/// The EC verdict (0 or 1) and RMS values of one pair of frames.
fn ec_values(result: &crate::comfort::ExtendedComfort) -> EcValues {
    EcValues {
        ec: f64::from(u8::from(result.comfortable)),
        rms_acceleration: result.rms_acceleration,
        rms_jerk: result.rms_jerk,
        rms_yaw_rate: result.rms_yaw_rate,
        rms_yaw_accel: result.rms_yaw_accel,
    }
}

/// The plan simulated from an ego state.
fn simulate_from(ego: &ztrs_scene::EgoState, plan: &[Pose]) -> SimulatedStates {
    simulate(&State::from_ego(ego), &compose_plan(&ego.pose, plan, DT))
}

/// Our outputs for an EC case: EC is taken against the case's previous states (not our re-simulation
/// of them, which is compared on its own).
///
/// # Errors
/// [`Error::UnknownProposal`] for a `vocab_index` past the vocabulary.
pub fn ec_outputs(case: &EcCase, vocabulary: VocabularyLookup<'_>) -> Result<EcOutputs> {
    let previous = &case.previous;
    let previous_states = simulated_states(&previous.simulated_states);
    let (_, previous_plan) = plan(&previous.plan, vocabulary)?;
    let resimulated = simulate_from(&previous.ego.state(), &previous_plan);
    let current_ego = case.current.ego.state();
    let proposals = case
        .current
        .proposals
        .iter()
        .map(|proposal| {
            let (label, plan) = plan(proposal, vocabulary)?;
            let states = simulate_from(&current_ego, &plan);
            Ok(EcProposalOutputs {
                label,
                simulated_states: rows(&states),
                aggregator: ec_values(&extended_comfort(&previous_states, &states)),
                ztrs: ec_values(&extended_comfort_ztrs(&previous_states, &states)),
            })
        })
        .collect::<Result<_>>()?;
    Ok(EcOutputs {
        previous_simulated_states: rows(&resimulated),
        proposals,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use ztrs_conformance::check::{Options, run};
    use ztrs_scene::Silent;
    use ztrs_testkit::fixtures;
    use ztrs_vocab::Vocabulary;

    fn vocabulary() -> Vocabulary {
        Vocabulary::load_npy(&fixtures().join("vocab/navsim_8192.npy")).unwrap()
    }

    /// A scene case with vocabulary and hand-made proposals, and an EC case.
    fn cases() -> Vec<PathBuf> {
        let suite = fixtures().join("conformance");
        vec![
            suite.join("epdms/v_intersection_red_1088.json.gz"),
            suite.join("epdms/v_fullvocab_intersection_1900.json.gz"),
            suite.join("epdms-ec/v_ec_100.json.gz"),
        ]
    }

    #[test]
    fn the_outputs_match_the_reference_on_scene_and_ec_cases() {
        let vocab = vocabulary();
        let lookup = |i| vocab.poses(i);
        let options = Options {
            cases: cases(),
            max_lines: 20,
        };
        let report = run(&options, &CaseScorer::new(&lookup), &Silent).unwrap();
        assert_eq!(report.mismatches(), 0, "{report}");
        assert_eq!(report.summary.cases, 3);
        for quantity in [
            "pdm_score_eval",
            "ep_eval",
            "masked_progress",
            "ec",
            "ec_ztrs",
        ] {
            assert!(report.summary.metrics[quantity].compared > 0, "{quantity}");
        }
    }

    /// The evaluation-mode aggregate is the scorer's own formula: in reward-generation mode it gives
    /// back the scorer's `pdm_score` bit for bit, and EP in evaluation mode is the scorer's when the
    /// batch is scored in that mode.
    #[test]
    fn the_evaluation_outputs_use_the_scorers_formulas() {
        let vocab = vocabulary();
        let path = &cases()[0];
        let case = ztrs_conformance::read_scene_case(path).unwrap();
        let scene = case.to_scene(path).unwrap();
        let ours = scene_outputs(&case, &scene, &|i| vocab.poses(i)).unwrap();

        let plans: Vec<Vec<Pose>> = case
            .proposals
            .iter()
            .map(|p| p.poses(|i| vocab.poses(i)).unwrap())
            .collect();
        let refs: Vec<&[Pose]> = plans.iter().map(Vec::as_slice).collect();
        let config = ScoreConfig {
            progress_mode: ProgressMode::Evaluation,
            human_filter: HumanFilter::Off,
            keep_states: false,
            keep_comfort_series: false,
        };
        let scorer = Scorer::new(&scene).unwrap();
        let evaluation = scorer
            .score_batch_with_scene_reference(&refs, &config)
            .unwrap();
        for (p, s) in ours.proposals.iter().zip(&evaluation.proposals) {
            assert_eq!(p.ep_eval.to_bits(), s.ep.to_bits(), "{}", p.label);
            assert_eq!(
                p.pdm_score_eval.to_bits(),
                s.pdm_score.to_bits(),
                "{}",
                p.label
            );
            let again = pdm_score(p.multiplier, p.ep_gen_gt, s.ttc, s.lk, s.hc);
            assert_eq!(again.to_bits(), p.pdm_score_gen_gt.to_bits(), "{}", p.label);
        }
        assert_eq!(ours.hc_history_states.len(), 14);
        assert!(
            ours.proposals
                .iter()
                .all(|p| p.simulated_states.len() == 41)
        );
    }

    #[test]
    fn a_proposal_past_the_vocabulary_is_refused_by_its_label() {
        let path = &cases()[1];
        let case = ztrs_conformance::read_scene_case(path).unwrap();
        let scene = case.to_scene(path).unwrap();
        let error = scene_outputs(&case, &scene, &|_| None).unwrap_err();
        assert!(
            matches!(&error, Error::UnknownProposal { label } if label.starts_with("vocab#")),
            "{error}"
        );
        let options = Options {
            cases: vec![path.clone()],
            max_lines: 1,
        };
        let error = run(&options, &CaseScorer::new(&|_| None), &Silent).unwrap_err();
        assert!(
            error.to_string().contains("v_fullvocab_intersection_1900"),
            "{error}"
        );
    }
}
