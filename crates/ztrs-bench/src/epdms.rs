//! `bench epdms`: throughput of the full scorer (composition, simulation and every sub-score, scene
//! preparation included) on one scene's batch of plans, per core: a conformance case's proposals, or a
//! real scene (docs/epdms-performance.md, [`crate::REAL_SET`]) with every vocabulary entry.

use crate::{Error, Result, SCORE_CONFIG, best_of};
use std::fmt;
use std::path::PathBuf;
use ztrs_epdms::score::Scorer;
use ztrs_scene::{Dataset, Pose, Scene};
use ztrs_vocab::Vocabulary;

/// The scene the batch is scored in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Input {
    /// A conformance case, with its proposals.
    Case(PathBuf),
    /// A scene of a dataset, with every vocabulary entry, against its stored PDM-Closed plan (planned
    /// with the config at `pdm_closed` when it has none; planning is not timed).
    Real {
        /// The dataset file.
        dataset: PathBuf,
        /// The scene id.
        id: String,
        /// PDM-Closed settings (TOML), read only when the scene has no plan.
        pdm_closed: PathBuf,
    },
}

/// What to measure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The scene and its plans.
    pub input: Input,
    /// The vocabulary the case's `vocab_index` proposals refer to (or every entry of which a real
    /// scene is scored with).
    pub vocab: PathBuf,
    /// Worker threads of the scorer.
    pub threads: usize,
    /// Timed repetitions (the best counts).
    pub repeats: usize,
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The scene id.
    pub scene_id: String,
    /// Plans scored per batch.
    pub trajectories: usize,
    /// Worker threads.
    pub threads: usize,
    /// Agents of the scene.
    pub agents: usize,
    /// Map polygons of the scene.
    pub map_polygons: usize,
    /// Timed repetitions.
    pub repeats: usize,
    /// The best batch time, seconds (scene preparation included).
    pub best_s: f64,
    /// The mean reward of the batch (a checksum: the same for any thread count).
    pub mean_pdm_score: f64,
}

impl Report {
    /// Plans scored per second.
    pub fn trajectories_per_s(&self) -> f64 {
        self.trajectories as f64 / self.best_s
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let per_s = self.trajectories_per_s();
        writeln!(
            f,
            "case: {}  trajectories: {}  threads: {}  agents: {}  map polygons: {}",
            self.scene_id, self.trajectories, self.threads, self.agents, self.map_polygons
        )?;
        writeln!(
            f,
            "best of {}: {:.3} ms per batch (scene preparation included)",
            self.repeats,
            self.best_s * 1e3
        )?;
        writeln!(f, "mean pdm_score: {:.6}", self.mean_pdm_score)?;
        writeln!(f, "trajectories_per_s: {per_s:.0}")?;
        writeln!(
            f,
            "trajectories_per_s_per_core: {:.0}",
            per_s / self.threads as f64
        )
    }
}

/// The scene and plans of `input` (module doc).
///
/// # Errors
/// The case, dataset or config cannot be read; [`Error::Input`] for a scene id not in the dataset or
/// a proposal not in `vocab`; [`Error::Planner`] when the scene cannot be planned.
pub fn inputs(input: &Input, vocab: &Vocabulary) -> Result<(Scene, Vec<Vec<Pose>>)> {
    match input {
        Input::Case(case) => crate::case_inputs(case, vocab),
        Input::Real {
            dataset: path,
            id,
            pdm_closed,
        } => {
            let dataset = Dataset::load(path)?;
            let mut scene = dataset
                .get(id)
                .ok_or_else(|| {
                    Error::input(path.display().to_string(), format!("no scene {id:?}"))
                })?
                .clone();
            if scene.reference_plan.is_none() {
                let config = ztrs_agent::planners::pdm_config(pdm_closed)?;
                scene.reference_plan = Some(ztrs_planner::plan(&scene, &config)?.poses);
            }
            let plans = (0..vocab.len())
                .filter_map(|i| vocab.poses(i).map(|p| p.to_vec()))
                .collect();
            Ok((scene, plans))
        }
    }
}

/// Scores the batch `repeats` times on `threads` threads (a scorer made anew each time).
///
/// # Errors
/// As [`inputs`]; [`Error::Threads`] when the pool cannot be built, [`Error::Epdms`] when the scorer
/// refuses the scene.
pub fn run(options: &Options) -> Result<Report> {
    let vocab = Vocabulary::load_npy(&options.vocab)?;
    let (scene, plans) = inputs(&options.input, &vocab)?;
    let refs: Vec<&[Pose]> = plans.iter().map(Vec::as_slice).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()?;
    let (best_s, batch) = best_of(options.repeats, || {
        pool.install(|| -> Result<_> {
            let scorer = Scorer::new(&scene)?;
            Ok(scorer.score_batch_with_scene_reference(&refs, &SCORE_CONFIG)?)
        })
    })?;
    let checksum = batch.proposals.iter().map(|s| s.pdm_score).sum::<f64>();
    Ok(Report {
        scene_id: scene.id.clone(),
        trajectories: plans.len(),
        threads: options.threads,
        agents: scene.agents.len(),
        map_polygons: scene.map.polygons.len(),
        repeats: options.repeats,
        best_s,
        mean_pdm_score: checksum / plans.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::repository;

    #[test]
    fn a_case_is_scored_and_reported_in_five_lines() {
        let options = Options {
            input: Input::Case(
                repository().join("data-fixtures/conformance/epdms/v_curve_1050.json.gz"),
            ),
            vocab: repository().join(crate::VOCABULARY),
            threads: 1,
            repeats: 2,
        };
        let report = run(&options).unwrap();
        assert!(report.trajectories > 0 && report.best_s > 0.0);
        assert!((0.0..=1.0).contains(&report.mean_pdm_score));
        // The checksum does not depend on the thread count.
        let two = run(&Options {
            threads: 2,
            ..options.clone()
        })
        .unwrap();
        assert_eq!(two.mean_pdm_score, report.mean_pdm_score);
        let text = report.to_string();
        let keys: Vec<&str> = text
            .lines()
            .map(|l| l.split(':').next().unwrap_or_default())
            .collect();
        assert_eq!(
            keys,
            [
                "case",
                "best of 2",
                "mean pdm_score",
                "trajectories_per_s",
                "trajectories_per_s_per_core"
            ],
            "{text}"
        );
    }

    #[test]
    fn a_real_scene_gets_every_entry_and_a_plan_when_it_has_none() {
        let dir = std::env::temp_dir().join(format!("ztrs-bench-epdms-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("one.ztrs");
        let mut dataset = Dataset::new();
        let mut scene =
            ztrs_conformance::read_case_scene(&repository().join(crate::FULL_VOCABULARY_CASE))
                .unwrap();
        scene.reference_plan = None;
        let id = scene.id.clone();
        dataset
            .push(ztrs_scene::DatasetEntry {
                scene,
                previous: None,
            })
            .unwrap();
        dataset.save(&path).unwrap();
        let vocab = Vocabulary::load_npy(&repository().join(crate::VOCABULARY)).unwrap();
        let input = |id: &str| Input::Real {
            dataset: path.clone(),
            id: id.into(),
            pdm_closed: repository().join("xtask/configs/pdm-closed.toml"),
        };
        let (scene, plans) = inputs(&input(&id), &vocab).unwrap();
        assert_eq!(plans.len(), vocab.len());
        assert_eq!(scene.reference_plan.map(|p| p.len()), Some(51));
        let error = inputs(&input("no/such/scene"), &vocab)
            .unwrap_err()
            .to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            error.contains("one.ztrs") && error.contains("no scene \"no/such/scene\""),
            "{error}"
        );
    }
}
