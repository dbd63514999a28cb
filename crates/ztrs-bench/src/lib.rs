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

/// A scene of the real benchmark set: the dataset it is imported into, its id, and why it is there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RealScene {
    /// The dataset file, relative to the repository root (built from ../shared with the commands of
    /// [`REAL_SET_COMMANDS`]).
    pub dataset: &'static str,
    /// The scene id.
    pub id: &'static str,
    /// What makes it hard.
    pub why: &'static str,
}

/// The real scenes `cargo xtask bench epdms --dataset <d> --id <id>` is measured on (issue 18): the
/// sample with the most agents of each source, among those with large maps.
pub const REAL_SET: [RealScene; 4] = [
    RealScene {
        dataset: "out/real/val.ztrs",
        id: "USA_Lanker-2_18_T-1/ego-2979/t2.0",
        why: "NGSIM Lankershim: 73 agents, 200 map polygons (an arterial with intersections)",
    },
    RealScene {
        dataset: "out/real/val.ztrs",
        id: "USA_US101-22_1_T-1/ego-643/t2.0",
        why: "NGSIM US-101: 45 agents, 34 polygons (dense highway traffic)",
    },
    RealScene {
        dataset: "out/real/val.ztrs",
        id: "CHN_SIND-7281_150_T-225/ego-10051/t29.0",
        why: "SinD: 22 agents, 68 polygons (the signalised intersection, a left turn)",
    },
    RealScene {
        dataset: "out/real/sumo.ztrs",
        id: "DEU_Flensburg-72_1_T-1/ego-361/t6.0",
        why: "SUMO Flensburg: 53 agents, 101 polygons",
    },
];

/// The commands that build the datasets of [`REAL_SET`] (from the repository root, ../shared present).
pub const REAL_SET_COMMANDS: &str = "S=../shared/data/commonroad
cargo xtask import --commonroad $( (ls $S/sind/*.xml.gz | grep -v solution | grep CHN_SIND-7281_; \
    ls $S/ngsim/*.xml.gz | grep -v solution | awk 'NR%3==1') ) --out out/real/val.ztrs
cargo xtask import --commonroad $(ls $S/sumo/*.xml.gz | grep -v solution) --out out/real/sumo.ztrs";
