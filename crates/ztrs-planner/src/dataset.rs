//! PDM-Closed over a whole [`Dataset`]: every frame (sample and previous frame) without a reference
//! plan is planned in parallel and the plan stored in the dataset; frames that cannot be planned keep
//! none and are counted by reason ([`PlanSummary`], the report `cargo xtask plan-reference` writes).
//! No IO: loading and saving the dataset is the caller's.

use crate::{Error, PdmClosedConfig, Plan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use ztrs_scene::{Dataset, Frame, Progress, Scene};

/// What [`plan_dataset`] did (written as JSON next to the dataset by `plan-reference`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSummary {
    /// Samples in the dataset.
    pub scenes: usize,
    /// Frames (scenes and their previous frames) planned in this run.
    pub planned: usize,
    /// Frames that already had a plan and were kept.
    pub kept: usize,
    /// Frames that could not be planned, by reason; they keep no plan.
    pub failed: BTreeMap<String, usize>,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Frames planned per second.
    pub frames_per_s: f64,
    /// How often each proposal won (index = lateral path × 5 + speed fraction).
    pub winners: Vec<usize>,
}

/// A [`PlanSummary`] with the first failure's whole message (what `plan-reference` prints).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOutcome {
    /// The counts.
    pub summary: PlanSummary,
    /// The first frame that could not be planned, its error in full.
    pub first_failure: Option<String>,
}

enum Outcome {
    Kept,
    Planned(Plan),
    Failed(Error),
}

fn plan_frame(scene: &Scene, config: &PdmClosedConfig, force: bool) -> Outcome {
    if !force && scene.reference_plan.is_some() {
        return Outcome::Kept;
    }
    match crate::plan(scene, config) {
        Ok(plan) => Outcome::Planned(plan),
        Err(e) => Outcome::Failed(e),
    }
}

/// Plans every frame of `dataset` that has no reference plan (all of them with `force`), in parallel,
/// and stores the plans; frames that cannot be planned keep none and are counted by
/// [`Error::reason`]. The plans do not depend on the thread count.
///
/// # Errors
/// [`Error::Dataset`] when a plan cannot be stored.
pub fn plan_dataset(
    dataset: &mut Dataset,
    config: &PdmClosedConfig,
    force: bool,
    progress: &dyn Progress,
) -> Result<PlanOutcome, Error> {
    let started = std::time::Instant::now();
    let task = progress.task("PDM-Closed", dataset.len() as u64);
    let outcomes: Vec<(Outcome, Option<Outcome>)> = dataset
        .entries()
        .par_iter()
        .map(|entry| {
            let scene = plan_frame(&entry.scene, config, force);
            let previous = entry
                .previous
                .as_ref()
                .map(|p| plan_frame(p, config, force));
            task.advance(1);
            (scene, previous)
        })
        .collect();
    task.finish();
    let mut summary = PlanSummary {
        scenes: dataset.len(),
        planned: 0,
        kept: 0,
        failed: BTreeMap::new(),
        seconds: 0.0,
        frames_per_s: 0.0,
        winners: vec![0; config.num_proposals()],
    };
    let mut first_failure: Option<String> = None;
    for (index, (scene, previous)) in outcomes.into_iter().enumerate() {
        let frames = [(Frame::Sample, Some(scene)), (Frame::Previous, previous)];
        for (frame, outcome) in frames {
            let plan = match outcome {
                None => continue,
                Some(Outcome::Kept) => {
                    summary.kept += 1;
                    continue;
                }
                Some(Outcome::Planned(plan)) => {
                    summary.planned += 1;
                    summary.winners[plan.proposal_index] += 1;
                    Some(plan.poses)
                }
                Some(Outcome::Failed(error)) => {
                    *summary.failed.entry(error.reason()).or_default() += 1;
                    first_failure.get_or_insert_with(|| error.to_string());
                    None
                }
            };
            dataset
                .set_reference_plan(index, frame, plan)
                .map_err(Error::Dataset)?;
        }
    }
    summary.seconds = started.elapsed().as_secs_f64();
    summary.frames_per_s = summary.planned as f64 / summary.seconds.max(1e-9);
    Ok(PlanOutcome {
        summary,
        first_failure,
    })
}

impl fmt::Display for PlanOutcome {
    /// One line of counts, a line per failure reason and the first failure in full.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.summary;
        write!(
            f,
            "PDM-Closed: {} scenes; planned {} frames, kept {}, failed {} ({:.1} s, {:.0} frames/s)",
            s.scenes,
            s.planned,
            s.kept,
            s.failed.values().sum::<usize>(),
            s.seconds,
            s.frames_per_s,
        )?;
        for (reason, n) in &s.failed {
            write!(f, "\n  not planned: {n} x {reason}")?;
        }
        if let Some(e) = &self.first_failure {
            write!(f, "\n  first failure: {e}")?;
        }
        Ok(())
    }
}
