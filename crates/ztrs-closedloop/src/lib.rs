//! Closed-loop driving in recorded traffic (the HUGSIM analogue): the planner's own choices change the
//! scene it is asked about next.
//!
//! An **episode** is a sample of a recording ([`SceneKey`]: the recorded ego, its start tick, route
//! and command) driven for `duration_s` (default 15 s) or until the recorded ego's track ends. At 10 Hz:
//! - every `replan_s` (0.5 s) the planner gets the scene cut from the recording at the current tick
//!   with the simulated ego in place of the recorded one (a synthetic ego object whose track is the
//!   recorded past before the episode and the simulated states since; no recorded future), and returns
//!   a 4 s plan; with [`Driver::LogReplay`] (the human) the ego follows its recording instead and the
//!   plan is its recorded future;
//! - the ego follows the plan through the metric's LQR tracker and kinematic bicycle model
//!   (`ztrs_epdms::simulation`) from its full simulated state, for one re-planning interval;
//! - the other road users replay their recording, or react ([`Traffic::Idm`]): each vehicle re-simulates
//!   its speed along its recorded path with `ztrs_eval`'s IDM behind the simulated ego; a vehicle held
//!   back keeps its delay (the distance it lags its log along its path) and goes on along its
//!   recording that much later, so a car that stopped behind the ego stays behind it;
//! - lights follow the recording.
//!
//! Per key frame the plan is scored as HUGSIM scores it ([`hd::score_plan`]); route completion is the
//! largest progress along the route reached, against the recorded ego's progress over the same time,
//! capped at 1 (1 when the recorded ego moved less than 1 m); HD-Score = route completion × the mean of
//! the key frames' `pdms`. Objects whose box touches the ego's at the start are left out of the
//! episode, as NAVSIM's log replay leaves them out. The episode **ends** at a collision (the ego box touching a vehicle, cyclist,
//! pedestrian or object box on an executed tick; at fault unless the ego was stopped, below 0.05 m/s, or
//! was hit from behind, the other box's centre behind the ego's rear bumper, as NAVSIM decides fault) or
//! when the ego's box centre is more than `offroad_end_m` (5 m) from the drivable area; both are counted.
//! Everything is a pure function of the recording, the key, the planner and the config: episodes run in
//! parallel and come back in order, the same for any thread count.
//!
//! The tables of a run ([`report`]): [`ClosedLoopSummary`] and [`ClosedLoopReport`] (overall and per
//! data group), [`RunReport`] (the JSON document, with a `Display` of what the driver prints) and one CSV
//! line per episode ([`EpisodeRow`], [`episodes_csv`]). The body of `cargo xtask closed-loop` on a
//! loaded dataset ([`command`]): the episode starts ([`starts`]), [`run`] (episodes with progress, the
//! report) and the pictures asked for ([`Run::pictures`]).
//!
//! What this crate does not do: render sensors (a learned planner brings its own, behind
//! `ztrs_eval::Planner`), read or write files (it builds the texts and types; the caller writes them),
//! or draw (the driver draws an episode through [`run_episode_watched`], e.g. with `ztrs_viz`).

pub mod command;
pub mod hd;
pub mod report;

pub use command::{Picture, Run, RunOptions, run, starts};
pub use report::{ClosedLoopReport, ClosedLoopSummary, EpisodeRow, RunReport, episodes_csv};

use hd::{PlanScore, score_plan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use ztrs_epdms::State;
use ztrs_epdms::simulation::{compose_plan, simulate};
use ztrs_eval::{Planner, Traffic};
use ztrs_scene::{
    DrivableArea, EgoState, FrameKey, HISTORY_TICKS, ObjectState, PREVIOUS_TICKS, Point, Pose,
    RecordedObject, Recording, RecordingEdit, Scene, SceneKey, TICK_S, boxes_overlap,
    normalize_angle, vehicle_box,
};

/// What can go wrong running an episode.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The settings cannot drive a loop.
    #[error("closed-loop config: {field}: {reason}")]
    Config {
        /// The field.
        field: &'static str,
        /// What was expected.
        reason: String,
    },
    /// The episode's scene could not be cut.
    #[error("episode {episode}: {source}")]
    Scene {
        /// The episode (its key's scene id).
        episode: String,
        /// The cause.
        source: Box<ztrs_scene::Error>,
    },
    /// The planner failed.
    #[error("episode {episode}: {source}")]
    Planner {
        /// The episode.
        episode: String,
        /// The cause.
        source: Box<ztrs_eval::Error>,
    },
    /// No selected sample of the dataset is cut from a recording.
    #[error("{dataset}: no sample cut from a recording to start an episode from")]
    NoEpisode {
        /// The dataset, as the run names it.
        dataset: String,
    },
    /// A picture asked for names no episode of the run.
    #[error("picture {wanted}: not an episode of this run (`first`, `worst` or an episode id)")]
    UnknownEpisode {
        /// The name asked for.
        wanted: String,
    },
    /// An episode CSV line that [`EpisodeRow::parse_csv`] cannot read.
    #[error("episode CSV line {line}: {column}: {reason}")]
    Csv {
        /// The line, from 1.
        line: usize,
        /// The column (or `header`, `line`).
        column: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// What [`run_episode_watched`] calls at every key frame: the scene the planner saw, its plan (global
/// poses) and the ego's path so far.
pub type Watch<'a> = dyn FnMut(&Scene, &[Pose], &[Pose]) + 'a;

/// How episodes are driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedLoopConfig {
    /// Longest episode, s.
    pub duration_s: f64,
    /// Time between two plans, s (a multiple of 0.1 s).
    pub replan_s: f64,
    /// The episode ends when the ego's box centre is farther than this from the drivable area, m.
    pub offroad_end_m: f64,
    /// What the other road users do.
    pub traffic: Traffic,
}

impl Default for ClosedLoopConfig {
    /// 15 s episodes, a plan every 0.5 s, 5 m off road ends it, log replay.
    fn default() -> Self {
        ClosedLoopConfig {
            duration_s: 15.0,
            replan_s: 0.5,
            offroad_end_m: 5.0,
            traffic: Traffic::LogReplay,
        }
    }
}

impl ClosedLoopConfig {
    fn ticks(&self) -> Result<(i64, i64)> {
        let fail = |field, reason: &str| Error::Config {
            field,
            reason: reason.into(),
        };
        if !(self.duration_s.is_finite() && self.duration_s >= TICK_S) {
            return Err(fail("duration_s", "expected at least 0.1 s"));
        }
        let replan = (self.replan_s / TICK_S).round();
        if !(self.replan_s.is_finite() && (1.0..=40.0).contains(&replan))
            || (replan * TICK_S - self.replan_s).abs() > 1e-9
        {
            return Err(fail(
                "replan_s",
                "expected a multiple of 0.1 s from 0.1 to 4 s (a zero horizon cannot drive)",
            ));
        }
        if !(self.offroad_end_m.is_finite() && self.offroad_end_m >= 0.0) {
            return Err(fail("offroad_end_m", "expected a finite number >= 0"));
        }
        Ok(((self.duration_s / TICK_S).round() as i64, replan as i64))
    }
}

/// Who drives the ego.
#[derive(Clone, Copy)]
pub enum Driver<'a> {
    /// The recording (the human's episode: the reference every planner is compared with).
    LogReplay,
    /// A planner, asked every re-planning interval.
    Plan(&'a dyn Planner),
}

/// Why an episode ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "reason")]
pub enum End {
    /// It ran its duration (or to the end of the recorded ego's track).
    Completed,
    /// The ego's box touched another box.
    Collision {
        /// The tick of the recording.
        tick: i64,
        /// The other object's id.
        with: String,
        /// Whether the ego is at fault (module doc).
        at_fault: bool,
    },
    /// The ego went off the drivable area.
    OffRoad {
        /// The tick of the recording.
        tick: i64,
    },
    /// The planner had no plan.
    NoPlan {
        /// The tick of the recording.
        tick: i64,
    },
}

/// One plan as made at a key frame, and its score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyFrame {
    /// The tick of the recording.
    pub tick: i64,
    /// The plan: global rear-axle poses at 0.1 s from the key frame (40).
    pub plan: Vec<Pose>,
    /// Its HUGSIM score.
    pub score: PlanScore,
}

/// One episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The key's scene id.
    pub id: String,
    /// The recording's data group.
    pub group: String,
    /// Why it ended.
    pub end: End,
    /// Simulated ticks.
    pub ticks: usize,
    /// Route completion (module doc).
    pub route_completion: f64,
    /// HD-Score.
    pub hd_score: f64,
    /// Means over key frames.
    pub nc: f64,
    /// DAC mean.
    pub dac: f64,
    /// TTC mean.
    pub ttc: f64,
    /// Comfort mean.
    pub comfort: f64,
    /// Seconds the ego drove against the route's direction (heading more than 90° from it).
    pub wrong_way_s: f64,
    /// The ego's rear-axle pose at every simulated tick, the start included.
    pub path: Vec<Pose>,
    /// The key frames.
    pub key_frames: Vec<KeyFrame>,
}

/// A recorded object's path: its box centres, arc lengths and the tick of each.
struct ObjectPath {
    first_tick: i64,
    points: Vec<Point>,
    arc: Vec<f64>,
}

impl ObjectPath {
    fn new(o: &RecordedObject) -> ObjectPath {
        let points: Vec<Point> = o.states.iter().map(|s| [s.x, s.y]).collect();
        let mut arc = Vec::with_capacity(points.len());
        let mut s = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                s += (p[0] - points[i - 1][0]).hypot(p[1] - points[i - 1][1]);
            }
            arc.push(s);
        }
        ObjectPath {
            first_tick: o.first_tick,
            points,
            arc,
        }
    }

    fn s_at_tick(&self, tick: i64) -> Option<f64> {
        let i = usize::try_from(tick - self.first_tick).ok()?;
        self.arc.get(i).copied()
    }

    /// Position and heading at progress `s` (clamped to the path).
    fn at(&self, s: f64) -> (Point, Option<f64>) {
        let n = self.points.len();
        if n == 1 {
            return (self.points[0], None);
        }
        let i = self.arc.partition_point(|&a| a <= s).clamp(1, n - 1);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let len = self.arc[i] - self.arc[i - 1];
        if len <= 1e-9 {
            return (a, None);
        }
        let t = ((s - self.arc[i - 1]) / len).clamp(0.0, 1.0);
        (
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])],
            Some((b[1] - a[1]).atan2(b[0] - a[0])),
        )
    }

    /// The arc length of the point of the path closest to `p`, searched near `around`.
    fn project(&self, p: Point, around: f64) -> f64 {
        let mut best = (around, f64::INFINITY);
        for i in 1..self.points.len() {
            if self.arc[i] < around - 30.0 || self.arc[i - 1] > around + 30.0 {
                continue;
            }
            let (a, b) = (self.points[i - 1], self.points[i]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            if len2 <= 1e-12 {
                continue;
            }
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let d = (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy);
            if d < best.1 {
                best = (self.arc[i - 1] + t * len2.sqrt(), d);
            }
        }
        best.0
    }
}

/// The object `o` delayed by `lag` metres along its recorded path, over ticks `from..=to` where its
/// log has a state (module doc), at speed `now_speed` at tick `now` (the speed the reaction left it
/// with; the later ticks move as the delayed log does).
fn delayed(
    o: &RecordedObject,
    path: &ObjectPath,
    (lag, now_speed): (f64, f64),
    now: i64,
    (from, to): (i64, i64),
) -> RecordedObject {
    let first = from.max(o.first_tick);
    let last = to.min(o.last_tick());
    let mut poses: Vec<Pose> = Vec::new();
    for tick in first..=last {
        let s = path.s_at_tick(tick).unwrap_or(0.0) - lag;
        let (p, heading) = path.at(s.max(0.0));
        let heading = heading
            .or_else(|| o.at(tick).map(|st| st.heading))
            .unwrap_or(0.0);
        poses.push(Pose::new(p[0], p[1], heading));
    }
    let mut speeds = ObjectState::speeds(&poses);
    if let Some(v) = usize::try_from(now - first)
        .ok()
        .and_then(|i| speeds.get_mut(i))
    {
        *v = now_speed;
    }
    let states = ObjectState::track(&poses, &speeds);
    RecordedObject {
        id: o.id.clone(),
        kind: o.kind.clone(),
        class: o.class,
        length: o.length,
        width: o.width,
        first_tick: first,
        states,
        gaps: Vec::new(),
    }
}

fn axle_pose(s: &State) -> Pose {
    Pose::new(s.x, s.y, s.heading)
}

/// Runs one episode (module doc).
///
/// # Errors
/// [`Error::Config`] for settings that cannot drive (a zero re-planning interval among them),
/// [`Error::Scene`] when the key does not fit the recording, [`Error::Planner`] when the planner fails.
pub fn run_episode(
    recording: &Recording,
    key: &SceneKey,
    driver: Driver<'_>,
    config: &ClosedLoopConfig,
) -> Result<EpisodeResult> {
    run_episode_watched(recording, key, driver, config, &mut |_, _, _| {})
}

/// [`run_episode`], calling `watch` at every key frame with the scene the planner saw, its plan and
/// the ego's path so far (for pictures).
///
/// # Errors
/// As [`run_episode`].
pub fn run_episode_watched(
    recording: &Recording,
    key: &SceneKey,
    driver: Driver<'_>,
    config: &ClosedLoopConfig,
    watch: &mut Watch<'_>,
) -> Result<EpisodeResult> {
    let (duration, replan) = config.ticks()?;
    let episode = key.scene.id.clone();
    let scene_error = |source| Error::Scene {
        episode: episode.clone(),
        source: Box::new(source),
    };
    let ego_index = key.ego as usize;
    let Some(ego_object) = recording.objects.get(ego_index) else {
        return Err(scene_error(ztrs_scene::Error::InvalidScene {
            scene_id: episode.clone(),
            field: "ego".into(),
            reason: format!("object {} of {}", key.ego, recording.objects.len()),
        }));
    };
    let start = key.scene.t0_tick;
    let end = (start + duration).min(ego_object.last_tick() - 1);
    let first_scene = recording.cut(key.ego, &key.scene).map_err(scene_error)?;
    let route = ztrs_scene::PolylineFrame::new(&first_scene.route.centerline);
    let progress = |p: &Pose| route.as_ref().map_or(0.0, |r| r.project([p.x, p.y]).0);
    let recorded_axle = |tick: i64| recording.ego_state(ego_object, tick).map(|e| e.pose);
    let s0 = progress(&first_scene.ego.current.pose);
    let human_progress = (start..=end)
        .filter_map(recorded_axle)
        .map(|p| progress(&p) - s0)
        .fold(0.0f64, f64::max);
    let drivable = DrivableArea::new(recording.map.as_ref());
    let vehicle = recording.cut.vehicle;
    // As NAVSIM's log replay does: objects whose box touches the ego's at the start are left out.
    let start_box = vehicle_box(&vehicle, &first_scene.ego.current.pose);
    let left_out: Vec<u32> = recording
        .objects
        .iter()
        .enumerate()
        .filter(|(j, o)| {
            *j != ego_index
                && o.at(start).is_some_and(|s| {
                    boxes_overlap(start_box, (s.x, s.y, s.heading, o.length, o.width))
                })
        })
        .map(|(j, _)| j as u32)
        .collect();

    // The synthetic ego's track: the recorded states before the episode, then the simulated ones.
    let past_from = (start - HISTORY_TICKS - PREVIOUS_TICKS - 5).max(ego_object.first_tick);
    let mut ego_states: Vec<ObjectState> = (past_from..=start)
        .filter_map(|t| ego_object.at(t).copied())
        .collect();
    let mut state = State::from_ego(&first_scene.ego.current);
    let mut path = vec![axle_pose(&state)];
    // Per delayed vehicle: its lag along its path and its speed now.
    let mut lags: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    let mut paths: BTreeMap<usize, ObjectPath> = BTreeMap::new();
    let by_id: BTreeMap<&str, usize> = recording
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| (o.id.as_str(), i))
        .collect();
    let mut key_frames = Vec::new();
    let mut best_progress = 0.0f64;
    let mut wrong_way_ticks = 0usize;
    let mut ended = End::Completed;
    let synthetic_id = format!("{}#closed-loop-ego", ego_object.id);
    let mut tick = start;
    'episode: while tick < end {
        // The scene at `tick`: the simulated ego, lagging vehicles delayed.
        let mut added = vec![RecordedObject {
            id: synthetic_id.clone(),
            kind: ego_object.kind.clone(),
            class: ego_object.class,
            length: ego_object.length,
            width: ego_object.width,
            first_tick: past_from,
            states: ego_states.clone(),
            gaps: Vec::new(),
        }];
        let mut hidden: Vec<u32> = std::iter::once(key.ego)
            .chain(left_out.iter().copied())
            .collect();
        for (&j, &lag) in &lags {
            let o = &recording.objects[j];
            let p = paths.entry(j).or_insert_with(|| ObjectPath::new(o));
            added.push(delayed(o, p, lag, tick, (tick - 10, tick + 45)));
            hidden.push(j as u32);
        }
        let edit = RecordingEdit {
            added,
            hidden,
            synthetic_ego: true,
            note: "closed-loop".into(),
        };
        let frame = FrameKey {
            id: format!("{episode}@{tick}"),
            t0_tick: tick,
            route: key.scene.route.clone(),
            command: key.scene.command,
        };
        let ego_in_edit = recording.objects.len() as u32;
        let mut scene = recording
            .cut_with(ego_in_edit, &frame, Some(&edit))
            .map_err(scene_error)?;
        // The simulated state carries more than a recorded one (steering, yaw rate).
        scene.ego.current = EgoState {
            pose: axle_pose(&state),
            vx: state.vx,
            vy: state.vy,
            ax: state.ax,
            ay: state.ay,
        };
        // The plan and the 41 states the ego would drive along it.
        let (plan, states41): (Vec<Pose>, Vec<State>) = match driver {
            Driver::LogReplay => {
                let poses: Vec<Pose> = (1..=40)
                    .map(|k| recorded_axle(tick + k).or_else(|| recorded_axle(end)))
                    .collect::<Option<Vec<Pose>>>()
                    .unwrap_or_default();
                let states = std::iter::once(state)
                    .chain((1..=40).map(|k| {
                        recording
                            .ego_state(ego_object, (tick + k).min(ego_object.last_tick()))
                            .map_or(state, |e| State::from_ego(&e))
                    }))
                    .collect();
                (poses, states)
            }
            Driver::Plan(planner) => {
                let local = planner
                    .plan(&scene, None)
                    .map_err(|source| Error::Planner {
                        episode: episode.clone(),
                        source: Box::new(source),
                    })?;
                let Some(local) = local.filter(|l| !l.is_empty() && l.iter().all(Pose::is_finite))
                else {
                    ended = End::NoPlan { tick };
                    break 'episode;
                };
                let reference = compose_plan(&axle_pose(&state), &local, 0.1);
                let states = simulate(&state, &reference);
                (reference[1..].to_vec(), states.to_vec())
            }
        };
        watch(&scene, &plan, &path);
        if plan.len() == 40 {
            key_frames.push(KeyFrame {
                tick,
                plan: plan.clone(),
                score: score_plan(&scene, &plan, &drivable),
            });
        }
        // The other road users over the next interval.
        let agents = match config.traffic {
            Traffic::LogReplay => scene.agents.clone(),
            Traffic::Idm(idm) => {
                let mut ego41 = [state; 41];
                for (k, s) in states41.iter().take(41).enumerate() {
                    ego41[k] = *s;
                }
                idm.react(&scene, &ego41, &HashSet::new())
            }
        };
        let steps = replan.min(end - tick);
        for k in 1..=steps as usize {
            let next = states41.get(k).copied().unwrap_or(state);
            let t = tick + k as i64;
            let pose = axle_pose(&next);
            let ego_box = vehicle_box(&vehicle, &pose);
            for a in &agents {
                let Some(Some(s)) = a.frames.get(k) else {
                    continue;
                };
                if boxes_overlap(ego_box, (s.x, s.y, s.heading, a.length, a.width)) {
                    let behind = pose.to_local([s.x, s.y])[0] < -vehicle.rear_length;
                    let at_fault = next.vx.abs() >= 0.05 && !behind;
                    path.push(pose);
                    ended = End::Collision {
                        tick: t,
                        with: a.id.clone(),
                        at_fault,
                    };
                    break 'episode;
                }
            }
            state = next;
            path.push(pose);
            let centre_ego = recording.ego_centre(&pose, ego_object.length);
            ego_states.push(ObjectState {
                x: centre_ego[0],
                y: centre_ego[1],
                heading: pose.heading,
                speed: next.vx,
                acceleration: next.ax,
                yaw_rate: next.yaw_rate,
            });
            if let Some(r) = &route {
                let (s, _) = r.project([pose.x, pose.y]);
                best_progress = best_progress.max(s - s0);
                if normalize_angle(pose.heading - r.heading(s)).abs() > std::f64::consts::FRAC_PI_2
                {
                    wrong_way_ticks += 1;
                }
            }
            if drivable.distance([ego_box.0, ego_box.1]) > config.offroad_end_m {
                ended = End::OffRoad { tick: t };
                break 'episode;
            }
        }
        // Vehicles the ego held back keep their delay.
        if let Traffic::Idm(_) = config.traffic {
            for a in &agents {
                let Some(&j) = by_id.get(a.id.as_str()) else {
                    continue;
                };
                let o = &recording.objects[j];
                let Some(Some(now)) = a.frames.get(steps as usize) else {
                    let _ = lags.remove(&j);
                    continue;
                };
                let p = paths.entry(j).or_insert_with(|| ObjectPath::new(o));
                let Some(s_log) = p.s_at_tick(tick + steps) else {
                    let _ = lags.remove(&j);
                    continue;
                };
                let before = lags.get(&j).map_or(0.0, |l| l.0);
                let s = p.project([now.x, now.y], s_log - before);
                let lag = (s_log - s).max(0.0);
                if lag > 1e-3 {
                    let _ = lags.insert(j, (lag, now.vx.hypot(now.vy)));
                } else {
                    let _ = lags.remove(&j);
                }
            }
        }
        tick += steps;
    }
    let route_completion = if human_progress < 1.0 {
        1.0
    } else {
        (best_progress / human_progress).clamp(0.0, 1.0)
    };
    let mean = |f: &dyn Fn(&PlanScore) -> f64| {
        if key_frames.is_empty() {
            0.0
        } else {
            key_frames.iter().map(|k| f(&k.score)).sum::<f64>() / key_frames.len() as f64
        }
    };
    let pdms = mean(&|s| s.pdms);
    Ok(EpisodeResult {
        id: episode.clone(),
        group: recording.source.group.clone(),
        end: ended,
        ticks: path.len() - 1,
        route_completion,
        hd_score: route_completion * pdms,
        nc: mean(&|s| s.nc),
        dac: mean(&|s| s.dac),
        ttc: mean(&|s| s.ttc),
        comfort: mean(&|s| s.comfort),
        wrong_way_s: wrong_way_ticks as f64 * TICK_S,
        path,
        key_frames,
    })
}

/// Runs every episode (a recording and a key each) in parallel on the current rayon pool, in order;
/// `on_episode` is called after each.
///
/// # Errors
/// The first error of [`run_episode`], in episode order.
pub fn run_episodes(
    episodes: &[(&Recording, &SceneKey)],
    driver: Driver<'_>,
    config: &ClosedLoopConfig,
    on_episode: &(dyn Fn() + Sync),
) -> Result<Vec<EpisodeResult>> {
    episodes
        .par_iter()
        .map(|(recording, key)| {
            let result = run_episode(recording, key, driver, config);
            on_episode();
            result
        })
        .collect()
}

#[cfg(test)]
mod tests;
