//! `cargo xtask build-vocab` (k-means over the vehicle windows of a dataset) and `cargo xtask
//! vocab-quality` (min-ADE / final displacement of vocabularies on the held-out windows): the flags,
//! turned into `ztrs_vocab::build::BuildOptions` / `ztrs_vocab::quality::QualityOptions` and run by
//! `ztrs_vocab::build::run` / `ztrs_vocab::quality::run`, which write the files; the reports print
//! themselves.

use crate::util::{Bars, given, prepare_outputs};
use anyhow::Result;
use std::io::IsTerminal;
use std::path::PathBuf;
use ztrs_vocab::build::{BuildOptions, BuildOutputs, BuildSettings};
use ztrs_vocab::quality::{QualityOptions, QualitySettings};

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
    fn options(&self) -> BuildOptions {
        BuildOptions {
            dataset: self.dataset.clone(),
            settings: BuildSettings {
                k: self.k,
                seed: self.seed,
                max_iter: self.max_iter,
                tol: self.tol,
                holdout_fraction: self.holdout_fraction,
                threads: self.threads,
            },
            outputs: BuildOutputs {
                vocabulary: self.out.clone(),
                corpus: self.corpus_out.clone(),
                init: self.init_out.clone(),
            },
        }
    }
}

/// `cargo xtask build-vocab`: checks the settings and the outputs, then runs the build.
pub(crate) fn build(args: BuildArgs) -> Result<()> {
    let options = args.options();
    options.settings.validate()?;
    let summary = options.outputs.summary();
    let mut outputs = vec![("--out", args.out.as_path()), ("--out (summary)", &summary)];
    outputs.extend(given(&[
        ("--corpus-out", &args.corpus_out),
        ("--init-out", &args.init_out),
    ]));
    prepare_outputs(&[("--dataset", &args.dataset)], &outputs)?;
    let run = ztrs_vocab::build::run(&options, &Bars)?;
    if !std::io::stderr().is_terminal() {
        // Where no bar is drawn, the iterations are logged as the bar would have shown them.
        eprintln!("{}", run.build.iteration_log());
    }
    println!("{run}");
    Ok(())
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

/// `cargo xtask vocab-quality`: measures the vocabularies and writes the table where asked.
pub(crate) fn quality(args: QualityArgs) -> Result<()> {
    let options = QualityOptions {
        dataset: args.dataset,
        vocabularies: args.vocab,
        settings: QualitySettings {
            holdout_fraction: args.holdout_fraction,
            all: args.all,
            stationary_radius_m: args.stationary_radius_m,
        },
        json: args.json,
    };
    println!("{}", ztrs_vocab::quality::run(&options, &Bars)?);
    Ok(())
}
