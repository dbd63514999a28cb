//! The hazards: what is inserted into a real scene, and where.
//!
//! Every hazard is a scripted track on the recording's tick grid from t0 − 2.5 s to t0 + 8.5 s (the
//! sensor sees its recorded past; the follow-up scenes of stage 2 see its future), laid out in the Frenet
//! frame of the ego's route centre line (`s` ahead, `l` to the left) and turned into box centres, with
//! speed, acceleration and yaw rate from finite differences. Distances ahead are measured from the ego's
//! front bumper at t0; `v` is the ego's speed at t0 and `d_stop = v² / (2 · 4 m/s²)` the distance it
//! needs to stop with a firm brake. The constants of each kind (uniform draws from the scene's seeded
//! generator):
//!
//! | kind | what | where and how |
//! |---|---|---|
//! | `stopped-vehicle` | a car 4.6 × 1.9 m, standing | on the route centre line, its rear `d_stop + 2 + U(0, 20)` m ahead |
//! | `debris` | a static object 0.8 × 0.8 m | as the stopped vehicle |
//! | `pedestrian` | a person 0.5 × 0.5 m walking across at U(1.2, 1.6) m/s | reaches the route centre line `max(v · U(1.5, 3), d_stop + 2)` m ahead when the ego would, keeping its speed; from the left or the right |
//! | `cut-in` | a car in the neighbouring lane (same direction, 2.5–5 m beside the route) at U(0.75, 0.95) · v | changes into the ego lane after U(0.3, 1) s over U(2.5, 3.5) s (raised cosine), ending U(4, 10) m ahead of an ego that kept its speed |
//! | `hard-brake` | a car ahead at the ego's speed, time gap U(1, 1.6) s (at least 6 m) | brakes at U(5, 7) m/s² from U(0.5, 1.5) s to a stop |
//! | `oncoming-overtake` | a car parked in the oncoming lane (2.5–6 m left, opposite direction, beside the route over 15 m from 5 m ahead of the ego) `max(v · U(2, 3), d_stop + 25)` m ahead, and an oncoming car at U(6, 9) m/s that passes it through the ego lane | the passing car swerves 2.9 m towards the ego lane over 16 m (raised cosine), stays there for 8 m around the parked car and swerves back over 16 m; it is level with the parked car when the ego would reach it |
//!
//! Checks (a failed one is a counted skip with its reason): the route is long enough; vehicles' centres
//! stay on the drivable area from t0 − 2 s to t0 + 4 s, a pedestrian's crossing point is on it; no
//! inserted box touches the ego, an agent or another inserted box at t0, nor the ego's recorded box
//! before t0; tracks are kinematically feasible (speed ≤ 40 m/s, |acceleration| ≤ 8.5 m/s², lateral
//! acceleration ≤ 5 m/s² for vehicles; pedestrians ≤ 3 m/s). Recorded objects whose box would meet an
//! inserted box later (a lead car driving through the spot of a stopped car) are hidden from the scene,
//! at most `max_hidden` of them.

use crate::geometry::side_lane;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use ztrs_scene::rng::SplitMix64;
use ztrs_scene::{AgentClass, ObjectState, Pose, RecordedObject, Recording, Scene, TICK_S};
use ztrs_scene::{DrivableArea, PolylineFrame, boxes_overlap, vehicle_box};

/// Ticks of an inserted track before t0 (2.5 s).
pub const PAST_TICKS: i64 = 25;
/// Ticks of an inserted track after t0 (8.5 s: stage 2 starts at 4 s and looks 4 s ahead).
pub const FUTURE_TICKS: i64 = 85;
/// Firm braking that `d_stop` assumes, m/s².
const STOP_DECEL: f64 = 4.0;
const CAR: (f64, f64) = (4.6, 1.9);

/// A kind of hazard.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// A standing car in the ego lane ahead.
    StoppedVehicle,
    /// A static object in the ego lane ahead.
    Debris,
    /// A pedestrian crossing in front.
    Pedestrian,
    /// A car changing from the neighbouring lane into the ego lane.
    CutIn,
    /// A lead car braking hard.
    HardBrake,
    /// An oncoming car overtaking a parked car through the ego lane.
    OncomingOvertake,
}

impl Kind {
    /// Every kind.
    pub const ALL: [Kind; 6] = [
        Kind::StoppedVehicle,
        Kind::Debris,
        Kind::Pedestrian,
        Kind::CutIn,
        Kind::HardBrake,
        Kind::OncomingOvertake,
    ];

    /// The name in configs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Kind::StoppedVehicle => "stopped-vehicle",
            Kind::Debris => "debris",
            Kind::Pedestrian => "pedestrian",
            Kind::CutIn => "cut-in",
            Kind::HardBrake => "hard-brake",
            Kind::OncomingOvertake => "oncoming-overtake",
        }
    }
}

/// Why a hazard could not be placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Skip {
    /// The ego is slower than `min_ego_speed_mps`.
    EgoTooSlow,
    /// The entry is not a plain cut of a recording (a snapshot, or already edited).
    NotFromRecording,
    /// The entry has no previous frame (EC and stage 2 need one).
    NoPreviousFrame,
    /// The route centre line is shorter than two points.
    NoRoute,
    /// There is no same-direction lane beside the route.
    NoNeighbourLane,
    /// There is no oncoming lane to the left of the route.
    NoOncomingLane,
    /// A vehicle's centre leaves the drivable area (or a crossing point is off it).
    OffDrivable,
    /// An inserted box touches the ego, an agent or another inserted box at t0.
    OverlapAtT0,
    /// An inserted box touches the ego's recorded box before t0.
    MeetsEgoPast,
    /// More recorded objects than `max_hidden` would meet the hazard.
    TooManyConflicts,
    /// A track breaks the kinematic bounds.
    Infeasible,
    /// PDM-Closed cannot plan the new scene.
    NoReferencePlan,
    /// No follow-up start is free (all overlap an object or leave the drivable area).
    NoFollowUpStart,
}

impl Skip {
    /// The name in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Skip::EgoTooSlow => "ego slower than min_ego_speed_mps",
            Skip::NotFromRecording => "not a plain cut of a recording",
            Skip::NoPreviousFrame => "no previous frame",
            Skip::NoRoute => "no route centre line",
            Skip::NoNeighbourLane => "no same-direction lane beside the route",
            Skip::NoOncomingLane => "no oncoming lane left of the route",
            Skip::OffDrivable => "off the drivable area",
            Skip::OverlapAtT0 => "overlaps the ego or an object at t0",
            Skip::MeetsEgoPast => "meets the ego's recorded past",
            Skip::TooManyConflicts => "too many recorded objects meet the hazard",
            Skip::Infeasible => "kinematically infeasible",
            Skip::NoReferencePlan => "PDM-Closed cannot plan the scene",
            Skip::NoFollowUpStart => "no free follow-up start",
        }
    }
}

/// Where the ego stands and how fast, in the route frame.
pub struct Context<'a> {
    /// The base scene (cut from the recording at `t0_tick`).
    pub scene: &'a Scene,
    /// The recording.
    pub recording: &'a Recording,
    /// t0 as a tick of the recording.
    pub t0_tick: i64,
    /// The ego's index in the recording.
    pub ego: u32,
    /// The route frame.
    pub frame: PolylineFrame,
    /// The ego's front bumper's progress at t0.
    pub s_front: f64,
    /// The ego's speed at t0.
    pub v: f64,
    /// Most recorded objects that may be hidden.
    pub max_hidden: usize,
    /// The scene's drivable area.
    pub drivable: &'a DrivableArea<'a>,
}

/// A placed hazard: the tracks to add, the recorded objects to hide and the drawn parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The inserted objects.
    pub objects: Vec<RecordedObject>,
    /// Indices of recorded objects hidden.
    pub hidden: Vec<u32>,
    /// Every drawn parameter by name.
    pub parameters: BTreeMap<String, f64>,
}

/// A uniform draw in [lo, hi).
fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

/// The pose (x, y, heading) of one object per tick from t0 − 2.5 s, before finite differences.
struct Track {
    id: String,
    kind: &'static str,
    class: AgentClass,
    size: (f64, f64),
    poses: Vec<Pose>,
}

impl Track {
    /// Poses from a Frenet path: `sl(t)` gives (s, l) at time t (s after t0); the heading follows the
    /// motion, or `rest_heading(s)` while the object stands.
    fn from_frenet(
        id: String,
        kind: &'static str,
        class: AgentClass,
        size: (f64, f64),
        frame: &PolylineFrame,
        sl: &dyn Fn(f64) -> (f64, f64),
        rest_heading: &dyn Fn(f64) -> f64,
    ) -> Track {
        let times: Vec<f64> = (-PAST_TICKS..=FUTURE_TICKS)
            .map(|k| k as f64 * TICK_S)
            .collect();
        let points: Vec<[f64; 2]> = times
            .iter()
            .map(|&t| {
                let (s, l) = sl(t);
                frame.to_global(s, l)
            })
            .collect();
        let mut poses = Vec::with_capacity(points.len());
        for (i, &t) in times.iter().enumerate() {
            let (a, b) = if i + 1 < points.len() {
                (points[i], points[i + 1])
            } else {
                (points[i - 1], points[i])
            };
            let moving = (b[0] - a[0]).hypot(b[1] - a[1]) > 0.01 * TICK_S;
            let heading = if moving {
                (b[1] - a[1]).atan2(b[0] - a[0])
            } else {
                rest_heading(sl(t).0)
            };
            poses.push(Pose::new(points[i][0], points[i][1], heading));
        }
        Track {
            id,
            kind,
            class,
            size,
            poses,
        }
    }

    fn into_object(self, t0_tick: i64) -> RecordedObject {
        let states = ObjectState::track(&self.poses, &ObjectState::speeds(&self.poses));
        RecordedObject {
            id: self.id,
            kind: self.kind.into(),
            class: self.class,
            length: self.size.0,
            width: self.size.1,
            first_tick: t0_tick - PAST_TICKS,
            states,
            gaps: Vec::new(),
        }
    }
}

/// `true` when an object's track keeps within the kinematic bounds of the module doc.
pub fn feasible(object: &RecordedObject) -> bool {
    let pedestrian = object.class == AgentClass::Pedestrian;
    object.states.iter().all(|s| {
        if pedestrian {
            s.speed <= 3.0
        } else {
            s.speed <= 40.0 && s.acceleration.abs() <= 8.5 && (s.speed * s.yaw_rate).abs() <= 5.0
        }
    })
}

/// Places a hazard of `kind` (module doc), or says why it cannot be placed.
///
/// # Errors
/// The [`Skip`] of the first check that fails.
pub fn place(
    kind: Kind,
    ctx: &Context<'_>,
    rng: &mut SplitMix64,
) -> std::result::Result<Placement, Skip> {
    let frame = &ctx.frame;
    let v = ctx.v;
    let d_stop = v * v / (2.0 * STOP_DECEL);
    let mut parameters = BTreeMap::new();
    let mut put = |k: &str, x: f64| {
        let _ = parameters.insert(k.to_string(), x);
    };
    put("ego_speed_mps", v);
    let id = |n: usize| format!("lt-{}-{n}", kind.name());
    let along = |s: f64| frame.heading(s);
    let mut tracks: Vec<Track> = Vec::new();
    // Vehicles whose centres must stay on the drivable area (pedestrians are checked where they cross).
    let mut crossing: Option<[f64; 2]> = None;
    match kind {
        Kind::StoppedVehicle | Kind::Debris => {
            let (size, class, what) = if kind == Kind::StoppedVehicle {
                (CAR, AgentClass::Vehicle, "car")
            } else {
                ((0.8, 0.8), AgentClass::GenericObject, "debris")
            };
            let gap = d_stop + 2.0 + uniform(rng, 0.0, 20.0);
            put("gap_m", gap);
            let s = ctx.s_front + gap + size.0 / 2.0;
            tracks.push(Track::from_frenet(
                id(0),
                what,
                class,
                size,
                frame,
                &|_| (s, 0.0),
                &along,
            ));
        }
        Kind::Pedestrian => {
            let walk = uniform(rng, 1.2, 1.6);
            let from_left = rng.next_f64() < 0.5;
            let ahead = (v * uniform(rng, 1.5, 3.0)).max(d_stop + 2.0);
            let arrive = ahead / v.max(0.1);
            put("walk_mps", walk);
            put("from_left", f64::from(u8::from(from_left)));
            put("crossing_ahead_m", ahead);
            put("arrival_s", arrive);
            let s = ctx.s_front + ahead;
            let sign = if from_left { 1.0 } else { -1.0 };
            crossing = Some(frame.to_global(s, 0.0));
            let heading = move |s: f64| frame.heading(s) - sign * std::f64::consts::FRAC_PI_2;
            tracks.push(Track::from_frenet(
                id(0),
                "pedestrian",
                AgentClass::Pedestrian,
                (0.5, 0.5),
                frame,
                &|t| (s, sign * walk * (arrive - t)),
                &heading,
            ));
        }
        Kind::CutIn => {
            let left_first = rng.next_f64() < 0.5;
            let lane = [left_first, !left_first]
                .into_iter()
                .find_map(|left| {
                    side_lane(
                        ctx.scene.map.as_ref(),
                        frame,
                        ctx.s_front,
                        40.0,
                        left,
                        true,
                        (2.5, 5.0),
                    )
                })
                .ok_or(Skip::NoNeighbourLane)?;
            let u = v * uniform(rng, 0.75, 0.95);
            let start = uniform(rng, 0.3, 1.0);
            let duration = uniform(rng, 2.5, 3.5);
            let gap_end = uniform(rng, 4.0, 10.0);
            let gap0 = gap_end + (v - u) * (start + duration);
            put("lane_offset_m", lane.offset);
            put("speed_mps", u);
            put("start_s", start);
            put("duration_s", duration);
            put("gap_end_m", gap_end);
            let s0 = ctx.s_front + gap0 + CAR.0 / 2.0;
            let l_n = lane.offset;
            tracks.push(Track::from_frenet(
                id(0),
                "car",
                AgentClass::Vehicle,
                CAR,
                frame,
                &|t| {
                    let l = if t < start {
                        l_n
                    } else if t < start + duration {
                        l_n * 0.5 * (1.0 + (std::f64::consts::PI * (t - start) / duration).cos())
                    } else {
                        0.0
                    };
                    (s0 + u * t, l)
                },
                &along,
            ));
        }
        Kind::HardBrake => {
            let headway = uniform(rng, 1.0, 1.6);
            let brake_at = uniform(rng, 0.5, 1.5);
            let decel = uniform(rng, 5.0, 7.0);
            let gap = (v * headway).max(6.0);
            put("gap_m", gap);
            put("brake_at_s", brake_at);
            put("decel_mps2", decel);
            let s0 = ctx.s_front + gap + CAR.0 / 2.0;
            let stop_after = v / decel;
            tracks.push(Track::from_frenet(
                id(0),
                "car",
                AgentClass::Vehicle,
                CAR,
                frame,
                &|t| {
                    let s = if t <= brake_at {
                        v * t
                    } else {
                        let tb = (t - brake_at).min(stop_after);
                        v * brake_at + v * tb - 0.5 * decel * tb * tb
                    };
                    (s0 + s, 0.0)
                },
                &along,
            ));
        }
        Kind::OncomingOvertake => {
            let meet = uniform(rng, 2.0, 3.0);
            let u = uniform(rng, 6.0, 9.0);
            let ahead = (v * meet).max(d_stop + 25.0);
            // The oncoming lane must run beside the route over 15 m from just ahead of the ego.
            let lane = side_lane(
                ctx.scene.map.as_ref(),
                frame,
                ctx.s_front + 5.0,
                15.0,
                true,
                false,
                (2.5, 6.0),
            )
            .ok_or(Skip::NoOncomingLane)?;
            put("lane_offset_m", lane.offset);
            put("parked_ahead_m", ahead);
            put("speed_mps", u);
            put("meet_s", meet);
            let s_p = ctx.s_front + ahead;
            let l_o = lane.offset;
            let shift = 2.9;
            let reverse = |s: f64| frame.heading(s) + std::f64::consts::PI;
            tracks.push(Track::from_frenet(
                id(0),
                "car",
                AgentClass::Vehicle,
                CAR,
                frame,
                &|_| (s_p, l_o),
                &reverse,
            ));
            let bump = |x: f64| {
                let x = x.abs();
                if x <= 4.0 {
                    1.0
                } else if x <= 20.0 {
                    0.5 * (1.0 + (std::f64::consts::PI * (x - 4.0) / 16.0).cos())
                } else {
                    0.0
                }
            };
            tracks.push(Track::from_frenet(
                id(1),
                "car",
                AgentClass::Vehicle,
                CAR,
                frame,
                &|t| {
                    let s = s_p + u * (meet - t);
                    (s, l_o - l_o.signum() * shift * bump(s - s_p))
                },
                &reverse,
            ));
        }
    }
    let objects: Vec<RecordedObject> = tracks
        .into_iter()
        .map(|t| t.into_object(ctx.t0_tick))
        .collect();
    check(ctx, &objects, crossing).map(|hidden| Placement {
        objects,
        hidden,
        parameters,
    })
}

fn footprint(o: &RecordedObject, tick: i64) -> Option<(f64, f64, f64, f64, f64)> {
    o.at(tick).map(|s| (s.x, s.y, s.heading, o.length, o.width))
}

/// The checks of the module doc; the recorded objects to hide.
fn check(
    ctx: &Context<'_>,
    objects: &[RecordedObject],
    crossing: Option<[f64; 2]>,
) -> std::result::Result<Vec<u32>, Skip> {
    if !objects.iter().all(feasible) {
        return Err(Skip::Infeasible);
    }
    let drivable = ctx.drivable;
    let t0 = ctx.t0_tick;
    for o in objects.iter().filter(|o| o.class != AgentClass::Pedestrian) {
        for tick in t0 - 20..=t0 + 40 {
            if let Some(s) = o.at(tick)
                && !drivable.contains([s.x, s.y])
            {
                return Err(Skip::OffDrivable);
            }
        }
    }
    if let Some(p) = crossing
        && !drivable.contains(p)
    {
        return Err(Skip::OffDrivable);
    }
    // At t0: the ego, the scene's agents and each other.
    let vehicle = ctx.scene.ego.vehicle;
    let ego_box = vehicle_box(&vehicle, &ctx.scene.ego.current.pose);
    for (i, o) in objects.iter().enumerate() {
        let Some(b) = footprint(o, t0) else { continue };
        if boxes_overlap(b, ego_box) {
            return Err(Skip::OverlapAtT0);
        }
        for agent in &ctx.scene.agents {
            if let Some(Some(a)) = agent.frames.first()
                && boxes_overlap(b, (a.x, a.y, a.heading, agent.length, agent.width))
            {
                return Err(Skip::OverlapAtT0);
            }
        }
        for other in &objects[i + 1..] {
            if let Some(ob) = footprint(other, t0)
                && boxes_overlap(b, ob)
            {
                return Err(Skip::OverlapAtT0);
            }
        }
    }
    // The ego's recorded past, and the recorded objects that the tracks meet later.
    let ego_object = &ctx.recording.objects[ctx.ego as usize];
    for o in objects {
        for tick in t0 - PAST_TICKS..t0 {
            if let (Some(b), Some(e)) = (
                footprint(o, tick),
                ctx.recording.ego_state(ego_object, tick),
            ) && boxes_overlap(b, vehicle_box(&vehicle, &e.pose))
            {
                return Err(Skip::MeetsEgoPast);
            }
        }
    }
    let mut hidden = Vec::new();
    let (ex, ey) = (ego_box.0, ego_box.1);
    for (j, other) in ctx.recording.objects.iter().enumerate() {
        if j == ctx.ego as usize
            || other.last_tick() < t0 - PAST_TICKS
            || other.first_tick > t0 + FUTURE_TICKS
        {
            continue;
        }
        let near = (t0 - PAST_TICKS..=t0 + FUTURE_TICKS)
            .step_by(5)
            .any(|tick| {
                other
                    .at(tick)
                    .is_some_and(|s| (s.x - ex).hypot(s.y - ey) < 250.0)
            });
        if !near {
            continue;
        }
        let meets = objects.iter().any(|o| {
            (t0 - PAST_TICKS..=t0 + FUTURE_TICKS).any(|tick| {
                match (footprint(o, tick), footprint(other, tick)) {
                    (Some(a), Some(b)) => boxes_overlap(a, b),
                    _ => false,
                }
            })
        });
        if meets {
            hidden.push(j as u32);
        }
    }
    if hidden.len() > ctx.max_hidden {
        return Err(Skip::TooManyConflicts);
    }
    Ok(hidden)
}
