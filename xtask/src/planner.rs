//! `cargo xtask plan-reference`, `eval-planner` and `compare-planners`: their flags, and the calls of
//! `ztrs_agent::plan_reference`, `ztrs_agent::eval_planner` and `ztrs_report::compare`.

use crate::util::{Bars, prepare_outputs};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use ztrs_agent::{EvalPlannerOptions, PlanReferenceOptions, PlannerName, Selection};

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

pub(crate) fn plan_reference(args: PlanArgs) -> Result<()> {
    let options = PlanReferenceOptions {
        dataset: args.dataset,
        out: args.out,
        force: args.force,
        config: args.config,
    };
    // --out may be --dataset (the file is read whole, then replaced atomically); not the summary.
    prepare_outputs(
        &[
            ("--config", &options.config),
            ("--dataset", &options.dataset),
        ],
        &[("--out (summary)", &options.summary_path())],
    )?;
    prepare_outputs(&[("--config", &options.config)], &[("--out", &options.out)])?;
    println!("{}", ztrs_agent::plan_reference(&options, &Bars)?);
    Ok(())
}

#[derive(clap::Args)]
pub(crate) struct EvalArgs {
    /// The planner: `pdm-closed`, `human` (the recorded future), `constant-velocity`, `model` (a trained
    /// checkpoint, `--checkpoint`), `oracle` (the best-reward entry of `--table` over `--vocab`) or
    /// `random-entry` (an entry of `--vocab` drawn per frame with `--seed`).
    #[arg(value_parser = PlannerName::NAMES)]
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
    #[arg(long, default_value = "fused", value_parser = Selection::NAMES)]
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

impl EvalArgs {
    /// Whether it runs the candle model (and so wants the malloc setting of `main`).
    pub(crate) fn runs_model(&self) -> bool {
        self.planner == "model"
    }

    fn options(self) -> Result<EvalPlannerOptions> {
        Ok(EvalPlannerOptions {
            planner: PlannerName::by_name(&self.planner)
                .with_context(|| format!("unknown planner {}", self.planner))?,
            dataset: self.dataset,
            json: self.json,
            group: self.group,
            validation_of: self.validation_of,
            config: self.config,
            checkpoint: self.checkpoint,
            sensor: self.sensor,
            select: Selection::by_name(&self.select)
                .with_context(|| format!("--select {}: expected fused or policy", self.select))?,
            batch: self.batch,
            table: self.table,
            vocab: self.vocab,
            seed: self.seed,
            pictures: self.pictures,
            worst: self.worst,
            agents: ztrs_eval::Traffic::by_name(&self.agents)
                .with_context(|| format!("--agents {}: expected log-replay or idm", self.agents))?,
            two_stage: self.two_stage,
        })
    }
}

pub(crate) fn eval_planner(args: EvalArgs) -> Result<()> {
    let options = args.options()?;
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--dataset", &options.dataset),
        ("--config", &options.config),
    ];
    inputs.extend(crate::util::given(&[
        ("--checkpoint", &options.checkpoint),
        ("--table", &options.table),
        ("--vocab", &options.vocab),
        ("--sensor", &options.sensor),
        ("--validation-of", &options.validation_of),
    ]));
    let derived = options.derived_outputs();
    let mut outputs: Vec<(&str, &Path)> = vec![("--json", &options.json)];
    outputs.extend(derived.iter().map(|p| ("--json (beside it)", p.as_path())));
    prepare_outputs(&inputs, &outputs)?;
    println!("{}", ztrs_agent::eval_planner(&options, &Bars)?);
    Ok(())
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

/// `cargo xtask compare-planners`: reports side by side in Markdown, or the document of a spec
/// (`ztrs_report::compare`).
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
    let options = match (args.spec, args.out) {
        (Some(spec), Some(out)) => ztrs_report::CompareOptions::Spec { spec, out },
        (_, out) => ztrs_report::CompareOptions::Reports {
            reports: args.reports,
            out,
        },
    };
    print!("{}", ztrs_report::compare(&options)?);
    Ok(())
}
