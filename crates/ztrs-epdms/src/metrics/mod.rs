//! The geometric sub-metrics of EPDMS for one scene and many simulated trajectories: NC, DAC, DDC, TLC,
//! TTC, LK and the raw progress (shared/specs/epdms.md sections 3 and 4.1–4.7; the contract is
//! shared/conformance/README.md).
//!
//! A scene is prepared once ([`PreparedScene::new`]):
//! - **Map.** The polygons NAVSIM's `PDMDrivableMap.from_simulation` keeps: map objects whose polygon
//!   intersects the axis-aligned square of half side [`MAP_RADIUS_M`] around the ego's **box centre** at t0
//!   (nuPlan's `get_proximal_map_objects` builds that square patch and keeps what `intersects` it, touching
//!   included). Roadblocks, intersections and car parks are tested themselves; lanes and lane connectors
//!   are kept when their roadblock (connector) is, which is how NAVSIM collects them (`interior_edges`).
//!   Without a lane graph a lane stands for itself. The kept polygons go into a grid
//!   (`map_index`) for strict point-in-polygon queries by layer: drivable (roadblock ∪ intersection ∪ car
//!   park), lane (lane ∪ lane connector), on-route lane, intersection.
//! - **Agents.** The 41 frames of agent boxes after NAVSIM's **log-replay removal**: an object whose box at
//!   frame 0 intersects the ego's box at t0 (touching counts) is dropped from every frame; an object absent
//!   at frame 0 is never dropped. Each kept object's first present frame gives its class and velocity, hence
//!   the "track is stopped" test (a static class, or |v| ≤ 0.05 m/s) and its NC value (0 for agents, 0.5 for
//!   static objects). Boxes, their bounding boxes and their GEOS centroids are precomputed per frame.
//! - **Red lights.** Per frame, the whole polygon of every on-route lane connector whose light is red at that
//!   frame (red lights off the route are ignored). They are not subject to the map radius: NAVSIM takes them
//!   from the route's lane objects. Only recorded light states count: a scene whose
//!   `source.lights_scorable` is false (NGSIM's synthetic signal cycles) gives no red-light polygon at
//!   all, so TLC is 1 there for every trajectory (NAVSIM scores only recorded light states).
//! - **Centre line.** The route polyline with a grid for GEOS-exact projection and distance (`centerline`).
//!
//! [`PreparedScene::score`] then evaluates one trajectory of 41 rear-axle states. The ego box at each step
//! and every comparison follow NAVSIM/shapely exactly: box corners are computed with nuPlan's formula,
//! "intersects" includes touching, point-in-polygon is the strict interior (a corner exactly on the shared
//! edge of two roadblocks is outside both, README 6.3), and all of it is decided with exact orientation
//! predicates (`geometry`). Fast paths (bounding boxes, a grid, separating axes on the ideal rectangles with
//! a margin) only answer where the exact predicate cannot differ. The ego-area masks (multiple lanes,
//! non-drivable area, intersection tests) are evaluated lazily: only the steps and points a metric needs.
//!
//! Scoring allocates nothing per trajectory: per-step data lives in fixed arrays and the per-trajectory
//! candidate and ignore lists in a per-thread scratch that is reused. Inputs are assumed finite (the
//! callers reject non-finite plans).
//!
//! **Why the broad phases are ours, not parry2d's** (issue 18, measured 2026-12-24 on this machine, 1
//! thread). parry2d 0.31 is f32 only, so it can only ever propose candidates (its boxes rounded outward)
//! for the exact f64 predicates to decide; it was measured in both places a broad phase sits:
//! - *Map points* (DAC, DDC, LK, intersection masks): on NGSIM Lankershim (200 polygons), 200,000 points
//!   within 60 m of the ego, parry2d's BVH over the polygon boxes plus the exact ring test takes 130 ns
//!   per point, the grid of `map_index` 29.5 ns (4.4× faster), with identical answers for every point
//!   (`metrics::tests::parry_map_broad_phase`, an ignored measurement test). The grid wins because most
//!   of its cells are wholly inside or outside every polygon (answered without an edge test) and the
//!   rest list only the edges a ray from that cell can cross.
//! - *Objects per trajectory* (`PreparedScene::collect_candidates`): a BVH over the objects' all-frame
//!   boxes, queried with the trajectory's swept box and sorted back into object order, gave identical
//!   scores but made whole 8,192-entry batches 0.5–1.6 % slower on the four real benchmark scenes
//!   (`cargo xtask bench epdms --dataset … --id …`: Lankershim 66,569 → 66,196 trajectories/s, US-101
//!   57,983 → 57,070, SinD 63,228 → 62,487, Flensburg 77,547 → 76,984): with at most a few dozen
//!   objects, a scan of their boxes is cheaper than a traversal.
//! - *Box tests*: `shared/specs/rust-stack.md` §4 measured a hand-written separating-axis test at 21 ns
//!   against parry2d's cuboid-cuboid 39–40 ns; ours is that test on the ideal rectangles, with the exact
//!   quad predicate where the margin leaves it unsure.
//!
//! What this module does not do: simulate ([`crate::simulation`]), comfort ([`crate::comfort`]) or the EP
//! normalisation and aggregation ([`crate::score`]); the reactive (IDM) traffic policy is out of scope.

mod centerline;
mod geometry;
mod map_index;

#[cfg(test)]
mod conformance_tests;
#[cfg(test)]
mod tests;

use crate::{Error, NUM_STATES, Result, SimulatedStates, State};
use centerline::Centerline;
use geometry::{Aabb, Obb, Point, Tri};
use map_index::{DRIVABLE, INTERSECTION, IndexedPolygon, LANE, MapIndex, ROUTE};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use ztrs_scene::{AgentClass, MapLayer, NUM_FRAMES, Scene, TrafficLight, VehicleParameters};

/// Half side of the square around the ego's box centre at t0 within which map objects are kept, metres.
pub const MAP_RADIUS_M: f64 = 100.0;
/// Ego or track speed at or below which a collision is "stopped" (NC), m/s.
pub const COLLISION_STOPPED_SPEED: f64 = 5e-2;
/// Ego speed below which a TTC step is skipped, m/s.
pub const TTC_STOPPED_SPEED: f64 = 5e-3;
/// The TTC projection offsets, steps: `arange(0, int(1.0 · 10), 3)`.
pub const TTC_OFFSETS: [usize; 4] = [0, 3, 6, 9];
/// The last step TTC evaluates (`num_poses − 9`).
pub const TTC_LAST_STEP: usize = NUM_STATES - 1 - 9;
/// DDC window: `int(1.0 / 0.1)` steps back, so 11 samples.
pub const DDC_HORIZON_STEPS: usize = 10;
/// DDC: a window sum below this is compliant (1.0), metres.
pub const DDC_COMPLIANCE_M: f64 = 2.0;
/// DDC: a window sum below this (and not below [`DDC_COMPLIANCE_M`]) gives 0.5; at or above, 0.0.
pub const DDC_VIOLATION_M: f64 = 6.0;
/// LK: lateral deviation limit (strict `>`), metres.
pub const LK_LIMIT_M: f64 = 0.5;
/// LK: consecutive deviating non-intersection steps that fail it: `ceil(2.0 / 0.1)`.
pub const LK_STEPS: usize = 20;

/// `np.deg2rad(30)`: an agent is ahead when its angle from the ego heading is below this.
const AHEAD_ANGLE: f64 = 30.0 * (PI / 180.0);
/// `np.deg2rad(150)`: an agent is behind when its angle from the ego heading is above this.
const BEHIND_ANGLE: f64 = 150.0 * (PI / 180.0);
/// Half side of the window around the ego that the grids cover, metres (points outside use a full scan).
const INDEX_WINDOW_M: f64 = 250.0;

/// The geometric sub-scores of one simulated trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricScores {
    /// No at-fault collision: 1, 0.5 (at fault with a static object only) or 0.
    pub nc: f64,
    /// Drivable area compliance: 1 or 0.
    pub dac: f64,
    /// Driving direction compliance: 1, 0.5 or 0.
    pub ddc: f64,
    /// Traffic light compliance: 1 or 0.
    pub tlc: f64,
    /// Time to collision within bound: 1 or 0.
    pub ttc: f64,
    /// Lane keeping: 1 or 0.
    pub lk: f64,
    /// max(0, centre-line projection of the box centre at t = 4 s − at t = 0), metres.
    pub progress_raw: f64,
    /// The step of the first at-fault collision, if any.
    pub collision_time_idx: Option<usize>,
    /// The first step (0 … 31) with a TTC violation, if any.
    pub ttc_time_idx: Option<usize>,
}

/// A kept object: what its first present frame says.
#[derive(Clone, Debug)]
struct ObjectInfo {
    /// Static class, or |v| ≤ 0.05 m/s at the first present frame.
    stopped: bool,
    /// The NC value of an at-fault collision with it.
    nc_value: f64,
    /// Bounding box of its boxes over all frames.
    aabb: Aabb,
}

/// An object's box at one frame.
#[derive(Clone, Copy, Debug)]
struct AgentBox {
    corners: [Point; 4],
    obb: Obb,
    aabb: Aabb,
    centroid: Point,
}

/// A red-light polygon (a whole lane-connector polygon).
#[derive(Clone, Debug)]
struct RedPolygon {
    rings: Vec<Vec<Point>>,
    aabb: Aabb,
}

/// The ego at one step.
#[derive(Clone, Copy, Debug)]
struct Step {
    rear: Point,
    cos: f64,
    sin: f64,
    speed: f64,
    centre: Point,
    corners: [Point; 4],
    aabb: Aabb,
    obb: Obb,
}

impl Step {
    const ZERO: Step = Step {
        rear: [0.0; 2],
        cos: 1.0,
        sin: 0.0,
        speed: 0.0,
        centre: [0.0; 2],
        corners: [[0.0; 2]; 4],
        aabb: Aabb::EMPTY,
        obb: Obb {
            c: [0.0; 2],
            u: [1.0, 0.0],
            hl: 0.0,
            hw: 0.0,
        },
    };
}

/// Per-thread buffers reused across trajectories.
#[derive(Default)]
struct Scratch {
    candidates: Vec<u32>,
    nc_ignored: Vec<bool>,
    ttc_ignored: Vec<bool>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Everything the geometric metrics need from one scene, built once and shared (read-only, `Sync`) by all
/// the trajectories scored against it. See the module documentation for what it holds.
pub struct PreparedScene {
    map: MapIndex,
    centerline: Centerline,
    objects: Vec<ObjectInfo>,
    /// Object-major: `boxes[object · 41 + frame]`.
    boxes: Vec<Option<AgentBox>>,
    /// The boxes' bounding boxes, same layout; [`Aabb::EMPTY`] (which overlaps nothing) where absent.
    frame_aabbs: Vec<Aabb>,
    red_polygons: Vec<RedPolygon>,
    red_by_frame: Vec<Vec<u32>>,
    removed: Vec<String>,
    margin: f64,
    /// The t0 box centre of the scene's own ego and its projection (state 0 of every proposal).
    start_projection: (Point, f64),
}

impl PreparedScene {
    /// Prepares `scene`: keeps the map objects near the ego and indexes them, applies the log-replay removal,
    /// builds the per-frame agent boxes and red-light polygons and indexes the centre line.
    ///
    /// # Errors
    /// [`Error::InvalidScene`] when an on-route traffic light names a lane connector that has no polygon
    /// (not checked when the scene's lights are not scorable: they are not read).
    pub fn new(scene: &Scene) -> Result<PreparedScene> {
        let vehicle = &scene.ego.vehicle;
        let ego_pose = scene.ego.current.pose;
        let t0 = ego_step(
            &State {
                x: ego_pose.x,
                y: ego_pose.y,
                heading: ego_pose.heading,
                ..State::default()
            },
            vehicle,
        );
        let margin = 1e-6 + 1e-12 * coordinate_scale(scene);
        let route: HashSet<&str> = scene.route.lane_ids.iter().map(String::as_str).collect();

        // Map objects near the ego (NAVSIM's PDMDrivableMap).
        let kept = proximal_polygons(scene, t0.centre);
        let mut polygons = Vec::new();
        for (polygon, keep) in scene.map.polygons.iter().zip(&kept) {
            if !*keep {
                continue;
            }
            let flags = match polygon.layer {
                MapLayer::Roadblock | MapLayer::Carpark => DRIVABLE,
                MapLayer::Intersection => DRIVABLE | INTERSECTION,
                MapLayer::Lane | MapLayer::LaneConnector => {
                    if route.contains(polygon.id.as_str()) {
                        LANE | ROUTE
                    } else {
                        LANE
                    }
                }
            };
            let rings = rings_of(polygon);
            let aabb = Aabb::of(&polygon.exterior);
            polygons.push(IndexedPolygon { flags, rings, aabb });
        }
        let window = Aabb {
            min: t0.centre,
            max: t0.centre,
        }
        .expand(INDEX_WINDOW_M);
        let map = MapIndex::new(polygons, &window, margin);
        let centerline = Centerline::new(&scene.route.centerline, &window, margin);

        // Agents after the log-replay removal.
        let mut objects = Vec::new();
        let mut boxes = Vec::new();
        let mut removed = Vec::new();
        for agent in &scene.agents {
            let frames: Vec<Option<AgentBox>> = (0..NUM_FRAMES)
                .map(|k| {
                    agent.frames.get(k).copied().flatten().map(|s| {
                        agent_box([s.x, s.y], s.heading, agent.length / 2.0, agent.width / 2.0)
                    })
                })
                .collect();
            if let Some(first) = &frames[0]
                && geometry::quads_intersect(&t0.corners, &first.corners)
            {
                removed.push(agent.id.clone());
                continue;
            }
            let Some(first_state) = agent.frames.iter().flatten().next() else {
                continue;
            };
            let is_static = agent.class.is_static();
            let stopped =
                is_static || first_state.vx.hypot(first_state.vy) <= COLLISION_STOPPED_SPEED;
            let aabb = frames
                .iter()
                .flatten()
                .fold(Aabb::EMPTY, |acc, b| acc.union(&b.aabb));
            objects.push(ObjectInfo {
                stopped,
                nc_value: nc_value(agent.class),
                aabb,
            });
            boxes.extend(frames);
        }

        // Red on-route lane connectors per frame.
        let by_id: HashMap<&str, &ztrs_scene::MapPolygon> = scene
            .map
            .polygons
            .iter()
            .map(|p| (p.id.as_str(), p))
            .collect();
        let mut red_polygons = Vec::new();
        let mut red_ids: HashMap<&str, u32> = HashMap::new();
        let mut red_by_frame = vec![Vec::new(); NUM_FRAMES];
        // Synthetic light cycles (`lights_scorable = false`) are not what the recorded drivers saw: no
        // red-light obstacle comes from them.
        let scored_lights: &[TrafficLight] = if scene.source.lights_scorable {
            &scene.traffic_lights
        } else {
            &[]
        };
        for light in scored_lights {
            let id = light.lane_connector_id.as_str();
            if !route.contains(id) {
                continue;
            }
            for (k, frame) in red_by_frame.iter_mut().enumerate() {
                if !light.states.get(k).is_some_and(|s| s.is_red()) {
                    continue;
                }
                let index = match red_ids.get(id) {
                    Some(i) => *i,
                    None => {
                        let polygon = by_id.get(id).ok_or_else(|| Error::InvalidScene {
                            scene_id: scene.id.clone(),
                            field: format!("traffic_lights[{id}]"),
                            reason: "an on-route light names a lane connector without a polygon"
                                .into(),
                        })?;
                        red_polygons.push(RedPolygon {
                            rings: rings_of(polygon),
                            aabb: Aabb::of(&polygon.exterior),
                        });
                        let i = (red_polygons.len() - 1) as u32;
                        let _ = red_ids.insert(id, i);
                        i
                    }
                };
                if !frame.contains(&index) {
                    frame.push(index);
                }
            }
        }

        let start_projection = (t0.centre, centerline.project(t0.centre));
        let frame_aabbs = boxes
            .iter()
            .map(|b| b.as_ref().map_or(Aabb::EMPTY, |b| b.aabb))
            .collect();
        Ok(PreparedScene {
            map,
            centerline,
            objects,
            boxes,
            frame_aabbs,
            red_polygons,
            red_by_frame,
            removed,
            margin,
            start_projection,
        })
    }

    /// The ids of the agents the log-replay removal dropped (their box touches the ego's at t0).
    pub fn removed_agent_ids(&self) -> &[String] {
        &self.removed
    }

    /// The number of map polygons kept within [`MAP_RADIUS_M`] of the ego.
    pub fn map_polygon_count(&self) -> usize {
        self.map.len()
    }

    /// The number of objects left after the log-replay removal (those present in at least one frame).
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    /// Scores one simulated trajectory (41 rear-axle states; state 0 is the ego at t0) driven by a vehicle
    /// with the dimensions `vehicle`.
    pub fn score(&self, states: &SimulatedStates, vehicle: &VehicleParameters) -> GeometricScores {
        SCRATCH.with(|scratch| self.score_with(states, vehicle, &mut scratch.borrow_mut()))
    }

    fn score_with(
        &self,
        states: &SimulatedStates,
        vehicle: &VehicleParameters,
        scratch: &mut Scratch,
    ) -> GeometricScores {
        let mut steps = [Step::ZERO; NUM_STATES];
        for (step, state) in steps.iter_mut().zip(states) {
            *step = ego_step(state, vehicle);
        }
        let mut areas = Areas::default();

        let dac = self.drivable_area_compliance(&steps, &mut areas);
        let ddc = self.driving_direction_compliance(&steps, &mut areas);
        let lk = self.lane_keeping(&steps, &mut areas);
        let tlc = self.traffic_light_compliance(&steps);

        self.collect_candidates(&steps, scratch);
        let (nc, collision_time_idx) = self.no_at_fault_collision(&steps, &mut areas, scratch);
        let (ttc, ttc_time_idx) = self.time_to_collision(&steps, &mut areas, scratch);

        GeometricScores {
            nc,
            dac,
            ddc,
            tlc,
            ttc,
            lk,
            progress_raw: self.progress(&steps),
            collision_time_idx,
            ttc_time_idx,
        }
    }

    /// DAC: 0 if some corner at some step lies in no drivable polygon.
    fn drivable_area_compliance(&self, steps: &[Step; NUM_STATES], areas: &mut Areas) -> f64 {
        if (0..NUM_STATES).any(|t| areas.non_drivable(self, steps, t)) {
            0.0
        } else {
            1.0
        }
    }

    /// DDC: the largest 11-sample window sum of the centre's step lengths while in oncoming traffic and
    /// outside intersections.
    fn driving_direction_compliance(&self, steps: &[Step; NUM_STATES], areas: &mut Areas) -> f64 {
        let mut progress = [0.0; NUM_STATES];
        for t in 1..NUM_STATES {
            let dx = steps[t].centre[0] - steps[t - 1].centre[0];
            let dy = steps[t].centre[1] - steps[t - 1].centre[1];
            progress[t] = (dx * dx + dy * dy).sqrt();
        }
        // Every window is part of the whole path: a path shorter than the compliance threshold (with a
        // relative slack far above the summation error) is compliant whatever the masks say. Masking only
        // zeroes terms; with no oncoming term left every window is 0.
        let total: f64 = progress.iter().sum();
        if total < DDC_COMPLIANCE_M * (1.0 - 1e-9) {
            return 1.0;
        }
        let mut any_oncoming = false;
        for (t, p) in progress.iter_mut().enumerate().skip(1) {
            if *p != 0.0 {
                if !areas.oncoming(self, steps, t) || areas.centre_in_intersection(self, steps, t) {
                    *p = 0.0;
                } else {
                    any_oncoming = true;
                }
            }
        }
        if !any_oncoming {
            return 1.0;
        }
        let m = max_window_sum(&progress);
        if m < DDC_COMPLIANCE_M {
            1.0
        } else if m < DDC_VIOLATION_M {
            0.5
        } else {
            0.0
        }
    }

    /// LK: 0 once the centre is more than 0.5 m from the centre line for 20 consecutive steps; steps with
    /// the centre inside an intersection neither count nor reset.
    fn lane_keeping(&self, steps: &[Step; NUM_STATES], areas: &mut Areas) -> f64 {
        let mut count = 0;
        for t in 0..NUM_STATES {
            let far = self
                .centerline
                .distance_exceeds(steps[t].centre, LK_LIMIT_M);
            // With count = 0 and a near centre, skipping and resetting agree: no intersection test needed.
            if (far || count > 0) && areas.centre_in_intersection(self, steps, t) {
                continue;
            }
            if far {
                count += 1;
            } else {
                count = 0;
            }
            if count >= LK_STEPS {
                return 0.0;
            }
        }
        1.0
    }

    /// TLC: 0 if the ego box touches a red on-route lane connector at its frame.
    fn traffic_light_compliance(&self, steps: &[Step; NUM_STATES]) -> f64 {
        for (t, step) in steps.iter().enumerate() {
            for &r in &self.red_by_frame[t] {
                let red = &self.red_polygons[r as usize];
                if red.aabb.overlaps(&step.aabb)
                    && geometry::polygon_intersects_quad(
                        &red.rings,
                        &step.corners,
                        &step.aabb,
                        Some((&step.obb, self.margin)),
                    )
                {
                    return 0.0;
                }
            }
        }
        1.0
    }

    /// The objects whose boxes (any frame) can meet the ego or its TTC projections; resets the ignore sets.
    fn collect_candidates(&self, steps: &[Step; NUM_STATES], scratch: &mut Scratch) {
        let mut swept = Aabb::EMPTY;
        for (t, step) in steps.iter().enumerate() {
            swept = swept.union(&step.aabb);
            if t <= TTC_LAST_STEP {
                let dt = TTC_OFFSETS[3] as f64 * crate::DT;
                let shift = [step.cos * step.speed * dt, step.sin * step.speed * dt];
                swept = swept.union(&step.aabb.shift(shift));
            }
        }
        let swept = swept.expand(self.margin);
        scratch.candidates.clear();
        // A scan, not parry2d's BVH: with at most a few dozen objects the BVH query (plus the sort that
        // keeps object order) made whole batches 0.5-1.6 % slower (module doc).
        for (i, object) in self.objects.iter().enumerate() {
            if object.aabb.overlaps(&swept) {
                scratch.candidates.push(i as u32);
            }
        }
        let n = scratch.candidates.len();
        scratch.nc_ignored.clear();
        scratch.nc_ignored.resize(n, false);
        scratch.ttc_ignored.clear();
        scratch.ttc_ignored.resize(n, false);
    }

    /// The ego box (ideal rectangle `obb`, computed `corners`) intersects `agent`'s box, touching included.
    #[inline]
    fn boxes_intersect(&self, obb: &Obb, corners: &[Point; 4], agent: &AgentBox) -> bool {
        match obb.box_test(&agent.obb, self.margin) {
            Tri::Yes => true,
            Tri::No => false,
            Tri::Unsure => geometry::quads_intersect(corners, &agent.corners),
        }
    }

    /// NC with NAVSIM's classification order and per-trajectory ignore set.
    fn no_at_fault_collision(
        &self,
        steps: &[Step; NUM_STATES],
        areas: &mut Areas,
        scratch: &mut Scratch,
    ) -> (f64, Option<usize>) {
        let mut nc: f64 = 1.0;
        let mut time = None;
        for (t, step) in steps.iter().enumerate() {
            for (c, &object) in scratch.candidates.iter().enumerate() {
                if scratch.nc_ignored[c] {
                    continue;
                }
                let slot = object as usize * NUM_FRAMES + t;
                if !self.frame_aabbs[slot].overlaps(&step.aabb) {
                    continue;
                }
                let Some(agent) = self.boxes[slot].as_ref() else {
                    continue;
                };
                if !self.boxes_intersect(&step.obb, &step.corners, agent) {
                    continue;
                }
                let info = &self.objects[object as usize];
                let at_fault = if step.speed <= COLLISION_STOPPED_SPEED {
                    false // stopped ego
                } else if info.stopped {
                    true // stopped track
                } else if relative_angle(step, agent.centroid) > BEHIND_ANGLE {
                    false // active rear
                } else if self.front_bumper_hits(step, agent) {
                    true // active front
                } else {
                    // active lateral
                    areas.multiple_lanes(self, steps, t) || areas.non_drivable(self, steps, t)
                };
                if at_fault {
                    nc = nc.min(info.nc_value);
                    let _ = time.get_or_insert(t);
                    if nc == 0.0 {
                        return (nc, time);
                    }
                } else {
                    scratch.nc_ignored[c] = true;
                }
            }
        }
        (nc, time)
    }

    /// The ego's front bumper (front-left → front-right) meets `agent`'s box.
    #[inline]
    fn front_bumper_hits(&self, step: &Step, agent: &AgentBox) -> bool {
        let (a, b) = (step.corners[0], step.corners[3]);
        match agent.obb.segment_test(a, b, self.margin) {
            Tri::Yes => true,
            Tri::No => false,
            Tri::Unsure => geometry::segment_intersects_quad(a, b, &agent.corners),
        }
    }

    /// TTC: the ego box at t shifted along its heading at its speed for 0, 0.3, 0.6, 0.9 s against the
    /// real boxes at t + 0, 3, 6, 9.
    fn time_to_collision(
        &self,
        steps: &[Step; NUM_STATES],
        areas: &mut Areas,
        scratch: &mut Scratch,
    ) -> (f64, Option<usize>) {
        if scratch.candidates.is_empty() {
            return (1.0, None);
        }
        for t in 0..=TTC_LAST_STEP {
            let step = &steps[t];
            if step.speed < TTC_STOPPED_SPEED {
                continue; // every hit at this step is skipped, none is ignored later
            }
            let per_s = [step.cos * step.speed, step.sin * step.speed];
            for offset in TTC_OFFSETS {
                let dt = offset as f64 * crate::DT;
                let d = [per_s[0] * dt, per_s[1] * dt];
                let aabb = step.aabb.shift(d);
                let obb = step.obb.shifted(d);
                let frame = t + offset;
                for (c, &object) in scratch.candidates.iter().enumerate() {
                    if scratch.ttc_ignored[c] {
                        continue;
                    }
                    let slot = object as usize * NUM_FRAMES + frame;
                    if !self.frame_aabbs[slot].overlaps(&aabb) {
                        continue;
                    }
                    let Some(agent) = self.boxes[slot].as_ref() else {
                        continue;
                    };
                    let hit = match obb.box_test(&agent.obb, self.margin) {
                        Tri::Yes => true,
                        Tri::No => false,
                        Tri::Unsure => {
                            // NAVSIM's projected ring: every corner + (cos h · v, sin h · v) · dt.
                            let corners = step.corners.map(|c| [c[0] + d[0], c[1] + d[1]]);
                            geometry::quads_intersect(&corners, &agent.corners)
                        }
                    };
                    if !hit {
                        continue;
                    }
                    let angle = relative_angle(step, agent.centroid);
                    // NaN (centroid on the rear axle) is neither ahead nor behind.
                    let ahead = angle < AHEAD_ANGLE;
                    let behind = angle > BEHIND_ANGLE;
                    let at_fault = ahead
                        || ((areas.multiple_lanes(self, steps, t)
                            || areas.non_drivable(self, steps, t)
                            || areas.rear_in_intersection(self, steps, t))
                            && !behind);
                    if at_fault {
                        return (0.0, Some(t));
                    }
                    scratch.ttc_ignored[c] = true;
                }
            }
        }
        (1.0, None)
    }

    /// max(0, projection of the box centre at t = 40 − at t = 0).
    fn progress(&self, steps: &[Step; NUM_STATES]) -> f64 {
        if !self.centerline.is_valid() {
            return 0.0;
        }
        let start_centre = steps[0].centre;
        let start = if start_centre == self.start_projection.0 {
            self.start_projection.1
        } else {
            self.centerline.project(start_centre)
        };
        let end = self.centerline.project(steps[NUM_STATES - 1].centre);
        (end - start).max(0.0)
    }
}

/// The per-step ego areas, each computed on first use (0 unknown, 1 false, 2 true).
#[derive(Default)]
struct Areas {
    non_drivable: Memo,
    multiple_lanes: Memo,
    oncoming: Memo,
    centre_in_intersection: Memo,
    rear_in_intersection: Memo,
}

/// A lazily filled boolean per step.
struct Memo([u8; NUM_STATES]);

impl Default for Memo {
    fn default() -> Self {
        Memo([0; NUM_STATES])
    }
}

impl Memo {
    #[inline]
    fn get(&mut self, t: usize, f: impl FnOnce() -> bool) -> bool {
        match self.0[t] {
            1 => false,
            2 => true,
            _ => {
                let v = f();
                self.0[t] = 1 + u8::from(v);
                v
            }
        }
    }
}

impl Areas {
    /// NON_DRIVABLE_AREA: some corner lies in no roadblock, intersection or car park.
    fn non_drivable(
        &mut self,
        scene: &PreparedScene,
        steps: &[Step; NUM_STATES],
        t: usize,
    ) -> bool {
        self.non_drivable.get(t, || {
            steps[t]
                .corners
                .iter()
                .any(|c| !scene.map.contains_any(*c, DRIVABLE))
        })
    }

    /// MULTIPLE_LANES: more than one lane polygon holds a corner, and none holds all four.
    fn multiple_lanes(
        &mut self,
        scene: &PreparedScene,
        steps: &[Step; NUM_STATES],
        t: usize,
    ) -> bool {
        self.multiple_lanes.get(t, || {
            let corners = &steps[t].corners;
            let mut first: Option<u32> = None;
            let mut several = false;
            for c in corners {
                let _ = scene.map.any_containing(*c, LANE, |poly| {
                    match first {
                        None => first = Some(poly),
                        Some(f) if f != poly => several = true,
                        Some(_) => {}
                    }
                    several
                });
                if several {
                    break;
                }
            }
            if !several {
                return false;
            }
            let all_four = scene.map.any_containing(corners[0], LANE, |poly| {
                corners[1..]
                    .iter()
                    .all(|c| scene.map.polygon_contains(poly, *c))
            });
            !all_four
        })
    }

    /// ONCOMING_TRAFFIC: the centre lies in no on-route lane polygon.
    fn oncoming(&mut self, scene: &PreparedScene, steps: &[Step; NUM_STATES], t: usize) -> bool {
        self.oncoming
            .get(t, || !scene.map.contains_any(steps[t].centre, ROUTE))
    }

    /// The box centre lies inside an intersection polygon.
    fn centre_in_intersection(
        &mut self,
        scene: &PreparedScene,
        steps: &[Step; NUM_STATES],
        t: usize,
    ) -> bool {
        self.centre_in_intersection
            .get(t, || scene.map.contains_any(steps[t].centre, INTERSECTION))
    }

    /// The rear axle lies inside an intersection polygon (TTC).
    fn rear_in_intersection(
        &mut self,
        scene: &PreparedScene,
        steps: &[Step; NUM_STATES],
        t: usize,
    ) -> bool {
        self.rear_in_intersection
            .get(t, || scene.map.contains_any(steps[t].rear, INTERSECTION))
    }
}

/// The ego at one state: NAVSIM's `state_array_to_coords_array` (centre = rear axle + d·(cos h, sin h),
/// corners by [`geometry::box_corners`]) and the speed hypot(vx, vy).
#[inline]
fn ego_step(s: &State, vehicle: &VehicleParameters) -> Step {
    let hl = vehicle.length() / 2.0;
    let hw = vehicle.width / 2.0;
    let d = hl - vehicle.rear_length;
    let (sin, cos) = s.heading.sin_cos();
    let centre = [s.x + d * cos, s.y + d * sin];
    let corners = geometry::box_corners(centre, s.heading, cos, sin, hl, hw);
    Step {
        rear: [s.x, s.y],
        cos,
        sin,
        // hypot(x, ±0) is exactly |x| (C Annex F); simulated states have vy = 0 after t0.
        speed: if s.vy == 0.0 {
            s.vx.abs()
        } else {
            s.vx.hypot(s.vy)
        },
        centre,
        corners,
        aabb: Aabb::of(&corners),
        obb: Obb {
            c: centre,
            u: [cos, sin],
            hl,
            hw,
        },
    }
}

/// An object's box (nuPlan `OrientedBox.geometry`) with its GEOS centroid.
fn agent_box(c: Point, heading: f64, hl: f64, hw: f64) -> AgentBox {
    let (sin, cos) = heading.sin_cos();
    let corners = geometry::box_corners(c, heading, cos, sin, hl, hw);
    AgentBox {
        corners,
        obb: Obb {
            c,
            u: [cos, sin],
            hl,
            hw,
        },
        aabb: Aabb::of(&corners),
        centroid: geometry::quad_centroid(&corners),
    }
}

/// nuPlan's `get_agent_relative_angle`: arccos of the dot product of the ego heading with the normalised
/// vector from the rear axle to `p`; NaN when `p` is the rear axle (then neither ahead nor behind).
#[inline]
fn relative_angle(step: &Step, p: Point) -> f64 {
    let vx = p[0] - step.rear[0];
    let vy = p[1] - step.rear[1];
    let norm = (vx * vx + vy * vy).sqrt();
    (step.cos * (vx / norm) + step.sin * (vy / norm)).acos()
}

/// NC value of an at-fault collision: 0 for agents (vehicle, pedestrian, bicycle), 0.5 for static objects.
fn nc_value(class: AgentClass) -> f64 {
    if class.is_static() { 0.5 } else { 0.0 }
}

/// numpy's `sum` of a short slice (reduction with identity 0, pairwise blocks of 8).
#[inline]
fn numpy_sum(a: &[f64]) -> f64 {
    let n = a.len();
    let pairwise = if n < 8 {
        a.iter().fold(0.0, |acc, x| acc + x)
    } else {
        let mut r = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]];
        let mut i = 8;
        while i < n - n % 8 {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    };
    0.0 + pairwise
}

/// The largest DDC window sum: Σ p[max(0, t − 10) ..= t] over t.
fn max_window_sum(p: &[f64; NUM_STATES]) -> f64 {
    (0..NUM_STATES)
        .map(|t| numpy_sum(&p[t.saturating_sub(DDC_HORIZON_STEPS)..=t]))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A polygon's rings, exterior first.
fn rings_of(polygon: &ztrs_scene::MapPolygon) -> Vec<Vec<Point>> {
    std::iter::once(polygon.exterior.clone())
        .chain(polygon.holes.iter().cloned())
        .collect()
}

/// The largest absolute coordinate of the scene (sets the margin of the fast paths).
fn coordinate_scale(scene: &Scene) -> f64 {
    let mut scale: f64 = scene
        .ego
        .current
        .pose
        .x
        .abs()
        .max(scene.ego.current.pose.y.abs());
    for p in scene
        .map
        .polygons
        .iter()
        .flat_map(|p| p.exterior.iter().chain(p.holes.iter().flatten()))
        .chain(scene.route.centerline.iter())
    {
        scale = scale.max(p[0].abs()).max(p[1].abs());
    }
    for s in scene.agents.iter().flat_map(|a| a.frames.iter().flatten()) {
        scale = scale.max(s.x.abs()).max(s.y.abs());
    }
    scale
}

/// Which map polygons NAVSIM's `PDMDrivableMap.from_simulation` keeps: roadblocks, intersections and car
/// parks that intersect the square of half side [`MAP_RADIUS_M`] around `centre`; lanes and connectors of
/// kept roadblocks (connector groups without a polygon: kept when one of their lanes reaches the square;
/// lanes without graph information: when they reach it themselves).
fn proximal_polygons(scene: &Scene, centre: Point) -> Vec<bool> {
    let r = MAP_RADIUS_M;
    let (x0, x1, y0, y1) = (centre[0] - r, centre[0] + r, centre[1] - r, centre[1] + r);
    let square = [[x1, y1], [x0, y1], [x0, y0], [x1, y0]];
    let square_box = Aabb::of(&square);
    let reaches = |polygon: &ztrs_scene::MapPolygon| {
        let aabb = Aabb::of(&polygon.exterior);
        aabb.overlaps(&square_box)
            && geometry::polygon_intersects_quad(&rings_of(polygon), &square, &square_box, None)
    };
    let polygons = &scene.map.polygons;
    let index: HashMap<&str, usize> = polygons
        .iter()
        .enumerate()
        .map(|(i, p)| (p.id.as_str(), i))
        .collect();
    let mut kept: Vec<Option<bool>> = polygons
        .iter()
        .map(|p| match p.layer {
            MapLayer::Roadblock | MapLayer::Intersection | MapLayer::Carpark => Some(reaches(p)),
            MapLayer::Lane | MapLayer::LaneConnector => None,
        })
        .collect();
    // Groups (roadblocks or roadblock connectors) of the lanes the map describes.
    let mut group_kept: HashMap<&str, bool> = HashMap::new();
    for lane in &scene.map.lanes {
        let group = lane.roadblock_id.as_str();
        if group_kept.contains_key(group) {
            continue;
        }
        let decided = match index.get(group) {
            Some(&g) if polygons[g].layer == MapLayer::Roadblock => kept[g],
            _ => None,
        };
        let keep = decided.unwrap_or_else(|| {
            scene
                .map
                .lanes
                .iter()
                .filter(|l| l.roadblock_id == lane.roadblock_id)
                .filter_map(|l| index.get(l.id.as_str()))
                .any(|&i| reaches(&polygons[i]))
        });
        let _ = group_kept.insert(group, keep);
    }
    let lane_group: HashMap<&str, &str> = scene
        .map
        .lanes
        .iter()
        .map(|l| (l.id.as_str(), l.roadblock_id.as_str()))
        .collect();
    for (i, p) in polygons.iter().enumerate() {
        if kept[i].is_none() {
            let keep = match lane_group.get(p.id.as_str()) {
                Some(group) => group_kept.get(group).copied().unwrap_or(false),
                None => reaches(p),
            };
            kept[i] = Some(keep);
        }
    }
    kept.into_iter().map(|k| k.unwrap_or(false)).collect()
}
