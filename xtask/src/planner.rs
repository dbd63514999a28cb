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
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer, TrajectoryScore, epdms_with_ec};
use ztrs_epdms::{SimulatedStates, State};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, Pose, Scene, normalize_angle};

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
}

/// The global reference plan (41 poses, t0 included) PDM-Closed gives for a scene.
fn reference_plan(scene: &Scene, config: &PdmClosedConfig) -> Result<Vec<Pose>> {
    let plan = ztrs_planner::plan(scene, config).with_context(|| format!("scene {}", scene.id))?;
    if plan.poses.len() < 41 {
        bail!("scene {}: PDM-Closed gave {} poses, 41 are needed", scene.id, plan.poses.len());
    }
    Ok(plan.poses[..41].to_vec())
}

pub(crate) fn plan_reference(args: PlanArgs) -> Result<()> {
    let mut dataset = Dataset::load(&args.dataset)?;
    let config = PdmClosedConfig::navsim();
    let bar = progress(dataset.len() as u64, "PDM-Closed");
    let planned: Vec<Result<(Option<Vec<Pose>>, Option<Vec<Pose>>)>> = dataset
        .entries()
        .par_iter()
        .map(|entry| {
            let todo = |s: &Scene| args.force || s.reference_plan.is_none();
            let scene = if todo(&entry.scene) { Some(reference_plan(&entry.scene, &config)?) } else { None };
            let previous = match &entry.previous {
                Some(p) if todo(p) => Some(reference_plan(p, &config)?),
                _ => None,
            };
            bar.inc(1);
            Ok((scene, previous))
        })
        .collect();
    bar.finish_and_clear();
    let mut filled = 0;
    for (entry, result) in dataset.entries_mut().iter_mut().zip(planned) {
        let (scene, previous) = result?;
        if let Some(plan) = scene {
            entry.scene.reference_plan = Some(plan);
            filled += 1;
        }
        if let (Some(plan), Some(p)) = (previous, entry.previous.as_mut()) {
            p.reference_plan = Some(plan);
            filled += 1;
        }
    }
    dataset.save(&args.out)?;
    println!("planned {filled} frames of {} scenes; wrote {}", dataset.len(), args.out.display());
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
}

/// The planner's trajectory for a scene: poses at 0.1 … 4.0 s in the ego rear-axle frame.
fn planner_plan(planner: &str, scene: &Scene, config: &PdmClosedConfig) -> Result<Option<Vec<Pose>>> {
    let ego = scene.ego.current.pose;
    let local = |p: &Pose| {
        let q = ego.to_local([p.x, p.y]);
        Pose::new(q[0], q[1], normalize_angle(p.heading - ego.heading))
    };
    Ok(match planner {
        "pdm-closed" => {
            let poses = match &scene.reference_plan {
                Some(plan) if plan.len() >= 41 => plan.clone(),
                _ => reference_plan(scene, config)?,
            };
            Some(poses[1..41].iter().map(local).collect())
        }
        "human" => scene.ego.recorded_future.as_ref().map(|f| f.iter().map(|t| local(&t.state.pose)).collect()),
        "constant-velocity" => {
            let v = scene.ego.current.vx;
            Some((1..=40).map(|k| Pose::new(v * 0.1 * k as f64, 0.0, 0.0)).collect())
        }
        other => bail!("unknown planner {other}"),
    })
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
    let states = batch.proposal_states.take().and_then(|mut s| s.pop()).unwrap_or([State::default(); 41]);
    let score = batch.proposals.pop().context("no score")?;
    Ok((score, states))
}

#[derive(Serialize)]
struct Report {
    planner: String,
    dataset: String,
    /// Mean EPDMS over the scenes (0..1): with EC where the scene has a previous frame (/16), without (/14).
    epdms: f64,
    scenes: usize,
    skipped: usize,
    /// Mean of each sub-score by its lower-case name.
    metrics: BTreeMap<String, f64>,
}

struct Row {
    id: String,
    group: String,
    values: [f64; 10],
    epdms: f64,
}

const COLUMNS: [&str; 10] = ["nc", "dac", "ddc", "tlc", "ep", "ttc", "lk", "hc", "ec", "pdm_score"];

pub(crate) fn eval_planner(args: EvalArgs) -> Result<()> {
    let dataset = Dataset::load(&args.dataset)?;
    let config = PdmClosedConfig::navsim();
    let entries: Vec<_> = dataset
        .entries()
        .iter()
        .filter(|e| args.group.as_ref().is_none_or(|g| &e.scene.source.group == g))
        .collect();
    let bar = progress(entries.len() as u64, &args.planner);
    let rows: Vec<Result<Option<Row>>> = entries
        .par_iter()
        .map(|entry| {
            let scene = &entry.scene;
            let Some(plan) = planner_plan(&args.planner, scene, &config)? else { return Ok(None) };
            let (score, states) = score_one(scene, &plan)?;
            let ec = match &entry.previous {
                Some(previous) => match planner_plan(&args.planner, previous, &config)? {
                    Some(previous_plan) => {
                        let (_, previous_states) = score_one(previous, &previous_plan)?;
                        Some(if extended_comfort(&previous_states, &states).comfortable { 1.0 } else { 0.0 })
                    }
                    None => None,
                },
                None => None,
            };
            let epdms = match ec {
                Some(ec) => epdms_with_ec(&score, ec),
                None => score.pdm_score,
            };
            bar.inc(1);
            Ok(Some(Row {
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
        })
        .collect();
    bar.finish_and_clear();
    let mut kept = Vec::new();
    let mut skipped = 0;
    for row in rows {
        match row? {
            Some(r) => kept.push(r),
            None => skipped += 1,
        }
    }
    let n = kept.len();
    let mut metrics = BTreeMap::new();
    for (c, name) in COLUMNS.iter().enumerate() {
        let values: Vec<f64> = kept.iter().map(|r| r.values[c]).filter(|v| !v.is_nan()).collect();
        if !values.is_empty() {
            metrics.insert(name.to_string(), values.iter().sum::<f64>() / values.len() as f64);
        }
    }
    let epdms = if n > 0 { kept.iter().map(|r| r.epdms).sum::<f64>() / n as f64 } else { f64::NAN };
    let report = Report {
        planner: args.planner.clone(),
        dataset: args.dataset.display().to_string(),
        epdms,
        scenes: n,
        skipped,
        metrics,
    };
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
    println!("{}: {} scenes ({} skipped), EPDMS {:.4}", args.planner, n, skipped, epdms);
    for (name, value) in &report.metrics {
        println!("  {name:<10} {value:.4}");
    }
    println!("wrote {} and {}", args.json.display(), csv_path.display());
    Ok(())
}
