//! `cargo xtask bench epdms|load|viz|render|model|comfort`: wall-clock figures, measured rather than
//! asserted in tests. The measurements, their inputs and their reports are `ztrs-bench`'s (its module
//! per target); this module turns the flags into its options, gives it what a library does not read
//! (the scratch folder, the malloc setting, the torch work folder) and the progress bars, and prints
//! the report.

use crate::util::Bars;
use anyhow::{Result, bail};
use std::path::PathBuf;
use ztrs_bench::{Scenes, comfort, epdms, load, model, render, torch, viz};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// What to measure: `epdms` (scorer throughput), `load` (dataset loading), `viz` (pictures),
    /// `render` (sensor frames), `model` (the scorer), `comfort` (EC verdicts from reward tables).
    #[arg(value_parser = ["epdms", "load", "viz", "render", "model", "comfort"])]
    target: String,
    /// The conformance case to score (`epdms`) or draw (`viz`).
    #[arg(long, default_value = ztrs_bench::FULL_VOCABULARY_CASE)]
    case: PathBuf,
    /// The vocabulary the case's `vocab_index` proposals refer to.
    #[arg(long, default_value = ztrs_bench::VOCABULARY)]
    vocab: PathBuf,
    /// Worker threads.
    #[arg(long, default_value_t = 1, value_parser = crate::util::parse_threads)]
    threads: usize,
    /// Timed repetitions (the best is reported).
    #[arg(long, default_value_t = 3, value_parser = crate::util::parse_repeats)]
    repeats: usize,
    /// The scene cases whose scenes make up the `load` dataset.
    #[arg(long, default_value = "data-fixtures/conformance/epdms")]
    cases: PathBuf,
    /// Scenes in the `load` dataset (at least).
    #[arg(long, default_value_t = 1000, value_parser = |t: &str| crate::util::parse_bounded(t, 1, 100_000))]
    scenes: usize,
    /// `render`: sensor settings; `model`: the model config (default `xtask/configs/model/cpu.toml`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// `render`: a dataset file to render (instead of `--commonroad`); `epdms` with `--id`: the
    /// dataset of the real scene to score with every entry of `--vocab` (instead of `--case`);
    /// `comfort`: the dataset the tables were built from (its previous frames give a_{t−1}).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// `epdms` with `--dataset`: the scene (`cargo xtask show-scene --dataset D --list` lists them).
    #[arg(long, requires = "dataset")]
    id: Option<String>,
    /// `render`: CommonRoad files or folders imported with `xtask/configs/import.toml`.
    #[arg(long, num_args = 1.., default_value = ztrs_bench::COMMONROAD_FIXTURES)]
    commonroad: Vec<PathBuf>,
    /// `comfort`: reward tables of the same scenes (any comfort encodings) to compare.
    #[arg(long, num_args = 1..)]
    table: Vec<PathBuf>,
    /// `render`: render at most this many scenes (spread evenly over the dataset); `comfort`: the
    /// first this many scenes with a previous frame.
    #[arg(long, default_value_t = 2000)]
    max_scenes: usize,
    /// `model`: also the same network and loss in PyTorch (`ztrs_bench::torch`): a check against
    /// candle's outputs, `torch_train_step_ms_b16` and `candle_over_torch`.
    #[arg(long)]
    torch: bool,
}

impl Args {
    /// Whether this bench runs the candle model (and so wants the malloc setting of `main`).
    pub(crate) fn runs_model(&self) -> bool {
        self.target == "model"
    }
}

pub(crate) fn run(args: Args) -> Result<()> {
    match args.target.as_str() {
        "load" => print!(
            "{}",
            load::run(&load::Options {
                cases: args.cases,
                scenes: args.scenes,
                repeats: args.repeats,
                scratch: std::env::temp_dir(),
            })?
        ),
        "viz" => print!(
            "{}",
            viz::run(&viz::Options {
                case: args.case,
                vocab: args.vocab,
                repeats: args.repeats,
            })?
        ),
        "render" => {
            let options = render::Options {
                scenes: match args.dataset {
                    Some(path) => Scenes::Dataset(path),
                    None => Scenes::commonroad(args.commonroad),
                },
                sensor_config: args
                    .config
                    .unwrap_or_else(|| PathBuf::from(ztrs_agent::sensor::DEFAULT_SENSOR_CONFIG)),
                max_scenes: args.max_scenes,
                repeats: args.repeats,
            };
            print!("{}", render::run(&options, &Bars)?);
        }
        "comfort" => {
            let Some(dataset) = args.dataset else {
                bail!("bench comfort needs --dataset (the tables' dataset)");
            };
            let options = comfort::Options {
                dataset,
                tables: args.table,
                vocab: args.vocab,
                max_scenes: args.max_scenes,
            };
            print!("{}", comfort::run(&options)?);
        }
        "model" => run_model(&args)?,
        _ => {
            let input = match (args.dataset, args.id) {
                (Some(dataset), Some(id)) => epdms::Input::Real {
                    dataset,
                    id,
                    pdm_closed: PathBuf::from("xtask/configs/pdm-closed.toml"),
                },
                _ => epdms::Input::Case(args.case),
            };
            let options = epdms::Options {
                input,
                vocab: args.vocab,
                threads: args.threads,
                repeats: args.repeats,
            };
            print!("{}", epdms::run(&options)?);
        }
    }
    Ok(())
}

/// `bench model [--torch]`: candle's figures on the fixture scenes, then (`--torch`) PyTorch's.
fn run_model(args: &Args) -> Result<()> {
    let config = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from("xtask/configs/model/cpu.toml"));
    let options = model::Options {
        scenes: Scenes::commonroad(vec![PathBuf::from(ztrs_bench::COMMONROAD_FIXTURES)]),
        config: config.clone(),
        sensor_config: PathBuf::from(ztrs_agent::sensor::DEFAULT_SENSOR_CONFIG),
        vocab: args.vocab.clone(),
        repeats: args.repeats,
        scratch: std::env::temp_dir(),
        malloc: std::env::var("GLIBC_TUNABLES").ok(),
    };
    let candle = model::run(&options, &Bars)?;
    print!("{candle}");
    if args.torch {
        let target = std::env::var_os("CARGO_TARGET_DIR")
            .map_or_else(|| PathBuf::from("target"), PathBuf::from);
        let options = torch::Options {
            config,
            vocab: args.vocab.clone(),
            repeats: args.repeats,
            work: target.join("torch-bench"),
            candle_ms: candle.train_step_ms(),
        };
        print!("{}", torch::run(&options, &mut std::io::stdout())?);
    }
    Ok(())
}
