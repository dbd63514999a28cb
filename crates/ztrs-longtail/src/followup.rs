//! Stage 2: the follow-up starts of a long-tail scene (shared/specs/epdms.md 5.5).
//!
//! The anchor is the stage-1 endpoint at t0 + 4 s: PDM-Closed's plan (it sees the hazard) or the
//! recorded ego (config). Each perturbation (left offset, heading change, speed change) moves the anchor
//! rigidly: the ego's path over the last 2 s before the anchor is rotated about the anchor by the
//! heading change and shifted to the left by the offset, and its speeds are multiplied by the speed
//! factor (a stopped anchor stays stopped: an ego that stopped behind an obstacle is not pushed into
//! it). That path becomes a synthetic ego object (the base ego's box) from t0 + 2 s to
//! t0 + 4 s, so a follow-up scene at t0 + 4 s has a 1.5 s history and a previous frame 0.5 s before; it
//! has no recorded future. The recorded ego is hidden there, and the hazards stay. A start whose ego
//! box touches an agent or a hazard at its t0, or whose rear axle is off the drivable area, is dropped.

use ztrs_scene::{DrivableArea, boxes_overlap, vehicle_box};
use ztrs_scene::{ObjectState, Pose, RecordedObject, Recording, Scene, TICK_S, normalize_angle};

/// Ticks from stage 1's t0 to the follow-up's t0 (4 s).
pub const STAGE2_OFFSET_TICKS: i64 = 40;
/// Ticks of synthetic ego track before the follow-up's t0 (2 s: 1.5 s of history of the previous frame).
const EGO_PAST_TICKS: i64 = 20;

/// The path the ego took to the anchor: rear-axle poses and speeds at the ticks from t0 + 2 s to
/// t0 + 4 s of stage 1 (21 of them).
#[derive(Clone, Debug, PartialEq)]
pub struct AnchorPath {
    /// Rear-axle poses.
    pub poses: Vec<Pose>,
    /// Speeds, m/s.
    pub speeds: Vec<f64>,
}

impl AnchorPath {
    /// From PDM-Closed's global plan (poses at 0.1 s from t0): poses 20..=40, speeds by central
    /// differences. `None` for a plan shorter than 4 s.
    pub fn from_plan(plan: &[Pose]) -> Option<AnchorPath> {
        let end = STAGE2_OFFSET_TICKS as usize;
        if plan.len() <= end {
            return None;
        }
        let from = end - EGO_PAST_TICKS as usize;
        let speed = |i: usize| {
            let (a, b) = (plan[i.saturating_sub(1)], plan[(i + 1).min(plan.len() - 1)]);
            let dt = ((i + 1).min(plan.len() - 1) - i.saturating_sub(1)) as f64 * TICK_S;
            (b.x - a.x).hypot(b.y - a.y) / dt
        };
        Some(AnchorPath {
            poses: plan[from..=end].to_vec(),
            speeds: (from..=end).map(speed).collect(),
        })
    }

    /// From the recorded ego of `scene` (its recorded future at 2.0..4.0 s). `None` without one.
    pub fn from_human(scene: &Scene) -> Option<AnchorPath> {
        let future = scene.ego.recorded_future.as_ref()?;
        let from = (EGO_PAST_TICKS - 1) as usize;
        let end = (STAGE2_OFFSET_TICKS - 1) as usize;
        let states = future.get(from..=end)?;
        Some(AnchorPath {
            poses: states.iter().map(|s| s.state.pose).collect(),
            speeds: states.iter().map(|s| s.state.vx).collect(),
        })
    }

    /// The anchor: the last pose.
    pub fn anchor(&self) -> Pose {
        self.poses[self.poses.len() - 1]
    }
}

/// The synthetic ego of one perturbation `[left m, heading rad, speed factor]`, as a recorded object with
/// id `id` shaped like `base_ego`, first tick `t0_tick + 2 s` (module doc).
pub fn synthetic_ego(
    recording: &Recording,
    base_ego: &RecordedObject,
    path: &AnchorPath,
    perturbation: [f64; 3],
    t0_tick: i64,
    id: String,
) -> RecordedObject {
    let [left, turn, factor] = perturbation;
    let anchor = path.anchor();
    let (sn, cs) = turn.sin_cos();
    let shift = anchor.offset(0.0, left);
    let moved: Vec<Pose> = path
        .poses
        .iter()
        .map(|p| {
            let (dx, dy) = (p.x - anchor.x, p.y - anchor.y);
            Pose::new(
                shift[0] + cs * dx - sn * dy,
                shift[1] + sn * dx + cs * dy,
                normalize_angle(p.heading + turn),
            )
        })
        .collect();
    let speeds: Vec<f64> = path.speeds.iter().map(|v| v * factor).collect();
    let centres: Vec<Pose> = moved
        .iter()
        .map(|p| {
            let c = recording.ego_centre(p, base_ego.length);
            Pose::new(c[0], c[1], p.heading)
        })
        .collect();
    let states = ObjectState::track(&centres, &speeds);
    RecordedObject {
        id,
        kind: base_ego.kind.clone(),
        class: base_ego.class,
        length: base_ego.length,
        width: base_ego.width,
        first_tick: t0_tick + STAGE2_OFFSET_TICKS - EGO_PAST_TICKS,
        states,
        gaps: Vec::new(),
    }
}

/// `true` when the synthetic ego's start is free (module doc): its ego-vehicle box at the follow-up's
/// t0 touches none of `others` (objects of the recording and hazards present then) and its rear axle is
/// on `drivable` (the scene's drivable area).
pub fn start_is_free<'a>(
    scene: &Scene,
    drivable: &DrivableArea<'_>,
    ego: &RecordedObject,
    recording: &Recording,
    others: impl Iterator<Item = &'a RecordedObject>,
    tick: i64,
) -> bool {
    let Some(state) = recording.ego_state(ego, tick) else {
        return false;
    };
    if !drivable.contains([state.pose.x, state.pose.y]) {
        return false;
    }
    let ego_box = vehicle_box(&scene.ego.vehicle, &state.pose);
    let centre = [ego_box.0, ego_box.1];
    for other in others {
        if let Some(s) = other.at(tick)
            && (s.x - centre[0]).hypot(s.y - centre[1]) < 30.0
            && boxes_overlap(ego_box, (s.x, s.y, s.heading, other.length, other.width))
        {
            return false;
        }
    }
    true
}
