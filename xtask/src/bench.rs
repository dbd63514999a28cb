//! `cargo xtask bench epdms|load|viz`: wall-clock figures, measured here rather than asserted in tests.
//!
//! - `epdms`: throughput of the full scorer (composition, simulation and every sub-score) on a
//!   conformance case, per core.
//! - `load`: seconds to load a dataset file of `--scenes` scenes (the conformance scenes, repeated under new
//!   ids), per 1000 scenes.
//! - `viz`: milliseconds per bird's-eye-view picture of a conformance scene, bare and with 2048 vocabulary
//!   trajectories drawn over it.
//! - `model`: the scorer's inference frames per second at 8192 candidates and a batch-16 training step
//!   (`bench_model`); with `--torch` also the same step in PyTorch (`bench_torch`).
//! - `comfort`: EC verdicts from reward tables of several comfort encodings against the exact series
//!   (bytes, time, recomputed share, mismatches; `bench_comfort`).
//! - `render`: camera and BEV sensor frames per second on one core (`ztrs-render`, `--config`) over the
//!   scenes of `--dataset`, or of the CommonRoad files `--commonroad` imported on the fly (default: the
//!   real SinD / NGSIM / SUMO recordings in data-fixtures/).

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer};
use ztrs_epdms::simulation::compose_plan;
use ztrs_scene::{Dataset, DatasetEntry, Pose};
use ztrs_viz::{BevOptions, Overlay, ScoredTrajectory, render_bev};
use ztrs_vocab::Vocabulary;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// What to measure: `epdms` (scorer throughput), `load` (dataset loading), `viz` (pictures),
    /// `render` (sensor frames), `model` (the scorer), `comfort` (EC verdicts from reward tables).
    #[arg(value_parser = ["epdms", "load", "viz", "render", "model", "comfort"])]
    target: String,
    /// The conformance case to score (`epdms`) or draw (`viz`).
    #[arg(
        long,
        default_value = "data-fixtures/conformance/epdms/v_fullvocab_intersection_1900.json.gz"
    )]
    case: PathBuf,
    /// The vocabulary the case's `vocab_index` proposals refer to.
    #[arg(long, default_value = "data-fixtures/vocab/navsim_8192.npy")]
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
    #[arg(long, num_args = 1.., default_value = "data-fixtures/commonroad")]
    commonroad: Vec<PathBuf>,
    /// `comfort`: reward tables of the same scenes (any comfort encodings) to compare.
    #[arg(long, num_args = 1..)]
    table: Vec<PathBuf>,
    /// `render`: render at most this many scenes (spread evenly over the dataset); `comfort`: the
    /// first this many scenes with a previous frame.
    #[arg(long, default_value_t = 2000)]
    max_scenes: usize,
    /// `model`: also the same network and loss in PyTorch (`bench_torch`): a check against candle's
    /// outputs, `torch_train_step_ms_b16` and `candle_over_torch`.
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
        "load" => load(&args),
        "viz" => viz(&args),
        "render" => render(&args),
        "comfort" => {
            let Some(dataset) = args.dataset.as_ref() else {
                anyhow::bail!("bench comfort needs --dataset (the tables' dataset)");
            };
            crate::bench_comfort::run(dataset, &args.table, &args.vocab, args.max_scenes)
        }
        "model" => {
            let config = args
                .config
                .as_deref()
                .unwrap_or(Path::new("xtask/configs/model/cpu.toml"));
            let candle_ms = crate::bench_model::run(config, &args.vocab, args.repeats)?;
            if args.torch {
                crate::bench_torch::run(config, &args.vocab, args.repeats, candle_ms)?;
            }
            Ok(())
        }
        _ => epdms(&args),
    }
}

/// The best of `repeats` timings of `f`, seconds.
fn best_of(repeats: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        f()?;
        best = best.min(start.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn load(args: &Args) -> Result<()> {
    let base = ztrs_conformance::scenes_in_dir(&args.cases)?.scenes;
    anyhow::ensure!(
        !base.is_empty(),
        "no scene cases in {}",
        args.cases.display()
    );
    let mut dataset = Dataset::new();
    let mut copy = 0;
    while dataset.len() < args.scenes {
        for scene in &base {
            let mut scene = scene.clone();
            scene.id = format!("{}#{copy}", scene.id);
            dataset.push(DatasetEntry {
                scene,
                previous: None,
            })?;
        }
        copy += 1;
    }
    let dir = std::env::temp_dir().join(format!("ztrs-bench-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let path = dir.join("bench.ztrs");
    dataset.save(&path)?;
    let bytes = std::fs::metadata(&path)?.len();
    let mut loaded_len = 0;
    let best = best_of(args.repeats, || {
        loaded_len = Dataset::load(&path)?.len();
        Ok(())
    });
    std::fs::remove_dir_all(&dir)?;
    let best = best?;
    anyhow::ensure!(loaded_len == dataset.len(), "loaded {loaded_len} scenes");
    println!(
        "scenes: {}  file: {:.1} MB  maps: {}",
        dataset.len(),
        bytes as f64 / 1e6,
        dataset.n_maps()
    );
    println!("best of {}: {:.3} s per load", args.repeats, best);
    println!(
        "seconds_per_1000_scenes: {:.3}",
        best * 1000.0 / dataset.len() as f64
    );
    Ok(())
}

fn viz(args: &Args) -> Result<()> {
    let vocab = Vocabulary::load_npy(&args.vocab)?;
    let scene = ztrs_conformance::read_case_scene(&args.case)?;
    let ego = scene.ego.current.pose;
    let n = vocab.len().min(2048);
    let trajectories = (0..n)
        .map(|i| {
            let local = vocab.poses(i).context("vocabulary entry")?;
            Ok(ScoredTrajectory {
                poses: compose_plan(&ego, &local, 0.1)[1..].to_vec(),
                score: i as f32 / n.max(1) as f32,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let overlay = Overlay { trajectories };
    let cases: [(&str, BevOptions, Option<&Overlay>); 4] = [
        (
            "ego view 1000x1000 at 0.1 m/px",
            BevOptions::ego_view(1000, 1000, 0.1),
            None,
        ),
        (
            "ego view 1000x1000 at 0.5 m/px",
            BevOptions::ego_view(1000, 1000, 0.5),
            None,
        ),
        ("fit 1200x1200", BevOptions::fit(1200, 1200), None),
        (
            "ego view + trajectories",
            BevOptions::ego_view(1000, 1000, 0.1),
            Some(&overlay),
        ),
    ];
    println!(
        "scene: {}  polygons: {}  agents: {}  trajectories: {n}",
        scene.id,
        scene.map.polygons.len(),
        scene.agents.len()
    );
    for (name, options, overlay) in cases {
        let _ = render_bev(&scene, &options, overlay)?; // warm-up
        let best = best_of(args.repeats, || {
            let _ = render_bev(&scene, &options, overlay)?;
            Ok(())
        })?;
        println!("{name}: {:.1} ms per picture", best * 1e3);
    }
    Ok(())
}

/// The scene and plans `bench epdms` scores: a conformance case's proposals, or (`--dataset --id`) a
/// real scene with every vocabulary entry, against its stored PDM-Closed plan (planned now with
/// xtask/configs/pdm-closed.toml when it has none; planning is not timed).
fn epdms_inputs(args: &Args, vocab: &Vocabulary) -> Result<(ztrs_scene::Scene, Vec<Vec<Pose>>)> {
    if let (Some(path), Some(id)) = (&args.dataset, &args.id) {
        let dataset = Dataset::load(path)?;
        let mut scene = dataset
            .get(id)
            .with_context(|| format!("{}: no scene {id:?}", path.display()))?
            .clone();
        if scene.reference_plan.is_none() {
            let config = crate::planner::load_config(Path::new("xtask/configs/pdm-closed.toml"))?;
            scene.reference_plan = Some(ztrs_planner::plan(&scene, &config)?.poses);
        }
        let plans = (0..vocab.len())
            .filter_map(|i| vocab.poses(i).map(|p| p.to_vec()))
            .collect();
        return Ok((scene, plans));
    }
    let case = ztrs_conformance::read_scene_case(&args.case)?;
    let scene = case.to_scene(&args.case)?;
    let plans: Vec<Vec<Pose>> = case
        .proposals
        .iter()
        .map(|p| {
            p.poses(|i| vocab.poses(i))
                .with_context(|| format!("{} out of range", p.label()))
        })
        .collect::<Result<_>>()?;
    Ok((scene, plans))
}

fn epdms(args: &Args) -> Result<()> {
    let vocab = Vocabulary::load_npy(&args.vocab)?;
    let (scene, plans) = epdms_inputs(args, &vocab)?;
    let refs: Vec<&[Pose]> = plans.iter().map(Vec::as_slice).collect();
    let config = ScoreConfig {
        progress_mode: ProgressMode::RewardGeneration,
        human_filter: HumanFilter::Off,
        keep_states: false,
        keep_comfort_series: false,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let mut best = f64::INFINITY;
    let mut checksum = 0.0;
    for _ in 0..args.repeats.max(1) {
        let start = Instant::now();
        let batch = pool.install(|| -> Result<_> {
            let scorer = Scorer::new(&scene)?;
            Ok(scorer.score_batch_with_scene_reference(&refs, &config)?)
        })?;
        best = best.min(start.elapsed().as_secs_f64());
        checksum = batch.proposals.iter().map(|s| s.pdm_score).sum::<f64>();
    }
    let per_s = plans.len() as f64 / best;
    println!(
        "case: {}  trajectories: {}  threads: {}  agents: {}  map polygons: {}",
        scene.id,
        plans.len(),
        args.threads,
        scene.agents.len(),
        scene.map.polygons.len()
    );
    println!(
        "best of {}: {:.3} ms per batch (scene preparation included)",
        args.repeats,
        best * 1e3
    );
    println!("mean pdm_score: {:.6}", checksum / plans.len() as f64);
    println!("trajectories_per_s: {per_s:.0}");
    println!(
        "trajectories_per_s_per_core: {:.0}",
        per_s / args.threads as f64
    );
    Ok(())
}

fn render(args: &Args) -> Result<()> {
    let dataset = match &args.dataset {
        Some(path) => Dataset::load(path)?,
        None => {
            let config = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(Path::new(
                "xtask/configs/import.toml",
            ))?;
            crate::import::import(&args.commonroad, &[], &config, false)?.0
        }
    };
    let dataset = if dataset.len() > args.max_scenes {
        thin(&dataset, args.max_scenes)?
    } else {
        dataset
    };
    let config = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from(crate::sensor::DEFAULT_CONFIG));
    crate::sensor::bench(&dataset, &config, args.repeats)
}

/// `n` scenes spread evenly over `dataset`, with their recordings (so past agents stay available).
fn thin(dataset: &Dataset, n: usize) -> Result<Dataset> {
    let step = dataset.len() as f64 / n as f64;
    let keep: std::collections::BTreeSet<usize> =
        (0..n).map(|k| (k as f64 * step) as usize).collect();
    let mut out = Dataset::new();
    let mut by_recording: std::collections::BTreeMap<usize, Vec<ztrs_scene::SceneKey>> =
        std::collections::BTreeMap::new();
    for &i in &keep {
        match dataset.origin(i) {
            Some(ztrs_scene::EntryOrigin::Recording {
                recording,
                key,
                edit: None,
            }) => {
                by_recording
                    .entry(*recording)
                    .or_default()
                    .push(key.clone());
            }
            _ => out.push(dataset.entries()[i].clone())?,
        }
    }
    for (r, keys) in by_recording {
        out.push_recording(dataset.recordings()[r].clone(), keys)?;
    }
    Ok(out)
}
