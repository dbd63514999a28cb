//! `cargo xtask plan-reference` (PDM-Closed plans for every scene that has none) and
//! `cargo xtask eval-planner` (a planner's mean EPDMS and sub-scores over a dataset, in the report format
//! the learned planners will use too).

use crate::util::{progress, write_json};
use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use ztrs_epdms::comfort::extended_comfort;
use ztrs_epdms::score::{
    HumanFilter, ProgressMode, ScoreConfig, Scorer, TrajectoryScore, epdms_with_ec,
};
use ztrs_epdms::{SimulatedStates, State};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, Frame, Pose, Scene};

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
                None | Some(Outcome::Kept) => {
                    if outcome.is_some() {
                        summary.kept += 1;
                    }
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
    #[arg(value_parser = ["pdm-closed", "human", "constant-velocity"])]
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

/// The planner's trajectory for a scene: poses at 0.1 … 4.0 s in the ego rear-axle frame; `None` when
/// the planner has nothing for it (no recorded future for `human`).
fn planner_plan(planner: &str, scene: &Scene) -> Result<Option<Vec<Pose>>> {
    let ego = scene.ego.current.pose;
    Ok(match planner {
        "pdm-closed" => scene
            .reference_plan
            .as_ref()
            .filter(|plan| plan.len() >= 41)
            .map(|plan| plan[1..41].iter().map(|p| ego.to_local_pose(p)).collect()),
        "human" => scene.ego.recorded_future_local(),
        "constant-velocity" => {
            let v = scene.ego.current.vx;
            Some(
                (1..=40)
                    .map(|k| Pose::new(v * 0.1 * k as f64, 0.0, 0.0))
                    .collect(),
            )
        }
        other => bail!("unknown planner {other}"),
    })
}

/// `scene` with a reference plan: its own, or PDM-Closed's computed now.
fn with_reference<'a>(
    scene: &'a Scene,
    config: &PdmClosedConfig,
) -> Result<std::borrow::Cow<'a, Scene>> {
    if scene.reference_plan.is_some() {
        return Ok(std::borrow::Cow::Borrowed(scene));
    }
    let plan = ztrs_planner::plan(scene, config)?;
    let mut owned = scene.clone();
    owned.reference_plan = Some(plan.poses);
    Ok(std::borrow::Cow::Owned(owned))
}

fn score_one(scene: &Scene, plan: &[Pose]) -> Result<(TrajectoryScore, SimulatedStates)> {
    let scorer = Scorer::new(scene)?;
    let config = ScoreConfig {
        progress_mode: ProgressMode::Evaluation,
        human_filter: HumanFilter::Off,
        keep_states: true,
        keep_comfort_series: false,
    };
    let mut batch = scorer.score_batch(&[plan], &config)?;
    let states = batch
        .proposal_states
        .take()
        .and_then(|mut s| s.pop())
        .unwrap_or([State::default(); 41]);
    let score = batch.proposals.pop().context("no score")?;
    Ok((score, states))
}

/// Means over a set of scenes.
#[derive(Serialize)]
pub(crate) struct Summary {
    /// Mean EPDMS (0..1): with EC (/16) where the scene has a previous frame, without (/14) otherwise.
    epdms: f64,
    scenes: usize,
    /// Mean of each sub-score by its lower-case name (EC over the scenes that have a previous frame).
    metrics: BTreeMap<String, f64>,
}

/// The evaluation report, the format every planner (rule-based or learned) reports in.
#[derive(Serialize)]
pub(crate) struct Report {
    pub(crate) planner: String,
    pub(crate) dataset: String,
    pub(crate) epdms: f64,
    pub(crate) scenes: usize,
    pub(crate) metrics: BTreeMap<String, f64>,
    /// Scenes not scored, by reason.
    pub(crate) skipped: BTreeMap<String, usize>,
    /// The same means per data group (`sind`, `ngsim`, `sumo`, ...).
    pub(crate) groups: BTreeMap<String, Summary>,
}

pub(crate) struct Row {
    id: String,
    group: String,
    values: [f64; 10],
    epdms: f64,
}

const COLUMNS: [&str; 10] = [
    "nc",
    "dac",
    "ddc",
    "tlc",
    "ep",
    "ttc",
    "lk",
    "hc",
    "ec",
    "pdm_score",
];

fn summarize<'a>(rows: impl Iterator<Item = &'a Row> + Clone) -> Summary {
    let n = rows.clone().count();
    let mut metrics = BTreeMap::new();
    for (c, name) in COLUMNS.iter().enumerate() {
        let values: Vec<f64> = rows
            .clone()
            .map(|r| r.values[c])
            .filter(|v| !v.is_nan())
            .collect();
        if !values.is_empty() {
            metrics.insert(
                name.to_string(),
                values.iter().sum::<f64>() / values.len() as f64,
            );
        }
    }
    let epdms = if n > 0 {
        rows.map(|r| r.epdms).sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    Summary {
        epdms,
        scenes: n,
        metrics,
    }
}

fn eval_entry(
    planner: &str,
    entry: &ztrs_scene::DatasetEntry,
    config: &PdmClosedConfig,
) -> Result<std::result::Result<Row, String>> {
    let scene = match with_reference(&entry.scene, config) {
        Ok(s) => s,
        Err(e) => return Ok(Err(format!("no reference plan: {e:#}"))),
    };
    let Some(plan) = planner_plan(planner, &scene)? else {
        return Ok(Err(format!("{planner} has no trajectory")));
    };
    let (score, states) = score_one(&scene, &plan)?;
    let mut ec = None;
    if let Some(previous) = &entry.previous
        && let Ok(previous) = with_reference(previous, config)
        && let Some(previous_plan) = planner_plan(planner, &previous)?
    {
        let (_, previous_states) = score_one(&previous, &previous_plan)?;
        let comfortable = extended_comfort(&previous_states, &states).comfortable;
        ec = Some(if comfortable { 1.0 } else { 0.0 });
    }
    let epdms = match ec {
        Some(ec) => epdms_with_ec(&score, ec),
        None => score.pdm_score,
    };
    Ok(Ok(Row {
        id: scene.id.clone(),
        group: scene.source.group.clone(),
        values: [
            score.nc,
            score.dac,
            score.ddc,
            score.tlc,
            score.ep,
            score.ttc,
            score.lk,
            score.hc,
            ec.unwrap_or(f64::NAN),
            score.pdm_score,
        ],
        epdms,
    }))
}

/// Scores `planner` on every scene of `dataset` (of one group if given).
pub(crate) fn evaluate(
    planner: &str,
    dataset: &Dataset,
    dataset_name: &str,
    config: &PdmClosedConfig,
    group: Option<&str>,
) -> Result<(Report, Vec<Row>)> {
    let entries: Vec<_> = dataset
        .entries()
        .iter()
        .filter(|e| group.is_none_or(|g| e.scene.source.group == g))
        .collect();
    let bar = progress(entries.len() as u64, planner);
    let rows: Vec<Result<std::result::Result<Row, String>>> = entries
        .par_iter()
        .map(|entry| {
            let row = eval_entry(planner, entry, config)
                .with_context(|| format!("scene {}", entry.scene.id));
            bar.inc(1);
            row
        })
        .collect();
    bar.finish_and_clear();
    let mut kept = Vec::new();
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    for row in rows {
        match row? {
            Ok(r) => kept.push(r),
            Err(reason) => *skipped.entry(reason).or_default() += 1,
        }
    }
    let all = summarize(kept.iter());
    let mut groups = BTreeMap::new();
    let names: std::collections::BTreeSet<&str> = kept.iter().map(|r| r.group.as_str()).collect();
    for name in names {
        groups.insert(
            name.to_string(),
            summarize(kept.iter().filter(|r| r.group == name)),
        );
    }
    let report = Report {
        planner: planner.to_string(),
        dataset: dataset_name.to_string(),
        epdms: all.epdms,
        scenes: all.scenes,
        metrics: all.metrics,
        skipped,
        groups,
    };
    Ok((report, kept))
}

pub(crate) fn eval_planner(args: EvalArgs) -> Result<()> {
    let config = load_config(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let (report, kept) = evaluate(
        &args.planner,
        &dataset,
        &args.dataset.display().to_string(),
        &config,
        args.group.as_deref(),
    )?;
    write_json(&args.json, &report)?;
    let mut csv = String::from("id,group,");
    csv.push_str(&COLUMNS.join(","));
    csv.push_str(",epdms\n");
    for r in &kept {
        let _ = write!(csv, "{},{}", r.id, r.group);
        for v in r.values {
            let _ = write!(csv, ",{v}");
        }
        let _ = writeln!(csv, ",{}", r.epdms);
    }
    let csv_path = args.json.with_extension("csv");
    ztrs_scene::write_atomically(&csv_path, csv.as_bytes())?;
    println!(
        "{}: {} scenes ({} skipped), EPDMS {:.4}",
        args.planner,
        report.scenes,
        report.skipped.values().sum::<usize>(),
        report.epdms
    );
    let mut header = format!("  {:<8} {:>6} {:>7}", "group", "scenes", "epdms");
    for c in COLUMNS {
        let _ = write!(header, " {c:>6}");
    }
    println!("{header}");
    let line = |name: &str, s: &BTreeMap<String, f64>, n: usize, e: f64| {
        let mut l = format!("  {name:<8} {n:>6} {e:>7.4}");
        for c in COLUMNS {
            let _ = write!(l, " {:>6.3}", s.get(c).copied().unwrap_or(f64::NAN));
        }
        println!("{l}");
    };
    for (name, g) in &report.groups {
        line(name, &g.metrics, g.scenes, g.epdms);
    }
    line("all", &report.metrics, report.scenes, report.epdms);
    for (reason, n) in &report.skipped {
        println!("  skipped {n} x {reason}");
    }
    println!("wrote {} and {}", args.json.display(), csv_path.display());
    Ok(())
}
