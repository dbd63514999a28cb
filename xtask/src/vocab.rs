//! `cargo xtask build-vocab` (k-means over the vehicle windows of a dataset) and `cargo xtask
//! vocab-quality` (min-ADE / final displacement of vocabularies on the held-out windows).
//!
//! Both split the dataset's source files with `ztrs_vocab::corpus::is_held_out(file, fraction)`:
//! build-vocab clusters the other files, vocab-quality measures on the held-out ones.

use crate::import::with_suffix;
use crate::util::{progress, write_json};
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_scene::Dataset;
use ztrs_vocab::corpus::{self, Corpus, CorpusStats};
use ztrs_vocab::kmeans::{self, KMeansConfig, Points, Progress};
use ztrs_vocab::quality;
use ztrs_vocab::{Vocabulary, corpus::DIM};

#[derive(clap::Args)]
pub(crate) struct BuildArgs {
    /// The dataset file (`cargo xtask import`).
    #[arg(long)]
    dataset: PathBuf,
    /// Number of vocabulary entries.
    #[arg(long, default_value_t = 8192)]
    k: usize,
    /// Seed of the k-means++ draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Maximum Lloyd iterations.
    #[arg(long, default_value_t = 100)]
    max_iter: usize,
    /// Relative centre-shift tolerance (scikit-learn's `tol`; 0 = until no label changes).
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Share of source files held out for `vocab-quality` (by file-name hash; 0 = cluster everything).
    #[arg(long, default_value_t = 0.2)]
    holdout_fraction: f64,
    /// The vocabulary to write (`.npy`, shape (k, 40, 3)); a `<out>.json` summary is written beside it.
    #[arg(long)]
    out: PathBuf,
    /// Also write the clustered corpus as `.npy` (N, 40, 3), e.g. for the scikit-learn comparison.
    #[arg(long)]
    corpus_out: Option<PathBuf>,
    /// Also write the k-means++ centres (before Lloyd) as `.npy` (k, 40, 3).
    #[arg(long)]
    init_out: Option<PathBuf>,
    /// Worker threads (default: every core). The vocabulary is the same for any count.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
pub(crate) struct QualityArgs {
    /// The dataset file (`cargo xtask import`).
    #[arg(long)]
    dataset: PathBuf,
    /// Vocabularies to measure (`.npy`).
    #[arg(long, num_args = 1.., required = true)]
    vocab: Vec<PathBuf>,
    /// Share of source files held out (must match the one build-vocab used).
    #[arg(long, default_value_t = 0.2)]
    holdout_fraction: f64,
    /// Measure on every window instead of the held-out ones.
    #[arg(long)]
    all: bool,
    /// A trajectory that never leaves a circle of this radius (m) is near-stationary.
    #[arg(long, default_value_t = 1.0)]
    stationary_radius_m: f32,
    /// Where to write the table as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Serialize)]
struct CorpusSummary {
    scenes: usize,
    windows_seen: usize,
    incomplete_vehicle_windows: usize,
    windows: usize,
    by_group: BTreeMap<String, usize>,
}

impl From<&CorpusStats> for CorpusSummary {
    fn from(s: &CorpusStats) -> Self {
        CorpusSummary {
            scenes: s.scenes,
            windows_seen: s.windows_seen,
            incomplete_vehicle_windows: s.incomplete,
            windows: s.kept,
            by_group: s.by_group.clone(),
        }
    }
}

#[derive(Serialize)]
struct BuildSummary {
    dataset: String,
    dataset_hash: String,
    holdout_fraction: f64,
    corpus_all: CorpusSummary,
    corpus_train: CorpusSummary,
    k: usize,
    seed: u64,
    max_iter: usize,
    tol: f64,
    threads: usize,
    iterations: usize,
    converged: bool,
    inertia: f64,
    inertia_per_window: f64,
    seeding_seconds: f64,
    lloyd_seconds: f64,
    seconds: f64,
    vocab_hash: String,
    history: Vec<IterationSummary>,
}

#[derive(Serialize)]
struct IterationSummary {
    iteration: usize,
    inertia: f64,
    changed: usize,
    shift: f64,
    distance_evaluations: u64,
    empty_clusters: usize,
}

fn print_stats(what: &str, stats: &CorpusStats) {
    let groups: Vec<String> = stats
        .by_group
        .iter()
        .map(|(g, n)| format!("{g} {n}"))
        .collect();
    println!(
        "{what}: {} windows from {} scenes ({} seen before dedup, {} vehicle windows incomplete); {}",
        stats.kept,
        stats.scenes,
        stats.windows_seen,
        stats.incomplete,
        groups.join(", ")
    );
}

fn load(dataset: &Path) -> Result<Dataset> {
    let started = Instant::now();
    let data = Dataset::load(dataset)?;
    println!(
        "loaded {} ({} scenes, {:.1} s)",
        dataset.display(),
        data.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(data)
}

fn check_fraction(fraction: f64) -> Result<()> {
    anyhow::ensure!(
        (0.0..=1.0).contains(&fraction),
        "--holdout-fraction must be in [0, 1], got {fraction}"
    );
    Ok(())
}

pub(crate) fn build(args: BuildArgs) -> Result<()> {
    match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()?
            .install(|| build_with_current_threads(args)),
        None => build_with_current_threads(args),
    }
}

fn build_with_current_threads(args: BuildArgs) -> Result<()> {
    let started = Instant::now();
    check_fraction(args.holdout_fraction)?;
    let data = load(&args.dataset)?;
    let (_, all_stats) = corpus::extract(&data, |_| true);
    print_stats("corpus (all files)", &all_stats);
    let fraction = args.holdout_fraction;
    let (train, train_stats) =
        corpus::extract(&data, |s| !corpus::is_held_out(&s.source.file, fraction));
    print_stats("corpus (clustered)", &train_stats);
    let config = KMeansConfig {
        k: args.k,
        seed: args.seed,
        max_iter: args.max_iter,
        tol: args.tol,
    };
    let flat = train.flattened();
    let points = Points::new(&flat, DIM)?;
    config
        .validate(points.len())
        .context("k-means settings for this corpus")?;
    if let Some(path) = &args.corpus_out {
        Vocabulary::new(train.trajectories().to_vec())?.save_npy(path)?;
        println!("wrote {}", path.display());
    }
    let seeding = Instant::now();
    let bar = progress(args.k as u64, "k-means++");
    let init = kmeans::kmeans_plus_plus(points, args.k, args.seed, &mut |p| {
        if let Progress::Seeding { done, .. } = p {
            bar.set_position(done as u64);
        }
    })?;
    bar.finish_and_clear();
    let seeding_seconds = seeding.elapsed().as_secs_f64();
    println!("k-means++: {} centres in {seeding_seconds:.1} s", args.k);
    if let Some(path) = &args.init_out {
        Vocabulary::from_flat(&init)?.save_npy(path)?;
        println!("wrote {}", path.display());
    }
    let lloyd = Instant::now();
    let bar = progress(args.max_iter as u64, "Lloyd");
    let n = points.len();
    let result = kmeans::lloyd(points, init, &config, &mut |p| {
        if let Progress::Iteration(s) = p {
            bar.set_position(s.iteration as u64);
            bar.set_message(format!(
                "inertia/window {:.3}, changed {}, evals/point {:.0}",
                s.inertia / n as f64,
                s.changed,
                s.distance_evaluations as f64 / n as f64
            ));
            if !bar.is_hidden() {
                return;
            }
            eprintln!(
                "iteration {:>3}: inertia/window {:.4}  changed {:>7}  shift {:.3e}  evals/point {:>6.0}  empty {}",
                s.iteration,
                s.inertia / n as f64,
                s.changed,
                s.shift,
                s.distance_evaluations as f64 / n as f64,
                s.empty_clusters
            );
        }
    })?;
    bar.finish_and_clear();
    let lloyd_seconds = lloyd.elapsed().as_secs_f64();
    let vocab = Vocabulary::from_flat(&result.centres)?;
    vocab.save_npy(&args.out)?;
    let summary = BuildSummary {
        dataset: args.dataset.display().to_string(),
        dataset_hash: data.content_hash()?,
        holdout_fraction: fraction,
        corpus_all: (&all_stats).into(),
        corpus_train: (&train_stats).into(),
        k: args.k,
        seed: args.seed,
        max_iter: args.max_iter,
        tol: args.tol,
        threads: rayon::current_num_threads(),
        iterations: result.iterations,
        converged: result.converged,
        inertia: result.inertia,
        inertia_per_window: result.inertia / n as f64,
        seeding_seconds,
        lloyd_seconds,
        seconds: started.elapsed().as_secs_f64(),
        vocab_hash: vocab.content_hash().to_string(),
        history: result
            .history
            .iter()
            .map(|h| IterationSummary {
                iteration: h.iteration,
                inertia: h.inertia,
                changed: h.changed,
                shift: h.shift,
                distance_evaluations: h.distance_evaluations,
                empty_clusters: h.empty_clusters,
            })
            .collect(),
    };
    let json = with_suffix(&args.out, ".json");
    write_json(&json, &summary)?;
    println!(
        "k = {}, n = {n}: {} iterations ({}), inertia {:.6e} ({:.4} per window), k-means++ {seeding_seconds:.1} s, Lloyd {lloyd_seconds:.1} s",
        args.k,
        result.iterations,
        if result.converged {
            "converged"
        } else {
            "max_iter reached"
        },
        result.inertia,
        result.inertia / n as f64,
    );
    println!("wrote {} and {}", args.out.display(), json.display());
    Ok(())
}

#[derive(Serialize)]
struct QualityRow {
    vocab: String,
    vocab_hash: String,
    entries: usize,
    trajectories: usize,
    mean_min_ade_m: f64,
    p95_min_ade_m: f64,
    mean_fde_m: f64,
    p95_fde_m: f64,
    stationary_entries: f64,
    stationary_recorded: f64,
    seconds: f64,
}

#[derive(Serialize)]
struct QualitySummary {
    dataset: String,
    holdout_fraction: f64,
    all_windows: bool,
    corpus: CorpusSummary,
    stationary_radius_m: f32,
    rows: Vec<QualityRow>,
}

pub(crate) fn quality(args: QualityArgs) -> Result<()> {
    check_fraction(args.holdout_fraction)?;
    let vocabs: Vec<(PathBuf, Vocabulary)> = args
        .vocab
        .iter()
        .map(|p| Ok((p.clone(), Vocabulary::load_npy(p)?)))
        .collect::<Result<_>>()?;
    let data = load(&args.dataset)?;
    let fraction = args.holdout_fraction;
    let all = args.all;
    let (held, stats): (Corpus, CorpusStats) = corpus::extract(&data, |s| {
        all || corpus::is_held_out(&s.source.file, fraction)
    });
    print_stats(
        if all {
            "corpus (all files)"
        } else {
            "corpus (held-out files)"
        },
        &stats,
    );
    anyhow::ensure!(!held.is_empty(), "no window to measure on");
    let mut rows = Vec::new();
    for (path, vocab) in &vocabs {
        let started = Instant::now();
        let q = quality::measure(held.trajectories(), vocab, args.stationary_radius_m);
        rows.push(QualityRow {
            vocab: path.display().to_string(),
            vocab_hash: vocab.content_hash().to_string(),
            entries: q.entries,
            trajectories: q.trajectories,
            mean_min_ade_m: q.mean_min_ade,
            p95_min_ade_m: q.p95_min_ade,
            mean_fde_m: q.mean_fde,
            p95_fde_m: q.p95_fde,
            stationary_entries: q.stationary_entries,
            stationary_recorded: q.stationary_recorded,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    println!(
        "{:<40} {:>6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11}",
        "vocabulary", "k", "windows", "ADE mean", "ADE p95", "FDE mean", "FDE p95", "stationary"
    );
    for r in &rows {
        println!(
            "{:<40} {:>6} {:>8} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.1}%",
            r.vocab,
            r.entries,
            r.trajectories,
            r.mean_min_ade_m,
            r.p95_min_ade_m,
            r.mean_fde_m,
            r.p95_fde_m,
            100.0 * r.stationary_entries
        );
    }
    if let Some(first) = rows.first() {
        println!(
            "near-stationary (never beyond {} m) recorded windows: {:.1}%",
            args.stationary_radius_m,
            100.0 * first.stationary_recorded
        );
    }
    if let Some(json) = &args.json {
        write_json(
            json,
            &QualitySummary {
                dataset: args.dataset.display().to_string(),
                holdout_fraction: fraction,
                all_windows: all,
                corpus: (&stats).into(),
                stationary_radius_m: args.stationary_radius_m,
                rows,
            },
        )?;
        println!("wrote {}", json.display());
    }
    Ok(())
}
