//! `cargo xtask plan-reference` (PDM-Closed plans for every scene that has none) and
//! `cargo xtask eval-planner` (a planner's mean EPDMS and sub-scores over a dataset, in the report format
//! the learned planners will use too). The evaluation protocol and its report are `ztrs-eval`; this
//! module parses the arguments, loads the dataset, calls it, writes the JSON and CSV and prints.

use crate::util::{prepare_outputs, progress, write_json};
use anyhow::{Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use ztrs_eval::{Column, EvalOptions, Evaluation, Summary, rows_csv};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, DatasetEntry, Frame, Scene};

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
    let summary_path = args.out.with_extension("plan-reference.json");
    // --out may be --dataset (the file is read whole, then replaced atomically); not the summary.
    prepare_outputs(
        &[("--config", &args.config), ("--dataset", &args.dataset)],
        &[("--out (summary)", &summary_path)],
    )?;
    prepare_outputs(&[("--config", &args.config)], &[("--out", &args.out)])?;
    let config = load_config(&args.config)?;
    let mut dataset = Dataset::load(&args.dataset)?;
    let (summary, first_failure) = plan_dataset(&mut dataset, &config, args.force)?;
    dataset.save(&args.out)?;
    print_plan_summary(&summary, first_failure.as_deref());
    write_json(&summary_path, &summary)?;
    println!(
        "wrote {} and {}",
        args.out.display(),
        summary_path.display()
    );
    Ok(())
}

/// The planners `eval-planner` knows: the rule-based ones, a trained checkpoint and the two rows that
/// bound a scorer over a vocabulary.
pub(crate) const EVAL_PLANNERS: [&str; 6] = [
    "pdm-closed",
    "human",
    "constant-velocity",
    "model",
    "oracle",
    "random-entry",
];

#[derive(clap::Args)]
pub(crate) struct EvalArgs {
    /// The planner: `pdm-closed`, `human` (the recorded future), `constant-velocity`, `model` (a trained
    /// checkpoint, `--checkpoint`), `oracle` (the best-reward entry of `--table` over `--vocab`) or
    /// `random-entry` (an entry of `--vocab` drawn per frame with `--seed`).
    #[arg(value_parser = EVAL_PLANNERS)]
    planner: String,
    /// The dataset (with reference plans: run `cargo xtask plan-reference` first).
    #[arg(long)]
    dataset: PathBuf,
    /// The JSON report; per-scene rows go to the same path with `.csv`, a Markdown table with `.md`.
    #[arg(long)]
    json: PathBuf,
    /// Only scenes whose group is this (`sind`, `ngsim`, `sumo`, `conformance`).
    #[arg(long)]
    group: Option<String>,
    /// Only the validation scenes of this training config (`xtask/configs/train/*.toml`: its
    /// `[validation]` split of this dataset), so that every planner is scored where the runs validated.
    #[arg(long)]
    validation_of: Option<PathBuf>,
    /// PDM-Closed settings for scenes that have no reference plan yet (planned on the fly).
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    config: PathBuf,
    /// `model`: the checkpoint (`cargo xtask train`; it carries its config and vocabulary).
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// `model`: camera settings (default: those the checkpoint records, else
    /// xtask/configs/sensor.toml), the views rescaled to the checkpoint's input size.
    #[arg(long)]
    sensor: Option<PathBuf>,
    /// `model`: how the plan is picked: `fused` (the reference's fusion of the policy and the scoring
    /// heads) or `policy` (the policy head alone: what the training method taught).
    #[arg(long, default_value = "fused", value_parser = ["fused", "policy"])]
    select: String,
    /// `model`: frames per forward pass.
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// `oracle`: the reward table (`model` with `--pictures`: the table the pictures take true rewards from).
    #[arg(long)]
    table: Option<PathBuf>,
    /// `oracle`, `random-entry`: the vocabulary (for `oracle`, the table's); `model`: score this
    /// vocabulary instead of the one the checkpoint was trained on.
    #[arg(long)]
    vocab: Option<PathBuf>,
    /// `random-entry`: the seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// `model`: write `cargo xtask show-plan` pictures of the worst scenes into this folder (with
    /// `--table`, the true rewards beside the model's scores).
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// With `--pictures`: how many of the worst scenes (lowest EPDMS, then id).
    #[arg(long, default_value_t = 20)]
    worst: usize,
    /// What the other road users do: `log-replay` (their recording) or `idm` (vehicles react to the
    /// ego along their recorded paths; objects a long-tail edit inserted keep their scripts).
    #[arg(long, default_value = "log-replay", value_parser = ztrs_eval::Traffic::NAMES)]
    agents: String,
    /// Two-stage scoring of a long-tail dataset (`cargo xtask make-longtail`): stage-1 scenes and
    /// their follow-ups 4 s later, aggregated as shared/specs/epdms.md 5.5 says; the JSON gains
    /// `two_stage` (overall and per kind of hazard).
    #[arg(long)]
    two_stage: bool,
}

/// How `eval-planner` scores: the traffic, and the two-stage groups when `--two-stage` is given.
pub(crate) struct EvalMode {
    traffic: ztrs_eval::Traffic,
    groups: Option<Vec<ztrs_eval::TwoStageGroup>>,
}

/// Evaluates `planner` on the entries at `indices` of `dataset` (or, two-stage, on every group) with a
/// progress bar.
fn run_eval(
    planner: &dyn ztrs_eval::Planner,
    dataset: &Dataset,
    indices: &[usize],
    dataset_name: &str,
    config: &PdmClosedConfig,
    mode: &EvalMode,
) -> Result<(Evaluation, Option<ztrs_eval::TwoStageEvaluation>)> {
    let options = EvalOptions {
        reference_config: config,
        group: None,
        traffic: mode.traffic,
    };
    match &mode.groups {
        None => {
            let bar = progress(indices.len() as u64, planner.name());
            let evaluation = ztrs_eval::evaluate_selected(
                planner,
                dataset,
                indices,
                dataset_name,
                &options,
                &|| bar.inc(1),
            );
            bar.finish_and_clear();
            Ok((evaluation?, None))
        }
        Some(groups) => {
            let n: usize = groups.iter().map(|g| 1 + g.stage2.len()).sum();
            let bar = progress(n as u64, planner.name());
            let two =
                ztrs_eval::evaluate_two_stage(planner, dataset, groups, &options, &|| bar.inc(1));
            bar.finish_and_clear();
            let two = two?;
            let report =
                ztrs_eval::Report::new(planner.name(), dataset_name, &two.stage1_rows, &[]);
            let evaluation = Evaluation {
                report,
                rows: two.stage1_rows.clone(),
                skips: Vec::new(),
            };
            Ok((evaluation, Some(two)))
        }
    }
}

/// The entries of `dataset` an evaluation covers: those of `group`, and with `validation_of` (a train
/// config) only that run's validation scenes.
pub(crate) fn selected_entries(
    dataset: &Dataset,
    group: Option<&str>,
    validation_of: Option<&std::path::Path>,
) -> Result<Vec<usize>> {
    let held: Option<std::collections::HashSet<usize>> = match validation_of {
        Some(path) => {
            let config = ztrs_epo::TrainConfig::from_toml_file(path)?;
            let split = ztrs_epo::data::split(dataset, &config.validation);
            Some(split.validation.into_iter().collect())
        }
        None => None,
    };
    let entries: Vec<usize> = dataset
        .entries()
        .iter()
        .enumerate()
        .filter(|(i, e)| {
            group.is_none_or(|g| e.scene.source.group == g)
                && held.as_ref().is_none_or(|h| h.contains(i))
        })
        .map(|(i, _)| i)
        .collect();
    if entries.is_empty() {
        anyhow::bail!(
            "no scene of the dataset is selected (group {group:?}, validation of {validation_of:?})"
        );
    }
    Ok(entries)
}

impl EvalArgs {
    /// Whether it runs the candle model (and so wants the malloc setting of `main`).
    pub(crate) fn runs_model(&self) -> bool {
        self.planner == "model"
    }
}

fn required<'a>(value: &'a Option<PathBuf>, flag: &str, planner: &str) -> Result<&'a PathBuf> {
    value
        .as_ref()
        .with_context(|| format!("eval-planner {planner} needs {flag}"))
}

pub(crate) fn eval_planner(args: EvalArgs) -> Result<()> {
    let mut inputs: Vec<(&str, &Path)> =
        vec![("--dataset", &args.dataset), ("--config", &args.config)];
    inputs.extend(crate::util::given(&[
        ("--checkpoint", &args.checkpoint),
        ("--table", &args.table),
        ("--vocab", &args.vocab),
        ("--sensor", &args.sensor),
        ("--validation-of", &args.validation_of),
    ]));
    let derived = ["csv", "md", "groups.csv"].map(|e| args.json.with_extension(e));
    let mut outputs: Vec<(&str, &Path)> = vec![("--json", &args.json)];
    outputs.extend(derived.iter().map(|p| ("--json (beside it)", p.as_path())));
    prepare_outputs(&inputs, &outputs)?;
    let config = load_config(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let name = match &args.validation_of {
        Some(config) => format!(
            "{} (validation of {})",
            args.dataset.display(),
            config.display()
        ),
        None => args.dataset.display().to_string(),
    };
    let group = args.group.as_deref();
    let traffic = ztrs_eval::Traffic::by_name(&args.agents)
        .with_context(|| format!("--agents {}: expected log-replay or idm", args.agents))?;
    let groups = if args.two_stage {
        if group.is_some() || args.validation_of.is_some() {
            anyhow::bail!(
                "--two-stage scores whole groups of a long-tail dataset: drop --group and --validation-of"
            );
        }
        let groups = ztrs_longtail::two_stage_groups(&dataset)?;
        if groups.is_empty() {
            anyhow::bail!(
                "{}: no long-tail scene in this dataset (make one with `cargo xtask make-longtail`)",
                args.dataset.display()
            );
        }
        Some(groups)
    } else {
        None
    };
    let indices: Vec<usize> = match &groups {
        Some(groups) => groups
            .iter()
            .flat_map(|g| std::iter::once(g.stage1).chain(g.stage2.iter().copied()))
            .collect(),
        None => selected_entries(&dataset, group, args.validation_of.as_deref())?,
    };
    let entries: Vec<&DatasetEntry> = indices.iter().map(|&i| &dataset.entries()[i]).collect();
    let mode = EvalMode { traffic, groups };
    if args.pictures.is_some() && args.planner != "model" {
        anyhow::bail!(
            "--pictures draws what a trained checkpoint thinks: use it with `eval-planner model`"
        );
    }
    let start = std::time::Instant::now();
    let (Evaluation { report, rows, .. }, two_stage) = match args.planner.as_str() {
        "model" => {
            let path = required(&args.checkpoint, "--checkpoint", "model")?;
            let mut model = ztrs_model::Model::load(
                path,
                ztrs_model::Weights::Constant,
                &candle_core::Device::Cpu,
            )?;
            if let Some(vocab_path) = &args.vocab {
                // Inference over another vocabulary than the one trained on.
                model = model.with_vocabulary(&ztrs_vocab::Vocabulary::load_npy(vocab_path)?)?;
            }
            let frames = crate::sensor::SensorFrames::for_checkpoint(
                args.sensor.as_deref(),
                path,
                model.config(),
            )?;
            let (selection, suffix) = match args.select.as_str() {
                "policy" => (ztrs_model::Selection::Policy, " (policy head alone)"),
                _ => (ztrs_model::Selection::Fused, ""),
            };
            let planner = ztrs_epo::LearnedPlanner::new(
                &format!(
                    "model {}{suffix}{}",
                    path.display(),
                    args.vocab
                        .as_ref()
                        .map(|v| format!(" over {}", v.display()))
                        .unwrap_or_default()
                ),
                &model,
                &frames,
            )?
            .with_selection(selection);
            // Every frame the protocol will plan, chosen ahead in batches.
            let frames_to_plan = ztrs_epo::frames::planned_frames(entries.iter().copied());
            let table = args
                .table
                .as_ref()
                .map(|p| ztrs_rewards::RewardTable::open(p, ztrs_rewards::Verify::Header))
                .transpose()?;
            if let Some(table) = &table {
                crate::show_plan::check_table(table, &model, path)?;
            }
            let bar = progress(frames_to_plan.len() as u64, "model inference");
            planner.precompute(&frames_to_plan, args.batch, &|n| bar.inc(n as u64))?;
            bar.finish_and_clear();
            let evaluation = run_eval(&planner, &dataset, &indices, &name, &config, &mode)?;
            if let Some(dir) = &args.pictures {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("{}: cannot create folder", dir.display()))?;
                let mut worst: Vec<&ztrs_eval::SceneRow> = evaluation.0.rows.iter().collect();
                worst.sort_by(|a, b| a.epdms.total_cmp(&b.epdms).then(a.id.cmp(&b.id)));
                let pictures = crate::show_plan::PlanPictures {
                    model: &model,
                    frames: &frames,
                    table: table.as_ref(),
                    top: 64,
                    size: 800,
                };
                for (rank, row) in worst.iter().take(args.worst).enumerate() {
                    let scene = dataset
                        .get(&row.id)
                        .with_context(|| format!("scene {} vanished", row.id))?;
                    let file = format!(
                        "{:02}-epdms-{:.3}-{}.png",
                        rank + 1,
                        row.epdms,
                        row.id.replace(['/', ' '], "_")
                    );
                    let scores: Vec<String> = Column::ALL
                        .iter()
                        .filter_map(|c| {
                            row.value(*c)
                                .map(|v| format!("{} {v:.2}", c.key().to_uppercase()))
                        })
                        .collect();
                    let line = format!(
                        "EVALUATION (NO HUMAN FILTER): {}  EPDMS {:.3}",
                        scores.join("  "),
                        row.epdms
                    );
                    pictures.draw(scene, &dir.join(file), Some(line))?;
                }
                println!(
                    "wrote {} pictures of the worst scenes to {}",
                    worst.len().min(args.worst),
                    dir.display()
                );
            }
            evaluation
        }
        "oracle" => {
            let table_path = required(&args.table, "--table", "oracle")?;
            let vocab_path = required(&args.vocab, "--vocab", "oracle")?;
            let table = ztrs_rewards::RewardTable::open(table_path, ztrs_rewards::Verify::Header)?;
            let vocabulary = ztrs_vocab::Vocabulary::load_npy(vocab_path)?;
            let planner = ztrs_eval::Oracle::new(&table, &vocabulary)?
                .named(&format!("oracle {}", vocab_path.display()));
            run_eval(&planner, &dataset, &indices, &name, &config, &mode)?
        }
        "random-entry" => {
            let vocab_path = required(&args.vocab, "--vocab", "random-entry")?;
            let vocabulary = ztrs_vocab::Vocabulary::load_npy(vocab_path)?;
            let planner = ztrs_eval::RandomEntry::new(&vocabulary, args.seed).named(&format!(
                "random-entry {} seed {}",
                vocab_path.display(),
                args.seed
            ));
            run_eval(&planner, &dataset, &indices, &name, &config, &mode)?
        }
        other => {
            let planner = ztrs_eval::planner_by_name(other, &config)?;
            run_eval(planner.as_ref(), &dataset, &indices, &name, &config, &mode)?
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    match &two_stage {
        None => write_json(&args.json, &report)?,
        Some(two) => {
            #[derive(serde::Serialize)]
            struct WithTwoStage<'a> {
                #[serde(flatten)]
                report: &'a ztrs_eval::Report,
                agents: &'a str,
                two_stage: &'a ztrs_eval::TwoStageReport,
            }
            write_json(
                &args.json,
                &WithTwoStage {
                    report: &report,
                    agents: &args.agents,
                    two_stage: &two.report,
                },
            )?;
            let groups_path = args.json.with_extension("groups.csv");
            ztrs_scene::write_atomically(&groups_path, two_stage_csv(&two.rows).as_bytes())?;
            print_two_stage(&two.report);
            println!("wrote {}", groups_path.display());
        }
    }
    let csv_path = args.json.with_extension("csv");
    ztrs_scene::write_atomically(&csv_path, rows_csv(&rows).as_bytes())?;
    let md_path = args.json.with_extension("md");
    ztrs_scene::write_atomically(
        &md_path,
        reports_markdown(std::slice::from_ref(&report)).as_bytes(),
    )?;
    println!(
        "{}: {} scenes ({} skipped), EPDMS {:.4} in {seconds:.1} s ({:.1} scenes/s)",
        report.planner,
        report.scenes,
        report.skipped_total(),
        report.epdms,
        (report.scenes + report.skipped_total()) as f64 / seconds.max(1e-9)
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
    println!(
        "wrote {}, {} and {}",
        args.json.display(),
        csv_path.display(),
        md_path.display()
    );
    Ok(())
}

/// One line per two-stage group: id, kind, stage-1 score, weighted stage-2 score, G, stage-2 rows.
fn two_stage_csv(rows: &[ztrs_eval::TwoStageRow]) -> String {
    let mut out = String::from("id,kind,stage1,stage2,epdms,stage2_rows\n");
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{:.6},{:.6},{:.6},{}",
            r.id, r.kind, r.stage1, r.stage2, r.epdms, r.stage2_rows
        );
    }
    out
}

fn print_two_stage(report: &ztrs_eval::TwoStageReport) {
    println!(
        "  two-stage: {:<18} {:>6} {:>7} {:>7} {:>7} {:>7}",
        "kind", "groups", "invalid", "stage1", "stage2", "epdms"
    );
    let line = |name: &str, s: &ztrs_eval::TwoStageSummary| {
        println!(
            "  two-stage: {name:<18} {:>6} {:>7} {:>7.4} {:>7.4} {:>7.4}",
            s.groups,
            s.invalid,
            s.stage1.epdms,
            s.stage2.epdms,
            s.epdms.unwrap_or(f64::NAN)
        );
    };
    for (kind, s) in &report.kinds {
        line(kind, s);
    }
    line("all", &report.overall);
}

/// Reports side by side: one table over all scenes, then one per data group, each a row per report
/// (EPDMS and every sub-score; `-` where a report has no value, EC included when no scene had a
/// previous frame).
pub(crate) fn reports_markdown(reports: &[ztrs_eval::Report]) -> String {
    let mut md = String::new();
    let table = |md: &mut String, title: &str, rows: &[(&str, &str, Summary)]| {
        let _ = writeln!(md, "### {title}\n");
        md.push_str("| planner | dataset | scenes | EPDMS |");
        for c in Column::ALL {
            let _ = write!(md, " {} |", c.key().to_uppercase());
        }
        md.push_str("\n|---|---|---|---|");
        for _ in Column::ALL {
            md.push_str("---|");
        }
        md.push('\n');
        for (planner, dataset, s) in rows {
            let _ = write!(
                md,
                "| {planner} | {dataset} | {} | {:.4} |",
                s.scenes, s.epdms
            );
            for c in Column::ALL {
                match s.mean(c) {
                    Some(v) => {
                        let _ = write!(md, " {v:.3} |");
                    }
                    None => md.push_str(" - |"),
                }
            }
            md.push('\n');
        }
        md.push('\n');
    };
    let all: Vec<(&str, &str, Summary)> = reports
        .iter()
        .map(|r| (r.planner.as_str(), r.dataset.as_str(), r.overall()))
        .collect();
    table(&mut md, "All scenes", &all);
    let groups: std::collections::BTreeSet<&String> =
        reports.iter().flat_map(|r| r.groups.keys()).collect();
    for group in groups {
        let rows: Vec<(&str, &str, Summary)> = reports
            .iter()
            .filter_map(|r| {
                r.groups
                    .get(group)
                    .map(|s| (r.planner.as_str(), r.dataset.as_str(), s.clone()))
            })
            .collect();
        table(&mut md, group, &rows);
    }
    md
}

#[derive(clap::Args)]
pub(crate) struct CompareArgs {
    /// `eval-planner` JSON reports.
    #[arg(required_unless_present = "spec", conflicts_with = "spec")]
    reports: Vec<PathBuf>,
    /// A results spec (`xtask/configs/results/*.toml`): labelled reports, run folders, extra tables,
    /// learning curves and included prose, made into one document (docs/results.md).
    #[arg(long, requires = "out")]
    spec: Option<PathBuf>,
    /// Where to write the Markdown (printed as well without `--spec`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `cargo xtask compare-planners`: reports side by side in Markdown, or the document of a spec.
pub(crate) fn compare_planners(args: CompareArgs) -> Result<()> {
    if let Some(out) = &args.out {
        let mut inputs: Vec<(&str, &Path)> = args
            .reports
            .iter()
            .map(|p| ("reports", p.as_path()))
            .collect();
        inputs.extend(crate::util::given(&[("--spec", &args.spec)]));
        prepare_outputs(&inputs, &[("--out", out)])?;
    }
    if let (Some(spec), Some(out)) = (&args.spec, &args.out) {
        let md = crate::results::document(spec, out)?;
        ztrs_scene::write_atomically(out, md.as_bytes())?;
        println!("wrote {}", out.display());
        return Ok(());
    }
    let reports = args
        .reports
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            serde_json::from_str::<ztrs_eval::Report>(&text)
                .with_context(|| format!("{}: not an eval-planner report", path.display()))
        })
        .collect::<Result<Vec<_>>>()?;
    let md = reports_markdown(&reports);
    print!("{md}");
    if let Some(out) = &args.out {
        ztrs_scene::write_atomically(out, md.as_bytes())?;
        println!("wrote {}", out.display());
    }
    Ok(())
}
