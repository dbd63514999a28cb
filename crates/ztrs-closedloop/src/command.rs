//! The body of a closed-loop run (`cargo xtask closed-loop`) on a loaded dataset: the episode starts
//! ([`starts`]: the samples cut from a recording, spread evenly, shifted by a seed), the episodes driven
//! in parallel with progress ([`run`]), the [`RunReport`] and the pictures asked for ([`Run::pictures`]:
//! `first`, `worst` or an episode id, and their file names). It reads and writes nothing: the caller
//! loads the dataset, writes the report ([`RunReport`], [`crate::episodes_csv`]) and draws the pictures
//! (`ztrs_viz::EpisodeFilm` over [`crate::run_episode_watched`]).

use crate::{
    ClosedLoopConfig, ClosedLoopReport, Driver, EpisodeResult, Error, Result, RunReport,
    run_episodes,
};
use ztrs_eval::Traffic;
use ztrs_scene::{Dataset, EntryOrigin, Progress, Recording, SceneKey};

/// The episode starts of `dataset` among the samples `indices`: those cut from a recording (unedited),
/// in order; `n` of them spread evenly (episode k is the cut sample `(⌊k · step⌋ + seed) mod count`,
/// `step = count / n`), or all of them when `n` is 0 or at least their count.
pub fn starts<'a>(
    dataset: &'a Dataset,
    indices: &[usize],
    n: usize,
    seed: u64,
) -> Vec<(&'a Recording, &'a SceneKey)> {
    let cut: Vec<(&Recording, &SceneKey)> = indices
        .iter()
        .filter_map(|&i| match dataset.origin(i) {
            Some(EntryOrigin::Recording {
                recording,
                key,
                edit: None,
            }) => Some((dataset.recordings()[*recording].as_ref(), key)),
            _ => None,
        })
        .collect();
    if n == 0 || n >= cut.len() {
        return cut;
    }
    let step = cut.len() as f64 / n as f64;
    (0..n)
        .map(|k| cut[((k as f64 * step) as usize + seed as usize) % cut.len()])
        .collect()
}

/// What a run is asked to do.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// The planner's name in the report (`pdm-closed`, `model <checkpoint>`, ...).
    pub planner: String,
    /// The dataset, as the report names it.
    pub dataset: String,
    /// What the other road users do: a name of [`Traffic::NAMES`].
    pub agents: String,
    /// At most this many episodes (0: every start; [`starts`]).
    pub episodes: usize,
    /// Shifts which samples the spread takes ([`starts`]).
    pub seed: u64,
    /// The longest episode, s.
    pub duration_s: f64,
    /// The episodes to draw: `first`, `worst` or episode ids (checked before any episode runs).
    pub pictures: Vec<String>,
}

/// A finished run: the report and what the pictures need.
#[derive(Clone, Debug)]
pub struct Run<'a> {
    /// The report (the JSON document).
    pub report: RunReport,
    /// Every episode, in start order.
    pub episodes: Vec<EpisodeResult>,
    /// The starts, in order (a recording and a key each).
    pub starts: Vec<(&'a Recording, &'a SceneKey)>,
    /// How the episodes were driven.
    pub config: ClosedLoopConfig,
    pictures: Vec<String>,
}

/// One picture asked for: the episode to drive again and draw, and the file name it gets.
#[derive(Clone, Debug)]
pub struct Picture<'a> {
    /// The episode's index in [`Run::episodes`].
    pub episode: usize,
    /// The episode's recording.
    pub recording: &'a Recording,
    /// The episode's start.
    pub key: &'a SceneKey,
    /// `<prefix>-<episode id>.png`, `/` and spaces in the id made `_`.
    pub file_name: String,
}

/// Drives the episodes of `dataset` among the samples `indices` with `driver` ([`RunOptions`]),
/// reporting one step per episode to `progress` (task `episodes`).
///
/// # Errors
/// [`Error::NoEpisode`] when no selected sample is cut from a recording; [`Error::UnknownEpisode`]
/// for a picture that names no episode of the run; [`Error::Config`] for an unknown traffic name or
/// settings that cannot drive; the first error of an episode, in episode order.
pub fn run<'a>(
    dataset: &'a Dataset,
    indices: &[usize],
    driver: Driver<'_>,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<Run<'a>> {
    let starts = starts(dataset, indices, options.episodes, options.seed);
    if starts.is_empty() {
        return Err(Error::NoEpisode {
            dataset: options.dataset.clone(),
        });
    }
    if let Some(wanted) = options.pictures.iter().find(|w| {
        !matches!(w.as_str(), "first" | "worst") && !starts.iter().any(|(_, k)| k.scene.id == **w)
    }) {
        return Err(Error::UnknownEpisode {
            wanted: wanted.clone(),
        });
    }
    let traffic = Traffic::by_name(&options.agents).ok_or_else(|| Error::Config {
        field: "agents",
        reason: format!("{}: expected log-replay or idm", options.agents),
    })?;
    let config = ClosedLoopConfig {
        duration_s: options.duration_s,
        traffic,
        ..ClosedLoopConfig::default()
    };
    let started = std::time::Instant::now();
    let task = progress.task("episodes", starts.len() as u64);
    let episodes = run_episodes(&starts, driver, &config, &|| task.advance(1));
    task.finish();
    let episodes = episodes?;
    let seconds = started.elapsed().as_secs_f64();
    let report = ClosedLoopReport::new(
        &options.planner,
        &options.dataset,
        &options.agents,
        &episodes,
    );
    Ok(Run {
        report: RunReport {
            report,
            duration_s: options.duration_s,
            seconds,
        },
        episodes,
        starts,
        config,
        pictures: options.pictures.clone(),
    })
}

impl<'a> Run<'a> {
    /// Who drove, as the pictures say it: `<planner> (<agents> traffic)`.
    pub fn who(&self) -> String {
        format!(
            "{} ({} traffic)",
            self.report.report.planner, self.report.report.agents
        )
    }

    /// The index of the episode `wanted` names: `first`, `worst` (the lowest HD-Score, the first of
    /// equals) or an episode id.
    pub fn episode_index(&self, wanted: &str) -> Option<usize> {
        match wanted {
            "first" => (!self.episodes.is_empty()).then_some(0),
            "worst" => self
                .episodes
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.hd_score.total_cmp(&b.1.hd_score))
                .map(|(i, _)| i),
            id => self.episodes.iter().position(|e| e.id == id),
        }
    }

    /// The pictures asked for ([`RunOptions::pictures`]), in order, each with its file name
    /// ([`Picture::file_name`]).
    ///
    /// # Errors
    /// [`Error::UnknownEpisode`] for a name that picks no episode.
    pub fn pictures(&self, prefix: &str) -> Result<Vec<Picture<'a>>> {
        self.pictures
            .iter()
            .map(|wanted| {
                let episode = self
                    .episode_index(wanted)
                    .ok_or_else(|| Error::UnknownEpisode {
                        wanted: wanted.clone(),
                    })?;
                let (recording, key) = self.starts[episode];
                Ok(Picture {
                    episode,
                    recording,
                    key,
                    file_name: format!("{prefix}-{}.png", key.scene.id.replace(['/', ' '], "_")),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    use ztrs_scene::synthetic::{road_key, road_recording, road_scene};
    use ztrs_scene::{DatasetEntry, RecordingEdit, Task};

    /// Eight samples cut from the synthetic road (t0 = 50, 60, ..., 120), a standalone scene and an
    /// edited sample (neither is an episode start).
    fn dataset() -> Dataset {
        let mut d = Dataset::new();
        let recording = Arc::new(road_recording());
        let keys = (0..8).map(|k| road_key(50 + 10 * k)).collect();
        d.push_recording(recording, keys).unwrap();
        d.push(DatasetEntry {
            scene: road_scene(),
            previous: None,
        })
        .unwrap();
        let mut key = road_key(140);
        key.scene.id = "road/edited".into();
        key.previous = None;
        let edit = RecordingEdit {
            added: Vec::new(),
            hidden: vec![2],
            synthetic_ego: false,
            note: "test".into(),
        };
        d.push_edited(0, key, edit).unwrap();
        d
    }

    fn ids(starts: &[(&Recording, &SceneKey)]) -> Vec<String> {
        starts.iter().map(|(_, k)| k.scene.id.clone()).collect()
    }

    #[test]
    fn starts_are_the_unedited_cut_samples_spread_evenly() {
        let d = dataset();
        let all: Vec<usize> = (0..d.len()).collect();
        let t =
            |ticks: &[i64]| -> Vec<String> { ticks.iter().map(|t| format!("road/t{t}")).collect() };
        assert_eq!(
            ids(&starts(&d, &all, 0, 0)),
            t(&[50, 60, 70, 80, 90, 100, 110, 120])
        );
        assert_eq!(ids(&starts(&d, &all, 8, 3)), ids(&starts(&d, &all, 0, 0)));
        // step 8 / 3: samples 0, 2, 5; shifted by one: 1, 3, 6; wrapping around.
        assert_eq!(ids(&starts(&d, &all, 3, 0)), t(&[50, 70, 100]));
        assert_eq!(ids(&starts(&d, &all, 3, 1)), t(&[60, 80, 110]));
        assert_eq!(ids(&starts(&d, &all, 3, 3)), t(&[80, 100, 50]));
        assert_eq!(ids(&starts(&d, &[7, 1, 8, 9], 0, 0)), t(&[120, 60]));
    }

    fn options(pictures: &[&str]) -> RunOptions {
        RunOptions {
            planner: "human".into(),
            dataset: "road.ztrs".into(),
            agents: "idm".into(),
            episodes: 3,
            seed: 0,
            duration_s: 2.0,
            pictures: pictures.iter().map(|p| (*p).to_string()).collect(),
        }
    }

    /// Counts the steps reported.
    struct Count(Arc<AtomicU64>);

    impl Progress for Count {
        fn task(&self, _what: &str, _len: u64) -> Box<dyn Task> {
            Box::new(Count(self.0.clone()))
        }
    }

    impl Task for Count {
        fn advance(&self, n: u64) {
            let _ = self.0.fetch_add(n, Ordering::Relaxed);
        }
        fn message(&self, _text: &str) {}
        fn finish(&self) {}
    }

    #[test]
    fn a_run_reports_its_episodes_and_finds_its_pictures() {
        let d = dataset();
        let all: Vec<usize> = (0..d.len()).collect();
        let steps = Arc::new(AtomicU64::new(0));
        let run = run(
            &d,
            &all,
            Driver::LogReplay,
            &options(&["first", "worst", "road/t100"]),
            &Count(steps.clone()),
        )
        .unwrap();
        assert_eq!(steps.load(Ordering::Relaxed), 3);
        assert_eq!(ids(&run.starts), ["road/t50", "road/t70", "road/t100"]);
        assert_eq!(run.episodes.len(), 3);
        assert_eq!(run.report.report.overall.episodes, 3);
        assert_eq!(run.report.report.agents, "idm");
        assert_eq!(run.report.duration_s, 2.0);
        assert!(matches!(run.config.traffic, Traffic::Idm(_)));
        assert_eq!(run.who(), "human (idm traffic)");
        let pictures = run.pictures("human").unwrap();
        let named: Vec<(usize, &str)> = pictures
            .iter()
            .map(|p| (p.episode, p.file_name.as_str()))
            .collect();
        // The human scores the same everywhere: the worst is the first of equals.
        assert_eq!(
            named,
            [
                (0, "human-road_t50.png"),
                (0, "human-road_t50.png"),
                (2, "human-road_t100.png")
            ]
        );
        assert_eq!(pictures[2].key.scene.id, "road/t100");
    }

    #[test]
    fn a_run_without_starts_or_with_an_unknown_picture_is_refused_before_driving() {
        let d = dataset();
        let steps = Arc::new(AtomicU64::new(0));
        let e = run(
            &d,
            &[8, 9],
            Driver::LogReplay,
            &options(&[]),
            &Count(steps.clone()),
        )
        .unwrap_err();
        assert!(
            matches!(&e, Error::NoEpisode { dataset } if dataset == "road.ztrs"),
            "{e}"
        );
        let all: Vec<usize> = (0..d.len()).collect();
        // road/t60 is a sample, but not one of the three episodes.
        let e = run(
            &d,
            &all,
            Driver::LogReplay,
            &options(&["first", "road/t60"]),
            &Count(steps.clone()),
        )
        .unwrap_err();
        assert!(
            matches!(&e, Error::UnknownEpisode { wanted } if wanted == "road/t60"),
            "{e}"
        );
        let mut unknown = options(&[]);
        unknown.agents = "swarm".into();
        let e = run(&d, &all, Driver::LogReplay, &unknown, &Count(steps.clone())).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Config {
                    field: "agents",
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(steps.load(Ordering::Relaxed), 0);
    }
}
