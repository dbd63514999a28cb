//! The summary of a training run, `summary.json` in its folder: what was trained on what, the run's
//! [`Outcome`], its last validation, and the rule-based planners on the same validation scenes for
//! scale ([`baselines`]). Written by the driver after [`crate::train`], read back by the documents that
//! show runs; one type both ways.

use crate::train::{Outcome, ValidationRow};
use crate::{Method, Result, TrainConfig};
use serde::{Deserialize, Serialize};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::Dataset;

/// A run folder's `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The training config's path, as given.
    pub config: String,
    /// The method.
    pub method: Method,
    /// The model config's path.
    pub model: String,
    /// Entries of the vocabulary.
    pub vocabulary_len: usize,
    /// The dataset's path.
    pub dataset: String,
    /// What the run did.
    pub outcome: Outcome,
    /// Its last validation (`null` when it validated never).
    pub last_validation: Option<ValidationRow>,
    /// The rule-based planners on the same validation scenes, for scale.
    pub baselines: Vec<Baseline>,
}

/// A rule-based planner's EPDMS on a run's validation scenes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// The planner's name (`ztrs_eval::PLANNER_NAMES`).
    pub planner: String,
    /// Scenes scored.
    pub scenes: usize,
    /// Their mean EPDMS.
    pub epdms: f64,
}

/// PDM-Closed, the recorded human and constant velocity on the run's validation scenes (the human
/// only where a recorded future exists).
///
/// # Errors
/// The evaluation's errors.
pub fn baselines(
    dataset: &Dataset,
    config: &TrainConfig,
    reference: &PdmClosedConfig,
    dataset_name: &str,
) -> Result<Vec<Baseline>> {
    let split = crate::data::split(dataset, &config.validation);
    let entries: Vec<_> = split
        .validation
        .iter()
        .map(|&i| &dataset.entries()[i])
        .collect();
    let options = ztrs_eval::EvalOptions {
        reference_config: reference,
        group: None,
        traffic: ztrs_eval::Traffic::LogReplay,
    };
    let mut out = Vec::new();
    for name in ztrs_eval::PLANNER_NAMES {
        let planner = ztrs_eval::planner_by_name(name, reference)?;
        let report =
            ztrs_eval::evaluate_entries(planner.as_ref(), &entries, dataset_name, &options, &|| {})?
                .report;
        out.push(Baseline {
            planner: name.to_string(),
            scenes: report.scenes,
            epdms: report.epdms,
        });
    }
    Ok(out)
}
