//! The benchmarks of the workspace: what `cargo xtask bench epdms|load|viz|render|model|comfort`
//! measures and prints, and the inputs it shares with the criterion benchmarks under `benches/`.
//!
//! Each measurement is a module with an `Options` struct (the inputs, as files or loaded values), a
//! `run` function that builds its inputs, times them (best of `repeats`, [`best_of`]) and returns a
//! typed `Report` whose `Display` is what the command prints:
//!
//! - [`epdms`]: throughput of the full scorer (composition, simulation and every sub-score) on a
//!   conformance case or a real scene of [`REAL_SET`], per core;
//! - [`load`]: seconds to load a dataset of conformance scenes repeated under new ids;
//! - [`viz`]: milliseconds per bird's-eye-view picture, bare and with 2048 vocabulary trajectories;
//! - [`render`]: camera and BEV sensor frames per second on one core, per source group;
//! - [`model`]: the scorer's inference frames per second at 8192 candidates and a batch-16 training
//!   step; [`torch`]: the same network and loss in PyTorch, checked against candle and timed;
//! - [`comfort`]: EC verdicts from reward tables of several comfort encodings against the exact series.
//!
//! The shared inputs: the full-vocabulary conformance case ([`FULL_VOCABULARY_CASE`],
//! [`case_inputs`], [`full_vocabulary_case`]), the scorer settings of every scoring benchmark
//! ([`SCORE_CONFIG`]) and the real scenes of docs/epdms-performance.md ([`REAL_SET`]).
//!
//! The scenes of `render` and `model` are a dataset file or CommonRoad files imported on the fly
//! ([`Scenes`], through `ztrs_import::import`, which reports its progress).
//!
//! What it does not do: assert anything about speed (wall-clock figures live here and in `cargo xtask
//! bench`, never in test assertions), or read the environment (the caller passes the scratch folder,
//! the malloc setting and the torch work folder).

pub mod comfort;
pub mod epdms;
mod error;
pub mod load;
pub mod model;
pub mod render;
pub mod torch;
pub mod viz;

pub use error::{Error, Result};

use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig};
use ztrs_scene::{Dataset, Pose, Progress, Scene};
use ztrs_vocab::Vocabulary;

/// The full-vocabulary conformance case (8192 proposals at an intersection), relative to the
/// repository root: what `bench epdms` scores and `bench viz` draws by default, and the scene of
/// `benches/epdms.rs`.
pub const FULL_VOCABULARY_CASE: &str =
    "data-fixtures/conformance/epdms/v_fullvocab_intersection_1900.json.gz";

/// The reference 8192-entry vocabulary, relative to the repository root.
pub const VOCABULARY: &str = "data-fixtures/vocab/navsim_8192.npy";

/// The real CommonRoad recordings of the repository (SinD, NGSIM, SUMO), relative to its root: the
/// scenes of `bench model`, and of `bench render` by default.
pub const COMMONROAD_FIXTURES: &str = "data-fixtures/commonroad";

/// The importer settings the CommonRoad scenes of a bench are imported with, relative to the
/// repository root.
pub const IMPORT_CONFIG: &str = "xtask/configs/import.toml";

/// The scorer settings of every scoring benchmark: reward-generation EP, no human filter, no states
/// or comfort series kept.
pub const SCORE_CONFIG: ScoreConfig = ScoreConfig {
    progress_mode: ProgressMode::RewardGeneration,
    human_filter: HumanFilter::Off,
    keep_states: false,
    keep_comfort_series: false,
};

/// The repository root of this checkout (`ztrs_testkit::repo_root`).
pub fn repository() -> PathBuf {
    ztrs_testkit::repo_root()
}

/// `data-fixtures/` of the repository (`ztrs_testkit::fixtures`).
pub fn fixtures() -> PathBuf {
    ztrs_testkit::fixtures()
}

/// The scene of the conformance case at `case` and its proposals as local plans (`vocab_index`
/// proposals looked up in `vocab`).
///
/// # Errors
/// [`Error::Conformance`] when the case cannot be read, [`Error::Input`] naming a proposal that is
/// not in `vocab`.
pub fn case_inputs(case: &Path, vocab: &Vocabulary) -> Result<(Scene, Vec<Vec<Pose>>)> {
    let read = ztrs_conformance::read_scene_case(case)?;
    let scene = read.to_scene(case)?;
    let plans = read
        .proposals
        .iter()
        .map(|p| {
            p.poses(|i| vocab.poses(i)).ok_or_else(|| {
                Error::input(
                    case.display().to_string(),
                    format!("{} out of range", p.label()),
                )
            })
        })
        .collect::<Result<_>>()?;
    Ok((scene, plans))
}

/// The scene and the proposals (the 8192 vocabulary plans) of [`FULL_VOCABULARY_CASE`], read from
/// this checkout (for the criterion benchmarks, which have no error path).
///
/// # Panics
/// If the fixtures are missing or broken (a benchmark cannot run without them).
pub fn full_vocabulary_case() -> (Scene, Vec<Vec<Pose>>) {
    let vocab = Vocabulary::load_npy(&repository().join(VOCABULARY))
        .unwrap_or_else(|e| panic!("vocabulary fixture: {e}"));
    case_inputs(&repository().join(FULL_VOCABULARY_CASE), &vocab)
        .unwrap_or_else(|e| panic!("case fixture: {e}"))
}

/// Where the scenes of a bench come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Scenes {
    /// A dataset file.
    Dataset(PathBuf),
    /// CommonRoad files or folders, imported now (not timed).
    CommonRoad {
        /// The files or folders.
        inputs: Vec<PathBuf>,
        /// The importer settings (TOML with a `[commonroad]` table, [`IMPORT_CONFIG`]).
        config: PathBuf,
    },
}

impl Scenes {
    /// The CommonRoad files `inputs` with the settings of [`IMPORT_CONFIG`].
    pub fn commonroad(inputs: Vec<PathBuf>) -> Self {
        Scenes::CommonRoad {
            inputs,
            config: PathBuf::from(IMPORT_CONFIG),
        }
    }

    /// The dataset: loaded, or imported (reporting to `progress`).
    ///
    /// # Errors
    /// [`Error::Scene`] when the dataset cannot be loaded, [`Error::Import`] when the files cannot be
    /// imported.
    pub fn load(&self, progress: &dyn Progress) -> Result<Dataset> {
        match self {
            Scenes::Dataset(path) => Ok(Dataset::load(path)?),
            Scenes::CommonRoad { inputs, config } => {
                let config = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(config)?;
                let options = ztrs_import::ImportOptions::recordings(inputs.clone(), config);
                Ok(ztrs_import::import(options, progress)?.0)
            }
        }
    }
}

/// The best (shortest) of `repeats` timings of `f` (at least one), seconds, and the value of its last
/// call.
///
/// # Errors
/// The first error of `f`.
pub fn best_of<T>(repeats: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut timed = || -> Result<(f64, T)> {
        let start = Instant::now();
        let value = f()?;
        Ok((start.elapsed().as_secs_f64(), value))
    };
    let (mut best, mut last) = timed()?;
    for _ in 1..repeats {
        let (seconds, value) = timed()?;
        best = best.min(seconds);
        last = value;
    }
    Ok((best, last))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_of_runs_at_least_once_and_keeps_the_last_value() {
        let mut calls = 0;
        let (best, last) = best_of(3, || {
            calls += 1;
            Ok(calls)
        })
        .unwrap();
        assert_eq!((calls, last), (3, 3));
        assert!(best.is_finite() && best >= 0.0, "{best}");
        // Zero repeats still measure once.
        assert_eq!(best_of(0, || Ok(7)).unwrap().1, 7);
        let error = best_of(2, || -> Result<()> { Err(Error::input("x", "y")) }).unwrap_err();
        assert_eq!(error.to_string(), "x: y");
    }

    #[test]
    fn the_full_vocabulary_case_has_every_entry() {
        let (scene, plans) = full_vocabulary_case();
        assert_eq!(plans.len(), 8192, "{}", scene.id);
        assert!(plans.iter().all(|p| p.len() == 40));
    }
}
