//! HUGSIM's per-plan score (shared/specs/closed-loop.md), computed on our geometry: NC, DAC, TTC and
//! comfort of one plan made at a key frame, and `pdms_t = NC × DAC × (5 TTC + 2 C) / 7`.
//!
//! The plan is the ego's pose at the key frame followed by its planned poses (global rear-axle poses at
//! 0.1 s); if its end is less than 1 m from its start every heading becomes the first one. Obstacles
//! are the scene's vehicles at each plan step (the last step repeats when there are fewer frames).
//! The ego box is the scene's vehicle at each pose. Where HUGSIM counts scene points, ours tests the
//! map: NC's "background" collision is left to DAC, and DAC's 2 × 2 cells count as drivable when their
//! centre is on the drivable area.

use serde::{Deserialize, Serialize};
use ztrs_scene::{
    AgentClass, DrivableArea, Pose, Scene, boxes_overlap, normalize_angle, vehicle_box,
};

/// The per-plan sub-scores and their aggregate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanScore {
    /// 0 or 1.
    pub nc: f64,
    /// 0, 0.5 or 1.
    pub dac: f64,
    /// 0 or 1.
    pub ttc: f64,
    /// Comfort, 0 or 1.
    pub comfort: f64,
    /// NC × DAC × (5 TTC + 2 C) / 7.
    pub pdms: f64,
}

/// NAVSIM's comfort bounds as HUGSIM uses them.
const MAX_LAT_ACC: f64 = 4.89;
const MIN_LON_ACC: f64 = -4.05;
const MAX_LON_ACC: f64 = 2.40;
const MAX_JERK: f64 = 8.37;
const MAX_YAW_ACC: f64 = 1.93;
const MAX_YAW_RATE: f64 = 0.95;
const DT: f64 = 0.1;

type Rect = (f64, f64, f64, f64, f64);

fn vehicles_at(scene: &Scene, step: usize) -> Vec<Rect> {
    scene
        .agents
        .iter()
        .filter(|a| a.class == AgentClass::Vehicle)
        .filter_map(|a| {
            let k = step.min(a.frames.len().saturating_sub(1));
            a.frames
                .get(k)
                .copied()
                .flatten()
                .map(|s| (s.x, s.y, s.heading, a.length, a.width))
        })
        .collect()
}

fn collides(scene: &Scene, poses: &[Pose]) -> bool {
    poses.iter().enumerate().any(|(k, p)| {
        let ego = vehicle_box(&scene.ego.vehicle, p);
        vehicles_at(scene, k)
            .into_iter()
            .any(|o| boxes_overlap(ego, o))
    })
}

/// The share of the 2 × 2 cells of the ego box at `p` whose centre is drivable.
fn drivable_share(scene: &Scene, drivable: &DrivableArea<'_>, p: &Pose) -> f64 {
    let v = scene.ego.vehicle;
    let centre = v.rear_axle_to_center();
    let (l, w) = (v.length() / 4.0, v.width / 4.0);
    let cells = [(-l, -w), (-l, w), (l, -w), (l, w)];
    let inside = cells
        .iter()
        .filter(|(dx, dy)| drivable.contains(p.offset(centre + dx, *dy)))
        .count();
    inside as f64 / 4.0
}

fn comfortable(poses: &[Pose]) -> bool {
    if poses.len() < 4 {
        return true;
    }
    let origin = poses[0];
    let local: Vec<Pose> = poses.iter().map(|p| origin.to_local_pose(p)).collect();
    let speed: Vec<f64> = local
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y) / DT)
        .collect();
    let yaw_rate: Vec<f64> = local
        .windows(2)
        .map(|w| normalize_angle(w[1].heading - w[0].heading) / DT)
        .collect();
    let diff = |v: &[f64]| {
        v.windows(2)
            .map(|w| (w[1] - w[0]) / DT)
            .collect::<Vec<f64>>()
    };
    let lon_acc = diff(&speed);
    let jerk = diff(&lon_acc);
    let yaw_acc = diff(&yaw_rate);
    // HUGSIM takes the lateral acceleration as 0 in the plan's frame.
    let lat_acc = 0.0f64;
    lat_acc.abs() <= MAX_LAT_ACC
        && lon_acc
            .iter()
            .all(|a| (MIN_LON_ACC..=MAX_LON_ACC).contains(a))
        && jerk.iter().all(|j| j.abs() <= MAX_JERK)
        && yaw_acc.iter().all(|a| a.abs() <= MAX_YAW_ACC)
        && yaw_rate.iter().all(|r| r.abs() <= MAX_YAW_RATE)
}

/// The score of `plan` (global poses at 0.1 s after the key frame) made in `scene` (module doc);
/// `drivable` is the drivable area of the scene's map.
pub fn score_plan(scene: &Scene, plan: &[Pose], drivable: &DrivableArea<'_>) -> PlanScore {
    let mut poses: Vec<Pose> = std::iter::once(scene.ego.current.pose)
        .chain(plan.iter().copied())
        .collect();
    let (first, last) = (poses[0], poses[poses.len() - 1]);
    if (last.x - first.x).hypot(last.y - first.y) < 1.0 {
        for p in &mut poses {
            p.heading = first.heading;
        }
    }
    let nc = if collides(scene, &poses) { 0.0 } else { 1.0 };
    let worst = poses
        .iter()
        .map(|p| drivable_share(scene, drivable, p))
        .fold(1.0f64, f64::min);
    let dac = if worst < 0.3 {
        0.0
    } else if worst < 0.5 {
        0.5
    } else {
        1.0
    };
    let velocity: Vec<(f64, f64)> = (0..poses.len())
        .map(|i| {
            let (a, b) = if i + 1 < poses.len() {
                (poses[i], poses[i + 1])
            } else if i > 0 {
                (poses[i - 1], poses[i])
            } else {
                (poses[0], poses[0])
            };
            ((b.x - a.x) / DT, (b.y - a.y) / DT)
        })
        .collect();
    // "the first pose using the second's" velocity.
    let velocity_at = |i: usize| velocity[if i == 0 { 1.min(poses.len() - 1) } else { i }];
    let ttc_hit = [0.5, 1.0].iter().any(|&t| {
        let shifted: Vec<Pose> = poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (vx, vy) = velocity_at(i);
                Pose::new(p.x + vx * t, p.y + vy * t, p.heading)
            })
            .collect();
        collides(scene, &shifted)
    });
    let ttc = if ttc_hit { 0.0 } else { 1.0 };
    let comfort = if comfortable(&poses) { 1.0 } else { 0.0 };
    PlanScore {
        nc,
        dac,
        ttc,
        comfort,
        pdms: nc * dac * (5.0 * ttc + 2.0 * comfort) / 7.0,
    }
}
