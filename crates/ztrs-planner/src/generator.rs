//! Unrolling the IDM policies along one path (NAVSIM's `PDMGenerator`): per step, the leading object,
//! then one IDM step, then the pose at the new progress. The leading-object rule is written out in the
//! crate documentation.

use crate::config::PdmClosedConfig;
use crate::geometry;
use crate::idm::idm_step;
use crate::observation::Observation;
use crate::path::Path;
use ztrs_scene::{Point, Pose, VehicleParameters, normalize_angle};

/// The leading object of one step: the progress of its near side, its speed along the ego's heading and
/// the length to subtract from the gap (NAVSIM's `LeadingAgentIndex`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Leader {
    pub progress: f64,
    pub speed: f64,
    pub rear_length: f64,
}

/// One proposal being unrolled: IDM state and poses per step.
#[derive(Clone, Debug)]
pub(crate) struct Rollout {
    pub target_speed: f64,
    pub progress: Vec<f64>,
    pub speed: Vec<f64>,
    pub poses: Vec<Pose>,
    leaders: Vec<Leader>,
}

/// The driving corridor of a path and the objects' progress on it, shared by the proposals on the path.
pub(crate) struct PathContext<'a> {
    path: &'a Path,
    /// The corridor's centre polyline (from the ego's progress to the farthest reachable progress).
    corridor: Vec<Point>,
    /// The square end caps of the corridor as rectangles.
    caps: [[Point; 4]; 2],
    half_width: f64,
    /// Bounding box of the whole corridor, caps included: (min, max).
    bounds: (Point, Point),
}

fn bounds_of(points: impl IntoIterator<Item = Point>) -> (Point, Point) {
    points.into_iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    )
}

fn overlaps(a: &(Point, Point), b: &(Point, Point)) -> bool {
    a.0[0] <= b.1[0] && b.0[0] <= a.1[0] && a.0[1] <= b.1[1] && b.0[1] <= a.1[1]
}

impl<'a> PathContext<'a> {
    /// The corridor from `ego_progress` to `ego_progress + max_target_speed · horizon`, `width / 2` to each
    /// side with square ends (NAVSIM buffers the path substring with `CAP_STYLE.square`).
    pub(crate) fn new(
        path: &'a Path,
        ego_progress: f64,
        reach_m: f64,
        width: f64,
    ) -> PathContext<'a> {
        let corridor = path.substring(ego_progress, ego_progress + reach_m);
        let half_width = width / 2.0;
        let cap = |at: Point, toward: Point| -> [Point; 4] {
            let (dx, dy) = (at[0] - toward[0], at[1] - toward[1]);
            let len = dx.hypot(dy);
            let (ux, uy) = if len > 0.0 {
                (dx / len, dy / len)
            } else {
                (1.0, 0.0)
            };
            let (nx, ny) = (-uy * half_width, ux * half_width);
            let far = [at[0] + ux * half_width, at[1] + uy * half_width];
            [
                [at[0] + nx, at[1] + ny],
                [far[0] + nx, far[1] + ny],
                [far[0] - nx, far[1] - ny],
                [at[0] - nx, at[1] - ny],
            ]
        };
        let n = corridor.len();
        let caps = if n >= 2 {
            [
                cap(corridor[0], corridor[1]),
                cap(corridor[n - 1], corridor[n - 2]),
            ]
        } else {
            let p = corridor.first().copied().unwrap_or([0.0, 0.0]);
            let q = [p[0] - 1.0, p[1]];
            [cap(p, q), cap(p, [p[0] + 1.0, p[1]])]
        };
        let (lo, hi) = bounds_of(corridor.iter().copied());
        let (clo, chi) = bounds_of(caps.iter().flatten().copied());
        let bounds = (
            [
                (lo[0] - half_width).min(clo[0]),
                (lo[1] - half_width).min(clo[1]),
            ],
            [
                (hi[0] + half_width).max(chi[0]),
                (hi[1] + half_width).max(chi[1]),
            ],
        );
        PathContext {
            path,
            corridor,
            caps,
            half_width,
            bounds,
        }
    }

    /// Whether `ring` touches the corridor. The bounding boxes only skip rings (and corridor segments)
    /// that cannot be within reach; the answer is the exact distance test's.
    fn intersects(&self, ring: &[Point]) -> bool {
        let ring_bounds = bounds_of(ring.iter().copied());
        if !overlaps(&self.bounds, &ring_bounds) {
            return false;
        }
        let reach = (
            [
                ring_bounds.0[0] - self.half_width,
                ring_bounds.0[1] - self.half_width,
            ],
            [
                ring_bounds.1[0] + self.half_width,
                ring_bounds.1[1] + self.half_width,
            ],
        );
        let near_segment = self.corridor.windows(2).any(|w| {
            overlaps(&bounds_of([w[0], w[1]]), &reach)
                && geometry::polyline_polygon_distance(w, ring) <= self.half_width
        });
        near_segment
            || (self.corridor.len() == 1
                && geometry::polyline_polygon_distance(&self.corridor, ring) <= self.half_width)
            || self
                .caps
                .iter()
                .any(|cap| geometry::polygon_distance(cap, ring) == 0.0)
    }

    /// The objects in the corridor at step `k` that the search may consider: their ring and progress on
    /// the path, and their speed along `ego_heading` (filled in later per proposal).
    fn candidates(&self, observation: &Observation, k: usize) -> Vec<Candidate> {
        let t = observation.sample_time(k);
        let mut out = Vec::new();
        for (i, object) in observation.objects.iter().enumerate() {
            if observation.collided_objects.contains(&i) {
                continue;
            }
            let ring = object.corners_at(t).to_vec();
            if !self.intersects(&ring) {
                continue;
            }
            let centre = [
                object.centre[0] + t * object.velocity[0],
                object.centre[1] + t * object.velocity[1],
            ];
            out.push(Candidate {
                progress: self.path.project(centre),
                ring,
                moving: object.dynamic.then_some((object.speed, object.heading)),
                red_light: false,
            });
        }
        for (i, (_, ring)) in observation.red_lights.iter().enumerate() {
            if observation.collided_lights.contains(&i) || !self.intersects(ring) {
                continue;
            }
            out.push(Candidate {
                progress: self.path.project(geometry::ring_centroid(ring)),
                ring: ring.clone(),
                moving: None,
                red_light: true,
            });
        }
        out
    }
}

struct Candidate {
    progress: f64,
    ring: Vec<Point>,
    /// Speed and heading of a dynamic object; `None` for static objects and red lights (speed 0).
    moving: Option<(f64, f64)>,
    red_light: bool,
}

impl Rollout {
    /// A rollout at `ego_progress` with the ego's speed, pose 0 on the path.
    pub(crate) fn start(
        path: &Path,
        ego_progress: f64,
        speed: f64,
        target_speed: f64,
        steps: usize,
    ) -> Rollout {
        let mut r = Rollout {
            target_speed,
            progress: Vec::with_capacity(steps + 1),
            speed: Vec::with_capacity(steps + 1),
            poses: Vec::with_capacity(steps + 1),
            leaders: Vec::with_capacity(steps + 1),
        };
        r.progress.push(ego_progress);
        r.speed.push(speed);
        r.poses.push(path.interpolate(ego_progress));
        r.leaders.push(Leader::default());
        r
    }
}

/// Unrolls every rollout on one path from its current length up to `until` steps (inclusive).
pub(crate) fn unroll(
    rollouts: &mut [Rollout],
    context: &PathContext<'_>,
    observation: &Observation,
    vehicle: &VehicleParameters,
    config: &PdmClosedConfig,
    until: usize,
) {
    let Some(first) = rollouts.first() else {
        return;
    };
    let from = first.poses.len();
    for k in from..=until {
        let update =
            k % config.leading_agent_update_steps == 0 || (k == 1 && !config.stale_first_leader);
        let candidates = if update {
            context.candidates(observation, k)
        } else {
            Vec::new()
        };
        // NAVSIM fills one leader record per step and path and reuses it for the proposals in order,
        // writing only some fields per case; the others keep the previous proposal's values.
        let mut scratch = Leader::default();
        for r in rollouts.iter_mut() {
            let leader = if update {
                update_leader(&mut scratch, r, &candidates, context.path, vehicle);
                scratch
            } else {
                r.leaders[k - 1]
            };
            let (progress, speed) = idm_step(
                &config.idm,
                r.target_speed,
                r.progress[k - 1],
                r.speed[k - 1],
                leader.progress - r.progress[k - 1] - leader.rear_length,
                leader.speed,
                0.1,
            );
            r.leaders.push(leader);
            r.progress.push(progress);
            r.speed.push(speed);
            r.poses.push(context.path.interpolate(progress));
        }
    }
}

/// Writes into `leader` the nearest object ahead of the rollout's previous step (its progress, and its
/// speed unless it is a red light), or the end of the path (its progress, and half the ego length as the
/// rear length). Fields a case does not write keep their values, as in NAVSIM.
fn update_leader(
    leader: &mut Leader,
    r: &Rollout,
    candidates: &[Candidate],
    path: &Path,
    vehicle: &VehicleParameters,
) {
    let k = r.poses.len() - 1;
    let ego_progress = r.progress[k];
    let ego_pose = r.poses[k];
    let ego_ring = vehicle.corners(&ego_pose);
    let mut best: Option<(f64, &Candidate)> = None;
    for c in candidates.iter().filter(|c| c.progress > ego_progress) {
        let d = geometry::polygon_distance(&ego_ring, &c.ring);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    match best {
        Some((distance, c)) => {
            leader.progress = ego_progress + distance;
            if !c.red_light {
                leader.speed = c
                    .moving
                    .map(|(speed, heading)| {
                        speed * normalize_angle(heading - ego_pose.heading).cos()
                    })
                    .unwrap_or(0.0);
            }
        }
        None => {
            leader.progress = path.length();
            leader.rear_length = vehicle.length() / 2.0;
        }
    }
}
