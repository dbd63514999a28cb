//! `cargo xtask precompute-rewards` and `cargo xtask merge-rewards`: the reward table of a dataset and a
//! vocabulary (ztrs-rewards), with a progress bar, and a JSON + Markdown summary beside the table.
//!
//! Settings that change the bytes (the comfort encoding, scenes per journal step) come from
//! `xtask/configs/rewards.toml`; the thread count and the shard never change them. The scoring, the
//! format, resumption and merging are in `ztrs-rewards`; this module only drives them.
//!
//! `precompute-rewards` parses its flags into [`PrecomputeSettings`], turns them into the library's
//! `Options` and calls [`write_table`] on the dataset and vocabulary in memory; `cargo xtask pipeline`
//! calls the same function, and prints the settings back as a command line.

use crate::util::{prepare_outputs, progress, with_suffix, write_json};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_rewards::format::METRICS;
use ztrs_rewards::table::{column_means, constant_reward_scenes};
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
    #[arg(long, value_parser = crate::util::parse_threads)]
    threads: Option<usize>,
    /// Settings (TOML).
    #[arg(long, default_value = DEFAULT_CONFIG)]
    config: PathBuf,
}

/// The settings file `precompute-rewards` reads unless told otherwise.
const DEFAULT_CONFIG: &str = "xtask/configs/rewards.toml";

/// The settings of a reward-table run: every flag of `precompute-rewards` but its inputs and output.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PrecomputeSettings {
    /// The part of the dataset to compute.
    pub(crate) shard: Shard,
    /// Worker threads (`None`: every core); the table is the same for any count.
    pub(crate) threads: Option<usize>,
    /// The settings that change the bytes (TOML: comfort encoding, scenes per journal step).
    pub(crate) config: PathBuf,
}

impl Default for PrecomputeSettings {
    /// The defaults of `precompute-rewards`.
    fn default() -> Self {
        PrecomputeSettings {
            shard: Shard::ALL,
            threads: None,
            config: PathBuf::from(DEFAULT_CONFIG),
        }
    }
}

impl PrecomputeSettings {
    /// The library's options: reads and checks the settings file, resolves the thread count.
    pub(crate) fn options(&self) -> Result<Options> {
        let config = load_config(&self.config)?;
        let comfort_encoding = ComfortEncoding::from_name(&config.comfort_encoding)
            .with_context(|| format!("{}", self.config.display()))?;
        let threads = self.threads.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        });
        Ok(Options {
            shard: self.shard,
            threads,
            chunk_scenes: config.chunk_scenes,
            comfort_encoding,
        })
    }
}

impl PrecomputeArgs {
    fn settings(&self) -> Result<PrecomputeSettings> {
        Ok(PrecomputeSettings {
            shard: Shard::parse(&self.shard)?,
            threads: self.threads,
            config: self.config.clone(),
        })
    }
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
    /// Scenes whose reward is the same for every vocabulary entry.
    constant_reward_scenes: usize,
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

/// `cargo xtask precompute-rewards`: reads the settings, loads the dataset and the vocabulary and calls
/// [`write_table`].
pub(crate) fn precompute(args: PrecomputeArgs) -> Result<()> {
    let out = &args.out;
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
            ("--out (summary)", &out.with_extension("summary.json")),
            ("--out (summary)", &out.with_extension("summary.md")),
        ],
    )?;
    let options = args.settings()?.options()?;
    let dataset = Dataset::load(&args.dataset)?;
    let vocabulary = Vocabulary::load_npy(&args.vocab)?;
    write_table(&dataset, &vocabulary, &options, &args.out)
}

/// Computes the reward table of `dataset` and `vocabulary` (the part `options.shard` names; resumed
/// where `out` holds an interrupted run) with a progress bar, and writes `<out>.summary.json` and
/// `<out>.summary.md` beside it (throughput, size, column means, a timed batch read).
pub(crate) fn write_table(
    dataset: &Dataset,
    vocabulary: &Vocabulary,
    options: &Options,
    out: &Path,
) -> Result<()> {
    let dataset_hash = dataset.content_hash()?;
    let inputs = Inputs {
        dataset,
        dataset_hash: &dataset_hash,
        vocabulary,
    };
    let (shard, threads, encoding) = (options.shard, options.threads, options.comfort_encoding);
    let bar = progress(shard.range(dataset.len()).len() as u64, "scenes");
    let start = Instant::now();
    let report = ztrs_rewards::precompute(&inputs, out, options, &|p| {
        bar.set_position(p.done as u64);
        if p.resumed > 0 {
            bar.set_message(format!("{} resumed", p.resumed));
        }
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let table = RewardTable::open(out, Verify::Full)?;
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
        table: out.display().to_string(),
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
        constant_reward_scenes: constant_reward_scenes(&table)?,
        metric_means: METRICS
            .iter()
            .zip(means)
            .map(|(m, v)| (m.name().to_string(), v))
            .collect(),
        batch_read: batch_read(&table)?,
    };
    let json = out.with_extension("summary.json");
    write_json(&json, &summary)?;
    let md = out.with_extension("summary.md");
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
        "# Reward table `{}`\n\n| quantity | value |\n|---|---|\n| shard | {} |\n| threads | {} |\n| scenes | {} ({} computed, {} resumed) |\n| vocabulary entries | {} |\n| trajectories scored | {} |\n| seconds | {:.2} |\n| scenes/s | {:.3} |\n| trajectories/s | {:.0} |\n| trajectories/s per core | {:.0} |\n| table bytes | {} ({:.0} per scene) |\n| comfort encoding | {} |\n| mean reward | {:.6} |\n| scenes with a constant reward | {} ({:.2} %) |\n",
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
        s.mean_reward,
        s.constant_reward_scenes,
        100.0 * s.constant_reward_scenes as f64 / s.scenes.max(1) as f64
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
    let inputs: Vec<(&str, &Path)> = args
        .shards
        .iter()
        .map(|s| ("--shards", s.as_path()))
        .collect();
    prepare_outputs(&inputs, &[("--out", &args.out)])?;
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
