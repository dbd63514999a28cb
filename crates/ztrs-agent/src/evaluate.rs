//! `eval-planner`: a planner, named as on the command line, scored over a dataset by the evaluation
//! protocol of `ztrs-eval`, its report written as JSON (the [`ztrs_eval::ReportFile`] schema), the
//! per-scene rows as CSV, a Markdown table, and with two-stage scoring the per-group CSV; a model can
//! also draw its worst scenes ([`crate::PlanPictures`]).

use crate::planners::{self, PlannerName, Selection};
use crate::{Error, PlanPictures, Result, SensorFrames};
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_eval::{Column, Evaluation, Report, ReportFile, Scope, TwoStageEvaluation};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Dataset, DatasetEntry, Progress};

/// What `eval-planner` is asked: its flags, typed (with the `cli` feature, parsed by clap).
#[derive(Clone, Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct EvalPlannerOptions {
    /// The planner: `pdm-closed`, `human` (the recorded future), `constant-velocity`, `model` (a trained
    /// checkpoint, `--checkpoint`), `oracle` (the best-reward entry of `--table` over `--vocab`),
    /// `oracle-eval` (the entry of `--vocab` the evaluation scores best, per frame: the protocol's own
    /// ceiling) or `random-entry` (an entry of `--vocab` drawn per frame with `--seed`).
    #[cfg_attr(feature = "cli", arg(value_parser = crate::cli::named(&PlannerName::NAMES, PlannerName::by_name)))]
    pub planner: PlannerName,
    /// The dataset (with reference plans: run `cargo xtask plan-reference` first).
    #[cfg_attr(feature = "cli", arg(long))]
    pub dataset: PathBuf,
    /// The JSON report; per-scene rows go to the same path with `.csv`, a Markdown table with `.md`.
    #[cfg_attr(feature = "cli", arg(long))]
    pub json: PathBuf,
    /// Only scenes whose group is this (`sind`, `ngsim`, `sumo`, `conformance`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub group: Option<String>,
    /// Only the validation scenes of this training config (`xtask/configs/train/*.toml`: its
    /// `[validation]` split of this dataset), so that every planner is scored where the runs validated.
    #[cfg_attr(feature = "cli", arg(long))]
    pub validation_of: Option<PathBuf>,
    /// Only the scenes of one part of this split (`xtask/configs/splits/*.toml`: `--part`), the
    /// report's intervals resampling its units (recordings, files, shared traffic).
    #[cfg_attr(feature = "cli", arg(long, conflicts_with = "validation_of"))]
    pub split: Option<PathBuf>,
    /// With `--split`: the part scored (`train`, `select`, `test`).
    #[cfg_attr(feature = "cli", arg(long, default_value = "test", requires = "split", value_parser = crate::cli::named(&ztrs_eval::Part::NAMES, ztrs_eval::Part::by_name)))]
    pub part: ztrs_eval::Part,
    /// With `--split`: every scene of the part (`all`) or NAVSIM's challenging ones (`challenging`:
    /// those constant velocity does not solve above 0.8 and the human solves at 0.8 or more).
    #[cfg_attr(feature = "cli", arg(long, default_value = "all", requires = "split", value_parser = crate::cli::named(&ztrs_eval::Subset::NAMES, ztrs_eval::Subset::by_name)))]
    pub subset: ztrs_eval::Subset,
    /// With `--split`: at most this many scenes, spread evenly over the part (default: all of them).
    #[cfg_attr(feature = "cli", arg(long, requires = "split"))]
    pub max_scenes: Option<usize>,
    /// PDM-Closed settings for scenes that have no reference plan yet (planned on the fly).
    #[cfg_attr(feature = "cli", arg(long, default_value = crate::PDM_CLOSED_CONFIG))]
    pub config: PathBuf,
    /// `model`: the checkpoint (`cargo xtask train`; it carries its config and vocabulary).
    #[cfg_attr(feature = "cli", arg(long))]
    pub checkpoint: Option<PathBuf>,
    /// `model`: camera settings (default: those the checkpoint records, else
    /// xtask/configs/sensor.toml), the views rescaled to the checkpoint's input size.
    #[cfg_attr(feature = "cli", arg(long))]
    pub sensor: Option<PathBuf>,
    /// `model`: how the plan is picked: `fused` (the reference's fusion of the policy and the scoring
    /// heads) or `policy` (the policy head alone: what the training method taught).
    #[cfg_attr(feature = "cli", arg(long, default_value = "fused", value_parser = crate::cli::named(&Selection::NAMES, Selection::by_name)))]
    pub select: Selection,
    /// `model`: frames per forward pass.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 16))]
    pub batch: usize,
    /// `oracle`: the reward table (`model` with `--pictures`: the table the pictures take true rewards from).
    #[cfg_attr(feature = "cli", arg(long))]
    pub table: Option<PathBuf>,
    /// `oracle`, `oracle-eval`, `random-entry`: the vocabulary (for `oracle`, the table's); `model`:
    /// score this vocabulary instead of the one the checkpoint was trained on.
    #[cfg_attr(feature = "cli", arg(long))]
    pub vocab: Option<PathBuf>,
    /// `random-entry`: the seed.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 0))]
    pub seed: u64,
    /// `model`: write `cargo xtask show-plan` pictures of the worst scenes into this folder (with
    /// `--table`, the true rewards beside the model's scores).
    #[cfg_attr(feature = "cli", arg(long))]
    pub pictures: Option<PathBuf>,
    /// With `--pictures`: how many of the worst scenes (lowest EPDMS, then id).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 20))]
    pub worst: usize,
    /// What the other road users do: `log-replay` (their recording) or `idm` (vehicles react to the
    /// ego along their recorded paths; objects a long-tail edit inserted keep their scripts).
    #[cfg_attr(feature = "cli", arg(long, default_value = "log-replay", value_parser = crate::cli::named(&ztrs_eval::Traffic::NAMES, ztrs_eval::Traffic::by_name)))]
    pub agents: ztrs_eval::Traffic,
    /// Two-stage scoring of a long-tail dataset (`cargo xtask make-longtail`): stage-1 scenes and
    /// their follow-ups 4 s later, aggregated as shared/specs/epdms.md 5.5 says; the JSON gains
    /// `two_stage` (overall and per kind of hazard).
    #[cfg_attr(feature = "cli", arg(long))]
    pub two_stage: bool,
}

/// What `eval-planner` did; its `Display` is what the command prints.
#[derive(Clone, Debug)]
pub struct EvalPlannerReport {
    /// The report (of the stage-1 scenes with two-stage scoring).
    pub report: Report,
    /// The two-stage aggregate, when asked.
    pub two_stage: Option<ztrs_eval::TwoStageReport>,
    /// Wall-clock seconds of the evaluation.
    pub seconds: f64,
    /// Pictures drawn: how many, and where.
    pub pictures: Option<(usize, PathBuf)>,
    /// The files written: JSON, CSV, Markdown, and the per-group CSV of two-stage scoring.
    pub json: PathBuf,
    /// The per-scene CSV.
    pub csv: PathBuf,
    /// The Markdown table.
    pub md: PathBuf,
    /// The per-group CSV (two-stage scoring).
    pub groups_csv: Option<PathBuf>,
}

impl EvalPlannerOptions {
    /// The files written beside `json`: `.csv`, `.md`, `.groups.csv`.
    #[must_use]
    pub fn derived_outputs(&self) -> [PathBuf; 3] {
        ["csv", "md", "groups.csv"].map(|e| self.json.with_extension(e))
    }
}

fn required<'a>(value: &'a Option<PathBuf>, flag: &str, planner: PlannerName) -> Result<&'a Path> {
    value
        .as_deref()
        .ok_or_else(|| Error::Usage(format!("eval-planner {} needs {flag}", planner.name())))
}

/// The scope of the evaluation: two-stage groups, a split's part, or the selected entries; with a
/// split, the split and what the report's `split` says of it.
fn scope(
    options: &EvalPlannerOptions,
    dataset: &Dataset,
    config: &PdmClosedConfig,
    progress: &dyn Progress,
) -> Result<(Scope, Option<(ztrs_eval::Split, ztrs_eval::SplitScope)>)> {
    if !options.two_stage {
        if let Some(path) = &options.split {
            let split = ztrs_eval::Split::parse(&ztrs_scene::files::read_text(path)?, path)?;
            let choice = ztrs_eval::PartChoice {
                part: options.part,
                group: options.group.as_deref(),
                subset: options.subset,
                max_scenes: options.max_scenes,
            };
            let (entries, part_scenes) = ztrs_eval::part_entries(
                &split,
                dataset,
                &choice,
                config,
                options.agents,
                progress,
            )?;
            let about = ztrs_eval::SplitScope {
                file: path.clone(),
                part: options.part,
                subset: options.subset,
                part_scenes,
                max_scenes: options.max_scenes,
            };
            return Ok((Scope::Entries(entries), Some((split, about))));
        }
        let entries = planners::selected_entries(
            dataset,
            options.group.as_deref(),
            options.validation_of.as_deref(),
        )?;
        return Ok((Scope::Entries(entries), None));
    }
    if options.group.is_some() || options.validation_of.is_some() || options.split.is_some() {
        return Err(Error::Usage(
            "--two-stage scores whole groups of a long-tail dataset: drop --group, --validation-of \
             and --split"
                .into(),
        ));
    }
    let groups = ztrs_longtail::two_stage_groups(dataset)?;
    if groups.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no long-tail scene in this dataset (make one with `cargo xtask make-longtail`)",
            options.dataset.display()
        )));
    }
    Ok((Scope::TwoStage(groups), None))
}

type Scored = (Evaluation, Option<TwoStageEvaluation>);

/// Runs `eval-planner` (module doc): loads the inputs, scores, writes the files.
///
/// # Errors
/// [`Error::Usage`] for flags that do not fit the planner; the inputs' and the protocol's errors.
pub fn eval_planner(
    options: &EvalPlannerOptions,
    progress: &dyn Progress,
) -> Result<EvalPlannerReport> {
    let config = planners::pdm_config(&options.config)?;
    let dataset = Dataset::load(&options.dataset)?;
    let name = match (&options.validation_of, &options.split) {
        (Some(config), _) => format!(
            "{} (validation of {})",
            options.dataset.display(),
            config.display()
        ),
        (None, Some(split)) => format!(
            "{} ({} of {}{})",
            options.dataset.display(),
            options.part,
            split.display(),
            match options.subset {
                ztrs_eval::Subset::All => String::new(),
                subset => format!(", {}", subset.name()),
            }
        ),
        (None, None) => options.dataset.display().to_string(),
    };
    let (scope, split) = scope(options, &dataset, &config, progress)?;
    if options.pictures.is_some() && options.planner != PlannerName::Model {
        return Err(Error::Usage(
            "--pictures draws what a trained checkpoint thinks: use it with `eval-planner model`"
                .into(),
        ));
    }
    let run = Run {
        options,
        dataset: &dataset,
        scope: &scope,
        name: &name,
        config: &config,
        progress,
    };
    let start = std::time::Instant::now();
    let mut pictures = None;
    let (evaluation, two_stage) = match options.planner {
        PlannerName::Model => run.model(&mut pictures)?,
        PlannerName::Oracle => {
            let table_path = required(&options.table, "--table", options.planner)?;
            let vocab_path = required(&options.vocab, "--vocab", options.planner)?;
            let table = ztrs_rewards::RewardTable::open(table_path, ztrs_rewards::Verify::Header)?;
            let vocabulary = ztrs_vocab::Vocabulary::load_npy(vocab_path)?;
            let planner = ztrs_eval::Oracle::new(&table, &vocabulary)?
                .named(&format!("oracle {}", vocab_path.display()));
            run.score(&planner)?
        }
        PlannerName::OracleEval => {
            let vocab_path = required(&options.vocab, "--vocab", options.planner)?;
            let vocabulary = ztrs_vocab::Vocabulary::load_npy(vocab_path)?;
            let planner = ztrs_eval::EvalOracle::new(&vocabulary)
                .named(&format!("oracle-eval {}", vocab_path.display()));
            run.score(&planner)?
        }
        PlannerName::RandomEntry => {
            let vocab_path = required(&options.vocab, "--vocab", options.planner)?;
            let vocabulary = ztrs_vocab::Vocabulary::load_npy(vocab_path)?;
            let planner = ztrs_eval::RandomEntry::new(&vocabulary, options.seed).named(&format!(
                "random-entry {} seed {}",
                vocab_path.display(),
                options.seed
            ));
            run.score(&planner)?
        }
        rule => {
            let planner = ztrs_eval::planner_by_name(rule.name(), &config)?;
            run.score(planner.as_ref())?
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let Evaluation { report, rows, .. } = match &split {
        Some((split, _)) => ztrs_eval::with_units(evaluation, split, &dataset),
        None => evaluation,
    };
    let [csv, md, groups] = options.derived_outputs();
    let file = ReportFile {
        split: split.map(|(_, about)| about),
        report,
        agents: two_stage
            .as_ref()
            .map(|_| options.agents.name().to_string()),
        two_stage: two_stage.as_ref().map(|t| t.report.clone()),
    };
    ztrs_scene::files::write_json(&options.json, &file)?;
    let groups_csv = match &two_stage {
        Some(two) => {
            ztrs_scene::write_atomically(&groups, ztrs_eval::two_stage_csv(&two.rows).as_bytes())?;
            Some(groups)
        }
        None => None,
    };
    ztrs_scene::write_atomically(&csv, ztrs_eval::rows_csv(&rows).as_bytes())?;
    let report = file.report;
    ztrs_scene::write_atomically(
        &md,
        ztrs_report::reports_markdown(std::slice::from_ref(&report)).as_bytes(),
    )?;
    Ok(EvalPlannerReport {
        report,
        two_stage: file.two_stage,
        seconds,
        pictures,
        json: options.json.clone(),
        csv,
        md,
        groups_csv,
    })
}

/// One evaluation's inputs.
struct Run<'a> {
    options: &'a EvalPlannerOptions,
    dataset: &'a Dataset,
    scope: &'a Scope,
    name: &'a str,
    config: &'a PdmClosedConfig,
    progress: &'a dyn Progress,
}

impl Run<'_> {
    fn score(&self, planner: &dyn ztrs_eval::Planner) -> Result<Scored> {
        Ok(ztrs_eval::evaluate_scope(
            planner,
            self.dataset,
            self.scope,
            self.name,
            self.config,
            self.options.agents,
            self.progress,
        )?)
    }

    /// `model`: the checkpoint as a learned planner, its frames inferred ahead in batches; the worst
    /// scenes drawn when asked.
    fn model(&self, pictures: &mut Option<(usize, PathBuf)>) -> Result<Scored> {
        let options = self.options;
        let path = required(&options.checkpoint, "--checkpoint", options.planner)?;
        let model = planners::load_model(path, options.vocab.as_deref())?;
        let frames = SensorFrames::for_checkpoint(options.sensor.as_deref(), path, model.config())?
            .with_past_of(self.dataset);
        let planner = planners::learned(
            &model,
            &frames,
            path,
            options.vocab.as_deref(),
            options.select,
        )?;
        // Every frame the protocol will plan, chosen ahead in batches.
        let indices = self.scope.indices();
        let entries: Vec<&DatasetEntry> = indices
            .iter()
            .map(|&i| &self.dataset.entries()[i])
            .collect();
        let frames_to_plan = ztrs_epo::frames::planned_frames(entries.iter().copied());
        let table = options
            .table
            .as_ref()
            .map(|p| ztrs_rewards::RewardTable::open(p, ztrs_rewards::Verify::Header))
            .transpose()?;
        if let Some(table) = &table {
            crate::check_table(table, &model, path)?;
        }
        let task = self
            .progress
            .task("model inference", frames_to_plan.len() as u64);
        planner.precompute(&frames_to_plan, options.batch, &|n| task.advance(n as u64))?;
        task.finish();
        let scored = self.score(&planner)?;
        if let Some(dir) = &options.pictures {
            let drawn = PlanPictures {
                model: &model,
                frames: &frames,
                table: table.as_ref(),
                top: 64,
                size: 800,
            };
            *pictures = Some((self.worst(&drawn, &scored.0, dir)?, dir.clone()));
        }
        Ok(scored)
    }

    /// Draws the `worst` lowest-EPDMS scenes (then by id) into `dir`; returns how many.
    fn worst(
        &self,
        pictures: &PlanPictures<'_>,
        evaluation: &Evaluation,
        dir: &Path,
    ) -> Result<usize> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut worst: Vec<&ztrs_eval::SceneRow> = evaluation.rows.iter().collect();
        worst.sort_by(|a, b| a.epdms.total_cmp(&b.epdms).then(a.id.cmp(&b.id)));
        for (rank, row) in worst.iter().take(self.options.worst).enumerate() {
            let scene = self.dataset.get(&row.id).ok_or_else(|| Error::NoScene {
                path: self.options.dataset.clone(),
                what: format!("scene {} vanished", row.id),
            })?;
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
                "EVALUATION (NAVSIM HUMAN FILTER): {}  EPDMS {:.3}",
                scores.join("  "),
                row.epdms
            );
            pictures.draw(scene, &dir.join(file), Some(line))?;
        }
        Ok(worst.len().min(self.options.worst))
    }
}

impl fmt::Display for EvalPlannerReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some((n, dir)) = &self.pictures {
            writeln!(
                f,
                "wrote {n} pictures of the worst scenes to {}",
                dir.display()
            )?;
        }
        if let (Some(two), Some(groups)) = (&self.two_stage, &self.groups_csv) {
            writeln!(f, "{two}")?;
            writeln!(f, "wrote {}", groups.display())?;
        }
        let r = &self.report;
        writeln!(
            f,
            "{}: {} scenes ({} skipped), EPDMS {:.4} (without the human filter {:.4}) in {:.1} s \
             ({:.1} scenes/s)",
            r.planner,
            r.scenes,
            r.skipped_total(),
            r.epdms,
            r.epdms_unfiltered,
            self.seconds,
            (r.scenes + r.skipped_total()) as f64 / self.seconds.max(1e-9)
        )?;
        if let Some([lo, hi]) = r.epdms_ci95 {
            writeln!(
                f,
                "  EPDMS 95 % interval [{lo:.4}, {hi:.4}] (cluster bootstrap over the scenes' units), \
                 macro over groups {:.4}",
                r.macro_epdms
            )?;
        }
        writeln!(f, "{}", ztrs_eval::summary_table(r))?;
        write!(
            f,
            "wrote {}, {} and {}",
            self.json.display(),
            self.csv.display(),
            self.md.display()
        )
    }
}
