//! `make-longtail`: long-tail scenes made from the recorded scenes of a dataset (a data group, or a
//! training run's validation split) by `ztrs_longtail::command::make`, every frame given its
//! PDM-Closed reference plan, written with their summary (JSON and Markdown).

use crate::Result;
use std::fmt;
use std::path::PathBuf;
use ztrs_longtail::command::{Invocation, Written};
use ztrs_planner::PlanOutcome;
use ztrs_scene::{Dataset, Progress};

/// What `make-longtail` is asked, besides the generator's [`Invocation`].
#[derive(Clone, Debug)]
pub struct LongtailOptions {
    /// The dataset, output, seed and generator settings.
    pub run: Invocation,
    /// Only the validation scenes of this training config.
    pub validation_of: Option<PathBuf>,
    /// Only scenes of this data group.
    pub group: Option<String>,
    /// PDM-Closed settings for the reference plans.
    pub planner: PathBuf,
}

/// What `make-longtail` made; its `Display` is what the command prints.
#[derive(Debug)]
pub struct MadeLongtail {
    /// The reference plans of the new scenes.
    pub plans: PlanOutcome,
    /// The files written.
    pub written: Written,
}

impl fmt::Display for MadeLongtail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}\n{}", self.plans, self.written)
    }
}

/// Runs `make-longtail` (module doc).
///
/// # Errors
/// The inputs', the generator's, the planner's and the files' errors.
pub fn make_longtail(options: &LongtailOptions, progress: &dyn Progress) -> Result<MadeLongtail> {
    let run = &options.run;
    let config = ztrs_longtail::LongtailConfig::load(&run.config)?;
    let planner = crate::planners::pdm_config(&options.planner)?;
    let base = Dataset::load(&run.dataset)?;
    let indices = crate::planners::selected_entries(
        &base,
        options.group.as_deref(),
        options.validation_of.as_deref(),
    )?;
    let started = std::time::Instant::now();
    let generated =
        ztrs_longtail::command::make(&base, &indices, &config, &planner, run.seed, progress)?;
    let mut dataset = generated.dataset;
    let plans = ztrs_planner::plan_dataset(&mut dataset, &planner, false, progress)?;
    let written = ztrs_longtail::command::write(&dataset, &generated.summary, run, started)?;
    Ok(MadeLongtail { plans, written })
}
