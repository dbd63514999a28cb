//! PDM-Closed, the rule-based reference planner of NAVSIM: the EP normaliser of every scene and the
//! paper's privileged baseline. [`plan`] turns a [`Scene`] into 51 global rear-axle poses (0 … 5 s at
//! 0.1 s) that `scene.reference_plan` stores.
//!
//! What it does (shared/specs/epdms.md 1.4; the settings are [`PdmClosedConfig::navsim`]):
//! 1. **Speed limit.** The starting lane is the route lane whose polygon contains the ego's rear axle
//!    with the smallest heading error (or, if none contains it, the route lane whose centre line is
//!    nearest). Its speed limit, or the fallback 15 m/s when it has none (or the map has no lanes), times
//!    each speed fraction (0.2 … 1.0) is a target speed.
//! 2. **Paths** ([`path`]). The route centre line, cleaned and resampled at 1 m, extended straight
//!    beyond its end as far as the fastest policy can drive in 5 s; plus the centre line shifted by
//!    −1 m and +1 m. 3 paths × 5 target speeds = 15 proposals.
//! 3. **Observation** ([`observation`]). The objects present at t0 within 100 m, forecast at constant
//!    velocity (sampled every 0.2 s), and the red on-route lane connectors at t0 as standing obstacles
//!    (none when the scene's lights are not scorable: synthetic cycles, which the metric ignores too;
//!    the reasoning is in [`observation`]).
//! 4. **IDM unrolling** (`generator`, [`idm`]). From the ego's progress on each path (its rear axle
//!    projected on the path, preferring segments that point the ego's way) and its longitudinal speed,
//!    40 steps of 0.1 s of forward-Euler IDM; the pose at step k is the path's pose at the new progress.
//!    **Leading object**: at every second step the *driving corridor* of the path is the path from the
//!    ego's t0 progress to that plus `max target speed × 5 s`, widened by half the ego width to each side
//!    with square ends. Every object whose forecast box at that step touches the corridor, and every red
//!    lane-connector polygon that does, is a candidate, except those touching the ego at t0 (and red
//!    polygons containing the whole ego at t0). A candidate is *ahead* of a proposal when the projection
//!    of its centre (the polygon centroid for a red light) on the path lies beyond the proposal's
//!    progress at the previous step. The leader is the ahead candidate nearest to the ego box of the
//!    previous step (polygon distance, 0 when touching); the IDM gap is that distance, the leader speed is
//!    `|v| cos(object heading − ego heading)` for moving objects and 0 for static objects and red lights.
//!    With no candidate ahead, the leader is a standing obstacle at the end of the path (gap = path length
//!    − progress − half the ego length). Between updates the leader is held. Two NAVSIM details are kept
//!    because the reference plans contain them: step 1 holds the zero-initialised leader of step 0 (an
//!    obstacle at the minimum gap, so a moving ego brakes at the maximum deceleration for the first
//!    0.1 s), and the leader record is reused across the 5 proposals of a path, so a field one case does
//!    not write (the speed for a red light, the rear length for an object) keeps the previous proposal's
//!    value. IDM speeds are not clamped at 0.
//! 5. **Scoring.** The 15 proposals (41 poses each) are tracked by the metric's LQR + kinematic bicycle
//!    and scored by `ztrs-epdms` against the forecast (agents and lights as the planner predicted them),
//!    without history (HC = 1) and with EP normalised by the best masked progress of the 15. The first
//!    proposal with the highest aggregate wins and is unrolled on to 50 steps.
//!
//! What it does not do: re-plan over time (closed-loop driving is the evaluation crate's job), react to
//! objects that appear after t0, or change lanes beyond the ±1 m offsets. It does no file IO.
//!
//! [`plan_dataset`] plans every frame of a dataset that has none, in parallel, counting failures by
//! reason ([`PlanSummary`]).

pub mod config;
pub mod dataset;
pub mod error;
mod generator;
mod geometry;
pub mod idm;
pub mod observation;
pub mod path;

pub use config::{IdmParams, PdmClosedConfig};
pub use dataset::{PlanOutcome, PlanSummary, plan_dataset};

/// The longest route centre line a scene may have, m: far beyond any real one (the importer's routes
/// run a few hundred metres past the recorded future), and short enough that resampling it every
/// metre stays small.
pub const MAX_ROUTE_LENGTH_M: f64 = 100_000.0;
pub use error::{Error, Result};
pub use observation::Observation;
pub use path::Path;

use generator::{PathContext, Rollout, unroll};
use std::collections::HashSet;
use ztrs_epdms::{NUM_STATES, score::Scorer, score::TrajectoryScore};
use ztrs_scene::{Lane, Point, Pose, Scene, normalize_angle};

/// A PDM-Closed plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Global rear-axle poses at 0.1 s from t0, `trajectory_steps + 1` of them (51 with the NAVSIM
    /// setting). Pose 0 is the path's pose at the ego's progress, as in NAVSIM.
    pub poses: Vec<Pose>,
    /// Index of the winning proposal (see [`PdmClosedConfig`] for the numbering).
    pub proposal_index: usize,
    /// The speed limit the fractions applied to, m/s.
    pub speed_limit_mps: f64,
    /// Every proposal's scores against the planner's forecast, in proposal order.
    pub proposal_scores: Vec<TrajectoryScore>,
}

/// Plans PDM-Closed in `scene`.
///
/// # Errors
/// [`Error::InvalidConfig`] for a bad config, [`Error::InvalidScene`] for a scene that fails validation,
/// [`Error::NoRoute`] without a route centre line, [`Error::Scoring`] if the metric refuses the scene.
pub fn plan(scene: &Scene, config: &PdmClosedConfig) -> Result<Plan> {
    config.validate()?;
    scene.validate().map_err(|e| Error::InvalidScene {
        scene_id: scene.id.clone(),
        field: "scene".into(),
        reason: e.to_string(),
    })?;
    let vehicle = &scene.ego.vehicle;
    let ego = scene.ego.current;
    let speed_limit = starting_lane(scene)
        .and_then(|lane| lane.speed_limit_mps)
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(config.fallback_target_speed_mps);
    let max_fraction = config
        .speed_limit_fractions
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let reach = speed_limit * max_fraction * config.trajectory_steps as f64 * 0.1;

    // The points are finite and within the physical range (`Scene::validate` above).
    let route_length: f64 = scene
        .route
        .centerline
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    if route_length > MAX_ROUTE_LENGTH_M {
        return Err(Error::RouteTooLong {
            scene_id: scene.id.clone(),
            length_m: route_length,
            max_m: MAX_ROUTE_LENGTH_M,
        });
    }
    let centre =
        Path::route_centerline(scene, reach + vehicle.length() + 10.0).ok_or_else(|| {
            Error::NoRoute {
                scene_id: scene.id.clone(),
            }
        })?;
    let mut paths = vec![centre.clone()];
    paths.extend(config.lateral_offsets_m.iter().map(|&o| centre.offset(o)));

    let observation = Observation::new(scene, config.map_radius_m, config.observation_sample_steps);
    let ego_point: Point = [ego.pose.x, ego.pose.y];
    let starts: Vec<f64> = paths
        .iter()
        .map(|p| p.project_heading_aware(ego_point, ego.pose.heading))
        .collect();
    let contexts: Vec<PathContext<'_>> = paths
        .iter()
        .zip(&starts)
        .map(|(p, &s)| PathContext::new(p, s, reach, vehicle.width))
        .collect();
    let mut rollouts: Vec<Vec<Rollout>> = paths
        .iter()
        .zip(&contexts)
        .zip(&starts)
        .map(|((p, context), &s)| {
            let mut group: Vec<Rollout> = config
                .speed_limit_fractions
                .iter()
                .map(|f| Rollout::start(p, s, ego.vx, f * speed_limit, config.trajectory_steps))
                .collect();
            unroll(
                &mut group,
                context,
                &observation,
                vehicle,
                config,
                NUM_STATES - 1,
            );
            group
        })
        .collect();

    let references: Vec<[Pose; NUM_STATES]> = rollouts
        .iter()
        .flatten()
        .map(|r| std::array::from_fn(|k| r.poses[k]))
        .collect();
    let forecast = observation.forecast_scene(scene);
    let scoring = |source| Error::Scoring {
        scene_id: scene.id.clone(),
        source,
    };
    let scorer = Scorer::new(&forecast).map_err(scoring)?;
    let proposal_scores = scorer
        .score_references(&references, false)
        .map_err(scoring)?;
    let mut best = 0;
    for (i, s) in proposal_scores.iter().enumerate() {
        if s.pdm_score > proposal_scores[best].pdm_score {
            best = i;
        }
    }
    let n = config.speed_limit_fractions.len();
    let (lateral, longitudinal) = (best / n, best % n);
    let winner = &mut rollouts[lateral][longitudinal..=longitudinal];
    unroll(
        winner,
        &contexts[lateral],
        &observation,
        vehicle,
        config,
        config.trajectory_steps,
    );
    Ok(Plan {
        poses: winner[0].poses.clone(),
        proposal_index: best,
        speed_limit_mps: speed_limit,
        proposal_scores,
    })
}

/// The route lane the ego starts in (see the crate documentation), if the map has route lanes.
pub fn starting_lane(scene: &Scene) -> Option<&Lane> {
    let route: HashSet<&str> = scene.route.lane_ids.iter().map(String::as_str).collect();
    let ego = scene.ego.current.pose;
    let p: Point = [ego.x, ego.y];
    let mut best: Option<(bool, f64, &Lane)> = None;
    for lane in scene
        .map
        .lanes
        .iter()
        .filter(|l| route.contains(l.id.as_str()))
    {
        if lane.centerline.len() < 2 {
            continue;
        }
        let mut ring = lane.left_boundary.clone();
        ring.extend(lane.right_boundary.iter().rev());
        let inside = ring.len() >= 3 && geometry::point_in_ring(p, &ring);
        let (distance, heading) = nearest_on(&lane.centerline, p);
        // Inside lanes rank by heading error, the others by distance.
        let key = if inside {
            normalize_angle(heading - ego.heading).abs()
        } else {
            distance
        };
        let better = match best {
            None => true,
            Some((b_inside, b_key, _)) => {
                (inside && !b_inside) || (inside == b_inside && key < b_key)
            }
        };
        if better {
            best = Some((inside, key, lane));
        }
    }
    best.map(|(_, _, lane)| lane)
}

/// Distance from `p` to a polyline and the heading of the nearest segment.
fn nearest_on(line: &[Point], p: Point) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for w in line.windows(2) {
        let d = geometry::point_segment_distance(p, w[0], w[1]);
        if d < best.0 {
            best = (d, (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]));
        }
    }
    best
}

#[cfg(test)]
mod tests;
