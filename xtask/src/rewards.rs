//! `cargo xtask precompute-rewards` and `cargo xtask merge-rewards`: the flags, turned into
//! `ztrs_rewards::command`'s settings (the settings file, the summary beside the table and the printed
//! report are that module's; the scoring, the format, resumption and merging are `ztrs-rewards`').

use crate::util::{Bars, prepare_outputs};
use anyhow::Result;
use std::path::{Path, PathBuf};
use ztrs_rewards::Shard;
use ztrs_rewards::command::{
    DEFAULT_CONFIG, Settings, merge_shards, precompute_files, summary_paths,
};
use ztrs_scene::files::with_suffix;

#[derive(clap::Args)]
pub(crate) struct PrecomputeArgs {
    /// The dataset (scenes with reference plans: `cargo xtask plan-reference` first).
    #[arg(long)]
    dataset: PathBuf,
    /// The vocabulary (`.npy`, N × 40 × 3).
    #[arg(long)]
    vocab: PathBuf,
    /// The table to write (a shard writes its part; join them with `merge-rewards`).
    #[arg(long)]
    out: PathBuf,
    /// Compute only shard i of n (`i/n`, 0-based).
    #[arg(long, default_value = "0/1")]
    shard: String,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = crate::util::parse_threads)]
    threads: Option<usize>,
    /// Settings (TOML).
    #[arg(long, default_value = DEFAULT_CONFIG)]
    config: PathBuf,
}

#[derive(clap::Args)]
pub(crate) struct MergeArgs {
    /// The shard tables (any order).
    #[arg(long, num_args = 1.., required = true)]
    shards: Vec<PathBuf>,
    /// The merged table.
    #[arg(long)]
    out: PathBuf,
}

/// `cargo xtask precompute-rewards`.
pub(crate) fn precompute(args: PrecomputeArgs) -> Result<()> {
    let out = &args.out;
    let (json, md) = summary_paths(out);
    prepare_outputs(
        &[
            ("--dataset", &args.dataset),
            ("--vocab", &args.vocab),
            ("--config", &args.config),
        ],
        &[
            ("--out", out),
            ("--out (.partial)", &with_suffix(out, ".partial")),
            ("--out (.journal)", &with_suffix(out, ".journal")),
            ("--out (summary)", &json),
            ("--out (summary)", &md),
        ],
    )?;
    let settings = Settings {
        shard: Shard::parse(&args.shard)?,
        threads: args.threads,
        config: args.config.clone(),
    };
    let written = precompute_files(&args.dataset, &args.vocab, out, &settings, &Bars)?;
    println!("{written}");
    Ok(())
}

/// `cargo xtask merge-rewards`.
pub(crate) fn merge(args: MergeArgs) -> Result<()> {
    let inputs: Vec<(&str, &Path)> = args
        .shards
        .iter()
        .map(|s| ("--shards", s.as_path()))
        .collect();
    prepare_outputs(&inputs, &[("--out", &args.out)])?;
    println!("{}", merge_shards(&args.shards, &args.out)?);
    Ok(())
}
