//! `cargo xtask build-vocab` (k-means over the vehicle windows of a dataset) and `cargo xtask
//! vocab-quality` (min-ADE / final displacement of vocabularies on the held-out windows).
//!
//! Both split the dataset's source files with `ztrs_vocab::corpus::is_held_out(file, fraction)`:
//! build-vocab clusters the other files, vocab-quality measures on the held-out ones.
//!
//! Each command parses its flags into typed settings ([`BuildSettings`], [`QualitySettings`]), loads its
//! inputs and calls a typed function on the dataset in memory ([`build_vocabulary`],
//! [`measure_quality`]) that runs `ztrs_vocab` and writes the files and summaries; `cargo xtask
//! pipeline` calls the same functions, and prints the settings back as a command line.

use crate::util::{prepare_outputs, with_suffix};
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

/// The settings of a k-means vocabulary build: every flag of `build-vocab` but its input and output.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BuildSettings {
    /// Number of vocabulary entries.
    pub(crate) k: usize,
    /// Seed of the k-means++ draws.
    pub(crate) seed: u64,
    /// Maximum Lloyd iterations.
    pub(crate) max_iter: usize,
    /// Relative centre-shift tolerance (0 = until no label changes).
    pub(crate) tol: f64,
    /// Share of source files held out (by file-name hash), not clustered.
    pub(crate) holdout_fraction: f64,
    /// Where to write the clustered corpus as well (`.npy`, N × 40 × 3).
    pub(crate) corpus_out: Option<PathBuf>,
    /// Where to write the k-means++ centres as well (`.npy`, k × 40 × 3).
    pub(crate) init_out: Option<PathBuf>,
    /// Worker threads (`None`: every core); the vocabulary is the same for any count.
    pub(crate) threads: Option<usize>,
}

impl BuildSettings {
    /// The defaults of `build-vocab`.
    pub(crate) const DEFAULT: BuildSettings = BuildSettings {
        k: 8192,
        seed: 0,
        max_iter: 100,
        tol: 1e-4,
        holdout_fraction: 0.2,
        corpus_out: None,
        init_out: None,
        threads: None,
    };

    fn validate(&self) -> Result<()> {
        check_fraction(self.holdout_fraction)
    }
}

#[derive(clap::Args)]
pub(crate) struct BuildArgs {
    /// The dataset file (`cargo xtask import`).
    #[arg(long)]
    dataset: PathBuf,
    /// Number of vocabulary entries.
    #[arg(long, default_value_t = BuildSettings::DEFAULT.k)]
    k: usize,
    /// Seed of the k-means++ draws.
    #[arg(long, default_value_t = BuildSettings::DEFAULT.seed)]
    seed: u64,
    /// Maximum Lloyd iterations.
    #[arg(long, default_value_t = BuildSettings::DEFAULT.max_iter)]
    max_iter: usize,
    /// Relative centre-shift tolerance (scikit-learn's `tol`; 0 = until no label changes).
    #[arg(long, default_value_t = BuildSettings::DEFAULT.tol)]
    tol: f64,
    /// Share of source files held out for `vocab-quality` (by file-name hash; 0 = cluster everything).
    #[arg(long, default_value_t = BuildSettings::DEFAULT.holdout_fraction)]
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
    #[arg(long, value_parser = crate::util::parse_threads)]
    threads: Option<usize>,
}

impl BuildArgs {
    fn settings(&self) -> BuildSettings {
        BuildSettings {
            k: self.k,
            seed: self.seed,
            max_iter: self.max_iter,
            tol: self.tol,
            holdout_fraction: self.holdout_fraction,
            corpus_out: self.corpus_out.clone(),
            init_out: self.init_out.clone(),
            threads: self.threads,
        }
    }
}

/// The settings of a vocabulary measurement: every flag of `vocab-quality` but its inputs and output.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct QualitySettings {
    /// Share of source files held out (must match the build's).
    pub(crate) holdout_fraction: f64,
    /// Measure on every window instead of the held-out ones.
    pub(crate) all: bool,
    /// A trajectory that never leaves a circle of this radius (m) is near-stationary.
    pub(crate) stationary_radius_m: f32,
}

impl QualitySettings {
    /// The defaults of `vocab-quality`.
    pub(crate) const DEFAULT: QualitySettings = QualitySettings {
        holdout_fraction: 0.2,
        all: false,
        stationary_radius_m: 1.0,
    };

    fn validate(&self) -> Result<()> {
        check_fraction(self.holdout_fraction)
    }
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
    #[arg(long, default_value_t = QualitySettings::DEFAULT.holdout_fraction)]
    holdout_fraction: f64,
    /// Measure on every window instead of the held-out ones.
    #[arg(long)]
    all: bool,
    /// A trajectory that never leaves a circle of this radius (m) is near-stationary.
    #[arg(long, default_value_t = QualitySettings::DEFAULT.stationary_radius_m)]
    stationary_radius_m: f32,
    /// Where to write the table as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

impl QualityArgs {
    fn settings(&self) -> QualitySettings {
        QualitySettings {
            holdout_fraction: self.holdout_fraction,
            all: self.all,
            stationary_radius_m: self.stationary_radius_m,
        }
    }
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
    /// Corpus, k-means and writing (loading the dataset is not counted).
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

/// `cargo xtask build-vocab`: loads the dataset and calls [`build_vocabulary`].
pub(crate) fn build(args: BuildArgs) -> Result<()> {
    let settings = args.settings();
    settings.validate()?;
    let mut outputs: Vec<(&str, &Path)> = vec![("--out", &args.out)];
    let summary = with_suffix(&args.out, ".json");
    outputs.push(("--out (summary)", &summary));
    outputs.extend(crate::util::given(&[
        ("--corpus-out", &args.corpus_out),
        ("--init-out", &args.init_out),
    ]));
    prepare_outputs(&[("--dataset", &args.dataset)], &outputs)?;
    let data = load(&args.dataset)?;
    build_vocabulary(&data, &args.dataset, &settings, &args.out)?;
    Ok(())
}

/// Builds the k-means vocabulary of `data` (loaded from or saved to `dataset_path`, the name its summary
/// gives) over the windows of its non-held-out files, writes it to `out` (`.npy`) with the `<out>.json`
/// summary beside it (and the corpus and initial centres where `settings` asks for them), prints the
/// corpus sizes and the k-means run, and returns the vocabulary.
pub(crate) fn build_vocabulary(
    data: &Dataset,
    dataset_path: &Path,
    settings: &BuildSettings,
    out: &Path,
) -> Result<Vocabulary> {
    settings.validate()?;
    match settings.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()?
            .install(|| build_with_current_threads(data, dataset_path, settings, out)),
        None => build_with_current_threads(data, dataset_path, settings, out),
    }
}

fn build_with_current_threads(
    data: &Dataset,
    dataset_path: &Path,
    settings: &BuildSettings,
    out: &Path,
) -> Result<Vocabulary> {
    let started = Instant::now();
    let (_, all_stats) = corpus::extract(data, |_| true);
    print_stats("corpus (all files)", &all_stats);
    let fraction = settings.holdout_fraction;
    let (train, train_stats) =
        corpus::extract(data, |s| !corpus::is_held_out(&s.source.file, fraction));
    print_stats("corpus (clustered)", &train_stats);
    let config = KMeansConfig {
        k: settings.k,
        seed: settings.seed,
        max_iter: settings.max_iter,
        tol: settings.tol,
    };
    let flat = train.flattened();
    let points = Points::new(&flat, DIM)?;
    config
        .validate(points.len())
        .context("k-means settings for this corpus")?;
    if let Some(path) = &settings.corpus_out {
        Vocabulary::new(train.trajectories().to_vec())?.save_npy(path)?;
        println!("wrote {}", path.display());
    }
    let seeding = Instant::now();
    let bar = progress(settings.k as u64, "k-means++");
    let init = kmeans::kmeans_plus_plus(points, settings.k, settings.seed, &mut |p| {
        if let Progress::Seeding { done, .. } = p {
            bar.set_position(done as u64);
        }
    })?;
    bar.finish_and_clear();
    let seeding_seconds = seeding.elapsed().as_secs_f64();
    println!(
        "k-means++: {} centres in {seeding_seconds:.1} s",
        settings.k
    );
    if let Some(path) = &settings.init_out {
        Vocabulary::from_flat(&init)?.save_npy(path)?;
        println!("wrote {}", path.display());
    }
    let lloyd = Instant::now();
    let bar = progress(settings.max_iter as u64, "Lloyd");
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
    vocab.save_npy(out)?;
    let summary = BuildSummary {
        dataset: dataset_path.display().to_string(),
        dataset_hash: data.content_hash()?,
        holdout_fraction: fraction,
        corpus_all: (&all_stats).into(),
        corpus_train: (&train_stats).into(),
        k: settings.k,
        seed: settings.seed,
        max_iter: settings.max_iter,
        tol: settings.tol,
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
    let json = with_suffix(out, ".json");
    write_json(&json, &summary)?;
    println!(
        "k = {}, n = {n}: {} iterations ({}), inertia {:.6e} ({:.4} per window), k-means++ {seeding_seconds:.1} s, Lloyd {lloyd_seconds:.1} s",
        settings.k,
        result.iterations,
        if result.converged {
            "converged"
        } else {
            "max_iter reached"
        },
        result.inertia,
        result.inertia / n as f64,
    );
    println!("wrote {} and {}", out.display(), json.display());
    Ok(vocab)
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

/// `cargo xtask vocab-quality`: loads the vocabularies and the dataset and calls [`measure_quality`].
pub(crate) fn quality(args: QualityArgs) -> Result<()> {
    let settings = args.settings();
    settings.validate()?;
    let vocabs: Vec<(PathBuf, Vocabulary)> = args
        .vocab
        .iter()
        .map(|p| Ok((p.clone(), Vocabulary::load_npy(p)?)))
        .collect::<Result<_>>()?;
    let data = load(&args.dataset)?;
    let named: Vec<(&Path, &Vocabulary)> = vocabs.iter().map(|(p, v)| (p.as_path(), v)).collect();
    measure_quality(
        &data,
        &args.dataset,
        &named,
        &settings,
        args.json.as_deref(),
    )
}

/// Measures `vocabs` (each named by its file) on the held-out windows of `data` (every window with
/// `settings.all`; `dataset_path` is the name the summary gives the dataset), prints the table and
/// writes it to `json` when given.
pub(crate) fn measure_quality(
    data: &Dataset,
    dataset_path: &Path,
    vocabs: &[(&Path, &Vocabulary)],
    settings: &QualitySettings,
    json: Option<&Path>,
) -> Result<()> {
    settings.validate()?;
    let fraction = settings.holdout_fraction;
    let all = settings.all;
    let (held, stats): (Corpus, CorpusStats) = corpus::extract(data, |s| {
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
    for (path, vocab) in vocabs {
        let started = Instant::now();
        let q = quality::measure(held.trajectories(), vocab, settings.stationary_radius_m);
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
            settings.stationary_radius_m,
            100.0 * first.stationary_recorded
        );
    }
    if let Some(json) = json {
        write_json(
            json,
            &QualitySummary {
                dataset: dataset_path.display().to_string(),
                holdout_fraction: fraction,
                all_windows: all,
                corpus: (&stats).into(),
                stationary_radius_m: settings.stationary_radius_m,
                rows,
            },
        )?;
        println!("wrote {}", json.display());
    }
    Ok(())
}
