//! Recordings, the source of truth for scenes cut from recorded traffic.
//!
//! A [`Recording`] is one source (a CommonRoad file, say) as a whole: the map, every recorded object's
//! track on the 10 Hz tick grid (tick `t` is `t × 0.1 s` after the start of the source), the traffic-light
//! timelines of the lane connectors, and the settings that say how an ego box is put on a recorded car.
//! A [`Scene`] is a window cut from it for one (ego object, t0): 1.5 s of 2 Hz ego history, 4 s of
//! recorded future, the agents near the ego over the horizon and the light states of the 41 frames. The
//! route is the one thing a cut cannot derive from the tracks alone (the importer follows the lane graph
//! along the recorded path): a [`FrameKey`] carries it as lane references ([`RouteKey`]), together with
//! the driving command.
//!
//! Rules of a cut ([`Recording::cut`]), all of them pure functions of the recording and the key:
//! - **Ego.** The state at tick `t` is the recorded box centre moved back along the heading to the rear
//!   axle of the ego vehicle put on the car ([`EgoAlignment`]); body velocity `vx` = the recorded signed
//!   speed, `vy` = 0; `ax` = the recorded acceleration; `ay` = speed × yaw rate. History at t0 − 1.5,
//!   −1.0, −0.5 and 0 s; recorded future at t0 + 0.1 … 4.0 s.
//! - **Agents.** Every other object present at some frame of [t0, t0 + 4 s] that comes within
//!   `agent_radius_m` of the ego's recorded box centre at t0, in recording order, with its 41 frames
//!   (`None` outside its track); velocity = speed along the heading.
//! - **Lights.** Every timeline, in recording order, sampled at the 41 frames.
//!
//! - **Edits.** A [`RecordingEdit`] changes what one sample is cut from without copying the recording:
//!   objects added after the recorded ones (index `objects.len() + k` is `added[k]`, so a key may name
//!   an added object as its ego), recorded objects hidden from every frame, and an ego without a
//!   recorded future (a synthetic ego: the scene's `recorded_future` is `None` and its track only has to
//!   cover the history). An edit with nothing in it cuts exactly what [`Recording::cut`] cuts.
//!
//! What this module does not do: decide which (ego, t0) pairs make samples or which lanes a route takes
//! (the importer writes that into the keys), or read any file format.

use crate::error::{Error, Result};
use crate::geometry::{Point, Pose, normalize_angle};
use crate::scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, LightState, Map, NUM_FRAMES,
    Route, Scene, SceneSource, TimedEgoState, TrafficLight, VehicleParameters,
};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Seconds per tick of a recording (the frame interval of a scene).
pub const TICK_S: f64 = 0.1;
/// Ticks of ego history before t0 (1.5 s).
pub const HISTORY_TICKS: i64 = 15;
/// Ticks between a sample and its previous frame (0.5 s).
pub const PREVIOUS_TICKS: i64 = 5;
/// Ticks of the horizon after t0 (4 s).
pub const HORIZON_TICKS: i64 = 40;

/// Where a recording came from (copied into every scene cut from it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingSource {
    /// The file it was imported from, as given to the importer.
    pub file: String,
    /// The data group (`sind`, `ngsim`, `sumo`, ...).
    pub group: String,
    /// Whether the traffic lights are recorded (and may be scored) or synthetic (NGSIM's cycles).
    pub lights_scorable: bool,
}

/// How the ego box is put on a recorded car.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EgoAlignment {
    /// Front bumpers coincide (a car waiting at a stop line does not cross it).
    FrontBumper,
    /// Box centres coincide.
    Center,
}

/// How scenes are cut from a recording.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CutSettings {
    /// The ego vehicle put on the recorded car.
    pub vehicle: VehicleParameters,
    /// Where its box sits on the recorded car.
    pub ego_alignment: EgoAlignment,
    /// Objects that never come closer than this (m) to the ego's t0 position during the horizon are left
    /// out of a scene.
    pub agent_radius_m: f64,
}

/// One object at one tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectState {
    /// Box centre x.
    pub x: f64,
    /// Box centre y.
    pub y: f64,
    /// Box heading.
    pub heading: f64,
    /// Signed longitudinal speed, m/s.
    pub speed: f64,
    /// Longitudinal acceleration, m/s².
    pub acceleration: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl ObjectState {
    /// The speeds of a track of box poses, one per tick: the distance to the next pose over 0.1 s (to
    /// the one before at the last tick; 0 for a single pose).
    pub fn speeds(poses: &[Pose]) -> Vec<f64> {
        (0..poses.len())
            .map(|i| {
                let (a, b) = forward_pair(i, poses.len());
                (poses[b].x - poses[a].x).hypot(poses[b].y - poses[a].y) / TICK_S
            })
            .collect()
    }

    /// The states of a track from its box poses and speeds, one per tick: acceleration and yaw rate
    /// (wrapped) by the same differences as [`ObjectState::speeds`].
    pub fn track(poses: &[Pose], speeds: &[f64]) -> Vec<ObjectState> {
        (0..poses.len().min(speeds.len()))
            .map(|i| {
                let (a, b) = forward_pair(i, poses.len().min(speeds.len()));
                ObjectState {
                    x: poses[i].x,
                    y: poses[i].y,
                    heading: poses[i].heading,
                    speed: speeds[i],
                    acceleration: (speeds[b] - speeds[a]) / TICK_S,
                    yaw_rate: normalize_angle(poses[b].heading - poses[a].heading) / TICK_S,
                }
            })
            .collect()
    }
}

/// The pair of ticks a forward difference at `i` of `n` uses: `(i, i + 1)`, `(i − 1, i)` at the last,
/// `(0, 0)` for a single tick.
fn forward_pair(i: usize, n: usize) -> (usize, usize) {
    if i + 1 < n {
        (i, i + 1)
    } else {
        (i.saturating_sub(1), i)
    }
}

/// A recorded object: its class, box and a state at every tick from `first_tick` to its last tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedObject {
    /// Id, unique in the recording.
    pub id: String,
    /// The source's type name (`car`, `truck`, `pedestrian`, ...).
    pub kind: String,
    /// The class scenes give it.
    pub class: AgentClass,
    /// Box length, metres.
    pub length: f64,
    /// Box width, metres.
    pub width: f64,
    /// The tick of `states[0]`.
    pub first_tick: i64,
    /// One state per tick, contiguous.
    pub states: Vec<ObjectState>,
    /// Tick spans `(a, b)` between two source samples farther apart than one source step: the states
    /// strictly inside are interpolated across missing samples.
    pub gaps: Vec<(i64, i64)>,
}

impl RecordedObject {
    /// The last tick with a state.
    pub fn last_tick(&self) -> i64 {
        self.first_tick + self.states.len() as i64 - 1
    }

    /// The state at `tick`, `None` outside the track.
    pub fn at(&self, tick: i64) -> Option<&ObjectState> {
        let i = usize::try_from(tick.checked_sub(self.first_tick)?).ok()?;
        self.states.get(i)
    }

    /// `true` when the track covers `[from, to]` and no gap reaches into it.
    pub fn covers_without_gap(&self, from: i64, to: i64) -> bool {
        from >= self.first_tick
            && to <= self.last_tick()
            && self.gaps.iter().all(|&(a, b)| b <= from || a >= to)
    }
}

/// A traffic light's states over a recording, as the ticks where the state changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LightTimeline {
    /// The lane connector it governs.
    pub lane_connector_id: String,
    /// `(tick, state)` in increasing tick order: the state from that tick on. Before the first change
    /// the state is [`LightState::Unknown`].
    pub changes: Vec<(i64, LightState)>,
}

impl LightTimeline {
    /// The timeline of per-tick states starting at `first_tick`, with repeated states merged.
    pub fn from_ticks(
        lane_connector_id: String,
        first_tick: i64,
        states: impl IntoIterator<Item = LightState>,
    ) -> Self {
        let mut changes: Vec<(i64, LightState)> = Vec::new();
        for (i, state) in states.into_iter().enumerate() {
            if changes.last().is_none_or(|&(_, last)| last != state) {
                changes.push((first_tick + i as i64, state));
            }
        }
        LightTimeline {
            lane_connector_id,
            changes,
        }
    }

    /// The state at `tick`.
    pub fn state_at(&self, tick: i64) -> LightState {
        match self.changes.partition_point(|&(t, _)| t <= tick) {
            0 => LightState::Unknown,
            i => self.changes[i - 1].1,
        }
    }
}

/// A route as references into the map's lanes.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RouteKey {
    /// The lanes whose joined centre lines make the route centre line, in driving order (indices into
    /// `Map::lanes`).
    pub chain: Vec<u32>,
    /// Every on-route lane and lane connector (indices into `Map::lanes`, in map order).
    pub lanes: Vec<u32>,
}

/// One frame to cut: its id, its t0 tick, and what the importer decided for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameKey {
    /// The scene id.
    pub id: String,
    /// t0 as a tick of the recording.
    pub t0_tick: i64,
    /// The route.
    pub route: RouteKey,
    /// The driving command.
    pub command: DrivingCommand,
}

/// A sample of a recording: the ego object, the frame at t0 and the same ego's frame 0.5 s earlier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneKey {
    /// Index of the ego in [`Recording::objects`].
    pub ego: u32,
    /// The sample.
    pub scene: FrameKey,
    /// Its previous frame, if any.
    pub previous: Option<FrameKey>,
}

/// One source of recorded traffic as a whole.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// A name for people (e.g. the benchmark id of the source file).
    pub name: String,
    /// Provenance.
    pub source: RecordingSource,
    /// The map. Not part of the serde form: a [`crate::Dataset`] file stores each map once.
    #[serde(skip)]
    pub map: Arc<Map>,
    /// How scenes are cut.
    pub cut: CutSettings,
    /// Every recorded object that a scene may show, in source order.
    pub objects: Vec<RecordedObject>,
    /// Light timelines of the governed lane connectors, in the order scenes list them.
    pub lights: Vec<LightTimeline>,
}

/// What one sample changes in the recording it is cut from (module doc: edits). The recording itself
/// is shared, unchanged, by every sample.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordingEdit {
    /// Objects added after the recorded ones; their ids must not be taken in the recording.
    pub added: Vec<RecordedObject>,
    /// Indices into [`Recording::objects`] of objects left out of every frame.
    pub hidden: Vec<u32>,
    /// The ego has no recorded future (a synthetic ego): scenes are cut with `recorded_future = None`.
    pub synthetic_ego: bool,
    /// What the edit is, for whoever made it (the long-tail generator writes its record here); opaque to
    /// this crate.
    pub note: String,
}

impl Recording {
    fn object_in<'a>(
        &'a self,
        edit: Option<&'a RecordingEdit>,
        ego: u32,
        id: &str,
    ) -> Result<&'a RecordedObject> {
        let i = ego as usize;
        let n = self.objects.len();
        let added = edit.map_or(0, |e| e.added.len());
        let found = if i < n {
            self.objects.get(i)
        } else {
            edit.and_then(|e| e.added.get(i - n))
        };
        found.ok_or_else(|| Error::InvalidScene {
            scene_id: id.to_string(),
            field: "ego".into(),
            reason: format!(
                "object {ego} of {} (+{added} added) in recording {}",
                n, self.name
            ),
        })
    }

    /// Every object a sample cut with `edit` may show, with its index (module doc: edits): the
    /// recorded ones that are not hidden, then the added ones.
    pub fn objects_with<'a>(
        &'a self,
        edit: Option<&'a RecordingEdit>,
    ) -> impl Iterator<Item = (usize, &'a RecordedObject)> + 'a {
        let hidden: &'a [u32] = edit.map_or(&[], |e| e.hidden.as_slice());
        let added: &'a [RecordedObject] = edit.map_or(&[], |e| e.added.as_slice());
        let n = self.objects.len();
        self.objects
            .iter()
            .enumerate()
            .filter(move |(i, _)| !hidden.contains(&(*i as u32)))
            .chain(added.iter().enumerate().map(move |(k, o)| (n + k, o)))
    }

    /// The box centre of the recorded car whose ego rear axle is at `axle`: the inverse of
    /// [`Recording::ego_state`]'s placement, for a car of length `length`.
    pub fn ego_centre(&self, axle: &Pose, length: f64) -> Point {
        axle.offset(self.ego_back(length), 0.0)
    }

    fn ego_back(&self, length: f64) -> f64 {
        let vehicle = &self.cut.vehicle;
        match self.cut.ego_alignment {
            EgoAlignment::FrontBumper => vehicle.front_length - length / 2.0,
            EgoAlignment::Center => vehicle.rear_axle_to_center(),
        }
    }

    /// The ego state of object `ego` at `tick`: its recorded state with the ego vehicle's rear axle put
    /// on it; `None` outside its track.
    pub fn ego_state(&self, ego: &RecordedObject, tick: i64) -> Option<EgoState> {
        let s = ego.at(tick)?;
        let back = self.ego_back(ego.length);
        let axle = Pose::new(s.x, s.y, s.heading).offset(-back, 0.0);
        Some(EgoState {
            pose: Pose::new(axle[0], axle[1], s.heading),
            vx: s.speed,
            vy: 0.0,
            ax: s.acceleration,
            ay: s.speed * s.yaw_rate,
        })
    }

    /// The route of a key: the chain's centre lines joined (a point within 1 µm of the previous one is
    /// dropped) and the on-route lane ids.
    ///
    /// # Errors
    /// [`Error::InvalidScene`] (field `route`) when a lane index is not in the map.
    pub fn route(&self, key: &RouteKey, scene_id: &str) -> Result<Route> {
        let lanes = &self.map.lanes;
        let lane = |i: u32| {
            lanes.get(i as usize).ok_or_else(|| Error::InvalidScene {
                scene_id: scene_id.to_string(),
                field: "route".into(),
                reason: format!("lane {i} of {} in map {}", lanes.len(), self.map.name),
            })
        };
        let mut centerline: Vec<Point> = Vec::new();
        for &i in &key.chain {
            for p in &lane(i)?.centerline {
                if centerline
                    .last()
                    .is_none_or(|q| (q[0] - p[0]).hypot(q[1] - p[1]) > 1e-6)
                {
                    centerline.push(*p);
                }
            }
        }
        let lane_ids = key
            .lanes
            .iter()
            .map(|&i| lane(i).map(|l| l.id.clone()))
            .collect::<Result<Vec<String>>>()?;
        Ok(Route {
            lane_ids,
            centerline,
        })
    }

    /// The scene of object `ego` at the frame `key` (module doc: rules of a cut), checked against the
    /// scene model ([`Scene::validate`]). The scene has no reference plan.
    ///
    /// # Errors
    /// [`Error::InvalidScene`] when the ego track does not cover the window, an index is out of range or
    /// the scene breaks the model's invariants.
    pub fn cut(&self, ego: u32, key: &FrameKey) -> Result<Scene> {
        self.cut_with(ego, key, None)
    }

    /// [`Recording::cut`] with the recording changed by `edit` (module doc: edits); `None` is
    /// [`Recording::cut`].
    ///
    /// The edit is not checked here ([`Recording::cut_pair_with`] and the dataset check it with
    /// [`RecordingEdit::validate`]).
    ///
    /// # Errors
    /// As [`Recording::cut`].
    pub fn cut_with(
        &self,
        ego: u32,
        key: &FrameKey,
        edit: Option<&RecordingEdit>,
    ) -> Result<Scene> {
        let object = self.object_in(edit, ego, &key.id)?;
        let synthetic = edit.is_some_and(|e| e.synthetic_ego);
        let t0 = key.t0_tick;
        let missing = |field: &str| Error::InvalidScene {
            scene_id: key.id.clone(),
            field: field.into(),
            reason: format!(
                "object {} has no state over the window of t0 = {:.1} s",
                object.id,
                t0 as f64 * TICK_S
            ),
        };
        let timed = |tick: i64| -> Option<TimedEgoState> {
            Some(TimedEgoState {
                t: (tick - t0) as f64 * TICK_S,
                state: self.ego_state(object, tick)?,
            })
        };
        let history = (0..4)
            .map(|i| timed(t0 - HISTORY_TICKS + 5 * i))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| missing("ego.history"))?;
        let future = if synthetic {
            None
        } else {
            Some(
                (1..=HORIZON_TICKS)
                    .map(|k| timed(t0 + k))
                    .collect::<Option<Vec<_>>>()
                    .ok_or_else(|| missing("ego.recorded_future"))?,
            )
        };
        let current = history[3].state;
        let centre = object.at(t0).ok_or_else(|| missing("ego.current"))?;
        let (cx, cy) = (centre.x, centre.y);

        let mut agents = Vec::new();
        for (j, other) in self.objects_with(edit) {
            if j == ego as usize || other.last_tick() < t0 || other.first_tick > t0 + HORIZON_TICKS
            {
                continue;
            }
            let near = (0..=HORIZON_TICKS).any(|k| {
                other
                    .at(t0 + k)
                    .is_some_and(|s| (s.x - cx).hypot(s.y - cy) <= self.cut.agent_radius_m)
            });
            if !near {
                continue;
            }
            let frames = (0..NUM_FRAMES as i64)
                .map(|k| {
                    other.at(t0 + k).map(|s| AgentState {
                        x: s.x,
                        y: s.y,
                        heading: s.heading,
                        vx: s.speed * s.heading.cos(),
                        vy: s.speed * s.heading.sin(),
                    })
                })
                .collect();
            agents.push(Agent {
                id: other.id.clone(),
                class: other.class,
                length: other.length,
                width: other.width,
                frames,
            });
        }
        let traffic_lights = self
            .lights
            .iter()
            .map(|light| TrafficLight {
                lane_connector_id: light.lane_connector_id.clone(),
                states: (0..NUM_FRAMES as i64)
                    .map(|k| light.state_at(t0 + k))
                    .collect(),
            })
            .collect();

        let scene = Scene {
            id: key.id.clone(),
            source: SceneSource {
                file: self.source.file.clone(),
                group: self.source.group.clone(),
                ego_object_id: Some(object.id.clone()),
                t0_s: t0 as f64 * TICK_S,
                lights_scorable: self.source.lights_scorable,
            },
            map: Arc::clone(&self.map),
            route: self.route(&key.route, &key.id)?,
            ego: Ego {
                vehicle: self.cut.vehicle,
                current,
                history,
                recorded_future: future,
                command: key.command,
            },
            agents,
            traffic_lights,
            reference_plan: None,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// The scene and previous frame of a sample key.
    ///
    /// # Errors
    /// As [`Recording::cut`].
    pub fn cut_pair(&self, key: &SceneKey) -> Result<(Scene, Option<Scene>)> {
        self.cut_pair_with(key, None)
    }

    /// [`Recording::cut_pair`] with `edit` (see [`Recording::cut_with`]); the edit is checked first.
    ///
    /// # Errors
    /// As [`Recording::cut_with`]; [`Error::InvalidRecording`] for an edit that does not fit the
    /// recording.
    pub fn cut_pair_with(
        &self,
        key: &SceneKey,
        edit: Option<&RecordingEdit>,
    ) -> Result<(Scene, Option<Scene>)> {
        if let Some(edit) = edit {
            edit.validate(self)?;
        }
        let scene = self.cut_with(key.ego, &key.scene, edit)?;
        let previous = key
            .previous
            .as_ref()
            .map(|p| self.cut_with(key.ego, p, edit))
            .transpose()?;
        Ok((scene, previous))
    }

    /// Checks what a cut relies on: finite sizes and states, ticks in increasing order, lights in
    /// increasing tick order.
    ///
    /// # Errors
    /// [`Error::InvalidRecording`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let fail = |field: String, reason: &str| Error::InvalidRecording {
            recording: self.name.clone(),
            field,
            reason: reason.to_string(),
        };
        if !(self.cut.agent_radius_m.is_finite() && self.cut.agent_radius_m >= 0.0) {
            return Err(fail(
                "cut.agent_radius_m".into(),
                "expected a finite number >= 0",
            ));
        }
        for (i, object) in self.objects.iter().enumerate() {
            check_object(object).map_err(|(what, reason)| {
                fail(format!("objects[{i}] ({}).{what}", object.id), reason)
            })?;
        }
        for light in &self.lights {
            if light.changes.windows(2).any(|w| w[0].0 >= w[1].0) {
                return Err(fail(
                    format!("lights[{}].changes", light.lane_connector_id),
                    "ticks must increase",
                ));
            }
        }
        Ok(())
    }
}

/// What is wrong with an object's track, as (field, reason).
fn check_object(object: &RecordedObject) -> std::result::Result<(), (String, &'static str)> {
    if object.states.is_empty() {
        return Err(("states".into(), "no state"));
    }
    use crate::scene::{
        MAX_ABS_ANGLE_RAD, MAX_ABS_POSITION_M, MAX_ABS_RATE, MAX_SIZE_M, OUT_OF_RANGE, within,
    };
    if !(within(object.length, MAX_SIZE_M) && within(object.width, MAX_SIZE_M))
        || object.length <= 0.0
        || object.width <= 0.0
    {
        return Err((
            "length/width".into(),
            "not a positive size of at most 1e3 m",
        ));
    }
    for (k, s) in object.states.iter().enumerate() {
        let sane = within(s.x, MAX_ABS_POSITION_M)
            && within(s.y, MAX_ABS_POSITION_M)
            && within(s.heading, MAX_ABS_ANGLE_RAD)
            && [s.speed, s.acceleration, s.yaw_rate]
                .iter()
                .all(|&v| within(v, MAX_ABS_RATE));
        if !sane {
            return Err((format!("states[{k}]"), OUT_OF_RANGE));
        }
    }
    if object.gaps.iter().any(|&(a, b)| a >= b) {
        return Err(("gaps".into(), "a gap must end after it starts"));
    }
    Ok(())
}

impl RecordingEdit {
    /// Checks the edit against the recording it applies to: added objects as [`Recording::validate`]
    /// checks recorded ones, with ids not taken in the recording or by another added object; hidden
    /// indices in range.
    ///
    /// # Errors
    /// [`Error::InvalidRecording`] naming the field (`edit.added[k]...`, `edit.hidden[k]`).
    pub fn validate(&self, recording: &Recording) -> Result<()> {
        let fail = |field: String, reason: String| Error::InvalidRecording {
            recording: recording.name.clone(),
            field,
            reason,
        };
        let mut ids: std::collections::HashSet<&str> =
            recording.objects.iter().map(|o| o.id.as_str()).collect();
        for (k, object) in self.added.iter().enumerate() {
            check_object(object).map_err(|(what, reason)| {
                fail(
                    format!("edit.added[{k}] ({}).{what}", object.id),
                    reason.into(),
                )
            })?;
            if !ids.insert(object.id.as_str()) {
                return Err(fail(
                    format!("edit.added[{k}].id"),
                    format!("id {} is taken", object.id),
                ));
            }
        }
        for (k, &i) in self.hidden.iter().enumerate() {
            if i as usize >= recording.objects.len() {
                return Err(fail(
                    format!("edit.hidden[{k}]"),
                    format!("object {i} of {}", recording.objects.len()),
                ));
            }
        }
        Ok(())
    }
}
