//! Shared inputs of the benchmarks: the fixture cases and vocabulary, loaded the same way every time.
//!
//! The benchmarks themselves are under `benches/` (criterion); `cargo xtask bench` prints the headline
//! numbers without criterion.

use std::path::PathBuf;
use ztrs_scene::{Pose, Scene};

/// `data-fixtures/` of the repository.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data-fixtures")
}

/// The scene and the vocabulary plans of the full-vocabulary conformance case (8192 trajectories).
///
/// # Panics
/// If the fixtures are missing or broken (a benchmark cannot run without them).
pub fn full_vocabulary_case() -> (Scene, Vec<Vec<Pose>>) {
    let case = fixtures().join("conformance/epdms/v_fullvocab_intersection_1900.json.gz");
    let vocab = ztrs_vocab::Vocabulary::load_npy(&fixtures().join("vocab/navsim_8192.npy"))
        .unwrap_or_else(|e| panic!("vocabulary fixture: {e}"));
    let scene = ztrs_import::conformance::read_case_scene(&case)
        .unwrap_or_else(|e| panic!("case fixture: {e}"));
    let plans = (0..vocab.len())
        .filter_map(|i| vocab.poses(i))
        .map(|p| p.to_vec())
        .collect();
    (scene, plans)
}
