//! The clustering corpus: every recorded vehicle's 4 s future in its own rear-axle frame.
//!
//! A window is one vehicle over t = 0 … 4.0 s (41 frames at 10 Hz, all present), expressed in the frame
//! of its rear axle at t = 0 and kept as the 40 poses at t = 0.1 … 4.0 s (the vocabulary layout).
//! Sources, per scene of a [`Dataset`]:
//! - every agent of class [`AgentClass::Vehicle`] whose 41 frames are all present. Agent poses are box
//!   centres; the rear axle is put `REAR_AXLE_FRACTION × length` behind the centre along the heading
//!   (the Pacifica's proportion, 1.461 m of 5.176 m, applied to every car);
//! - the ego: its current rear-axle pose and its recorded future (40 states at 0.1 s), if recorded.
//!
//! Scenes of one recording overlap in time (one scene per ego every 2 s), so the same car is seen in
//! many scenes. Windows are deduplicated on (source file, object id, start time in 0.1 s ticks); the
//! first one in dataset order wins, an ego window before an agent window of the same scene. The result
//! is sorted by that key, so it does not depend on the order of the scenes.
//!
//! [`CorpusStats`] is what an extraction saw, in the form the build and quality summaries write
//! (JSON); [`load`] reads the dataset the commands extract from and says how long it took ([`Loaded`]).

use crate::{Error, POSES, Result, Trajectory};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_scene::{AgentClass, Dataset, NUM_FRAMES, Scene};

/// Rear axle to box centre over box length, from the Pacifica (1.461 / 5.176).
pub const REAR_AXLE_FRACTION: f64 = 1.461 / 5.176;

/// Values per flattened trajectory (40 poses × 3).
pub const DIM: usize = POSES * 3;

/// The identity of a window: where it comes from and when it starts.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct WindowKey {
    /// The source file of the scene.
    pub file: String,
    /// The recorded object (agent id, or the ego's object id).
    pub object: String,
    /// Start time in 0.1 s ticks since the start of the recording.
    pub start_tick: i64,
}

/// A set of trajectories to cluster, with their keys, sorted by key.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Corpus {
    keys: Vec<WindowKey>,
    groups: Vec<String>,
    trajectories: Vec<Trajectory>,
}

/// What an extraction saw (in JSON: `scenes`, `windows_seen`, `incomplete_vehicle_windows`,
/// `windows`, `by_group`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CorpusStats {
    /// Scenes read (after the filter).
    pub scenes: usize,
    /// Windows found before deduplication.
    pub windows_seen: usize,
    /// Vehicle agents skipped because a frame is missing.
    #[serde(rename = "incomplete_vehicle_windows")]
    pub incomplete: usize,
    /// Distinct windows kept.
    #[serde(rename = "windows")]
    pub kept: usize,
    /// Distinct windows kept per data group.
    pub by_group: BTreeMap<String, usize>,
}

impl Corpus {
    /// A corpus from explicit trajectories (keys are their indices, group `memory`).
    ///
    /// # Errors
    /// [`Error::NonFinite`] (path `<memory>`).
    pub fn from_trajectories(trajectories: Vec<Trajectory>) -> Result<Self> {
        check_finite(&trajectories)?;
        let keys = (0..trajectories.len())
            .map(|i| WindowKey {
                file: "<memory>".into(),
                object: i.to_string(),
                start_tick: 0,
            })
            .collect();
        let groups = vec!["memory".to_string(); trajectories.len()];
        Ok(Corpus {
            keys,
            groups,
            trajectories,
        })
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.trajectories.len()
    }

    /// `true` when there is no window.
    pub fn is_empty(&self) -> bool {
        self.trajectories.is_empty()
    }

    /// The trajectories, sorted by key.
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }

    /// The keys, in the same order.
    pub fn keys(&self) -> &[WindowKey] {
        &self.keys
    }

    /// The data group of each window, in the same order.
    pub fn groups(&self) -> &[String] {
        &self.groups
    }

    /// The trajectories as one row-major `len × 120` array.
    pub fn flattened(&self) -> Vec<f32> {
        self.trajectories
            .iter()
            .flatten()
            .flatten()
            .copied()
            .collect()
    }

    /// The windows whose key satisfies `keep`, in the same order.
    pub fn filter(&self, keep: impl Fn(&WindowKey) -> bool) -> Corpus {
        let mut out = Corpus::default();
        for ((key, group), t) in self.keys.iter().zip(&self.groups).zip(&self.trajectories) {
            if keep(key) {
                out.keys.push(key.clone());
                out.groups.push(group.clone());
                out.trajectories.push(*t);
            }
        }
        out
    }
}

/// `true` if `file` belongs to the held-out part: blake3 of the file name, as a number in [0, 1), is
/// below `fraction`. Deterministic and independent of the other files.
pub fn is_held_out(file: &str, fraction: f64) -> bool {
    let hash = blake3::hash(file.as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&hash.as_bytes()[..8]);
    let unit = (u64::from_le_bytes(first) >> 11) as f64 / (1u64 << 53) as f64;
    unit < fraction
}

/// Extracts the distinct vehicle windows of the scenes of `dataset` that satisfy `keep_scene`.
pub fn extract(dataset: &Dataset, keep_scene: impl Fn(&Scene) -> bool) -> (Corpus, CorpusStats) {
    let mut stats = CorpusStats::default();
    let mut windows: BTreeMap<WindowKey, (String, Trajectory)> = BTreeMap::new();
    for scene in dataset.scenes().filter(|s| keep_scene(s)) {
        stats.scenes += 1;
        let start_tick = (scene.source.t0_s / ztrs_scene::FRAME_DT_S).round() as i64;
        let key = |object: &str| WindowKey {
            file: scene.source.file.clone(),
            object: object.to_string(),
            start_tick,
        };
        if let (Some(future), Some(object)) =
            (&scene.ego.recorded_future, &scene.source.ego_object_id)
            && future.len() == POSES
        {
            let c = scene.ego.current.pose;
            let poses: Vec<[f64; 3]> = std::iter::once([c.x, c.y, c.heading])
                .chain(
                    future
                        .iter()
                        .map(|s| [s.state.pose.x, s.state.pose.y, s.state.pose.heading]),
                )
                .collect();
            if let Some(t) = to_local(&poses) {
                stats.windows_seen += 1;
                let _ = windows
                    .entry(key(object))
                    .or_insert_with(|| (scene.source.group.clone(), t));
            }
        }
        for agent in scene
            .agents
            .iter()
            .filter(|a| a.class == AgentClass::Vehicle)
        {
            let back = REAR_AXLE_FRACTION * agent.length;
            let poses: Option<Vec<[f64; 3]>> = agent
                .frames
                .iter()
                .map(|f| {
                    f.map(|s| {
                        let (sin, cos) = s.heading.sin_cos();
                        [s.x - back * cos, s.y - back * sin, s.heading]
                    })
                })
                .collect();
            match poses
                .filter(|p| p.len() == NUM_FRAMES)
                .and_then(|p| to_local(&p))
            {
                Some(t) => {
                    stats.windows_seen += 1;
                    let _ = windows
                        .entry(key(&agent.id))
                        .or_insert_with(|| (scene.source.group.clone(), t));
                }
                None => stats.incomplete += 1,
            }
        }
    }
    let mut corpus = Corpus::default();
    for (key, (group, t)) in windows {
        *stats.by_group.entry(group.clone()).or_default() += 1;
        corpus.keys.push(key);
        corpus.groups.push(group);
        corpus.trajectories.push(t);
    }
    stats.kept = corpus.len();
    (corpus, stats)
}

/// One line on a corpus: `<what>: <kept> windows from <scenes> scenes (…); <group> <n>, …`.
pub(crate) struct StatsLine<'a>(pub(crate) &'a str, pub(crate) &'a CorpusStats);

impl fmt::Display for StatsLine<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let StatsLine(what, stats) = self;
        let groups: Vec<String> = stats
            .by_group
            .iter()
            .map(|(g, n)| format!("{g} {n}"))
            .collect();
        write!(
            f,
            "{what}: {} windows from {} scenes ({} seen before dedup, {} vehicle windows incomplete); {}",
            stats.kept,
            stats.scenes,
            stats.windows_seen,
            stats.incomplete,
            groups.join(", ")
        )
    }
}

/// A dataset loaded for extraction. `Display`: `loaded <path> (<scenes> scenes, <seconds> s)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The file.
    pub path: PathBuf,
    /// Its scenes.
    pub scenes: usize,
    /// Wall-clock seconds of the load.
    pub seconds: f64,
}

impl fmt::Display for Loaded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "loaded {} ({} scenes, {:.1} s)",
            self.path.display(),
            self.scenes,
            self.seconds
        )
    }
}

/// Loads the dataset at `path`, timed.
///
/// # Errors
/// [`Error::Scene`] as [`Dataset::load`].
pub fn load(path: &Path) -> Result<(Dataset, Loaded)> {
    let started = Instant::now();
    let data = Dataset::load(path)?;
    let loaded = Loaded {
        path: path.to_path_buf(),
        scenes: data.len(),
        seconds: started.elapsed().as_secs_f64(),
    };
    Ok((data, loaded))
}

/// 41 global poses to the 40 poses after the first, in the frame of the first (headings wrapped to
/// (−π, π]). `None` if a value is not finite.
fn to_local(poses: &[[f64; 3]]) -> Option<Trajectory> {
    let [x0, y0, h0] = *poses.first()?;
    let (sin, cos) = h0.sin_cos();
    let mut out = [[0f32; 3]; POSES];
    for (o, p) in out.iter_mut().zip(poses.get(1..)?) {
        let (dx, dy) = (p[0] - x0, p[1] - y0);
        let v = [
            cos * dx + sin * dy,
            -sin * dx + cos * dy,
            ztrs_scene::normalize_angle(p[2] - h0),
        ];
        if v.iter().any(|v| !v.is_finite()) {
            return None;
        }
        *o = v.map(|v| v as f32);
    }
    Some(out)
}

pub(crate) fn check_finite(trajectories: &[Trajectory]) -> Result<()> {
    for (index, t) in trajectories.iter().enumerate() {
        if let Some(pose) = t.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(Error::NonFinite {
                path: "<memory>".into(),
                index,
                pose,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_in_the_start_frame() {
        // Heading north at 10 m/s: local x grows 1 m per step, y stays 0, heading 0.
        let poses: Vec<[f64; 3]> = (0..NUM_FRAMES)
            .map(|k| [5.0, -3.0 + k as f64, std::f64::consts::FRAC_PI_2])
            .collect();
        let t = to_local(&poses).unwrap();
        for (k, p) in t.iter().enumerate() {
            assert!((f64::from(p[0]) - (k + 1) as f64).abs() < 1e-5);
            assert!(p[1].abs() < 1e-5 && p[2].abs() < 1e-6);
        }
        // A left turn: positive y and heading; headings wrap.
        let turn: Vec<[f64; 3]> = (0..NUM_FRAMES)
            .map(|k| {
                let a = k as f64 * 0.05;
                let (lx, ly) = (a.sin() * 10.0, 10.0 - a.cos() * 10.0);
                let (sin, cos) = 3.1f64.sin_cos();
                [cos * lx - sin * ly, sin * lx + cos * ly, 3.1 + a]
            })
            .collect();
        let t = to_local(&turn).unwrap();
        assert!(t[39][1] > 0.0 && (f64::from(t[39][2]) - 2.0).abs() < 1e-5);
        let mut bad = poses.clone();
        bad[7][1] = f64::NAN;
        assert!(to_local(&bad).is_none());
    }

    #[test]
    fn held_out_split_is_stable_and_near_the_fraction() {
        let files: Vec<String> = (0..2000).map(|i| format!("sind/file-{i}.xml.gz")).collect();
        let held = files.iter().filter(|f| is_held_out(f, 0.2)).count();
        assert!((300..500).contains(&held), "{held}");
        assert_eq!(is_held_out("a", 0.2), is_held_out("a", 0.2));
        assert!(!is_held_out("a", 0.0) && is_held_out("a", 1.0));
    }

    #[test]
    fn stats_are_written_with_the_summaries_names_and_printed_on_one_line() {
        let stats = CorpusStats {
            scenes: 3,
            windows_seen: 9,
            incomplete: 1,
            kept: 7,
            by_group: BTreeMap::from([("ngsim".to_string(), 4), ("sind".to_string(), 3)]),
        };
        let dir = crate::tests_support::scratch("stats");
        let path = dir.join("stats.json");
        ztrs_scene::files::write_json(&path, &stats).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("\"incomplete_vehicle_windows\": 1") && text.contains("\"windows\": 7"),
            "{text}"
        );
        let back: CorpusStats = ztrs_scene::files::read_json(&path).unwrap();
        assert_eq!(back, stats);
        assert_eq!(
            StatsLine("corpus", &stats).to_string(),
            "corpus: 7 windows from 3 scenes (9 seen before dedup, 1 vehicle windows incomplete); \
             ngsim 4, sind 3"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn corpus_refuses_non_finite_values_and_filters() {
        let mut t = [[0f32; 3]; POSES];
        let corpus = Corpus::from_trajectories(vec![t, t]).unwrap();
        assert_eq!(corpus.flattened().len(), 2 * DIM);
        assert_eq!(corpus.filter(|k| k.object == "1").len(), 1);
        t[3][2] = f32::INFINITY;
        assert!(matches!(
            Corpus::from_trajectories(vec![t]),
            Err(Error::NonFinite {
                index: 0,
                pose: 3,
                ..
            })
        ));
    }
}
