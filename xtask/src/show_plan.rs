//! `cargo xtask show-plan --checkpoint <file> --dataset <file> --id <scene> --out <png> [--table <rwd>]`:
//! what the scorer thinks of one scene (`ztrs_agent::PlanPictures`, whose module doc says what the
//! picture shows). `eval-planner model --pictures <dir> --worst 20` draws these for the scenes where
//! the model scores worst.

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The checkpoint (`cargo xtask train`).
    #[arg(long)]
    checkpoint: PathBuf,
    /// The dataset.
    #[arg(long)]
    dataset: PathBuf,
    /// The scene id (`cargo xtask show-scene --list` lists them).
    #[arg(long)]
    id: String,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// A reward table of the checkpoint's vocabulary: the right panel shows the true rewards.
    #[arg(long)]
    table: Option<PathBuf>,
    /// Camera settings (default: those the checkpoint records, else xtask/configs/sensor.toml), the
    /// views rescaled to the checkpoint's input.
    #[arg(long)]
    sensor: Option<PathBuf>,
    /// Candidates drawn.
    #[arg(long, default_value_t = 64)]
    top: usize,
    /// Side of each panel, pixels.
    #[arg(long, default_value_t = 800)]
    size: u32,
}

pub(crate) fn run(args: Args) -> Result<()> {
    crate::util::prepare_outputs(
        &[
            ("--dataset", &args.dataset),
            ("--checkpoint", &args.checkpoint),
        ],
        &[("--out", &args.out)],
    )?;
    ztrs_agent::pictures::show_plan(&ztrs_agent::pictures::ShowPlanOptions {
        checkpoint: args.checkpoint,
        dataset: args.dataset,
        id: args.id,
        out: args.out.clone(),
        table: args.table,
        sensor: args.sensor,
        top: args.top,
        size: args.size,
    })?;
    println!("wrote {}", args.out.display());
    Ok(())
}
