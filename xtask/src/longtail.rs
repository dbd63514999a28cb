//! `cargo xtask make-longtail`: long-tail scenes made from a dataset of recorded ones, with every
//! frame's PDM-Closed reference plan, and their summary (JSON and Markdown); the generation, the
//! summary and the report are `ztrs_agent::make_longtail`'s.

use crate::util::{Bars, prepare_outputs};
use anyhow::Result;
use std::path::PathBuf;
use ztrs_longtail::command::Invocation;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The dataset of recorded scenes to start from (`cargo xtask import`).
    #[arg(long)]
    dataset: PathBuf,
    /// The long-tail dataset to write; its summary goes beside it (`.summary.json`, `.summary.md`).
    #[arg(long)]
    out: PathBuf,
    /// The seed of every draw (kinds, distances, speeds).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The generator's settings (the mix of kinds, the follow-up perturbations).
    #[arg(long, default_value = "xtask/configs/longtail.toml")]
    config: PathBuf,
    /// Only the validation scenes of this training config (its `[validation]` split of the dataset).
    #[arg(long)]
    validation_of: Option<PathBuf>,
    /// Only scenes of this data group (`sind`, `ngsim`, ...).
    #[arg(long)]
    group: Option<String>,
    /// PDM-Closed settings for the reference plans.
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    planner: PathBuf,
}

/// `cargo xtask make-longtail`.
pub(crate) fn run(args: Args) -> Result<()> {
    let run = Invocation {
        dataset: args.dataset,
        out: args.out,
        seed: args.seed,
        config: args.config,
    };
    let (json, md) = run.summary_paths();
    let mut inputs: Vec<(&str, &std::path::Path)> = vec![
        ("--dataset", &run.dataset),
        ("--config", &run.config),
        ("--planner", &args.planner),
    ];
    inputs.extend(crate::util::given(&[(
        "--validation-of",
        &args.validation_of,
    )]));
    prepare_outputs(
        &inputs,
        &[
            ("--out", &run.out),
            ("--out (summary)", &json),
            ("--out (summary)", &md),
        ],
    )?;
    let options = ztrs_agent::LongtailOptions {
        run,
        validation_of: args.validation_of,
        group: args.group,
        planner: args.planner,
    };
    println!("{}", ztrs_agent::make_longtail(&options, &Bars)?);
    Ok(())
}
