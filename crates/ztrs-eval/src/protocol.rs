//! The evaluation protocol: a planner on every scene of a dataset, scored by EPDMS.
//!
//! Per scene ([`evaluate_entry`]):
//! 1. **Reference.** The scene's PDM-Closed reference plan normalises EP: the stored one, or one planned
//!    now with [`ztrs_planner::plan`] (passed to the scorer, the scene is not copied). A scene that
//!    cannot be planned is skipped ([`SkipReason::NoReferencePlan`]).
//! 2. **Plan.** The planner's 40 local poses ([`Planner::plan`], given that reference); `None` is a skip
//!    ([`SkipReason::NoTrajectory`]).
//! 3. **Score.** [`ProgressMode::Evaluation`], [`HumanFilter::Off`]: NC, DAC, DDC, TLC, EP, TTC, LK, HC
//!    and `pdm_score` (/14).
//! 4. **EC.** When the entry has a previous frame (t0 − 0.5 s) with a reference plan (stored or planned
//!    now) and the planner has a plan for it, that plan is scored the same way and EC compares the two
//!    simulated trajectories (`ztrs_epdms::comfort::extended_comfort`); EPDMS is then the /16 aggregate
//!    with EC. Otherwise EC is absent and EPDMS is `pdm_score`.
//!
//! [`evaluate`] runs the entries in parallel on the current rayon pool and keeps dataset order, so the
//! report is the same for any thread count. Errors of the metric or the planner stop the evaluation;
//! skips are counted.

use crate::error::{Error, Result};
use crate::planner::Planner;
use crate::report::{Report, SceneRow, SkipReason};
use rayon::prelude::*;
use std::borrow::Cow;
use ztrs_epdms::SimulatedStates;
use ztrs_epdms::comfort::extended_comfort;
use ztrs_epdms::score::{
    BatchScores, HumanFilter, ProgressMode, ScoreConfig, Scorer, TrajectoryScore, epdms_with_ec,
};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, DatasetEntry, Pose, Scene};

/// The scorer settings of the protocol.
pub const EVAL_SCORE_CONFIG: ScoreConfig = ScoreConfig {
    progress_mode: ProgressMode::Evaluation,
    human_filter: HumanFilter::Off,
    keep_states: true,
    keep_comfort_series: false,
};

/// What to evaluate on.
#[derive(Clone, Copy, Debug)]
pub struct EvalOptions<'a> {
    /// PDM-Closed settings for frames without a stored reference plan.
    pub reference_config: &'a PdmClosedConfig,
    /// Only scenes of this data group (`sind`, `ngsim`, `sumo`, `conformance`).
    pub group: Option<&'a str>,
}

/// The outcome of one entry.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneOutcome {
    /// Scored.
    Scored(SceneRow),
    /// Not scored, and why.
    Skipped(SkipReason),
}

/// An evaluation: the report and its per-scene rows (dataset order).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Means and skips.
    pub report: Report,
    /// One row per scored scene.
    pub rows: Vec<SceneRow>,
    /// One reason per skipped scene, in dataset order.
    pub skips: Vec<SkipReason>,
}

/// An error's text followed by its sources', joined by `": "`.
fn with_sources(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// The frame's PDM-Closed reference plan: its own, or one planned now.
///
/// # Errors
/// PDM-Closed's error when the frame has none and cannot be planned.
pub fn reference_plan<'a>(
    scene: &'a Scene,
    config: &PdmClosedConfig,
) -> std::result::Result<Cow<'a, [Pose]>, ztrs_planner::Error> {
    match &scene.reference_plan {
        Some(plan) => Ok(Cow::Borrowed(plan.as_slice())),
        None => Ok(Cow::Owned(ztrs_planner::plan(scene, config)?.poses)),
    }
}

/// The single proposal's score and simulated states out of a batch of one.
///
/// # Errors
/// [`Error::MissingOutput`] when the batch has no score or no states (EC would have nothing to
/// compare).
pub fn single_result(
    scene_id: &str,
    mut batch: BatchScores,
) -> Result<(TrajectoryScore, SimulatedStates)> {
    let missing = |field| Error::MissingOutput {
        scene_id: scene_id.to_string(),
        field,
    };
    let states = batch
        .proposal_states
        .take()
        .and_then(|mut s| s.pop())
        .ok_or_else(|| missing("proposal_states"))?;
    let score = batch.proposals.pop().ok_or_else(|| missing("proposals"))?;
    Ok((score, states))
}

/// Scores one local plan in `scene` against `reference` with [`EVAL_SCORE_CONFIG`].
///
/// # Errors
/// [`Error::Metric`] if the metric refuses the scene, the reference or the plan (`field` says which
/// frame); [`Error::MissingOutput`] if it returns no states.
pub fn score_plan(
    scene: &Scene,
    reference: &[Pose],
    plan: &[Pose],
    field: &'static str,
) -> Result<(TrajectoryScore, SimulatedStates)> {
    let metric = |source| Error::Metric {
        scene_id: scene.id.clone(),
        field,
        source,
    };
    let scorer = Scorer::new(scene).map_err(metric)?;
    let batch = scorer
        .score_batch(reference, &[plan], &EVAL_SCORE_CONFIG)
        .map_err(metric)?;
    single_result(&scene.id, batch)
}

/// Evaluates `planner` on one dataset entry (see the module documentation).
///
/// # Errors
/// The planner's errors, [`Error::Metric`] and [`Error::MissingOutput`].
pub fn evaluate_entry(
    planner: &dyn Planner,
    entry: &DatasetEntry,
    reference_config: &PdmClosedConfig,
) -> Result<SceneOutcome> {
    let scene = &entry.scene;
    let reference = match reference_plan(scene, reference_config) {
        Ok(r) => r,
        Err(e) => {
            return Ok(SceneOutcome::Skipped(SkipReason::NoReferencePlan {
                scene_id: scene.id.clone(),
                reason: with_sources(&e),
            }));
        }
    };
    let Some(plan) = planner.plan(scene, Some(&reference))? else {
        return Ok(SceneOutcome::Skipped(SkipReason::NoTrajectory {
            planner: planner.name().to_string(),
        }));
    };
    let (score, states) = score_plan(scene, &reference, &plan, "plan")?;
    let mut ec = None;
    if let Some(previous) = &entry.previous
        && let Ok(previous_reference) = reference_plan(previous, reference_config)
        && let Some(previous_plan) = planner.plan(previous, Some(&previous_reference))?
    {
        let (_, previous_states) = score_plan(
            previous,
            &previous_reference,
            &previous_plan,
            "previous.plan",
        )?;
        let comfortable = extended_comfort(&previous_states, &states).comfortable;
        ec = Some(if comfortable { 1.0 } else { 0.0 });
    }
    let epdms = match ec {
        Some(ec) => epdms_with_ec(&score, ec),
        None => score.pdm_score,
    };
    Ok(SceneOutcome::Scored(SceneRow {
        id: scene.id.clone(),
        group: scene.source.group.clone(),
        nc: score.nc,
        dac: score.dac,
        ddc: score.ddc,
        tlc: score.tlc,
        ep: score.ep,
        ttc: score.ttc,
        lk: score.lk,
        hc: score.hc,
        ec,
        pdm_score: score.pdm_score,
        epdms,
    }))
}

/// Evaluates `planner` on `dataset` (see the module documentation); `dataset_name` goes into the
/// report.
///
/// # Errors
/// The first error of [`evaluate_entry`] in dataset order.
pub fn evaluate(
    planner: &dyn Planner,
    dataset: &Dataset,
    dataset_name: &str,
    options: &EvalOptions<'_>,
) -> Result<Evaluation> {
    evaluate_with_progress(planner, dataset, dataset_name, options, &|| {})
}

/// [`evaluate`], calling `on_scene` after each entry (from the worker threads), for progress bars.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_with_progress(
    planner: &dyn Planner,
    dataset: &Dataset,
    dataset_name: &str,
    options: &EvalOptions<'_>,
    on_scene: &(dyn Fn() + Sync),
) -> Result<Evaluation> {
    let entries: Vec<&DatasetEntry> = dataset
        .entries()
        .iter()
        .filter(|e| options.group.is_none_or(|g| e.scene.source.group == g))
        .collect();
    evaluate_entries(planner, &entries, dataset_name, options, on_scene)
}

/// [`evaluate_with_progress`] on a chosen list of entries (a validation split, say), in their order;
/// `options.group` is not applied again.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_entries(
    planner: &dyn Planner,
    entries: &[&DatasetEntry],
    dataset_name: &str,
    options: &EvalOptions<'_>,
    on_scene: &(dyn Fn() + Sync),
) -> Result<Evaluation> {
    let outcomes: Vec<Result<SceneOutcome>> = entries
        .par_iter()
        .map(|entry| {
            let outcome = evaluate_entry(planner, entry, options.reference_config);
            on_scene();
            outcome
        })
        .collect();
    let mut rows = Vec::new();
    let mut skips = Vec::new();
    for outcome in outcomes {
        match outcome? {
            SceneOutcome::Scored(row) => rows.push(row),
            SceneOutcome::Skipped(reason) => skips.push(reason),
        }
    }
    let report = Report::new(planner.name(), dataset_name, &rows, &skips);
    Ok(Evaluation {
        report,
        rows,
        skips,
    })
}
