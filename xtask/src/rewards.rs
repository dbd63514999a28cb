//! `cargo xtask precompute-rewards` and `cargo xtask merge-rewards`: the reward table of a dataset and a
//! vocabulary (ztrs-rewards), with a progress bar, and a JSON + Markdown summary beside the table.
//!
//! Settings that change the bytes (the comfort encoding, scenes per journal step) come from
//! `xtask/configs/rewards.toml`; the thread count and the shard never change them. The scoring, the
//! format, resumption and merging are in `ztrs-rewards`; this module only drives them.

use crate::util::{progress, write_json};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_rewards::format::METRICS;
use ztrs_rewards::table::column_means;
use ztrs_rewards::{ComfortEncoding, Inputs, Options, RewardTable, Shard, Verify};
use ztrs_scene::Dataset;
use ztrs_vocab::Vocabulary;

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
    #[arg(long)]
    threads: Option<usize>,
    /// Settings (TOML).
    #[arg(long, default_value = "xtask/configs/rewards.toml")]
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

/// `xtask/configs/rewards.toml`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    /// `fixed_i32` (error <= 5e-8 per sample) or `f16`.
    comfort_encoding: String,
    /// Scenes between two fsync + journal steps.
    chunk_scenes: usize,
}

#[derive(Serialize)]
struct Summary {
    table: String,
    shard: String,
    threads: usize,
    scenes: usize,
    computed_scenes: usize,
    resumed_scenes: usize,
    vocabulary_entries: usize,
    trajectories: usize,
    seconds: f64,
    scenes_per_s: f64,
    trajectories_per_s: f64,
    trajectories_per_s_per_core: f64,
    table_bytes: u64,
    bytes_per_scene: f64,
    comfort_encoding: String,
    mean_reward: f64,
    metric_means: Vec<(String, f64)>,
    batch_read: Option<BatchRead>,
}

#[derive(Serialize)]
struct BatchRead {
    scenes: usize,
    entries: usize,
    views_us: f64,
    decode_f32_ms: f64,
}

fn load_config(path: &Path) -> Result<Config> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let config: Config = toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    anyhow::ensure!(
        config.chunk_scenes >= 1,
        "{}: chunk_scenes must be at least 1",
        path.display()
    );
    Ok(config)
}

pub(crate) fn precompute(args: PrecomputeArgs) -> Result<()> {
    let config = load_config(&args.config)?;
    let encoding = ComfortEncoding::from_name(&config.comfort_encoding)
        .with_context(|| format!("{}", args.config.display()))?;
    let shard = Shard::parse(&args.shard)?;
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let dataset = Dataset::load(&args.dataset)?;
    let dataset_hash = dataset.content_hash()?;
    let vocabulary = Vocabulary::load_npy(&args.vocab)?;
    let options = Options {
        shard,
        threads,
        chunk_scenes: config.chunk_scenes,
        comfort_encoding: encoding,
    };
    let inputs = Inputs {
        dataset: &dataset,
        dataset_hash: &dataset_hash,
        vocabulary: &vocabulary,
    };
    let bar = progress(shard.range(dataset.len()).len() as u64, "scenes");
    let start = Instant::now();
    let report = ztrs_rewards::precompute(&inputs, &args.out, &options, &|p| {
        bar.set_position(p.done as u64);
        if p.resumed > 0 {
            bar.set_message(format!("{} resumed", p.resumed));
        }
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let table = RewardTable::open(&args.out, Verify::Full)?;
    let means = column_means(&table)?;
    let trajectories = report.computed * report.entries;
    let per_s = |x: usize| {
        if seconds > 0.0 {
            x as f64 / seconds
        } else {
            0.0
        }
    };
    let summary = Summary {
        table: args.out.display().to_string(),
        shard: format!("{}/{}", shard.index, shard.count),
        threads,
        scenes: report.scenes,
        computed_scenes: report.computed,
        resumed_scenes: report.resumed,
        vocabulary_entries: report.entries,
        trajectories,
        seconds,
        scenes_per_s: per_s(report.computed),
        trajectories_per_s: per_s(trajectories),
        trajectories_per_s_per_core: per_s(trajectories) / threads as f64,
        table_bytes: report.bytes,
        bytes_per_scene: report.bytes as f64 / report.scenes.max(1) as f64,
        comfort_encoding: encoding.name().into(),
        mean_reward: means[8],
        metric_means: METRICS
            .iter()
            .zip(means)
            .map(|(m, v)| (m.name().to_string(), v))
            .collect(),
        batch_read: batch_read(&table)?,
    };
    let json = args.out.with_extension("summary.json");
    write_json(&json, &summary)?;
    let md = args.out.with_extension("summary.md");
    ztrs_scene::write_atomically(&md, markdown(&summary).as_bytes())?;
    println!(
        "{} scenes ({} computed, {} resumed) x {} entries in {:.1} s: {:.2} scenes/s, {:.0} trajectories/s, {:.0} per core ({threads} threads); mean reward {:.4}; {} bytes ({:.0} per scene)",
        summary.scenes,
        summary.computed_scenes,
        summary.resumed_scenes,
        summary.vocabulary_entries,
        seconds,
        summary.scenes_per_s,
        summary.trajectories_per_s,
        summary.trajectories_per_s_per_core,
        summary.mean_reward,
        summary.table_bytes,
        summary.bytes_per_scene
    );
    if let Some(b) = &summary.batch_read {
        println!(
            "batch read ({} scenes x {} entries x 9 metrics): views {:.2} us, decode to f32 {:.3} ms",
            b.scenes, b.entries, b.views_us, b.decode_f32_ms
        );
    }
    println!("summary: {} and {}", json.display(), md.display());
    Ok(())
}

/// Times a training-batch read on the written table (up to 32 scenes): zero-copy views, and decoding
/// the nine columns into an f32 buffer (best of 5).
fn batch_read(table: &RewardTable) -> Result<Option<BatchRead>> {
    if table.is_empty() {
        return Ok(None);
    }
    let blocks: Vec<usize> = (0..table.len().min(32)).collect();
    let mut out = vec![0f32; blocks.len() * 9 * table.vocabulary_len()];
    let (mut views, mut decode) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let t = Instant::now();
        let mut touched = 0usize;
        for &i in &blocks {
            touched += table.scene(i)?.len();
        }
        views = views.min(t.elapsed().as_secs_f64());
        anyhow::ensure!(touched == blocks.len() * table.vocabulary_len());
        let t = Instant::now();
        table.decode_batch(&blocks, &mut out)?;
        decode = decode.min(t.elapsed().as_secs_f64());
    }
    Ok(Some(BatchRead {
        scenes: blocks.len(),
        entries: table.vocabulary_len(),
        views_us: views * 1e6,
        decode_f32_ms: decode * 1e3,
    }))
}

fn markdown(s: &Summary) -> String {
    let mut md = format!(
        "# Reward table `{}`\n\n| quantity | value |\n|---|---|\n| shard | {} |\n| threads | {} |\n| scenes | {} ({} computed, {} resumed) |\n| vocabulary entries | {} |\n| trajectories scored | {} |\n| seconds | {:.2} |\n| scenes/s | {:.3} |\n| trajectories/s | {:.0} |\n| trajectories/s per core | {:.0} |\n| table bytes | {} ({:.0} per scene) |\n| comfort encoding | {} |\n| mean reward | {:.6} |\n",
        s.table,
        s.shard,
        s.threads,
        s.scenes,
        s.computed_scenes,
        s.resumed_scenes,
        s.vocabulary_entries,
        s.trajectories,
        s.seconds,
        s.scenes_per_s,
        s.trajectories_per_s,
        s.trajectories_per_s_per_core,
        s.table_bytes,
        s.bytes_per_scene,
        s.comfort_encoding,
        s.mean_reward
    );
    md.push_str("\n| metric | mean |\n|---|---|\n");
    for (name, v) in &s.metric_means {
        md.push_str(&format!("| {name} | {v:.6} |\n"));
    }
    if let Some(b) = &s.batch_read {
        md.push_str(&format!(
            "\nBatch read ({} scenes × {} entries × 9 metrics): zero-copy views {:.2} µs, decode to f32 {:.3} ms.\n",
            b.scenes, b.entries, b.views_us, b.decode_f32_ms
        ));
    }
    md
}

pub(crate) fn merge(args: MergeArgs) -> Result<()> {
    let start = Instant::now();
    let report = ztrs_rewards::merge(&args.shards, &args.out)?;
    println!(
        "merged {} shards: {} scenes x {} entries, {} bytes in {:.1} s -> {}",
        args.shards.len(),
        report.scenes,
        report.entries,
        report.bytes,
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
