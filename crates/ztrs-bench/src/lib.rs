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

/// The scene and the proposals (the 8192 vocabulary plans) of the full-vocabulary conformance case.
///
/// # Panics
/// If the fixtures are missing or broken (a benchmark cannot run without them).
pub fn full_vocabulary_case() -> (Scene, Vec<Vec<Pose>>) {
    let path = fixtures().join("conformance/epdms/v_fullvocab_intersection_1900.json.gz");
    let vocab = ztrs_vocab::Vocabulary::load_npy(&fixtures().join("vocab/navsim_8192.npy"))
        .unwrap_or_else(|e| panic!("vocabulary fixture: {e}"));
    let case =
        ztrs_conformance::read_scene_case(&path).unwrap_or_else(|e| panic!("case fixture: {e}"));
    let scene = case
        .to_scene(&path)
        .unwrap_or_else(|e| panic!("case fixture: {e}"));
    let plans = case
        .proposals
        .iter()
        .map(|p| {
            p.poses(|i| vocab.poses(i))
                .unwrap_or_else(|| panic!("{} is not in the vocabulary", p.label()))
        })
        .collect();
    (scene, plans)
}
