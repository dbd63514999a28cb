//! `cargo xtask plan-reference` (PDM-Closed plans for every scene that has none) and
//! `cargo xtask eval-planner` (a planner's mean EPDMS and sub-scores over a dataset, in the report format
//! the learned planners will use too). The evaluation protocol and its report are `ztrs-eval`; this
//! module parses the arguments, loads the dataset, calls it, writes the JSON and CSV and prints.

use crate::util::{progress, write_json};
use anyhow::{Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use ztrs_eval::{Column, EvalOptions, Evaluation, Summary, rows_csv};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, Frame, Scene};

#[derive(clap::Args)]
pub(crate) struct PlanArgs {
    /// The dataset to complete.
    #[arg(long)]
    dataset: PathBuf,
    /// Where to write the dataset with reference plans (may be the same file).
    #[arg(long)]
    out: PathBuf,
    /// Recompute plans that already exist.
    #[arg(long)]
    force: bool,
    /// PDM-Closed settings.
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    config: PathBuf,
}

/// Reads and validates PDM-Closed settings from TOML.
pub(crate) fn load_config(path: &std::path::Path) -> Result<PdmClosedConfig> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let config: PdmClosedConfig =
        toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    config
        .validate()
        .with_context(|| format!("{}", path.display()))?;
    Ok(config)
}

/// What plan-reference did, written as JSON next to the output.
#[derive(Serialize)]
pub(crate) struct PlanSummary {
    pub(crate) scenes: usize,
    /// Frames (scenes and their previous frames) planned in this run.
    pub(crate) planned: usize,
    /// Frames that already had a plan and were kept.
    pub(crate) kept: usize,
    /// Frames that could not be planned, by reason; they keep no plan.
    pub(crate) failed: BTreeMap<String, usize>,
    pub(crate) seconds: f64,
    pub(crate) frames_per_s: f64,
    /// How often each proposal won (index = lateral path × 5 + speed fraction).
    pub(crate) winners: Vec<usize>,
}

enum Outcome {
    Kept,
    Planned(ztrs_planner::Plan),
    Failed(String),
}

fn plan_frame(scene: &Scene, config: &PdmClosedConfig, force: bool) -> Outcome {
    if !force && scene.reference_plan.is_some() {
        return Outcome::Kept;
    }
    match ztrs_planner::plan(scene, config) {
        Ok(plan) => Outcome::Planned(plan),
        Err(e) => Outcome::Failed(e.to_string()),
    }
}

fn reason_of(error: &str) -> String {
    // "scene <id>: <reason>" -> the reason without the id, so that failures group.
    match error.split_once(": ") {
        Some((head, tail)) if head.starts_with("scene ") => tail.to_string(),
        _ => error.to_string(),
    }
}

/// Plans every frame of `dataset` that has no reference plan (all of them with `force`), in parallel.
/// Frames that cannot be planned keep none and are counted by reason.
pub(crate) fn plan_dataset(
    dataset: &mut Dataset,
    config: &PdmClosedConfig,
    force: bool,
) -> Result<(PlanSummary, Option<String>)> {
    let started = std::time::Instant::now();
    let bar = progress(dataset.len() as u64, "PDM-Closed");
    let outcomes: Vec<(Outcome, Option<Outcome>)> = dataset
        .entries()
        .par_iter()
        .map(|entry| {
            let scene = plan_frame(&entry.scene, config, force);
            let previous = entry
                .previous
                .as_ref()
                .map(|p| plan_frame(p, config, force));
            bar.inc(1);
            (scene, previous)
        })
        .collect();
    bar.finish_and_clear();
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
                    *summary.failed.entry(reason_of(&error)).or_default() += 1;
                    first_failure.get_or_insert(error);
                    None
                }
            };
            dataset.set_reference_plan(index, frame, plan)?;
        }
    }
    summary.seconds = started.elapsed().as_secs_f64();
    summary.frames_per_s = summary.planned as f64 / summary.seconds.max(1e-9);
    Ok((summary, first_failure))
}

/// One line per outcome of [`plan_dataset`].
pub(crate) fn print_plan_summary(summary: &PlanSummary, first_failure: Option<&str>) {
    println!(
        "PDM-Closed: {} scenes; planned {} frames, kept {}, failed {} ({:.1} s, {:.0} frames/s)",
        summary.scenes,
        summary.planned,
        summary.kept,
        summary.failed.values().sum::<usize>(),
        summary.seconds,
        summary.frames_per_s,
    );
    for (reason, n) in &summary.failed {
        println!("  not planned: {n} x {reason}");
    }
    if let Some(e) = first_failure {
        println!("  first failure: {e}");
    }
}

pub(crate) fn plan_reference(args: PlanArgs) -> Result<()> {
    let config = load_config(&args.config)?;
    let mut dataset = Dataset::load(&args.dataset)?;
    let (summary, first_failure) = plan_dataset(&mut dataset, &config, args.force)?;
    dataset.save(&args.out)?;
    print_plan_summary(&summary, first_failure.as_deref());
    let summary_path = args.out.with_extension("plan-reference.json");
    write_json(&summary_path, &summary)?;
    println!(
        "wrote {} and {}",
        args.out.display(),
        summary_path.display()
    );
    Ok(())
}

#[derive(clap::Args)]
pub(crate) struct EvalArgs {
    /// The planner: `pdm-closed`, `human` (the recorded future) or `constant-velocity`.
    #[arg(value_parser = ztrs_eval::PLANNER_NAMES)]
    planner: String,
    /// The dataset (with reference plans: run `cargo xtask plan-reference` first).
    #[arg(long)]
    dataset: PathBuf,
    /// The JSON report; per-scene rows go to the same path with `.csv`.
    #[arg(long)]
    json: PathBuf,
    /// Only scenes whose group is this (`sind`, `ngsim`, `sumo`, `conformance`).
    #[arg(long)]
    group: Option<String>,
    /// PDM-Closed settings for scenes that have no reference plan yet (planned on the fly).
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    config: PathBuf,
}

/// Evaluates the planner named `planner` on `dataset` with a progress bar (`ztrs_eval::evaluate`).
pub(crate) fn evaluate(
    planner: &str,
    dataset: &Dataset,
    dataset_name: &str,
    config: &PdmClosedConfig,
    group: Option<&str>,
) -> Result<Evaluation> {
    let planner = ztrs_eval::planner_by_name(planner, config)?;
    let options = EvalOptions {
        reference_config: config,
        group,
    };
    let len = dataset
        .scenes()
        .filter(|s| group.is_none_or(|g| s.source.group == g))
        .count();
    let bar = progress(len as u64, planner.name());
    let evaluation = ztrs_eval::evaluate_with_progress(
        planner.as_ref(),
        dataset,
        dataset_name,
        &options,
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    Ok(evaluation?)
}

pub(crate) fn eval_planner(args: EvalArgs) -> Result<()> {
    let config = load_config(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let Evaluation { report, rows, .. } = evaluate(
        &args.planner,
        &dataset,
        &args.dataset.display().to_string(),
        &config,
        args.group.as_deref(),
    )?;
    write_json(&args.json, &report)?;
    let csv_path = args.json.with_extension("csv");
    ztrs_scene::write_atomically(&csv_path, rows_csv(&rows).as_bytes())?;
    println!(
        "{}: {} scenes ({} skipped), EPDMS {:.4}",
        report.planner,
        report.scenes,
        report.skipped_total(),
        report.epdms
    );
    let mut header = format!("  {:<8} {:>6} {:>7}", "group", "scenes", "epdms");
    for c in Column::ALL {
        let _ = write!(header, " {:>6}", c.key());
    }
    println!("{header}");
    let line = |name: &str, s: &Summary| {
        let mut l = format!("  {name:<8} {:>6} {:>7.4}", s.scenes, s.epdms);
        for c in Column::ALL {
            let _ = write!(l, " {:>6.3}", s.mean(c).unwrap_or(f64::NAN));
        }
        println!("{l}");
    };
    for (name, g) in &report.groups {
        line(name, g);
    }
    line("all", &report.overall());
    for (reason, n) in &report.skipped {
        println!("  skipped {n} x {reason}");
    }
    println!("wrote {} and {}", args.json.display(), csv_path.display());
    Ok(())
}
