//! The inputs the reward-table integration tests share: a scratch folder per test, and a few
//! conformance scenes with a slice of the 8192-entry vocabulary.

#![allow(clippy::unwrap_used, dead_code)]

use std::path::PathBuf;
use ztrs_scene::{Dataset, DatasetEntry};
use ztrs_testkit::fixtures;
use ztrs_vocab::Vocabulary;

/// A fresh folder for one test (the process id keeps parallel test runs apart).
pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ztrs-rewards-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `scenes` conformance scene cases (spread over the suite) and every `step`-th vocabulary entry.
pub(crate) fn inputs(scenes: usize, step: usize) -> (Dataset, Vocabulary) {
    let files: Vec<PathBuf> = ztrs_conformance::list_cases(&[fixtures().join("conformance/epdms")])
        .unwrap()
        .into_iter()
        .filter(|p| !p.to_string_lossy().contains("fullvocab"))
        .collect();
    let stride = (files.len() / scenes).max(1);
    let mut dataset = Dataset::new();
    for path in files.iter().step_by(stride).take(scenes) {
        let scene = ztrs_conformance::read_case_scene(path).unwrap();
        dataset
            .push(DatasetEntry {
                scene,
                previous: None,
            })
            .unwrap();
    }
    let full = Vocabulary::load_npy(&fixtures().join("vocab/navsim_8192.npy")).unwrap();
    let vocab =
        Vocabulary::new(full.trajectories().iter().step_by(step).copied().collect()).unwrap();
    (dataset, vocab)
}
