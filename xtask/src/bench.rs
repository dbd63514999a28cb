//! `cargo xtask bench epdms`: throughput of the full scorer (composition, simulation and every
//! sub-score) on a conformance case, per core.

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Instant;
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer};
use ztrs_scene::Pose;
use ztrs_vocab::Vocabulary;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// What to measure (`epdms`).
    #[arg(value_parser = ["epdms"])]
    target: String,
    /// The conformance case to score (its scene and proposals).
    #[arg(
        long,
        default_value = "data-fixtures/conformance/epdms/v_fullvocab_intersection_1900.json.gz"
    )]
    case: PathBuf,
    /// The vocabulary the case's `vocab_index` proposals refer to.
    #[arg(long, default_value = "data-fixtures/vocab/navsim_8192.npy")]
    vocab: PathBuf,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed repetitions (the best is reported).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
}

pub(crate) fn run(args: Args) -> Result<()> {
    let vocab = Vocabulary::load_npy(&args.vocab)?;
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
            Ok(scorer.score_batch(&refs, &config)?)
        })?;
        best = best.min(start.elapsed().as_secs_f64());
        checksum = batch.proposals.iter().map(|s| s.pdm_score).sum::<f64>();
    }
    let per_s = plans.len() as f64 / best;
    println!(
        "case: {}  trajectories: {}  threads: {}",
        scene.id,
        plans.len(),
        args.threads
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
