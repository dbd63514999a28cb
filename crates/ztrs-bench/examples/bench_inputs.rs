//! What the benchmarks run on: the full-vocabulary conformance scene with its 8192 proposals (the
//! input of `benches/epdms.rs`), a slice of it scored once on one thread as the batch-scorer
//! benchmark scores it, and the real benchmark set of `cargo xtask bench epdms --dataset --id`, with
//! whether its datasets have been built here. It prints scores, not timings: for those run
//! `cargo bench -p ztrs-bench` or `cargo xtask bench`. It asserts the inputs: 8192 proposals, 512 of
//! them scored with rewards in [0, 1], and a command for every dataset of the real set.
//!
//! Run it with `cargo run -p ztrs-bench --example bench_inputs`.

use ztrs_bench::{REAL_SET, REAL_SET_COMMANDS, SCORE_CONFIG, full_vocabulary_case, repository};
use ztrs_epdms::score::Scorer;
use ztrs_scene::Pose;

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = repository();

    // The benchmark's scene and proposals (read from data-fixtures/; this call panics without them).
    let (scene, plans) = full_vocabulary_case();
    println!(
        "full-vocabulary case {}: {} agents, {} map polygons, {} proposals",
        scene.id,
        scene.agents.len(),
        scene.map.polygons.len(),
        plans.len()
    );
    assert_eq!(plans.len(), 8192, "one proposal per vocabulary entry");

    // The first 512 proposals through the batch scorer, on one thread, in the benchmark's settings.
    let scorer = Scorer::new(&scene)?;
    let slice: Vec<&[Pose]> = plans.iter().take(512).map(Vec::as_slice).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let scores = pool.install(|| scorer.score_batch_with_scene_reference(&slice, &SCORE_CONFIG))?;
    // The first proposal of the highest reward.
    let (best, score) = scores
        .proposals
        .iter()
        .enumerate()
        .reduce(|a, b| if b.1.pdm_score > a.1.pdm_score { b } else { a })
        .ok_or("no proposal was scored")?;
    let collisions = scores.proposals.iter().filter(|s| s.nc == 0.0).count();
    println!(
        "scored {}: best proposal {best} with reward {:.3} (NC {}, DAC {}, EP {:.3}); {collisions} at-fault collisions",
        scores.proposals.len(),
        score.pdm_score,
        score.nc,
        score.dac,
        score.ep
    );
    println!("reference plan: reward {:.3}", scores.reference.pdm_score);
    assert_eq!(scores.proposals.len(), slice.len());
    let unit = |r: f64| (0.0..=1.0).contains(&r);
    assert!(scores.proposals.iter().all(|s| unit(s.pdm_score)) && unit(scores.reference.pdm_score));
    assert!(
        collisions < scores.proposals.len(),
        "every proposal collides"
    );

    // The real benchmark set: scenes of datasets imported from ../shared (not in the repository).
    println!("real benchmark set ({} scenes):", REAL_SET.len());
    assert_eq!(REAL_SET.len(), 4, "the four real scenes");
    for real in REAL_SET {
        let state = if root.join(real.dataset).is_file() {
            "built"
        } else {
            "not built"
        };
        println!("  {} in {} ({state}): {}", real.id, real.dataset, real.why);
        // The commands below build every dataset the set names.
        assert!(REAL_SET_COMMANDS.contains(&format!("--out {}", real.dataset)));
    }
    println!("built from the repository root, ../shared present, with:");
    for line in REAL_SET_COMMANDS.lines() {
        println!("  {line}");
    }
    Ok(())
}
