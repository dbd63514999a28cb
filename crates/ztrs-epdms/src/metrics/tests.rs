//! Unit tests: the exact predicates, the indexes against brute force, and every sub-metric branch on tiny
//! hand-built scenes (heading 0, so the box corners are exact and the expected steps can be computed by
//! hand).

use super::centerline::Centerline;
use super::geometry::{self, Aabb, Point};
use super::map_index::{IndexedPolygon, MapIndex};
use super::*;
use std::sync::Arc;
use ztrs_scene::{
    Agent, AgentState, DrivingCommand, Ego, EgoState, LightState, Map, MapPolygon, Pose, Route,
    SceneSource, TrafficLight,
};

// ---------------------------------------------------------------------------------------------------------
// Builders.

fn rect(id: &str, layer: MapLayer, x0: f64, y0: f64, x1: f64, y1: f64) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        holes: Vec::new(),
    }
}

/// Two parallel roads along +x: "in" (y ∈ [−2, 2], on the route) and "out" (y ∈ [2, 6], oncoming), each a
/// roadblock with one lane, x ∈ [−50, 150]; the centre line is y = 0.
fn two_lane_road() -> Vec<MapPolygon> {
    vec![
        rect("rb_in", MapLayer::Roadblock, -50.0, -2.0, 150.0, 2.0),
        rect("in", MapLayer::Lane, -50.0, -2.0, 150.0, 2.0),
        rect("rb_out", MapLayer::Roadblock, -50.0, 2.0, 150.0, 6.0),
        rect("out", MapLayer::Lane, -50.0, 2.0, 150.0, 6.0),
    ]
}

fn centre_line() -> Vec<Point> {
    (0..=20).map(|i| [-50.0 + 10.0 * i as f64, 0.0]).collect()
}

struct SceneSpec {
    polygons: Vec<MapPolygon>,
    route: Vec<&'static str>,
    centerline: Vec<Point>,
    agents: Vec<Agent>,
    lights: Vec<TrafficLight>,
    ego: State,
}

impl SceneSpec {
    fn road(ego: State) -> SceneSpec {
        SceneSpec {
            polygons: two_lane_road(),
            route: vec!["in"],
            centerline: centre_line(),
            agents: Vec::new(),
            lights: Vec::new(),
            ego,
        }
    }

    fn build(self) -> Scene {
        let ego = EgoState {
            pose: Pose::new(self.ego.x, self.ego.y, self.ego.heading),
            vx: self.ego.vx,
            vy: self.ego.vy,
            ax: 0.0,
            ay: 0.0,
        };
        Scene {
            id: "unit".into(),
            source: SceneSource {
                file: "unit".into(),
                group: "unit".into(),
                ego_object_id: None,
                t0_s: 0.0,
                lights_scorable: true,
            },
            map: Arc::new(Map {
                name: "unit".into(),
                polygons: self.polygons,
                lanes: Vec::new(),
                stop_lines: Vec::new(),
            }),
            route: Route {
                lane_ids: self.route.iter().map(|s| s.to_string()).collect(),
                centerline: self.centerline,
            },
            ego: Ego {
                vehicle: VehicleParameters::pacifica(),
                current: ego,
                history: Vec::new(),
                recorded_future: None,
                command: DrivingCommand::Unknown,
            },
            agents: self.agents,
            traffic_lights: self.lights,
            reference_plan: None,
        }
    }
}

/// Constant speed `v` along heading `h` from the rear axle (x0, y0).
fn drive(x0: f64, y0: f64, h: f64, v: f64) -> SimulatedStates {
    std::array::from_fn(|t| {
        let s = t as f64 * 0.1 * v;
        State {
            x: x0 + s * h.cos(),
            y: y0 + s * h.sin(),
            heading: h,
            vx: v,
            ..State::default()
        }
    })
}

/// An object whose box centre at frame k is `at(k)` (None: absent), heading `h`, global velocity `v`.
fn object(
    id: &str,
    class: AgentClass,
    size: (f64, f64),
    h: f64,
    v: [f64; 2],
    at: impl Fn(usize) -> Option<Point>,
) -> Agent {
    Agent {
        id: id.into(),
        class,
        length: size.0,
        width: size.1,
        frames: (0..NUM_FRAMES)
            .map(|k| {
                at(k).map(|p| AgentState {
                    x: p[0],
                    y: p[1],
                    heading: h,
                    vx: v[0],
                    vy: v[1],
                })
            })
            .collect(),
    }
}

fn t_of(k: usize) -> f64 {
    k as f64 * 0.1
}

fn score(spec: SceneSpec, states: &SimulatedStates) -> GeometricScores {
    let scene = spec.build();
    PreparedScene::new(&scene)
        .expect("valid scene")
        .score(states, &scene.ego.vehicle)
}

const CAR: (f64, f64) = (4.4, 1.9);

// ---------------------------------------------------------------------------------------------------------
// Exact predicates.

#[test]
fn orientation_is_exact_at_utm_magnitudes() {
    let a = [4.0e6, 4.0e6];
    let b = [4.0e6 + 1.0, 4.0e6 + 1.0];
    let c = [4.0e6 + 2.0, 4.0e6 + 2.0];
    assert_eq!(geometry::orient(a, b, c), 0);
    assert_eq!(geometry::orient(a, b, [c[0], c[1].next_up()]), 1);
    assert_eq!(geometry::orient(a, b, [c[0], c[1].next_down()]), -1);
    // Nearly collinear far from the origin: the naive determinant cannot tell.
    let p = [0.5, 0.5];
    let q = [12.0, 12.0];
    let r = [24.0_f64.next_up(), 24.0];
    assert_eq!(geometry::orient(p, q, r), -1);
    assert_eq!(geometry::orient(q, p, r), 1);
}

#[test]
fn point_in_polygon_is_strict_and_respects_holes() {
    let square = vec![vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]];
    assert!(geometry::point_in_rings([1.0, 1.0], &square));
    assert!(!geometry::point_in_rings([4.0, 2.0], &square), "on an edge");
    assert!(
        !geometry::point_in_rings([0.0, 0.0], &square),
        "on a vertex"
    );
    assert!(
        !geometry::point_in_rings([2.0, 4.0], &square),
        "on the top edge"
    );
    assert!(!geometry::point_in_rings([5.0, 2.0], &square));
    let with_hole = vec![
        square[0].clone(),
        vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]],
    ];
    assert!(
        !geometry::point_in_rings([2.0, 2.0], &with_hole),
        "in the hole"
    );
    assert!(
        !geometry::point_in_rings([1.0, 2.0], &with_hole),
        "on the hole's edge"
    );
    assert!(geometry::point_in_rings([0.5, 2.0], &with_hole));
}

#[test]
fn convex_quads_touching_counts_as_intersecting() {
    let a = [[2.0, 1.0], [0.0, 1.0], [0.0, 0.0], [2.0, 0.0]];
    let shared_edge = [[4.0, 1.0], [2.0, 1.0], [2.0, 0.0], [4.0, 0.0]];
    let shared_corner = [[4.0, 2.0], [2.0, 2.0], [2.0, 1.0], [4.0, 1.0]];
    let gap = [
        [4.0, 1.0],
        [2.0_f64.next_up(), 1.0],
        [2.0_f64.next_up(), 0.0],
        [4.0, 0.0],
    ];
    let inside = [[1.5, 0.75], [0.5, 0.75], [0.5, 0.25], [1.5, 0.25]];
    assert!(geometry::quads_intersect(&a, &shared_edge));
    assert!(geometry::quads_intersect(&a, &shared_corner));
    assert!(!geometry::quads_intersect(&a, &gap));
    assert!(geometry::quads_intersect(&a, &inside));
    assert!(geometry::quads_intersect(&inside, &a));
    // A rotated square whose vertex lies on a's top edge... and one that misses it.
    let vertex_on_edge = [[1.0, 1.0], [1.5, 1.5], [1.0, 2.0], [0.5, 1.5]];
    assert!(geometry::quads_intersect(&a, &vertex_on_edge));
    let above = [[1.0, 1.0_f64.next_up()], [1.5, 1.5], [1.0, 2.0], [0.5, 1.5]];
    assert!(!geometry::quads_intersect(&a, &above));
}

#[test]
fn segment_and_polygon_versus_quad() {
    let q = [[2.0, 1.0], [0.0, 1.0], [0.0, 0.0], [2.0, 0.0]];
    assert!(
        geometry::segment_intersects_quad([2.0, -1.0], [2.0, 3.0], &q),
        "touches the right edge"
    );
    assert!(!geometry::segment_intersects_quad(
        [2.0_f64.next_up(), -1.0],
        [2.5, 3.0],
        &q
    ));
    assert!(
        geometry::segment_intersects_quad([0.5, 0.5], [1.0, 0.5], &q),
        "inside"
    );
    assert!(
        geometry::segment_intersects_quad([-1.0, 2.0], [1.0, 0.0], &q),
        "crosses a corner diagonal"
    );
    // A U-shaped polygon; the quad sits in its notch without touching, then touching its inner edge.
    let u = vec![vec![
        [0.0, 0.0],
        [6.0, 0.0],
        [6.0, 6.0],
        [4.0, 6.0],
        [4.0, 2.0],
        [2.0, 2.0],
        [2.0, 6.0],
        [0.0, 6.0],
    ]];
    let in_notch = [[3.5, 5.0], [2.5, 5.0], [2.5, 3.0], [3.5, 3.0]];
    let touching = [[4.0, 5.0], [2.5, 5.0], [2.5, 3.0], [4.0, 3.0]];
    let around = [[10.0, 10.0], [-10.0, 10.0], [-10.0, -10.0], [10.0, -10.0]];
    let inside = [[5.5, 5.0], [4.5, 5.0], [4.5, 3.0], [5.5, 3.0]];
    for (q, want) in [
        (in_notch, false),
        (touching, true),
        (around, true),
        (inside, true),
    ] {
        let b = Aabb::of(&q);
        assert_eq!(
            geometry::polygon_intersects_quad(&u, &q, &b, None),
            want,
            "{q:?}"
        );
    }
}

#[test]
fn centroid_of_a_box_is_its_centre() {
    let (s, c) = 0.3_f64.sin_cos();
    let corners = geometry::box_corners([430000.0, 4200000.0], 0.3, c, s, 2.2, 0.95);
    let g = geometry::quad_centroid(&corners);
    assert!(
        (g[0] - 430000.0).abs() < 1e-8 && (g[1] - 4200000.0).abs() < 1e-8,
        "{g:?}"
    );
}

/// A deterministic pseudo-random sequence in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn map_index_equals_the_full_test_including_boundary_points() {
    // A star (non-convex), a car park with a hole, and two rectangles sharing an edge.
    let star: Vec<Point> = (0..14)
        .map(|i| {
            let a = i as f64 * std::f64::consts::PI / 7.0;
            let r = if i % 2 == 0 { 9.0 } else { 3.5 };
            [20.0 + r * a.cos(), 5.0 + r * a.sin()]
        })
        .collect();
    let polygons = vec![
        vec![star],
        vec![
            vec![[-10.0, -10.0], [5.0, -10.0], [5.0, 5.0], [-10.0, 5.0]],
            vec![[-5.0, -5.0], [0.0, -5.0], [0.0, 0.0], [-5.0, 0.0]],
        ],
        vec![vec![[-10.0, 5.0], [5.0, 5.0], [5.0, 9.0], [-10.0, 9.0]]],
        vec![vec![[5.0, 5.0], [12.0, 5.0], [12.0, 9.0], [5.0, 9.0]]],
    ];
    let indexed: Vec<IndexedPolygon> = polygons
        .iter()
        .map(|rings| IndexedPolygon {
            flags: map_index::DRIVABLE,
            rings: rings.clone(),
            aabb: Aabb::of(&rings[0]),
        })
        .collect();
    let window = Aabb {
        min: [-100.0, -100.0],
        max: [100.0, 100.0],
    };
    let index = MapIndex::new(indexed, &window, 1e-6);
    let mut rng = Lcg(7);
    let mut points: Vec<Point> = (0..20000)
        .map(|_| [-15.0 + 50.0 * rng.next(), -15.0 + 30.0 * rng.next()])
        .collect();
    // Every vertex, edge midpoint and points along the edges: exactly on the boundary.
    for rings in &polygons {
        for ring in rings {
            for i in 0..ring.len() {
                let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                points.push(a);
                for f in [0.25, 0.5, 0.75] {
                    points.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
                }
            }
        }
    }
    for p in points {
        for (i, rings) in polygons.iter().enumerate() {
            let want = geometry::point_in_rings(p, rings);
            assert_eq!(
                index.polygon_contains(i as u32, p),
                want,
                "polygon {i} at {p:?}"
            );
        }
        let any = polygons.iter().any(|r| geometry::point_in_rings(p, r));
        assert_eq!(index.contains_any(p, map_index::DRIVABLE), any, "{p:?}");
    }
    // On the shared edge y = 5 between x = −10 and 5: in neither polygon (strict interior).
    assert!(!index.contains_any([0.5, 5.0], map_index::DRIVABLE));
}

#[test]
fn centerline_index_equals_the_full_scan() {
    let points: Vec<Point> = (0..60)
        .map(|i| {
            let s = i as f64 * 1.7;
            [s, 8.0 * (s / 15.0).sin()]
        })
        .collect();
    let window = Aabb {
        min: [-300.0, -300.0],
        max: [300.0, 300.0],
    };
    let line = Centerline::new(&points, &window, 1e-6);
    let brute_project = |p: Point| {
        let mut best = f64::INFINITY;
        let mut measure = 0.0;
        let mut start = 0.0;
        for w in points.windows(2) {
            let d = geometry::point_segment_distance(p, w[0], w[1]);
            let len = geometry::point_distance(w[0], w[1]);
            let f = geometry::projection_factor(p, w[0], w[1]);
            let m = if f <= 0.0 {
                start
            } else if f <= 1.0 {
                start + f * len
            } else {
                start + len
            };
            if d < best {
                best = d;
                measure = m;
            }
            start += len;
        }
        (measure, best)
    };
    let mut rng = Lcg(11);
    for _ in 0..20000 {
        let p = [-20.0 + 140.0 * rng.next(), -20.0 + 40.0 * rng.next()];
        let (m, d) = brute_project(p);
        assert_eq!(line.project(p), m, "{p:?}");
        assert_eq!(
            line.distance_exceeds(p, LK_LIMIT_M),
            d > LK_LIMIT_M,
            "{p:?}"
        );
    }
    // Beyond the ends the projection clamps.
    assert_eq!(line.project([-30.0, 0.0]), 0.0);
    let total = brute_project([500.0, 0.0]).0;
    assert_eq!(line.project([500.0, 0.0]), total);
}

// ---------------------------------------------------------------------------------------------------------
// The ego areas.

#[test]
fn multiple_lanes_needs_two_lanes_and_no_lane_holding_all_corners() {
    let scene = SceneSpec::road(drive(0.0, 0.0, 0.0, 8.0)[0]).build();
    let prepared = PreparedScene::new(&scene).expect("scene");
    let v = scene.ego.vehicle;
    let step_at = |y: f64| ego_step(&drive(0.0, y, 0.0, 8.0)[0], &v);
    let areas_of = |y: f64| {
        let steps = [step_at(y); NUM_STATES];
        let mut areas = Areas::default();
        (
            areas.multiple_lanes(&prepared, &steps, 0),
            areas.non_drivable(&prepared, &steps, 0),
            areas.oncoming(&prepared, &steps, 0),
        )
    };
    assert_eq!(areas_of(0.0), (false, false, false), "inside lane 'in'");
    // Straddling in/out; the centre lies exactly on the lanes' shared edge, so in no route lane.
    assert_eq!(areas_of(2.0), (true, false, true));
    assert_eq!(
        areas_of(4.0),
        (false, false, true),
        "inside the oncoming lane"
    );
    // A wide lane holding all four corners as well: no longer "multiple lanes".
    let mut spec = SceneSpec::road(drive(0.0, 0.0, 0.0, 8.0)[0]);
    spec.polygons
        .push(rect("wide", MapLayer::Lane, -50.0, -2.0, 150.0, 6.0));
    let scene = spec.build();
    let prepared = PreparedScene::new(&scene).expect("scene");
    let steps = [step_at(2.0); NUM_STATES];
    let mut areas = Areas::default();
    assert!(!areas.multiple_lanes(&prepared, &steps, 0));
}

#[test]
fn relative_angle_is_nan_on_the_rear_axle() {
    let step = ego_step(
        &drive(3.0, 4.0, 0.7, 8.0)[0],
        &VehicleParameters::pacifica(),
    );
    let a = relative_angle(&step, step.rear);
    assert!(a.is_nan());
    let (ahead, behind) = (a < AHEAD_ANGLE, a > BEHIND_ANGLE);
    assert!(!ahead && !behind, "neither ahead nor behind");
    let ahead = [
        step.rear[0] + 10.0 * step.cos,
        step.rear[1] + 10.0 * step.sin,
    ];
    assert!(relative_angle(&step, ahead) < AHEAD_ANGLE);
    let behind = [
        step.rear[0] - 10.0 * step.cos,
        step.rear[1] - 10.0 * step.sin,
    ];
    assert!(relative_angle(&step, behind) > BEHIND_ANGLE);
}

// ---------------------------------------------------------------------------------------------------------
// Preparation: map radius and log-replay removal.

#[test]
fn map_objects_are_kept_within_the_square_around_the_ego_centre() {
    let v = VehicleParameters::pacifica();
    // Heading 0 at the origin: the box centre is (d, 0), the square's right side x = fl(d + 100).
    let edge = v.rear_axle_to_center() + MAP_RADIUS_M;
    let mut spec = SceneSpec::road(drive(0.0, 0.0, 0.0, 8.0)[0]);
    spec.polygons = vec![
        rect(
            "touching",
            MapLayer::Roadblock,
            edge,
            -2.0,
            edge + 10.0,
            2.0,
        ),
        rect(
            "beyond",
            MapLayer::Roadblock,
            edge.next_up(),
            10.0,
            edge + 10.0,
            20.0,
        ),
        rect(
            "corner_far",
            MapLayer::Carpark,
            edge + 1.0,
            edge + 1.0,
            edge + 9.0,
            edge + 9.0,
        ),
        rect("near", MapLayer::Intersection, -5.0, -5.0, 5.0, 5.0),
        rect("lane_far", MapLayer::Lane, 500.0, 0.0, 510.0, 4.0),
    ];
    spec.route = Vec::new();
    let prepared = PreparedScene::new(&spec.build()).expect("scene");
    assert_eq!(prepared.map_polygon_count(), 2, "touching + near");
}

#[test]
fn log_replay_removal_drops_objects_touching_the_ego_at_frame_zero_only() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Ego box at t0: x ∈ [−1.127, 4.049], y ∈ [−1.1485, 1.1485].
    spec.agents = vec![
        // Overlaps by 1 cm at frame 0.
        object("overlap", AgentClass::Vehicle, CAR, 0.0, [8.0, 0.0], |k| {
            Some([4.049 + 2.2 - 0.01 + 8.0 * t_of(k), 0.0])
        }),
        // 1 cm clear at frame 0.
        object("clear", AgentClass::Vehicle, CAR, 0.0, [8.0, 0.0], |k| {
            Some([4.049 + 2.2 + 0.01 + 8.0 * t_of(k), 0.0])
        }),
        // Absent at frame 0, overlapping from frame 3 on: never removed.
        object(
            "late",
            AgentClass::Pedestrian,
            (0.7, 0.7),
            0.0,
            [0.0, 0.0],
            |k| (k >= 3).then_some([2.0, 0.0]),
        ),
        // A cone touching the ego's left side at frame 0 (any class is removed).
        object(
            "cone",
            AgentClass::TrafficCone,
            (0.5, 0.5),
            0.0,
            [0.0, 0.0],
            |_| Some([0.0, 1.1485 + 0.25 - 1e-3]),
        ),
    ];
    let prepared = PreparedScene::new(&spec.build()).expect("scene");
    assert_eq!(
        prepared.removed_agent_ids(),
        ["overlap".to_string(), "cone".to_string()]
    );
    assert_eq!(prepared.object_count(), 2);
}

// ---------------------------------------------------------------------------------------------------------
// NC.

#[test]
fn nc_stopped_ego_is_never_at_fault() {
    let ego = drive(0.0, 0.0, 0.0, 0.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![object(
        "v",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [-5.0, 0.0],
        |k| (k >= 1).then_some([5.0, 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (1.0, None));
    // TTC skips every step of a stopped ego.
    assert_eq!((g.ttc, g.ttc_time_idx), (1.0, None));
}

#[test]
fn nc_stopped_track_is_at_fault() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Parked car, rear at x = 17.8; the ego front 8t + 4.049 reaches it at t = 1.72 s: step 18.
    spec.agents = vec![object(
        "parked",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [0.0, 0.0],
        |_| Some([20.0, 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (0.0, Some(18)));
}

#[test]
fn nc_vehicle_below_the_stopped_speed_counts_as_stopped() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Moving at 0.04 m/s (≤ 0.05): a stopped track even when hit laterally in a single lane.
    spec.agents = vec![object(
        "slow",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [0.04, 0.0],
        |k| (k >= 1).then_some([1.461 + 8.0 * t_of(k), 2.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (0.0, Some(1)));
}

#[test]
fn nc_static_object_scores_half() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Cone rear at 19.75: step 20.
    spec.agents = vec![object(
        "cone",
        AgentClass::TrafficCone,
        (0.5, 0.5),
        0.0,
        [0.0, 0.0],
        |_| Some([20.0, 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (0.5, Some(20)));
}

/// A car 2 m/s faster than a 2 m/s ego, from behind: it reaches the rear bumper at t ≈ 1.84 s.
fn slow_rear() -> Agent {
    object("rear", AgentClass::Vehicle, CAR, 0.0, [4.0, 0.0], |k| {
        Some([-7.0 + 4.0 * t_of(k), 0.0])
    })
}

#[test]
fn nc_rear_collision_is_ignored() {
    let ego = drive(0.0, 0.0, 0.0, 2.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![slow_rear()];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (1.0, None));
    // TTC first meets it at t = 1.0 s in the 0.9 s projection, still behind the rear axle: ignored.
    assert_eq!((g.ttc, g.ttc_time_idx), (1.0, None));
}

#[test]
fn ttc_fast_car_from_behind_is_ahead_of_the_current_rear_axle() {
    // NAVSIM compares the agent's centroid at t + s with the ego's rear axle at t. A car closing at
    // 5 m/s on a 5 m/s ego has passed that rear axle by the time it meets the 0.9 s projection
    // (t = 0.9 s): "ahead", a TTC violation, although the real collision is a rear one (NC 1).
    let ego = drive(0.0, 0.0, 0.0, 5.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![object(
        "rear",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [10.0, 0.0],
        |k| Some([-12.0 + 10.0 * t_of(k), 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (1.0, None));
    assert_eq!((g.ttc, g.ttc_time_idx), (0.0, Some(9)));
}

#[test]
fn nc_front_collision_with_a_moving_agent_is_at_fault() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Lead at 2 m/s, rear 17.8 + 2t; the ego front 4.049 + 8t reaches it at t = 2.29 s: step 23.
    spec.agents = vec![object(
        "lead",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [2.0, 0.0],
        |k| Some([20.0 + 2.0 * t_of(k), 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (0.0, Some(23)));
}

/// A car alongside the ego's left side (overlapping by about 10 cm, its front behind the ego's front
/// bumper) from frame 1 on, moving with the ego.
fn alongside(ego_y: f64) -> Agent {
    object(
        "side",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [8.0, 0.0],
        move |k| (k >= 1).then_some([1.461 + 8.0 * t_of(k), ego_y + 2.0]),
    )
}

#[test]
fn nc_lateral_collision_in_a_single_lane_is_not_at_fault() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![alongside(0.0)];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (1.0, None));
}

#[test]
fn nc_lateral_collision_across_lanes_is_at_fault() {
    // The ego straddles the in/out lane boundary (y = 2): multiple lanes.
    let ego = drive(0.0, 2.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![alongside(2.0)];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.collision_time_idx), (0.0, Some(1)));
    assert_eq!(g.dac, 1.0, "no corner on the shared roadblock edge");
}

#[test]
fn nc_lateral_collision_off_road_is_at_fault() {
    // The ego's right corners leave the road (y < −2): non-drivable area.
    let ego = drive(0.0, -1.5, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![alongside(-1.5)];
    let g = score(spec, &ego);
    assert_eq!((g.nc, g.dac), (0.0, 0.0));
}

// ---------------------------------------------------------------------------------------------------------
// DAC.

#[test]
fn dac_boundary_is_strict() {
    let v = VehicleParameters::pacifica();
    let hw = v.width / 2.0;
    // Heading 0: the left corners are at y = rear y + hw exactly. 2 − hw is exact (Sterbenz), so the
    // corners lie exactly on the road edge y = 2 and are outside.
    let on_edge = drive(0.0, 2.0 - hw, 0.0, 8.0);
    assert_eq!(on_edge[0].y + hw, 2.0);
    let mut spec = SceneSpec::road(on_edge[0]);
    spec.polygons = vec![rect("rb", MapLayer::Roadblock, -50.0, -2.0, 150.0, 2.0)];
    assert_eq!(score(spec, &on_edge).dac, 0.0);
    let inside = drive(0.0, 2.0 - hw - 1e-9, 0.0, 8.0);
    let mut spec = SceneSpec::road(inside[0]);
    spec.polygons = vec![rect("rb", MapLayer::Roadblock, -50.0, -2.0, 150.0, 2.0)];
    assert_eq!(score(spec, &inside).dac, 1.0);
}

#[test]
fn dac_corner_on_a_shared_roadblock_edge_is_off_road() {
    // Two roadblocks sharing the edge y = 2; the ego's right corners exactly on it: outside both
    // (README 6.3: NAVSIM's behaviour, not to be fixed).
    let hw = VehicleParameters::pacifica().width / 2.0;
    let ego = drive(0.0, 2.0 + hw, 0.0, 8.0);
    assert_eq!(ego[0].y - hw, 2.0);
    let spec = SceneSpec::road(ego[0]);
    assert_eq!(score(spec, &ego).dac, 0.0);
    // Straddling the same edge with no corner on it is fine.
    let ego = drive(0.0, 2.0, 0.0, 8.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).dac, 1.0);
}

#[test]
fn dac_leaving_the_road_at_any_step_fails() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons = vec![rect("rb", MapLayer::Roadblock, -50.0, -2.0, 30.0, 2.0)];
    // The front reaches x = 30 at t ≈ 3.24 s.
    assert_eq!(score(spec, &ego).dac, 0.0);
    let short = drive(0.0, 0.0, 0.0, 5.0);
    let mut spec = SceneSpec::road(short[0]);
    spec.polygons = vec![rect("rb", MapLayer::Roadblock, -50.0, -2.0, 30.0, 2.0)];
    assert_eq!(score(spec, &short).dac, 1.0);
}

// ---------------------------------------------------------------------------------------------------------
// DDC.

#[test]
fn ddc_thresholds_on_the_oncoming_lane() {
    // In the oncoming lane a window holds 11 step lengths: 1.1 s of travel.
    for (v, want) in [(1.0, 1.0), (1.7, 1.0), (3.0, 0.5), (5.0, 0.5), (8.0, 0.0)] {
        let ego = drive(0.0, 4.0, 0.0, v);
        assert_eq!(score(SceneSpec::road(ego[0]), &ego).ddc, want, "v = {v}");
    }
    // On the route there is no oncoming progress at any speed.
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).ddc, 1.0);
}

#[test]
fn ddc_ignores_intersections_and_counts_an_empty_route_as_oncoming() {
    let ego = drive(0.0, 4.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons
        .push(rect("x", MapLayer::Intersection, -50.0, 2.0, 150.0, 6.0));
    assert_eq!(score(spec, &ego).ddc, 1.0);
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.route = Vec::new();
    assert_eq!(score(spec, &ego).ddc, 0.0);
}

// ---------------------------------------------------------------------------------------------------------
// TLC.

fn red_light_spec(ego: State, on_route: bool, state: LightState) -> SceneSpec {
    let mut spec = SceneSpec::road(ego);
    spec.polygons
        .push(rect("C", MapLayer::LaneConnector, 60.0, -2.0, 80.0, 2.0));
    if on_route {
        spec.route.push("C");
    }
    spec.lights = vec![TrafficLight {
        lane_connector_id: "C".into(),
        states: vec![state; NUM_FRAMES],
    }];
    spec
}

#[test]
fn tlc_ignores_the_lights_of_a_scene_whose_lights_are_not_scorable() {
    // The same red on-route connector: TLC 0 with recorded lights, 1 with synthetic ones (NGSIM).
    let ego = drive(30.0, 0.0, 0.0, 10.0);
    let recorded = red_light_spec(ego[0], true, LightState::Red).build();
    let mut synthetic = recorded.clone();
    synthetic.source.lights_scorable = false;
    let tlc = |scene: &Scene| {
        PreparedScene::new(scene)
            .expect("valid scene")
            .score(&ego, &scene.ego.vehicle)
            .tlc
    };
    assert_eq!(tlc(&recorded), 0.0);
    assert_eq!(tlc(&synthetic), 1.0);
    // Unscorable lights are not read at all: one naming a connector without a polygon is no error.
    synthetic.traffic_lights[0].lane_connector_id = "nowhere".into();
    synthetic.route.lane_ids.push("nowhere".into());
    assert_eq!(tlc(&synthetic), 1.0);
}

#[test]
fn tlc_red_on_route_fails_red_off_route_and_green_pass() {
    // The front reaches x = 60 at t = 2.6 s.
    let ego = drive(30.0, 0.0, 0.0, 10.0);
    let g = score(red_light_spec(ego[0], true, LightState::Red), &ego);
    assert_eq!((g.tlc, g.nc), (0.0, 1.0), "red lights are not collisions");
    assert_eq!(
        score(red_light_spec(ego[0], false, LightState::Red), &ego).tlc,
        1.0
    );
    assert_eq!(
        score(red_light_spec(ego[0], true, LightState::Green), &ego).tlc,
        1.0
    );
    assert_eq!(
        score(red_light_spec(ego[0], true, LightState::Yellow), &ego).tlc,
        1.0
    );
    // Stopping 1 cm short of the connector passes; touching it fails.
    let stop = |front: f64| -> SimulatedStates {
        let rear = front - 4.049;
        std::array::from_fn(|_| State {
            x: rear,
            ..State::default()
        })
    };
    let short = stop(59.99);
    assert_eq!(
        score(red_light_spec(short[0], true, LightState::Red), &short).tlc,
        1.0
    );
    let inside = stop(60.5);
    assert_eq!(
        score(red_light_spec(inside[0], true, LightState::Red), &inside).tlc,
        0.0
    );
}

#[test]
fn tlc_uses_the_light_state_of_each_frame() {
    let ego = drive(30.0, 0.0, 0.0, 10.0);
    let mut spec = red_light_spec(ego[0], true, LightState::Red);
    // Red until frame 24, green from 25 on: the ego enters at step 26.
    spec.lights[0].states = (0..NUM_FRAMES)
        .map(|k| {
            if k < 25 {
                LightState::Red
            } else {
                LightState::Green
            }
        })
        .collect();
    assert_eq!(score(spec, &ego).tlc, 1.0);
}

// ---------------------------------------------------------------------------------------------------------
// TTC.

#[test]
fn ttc_agent_ahead_is_at_fault_before_the_collision() {
    let ego = drive(0.0, 0.0, 0.0, 10.0);
    let mut spec = SceneSpec::road(ego[0]);
    // Lead at 5 m/s from x = 20: the 0.9 s projection reaches it at step 19; the real collision is at
    // t = 2.75 s (step 28).
    spec.agents = vec![object(
        "lead",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [5.0, 0.0],
        |k| Some([20.0 + 5.0 * t_of(k), 0.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.ttc, g.ttc_time_idx), (0.0, Some(19)));
    assert_eq!((g.nc, g.collision_time_idx), (0.0, Some(28)));
}

#[test]
fn ttc_skips_steps_below_the_stopped_speed() {
    // An oncoming car drives into a standing ego: no TTC violation (every step skipped).
    let oncoming = || {
        object("onc", AgentClass::Vehicle, CAR, PI, [-5.0, 0.0], |k| {
            Some([20.0 - 5.0 * t_of(k), 0.0])
        })
    };
    let standing: SimulatedStates = std::array::from_fn(|_| State::default());
    let mut spec = SceneSpec::road(standing[0]);
    spec.agents = vec![oncoming()];
    let g = score(spec, &standing);
    assert_eq!((g.ttc, g.nc), (1.0, 1.0));
    // Creeping at 0.01 m/s (≥ 5e−3): the car ahead is a TTC violation; NC still sees a stopped ego.
    let creeping: SimulatedStates = std::array::from_fn(|t| State {
        x: 0.01 * t_of(t),
        vx: 0.01,
        ..State::default()
    });
    let mut spec = SceneSpec::road(creeping[0]);
    spec.agents = vec![oncoming()];
    let g = score(spec, &creeping);
    assert_eq!(g.ttc, 0.0);
    assert_eq!(g.nc, 1.0);
}

#[test]
fn ttc_agent_behind_is_ignored_even_in_an_intersection() {
    let ego = drive(0.0, 0.0, 0.0, 2.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons
        .push(rect("x", MapLayer::Intersection, -50.0, -2.0, 150.0, 6.0));
    spec.agents = vec![slow_rear()];
    assert_eq!(score(spec, &ego).ttc, 1.0);
}

#[test]
fn ttc_agent_alongside_counts_only_off_lane_or_in_an_intersection() {
    // A car alongside from frame 1 on (neither ahead nor behind): the first hit is the 0.3 s projection
    // at t = 0 (34° from the heading). In a single lane outside intersections it is ignored.
    let ego = drive(0.0, 0.0, 0.0, 5.0);
    let side = || {
        object("side", AgentClass::Vehicle, CAR, 0.0, [5.0, 0.0], |k| {
            (k >= 1).then_some([1.461 + 5.0 * t_of(k), 2.0])
        })
    };
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![side()];
    assert_eq!(score(spec, &ego).ttc, 1.0);
    // With the rear axle inside an intersection it counts.
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons
        .push(rect("x", MapLayer::Intersection, -50.0, -2.0, 150.0, 6.0));
    spec.agents = vec![side()];
    let g = score(spec, &ego);
    assert_eq!((g.ttc, g.ttc_time_idx), (0.0, Some(0)));
    // And with the ego straddling two lanes.
    let ego = drive(0.0, 2.0, 0.0, 5.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![object(
        "side",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [5.0, 0.0],
        |k| (k >= 1).then_some([1.461 + 5.0 * t_of(k), 4.0]),
    )];
    let g = score(spec, &ego);
    assert_eq!((g.ttc, g.ttc_time_idx), (0.0, Some(0)));
}

// ---------------------------------------------------------------------------------------------------------
// LK.

#[test]
fn lk_counts_consecutive_deviating_steps() {
    let ego = drive(0.0, 0.8, 0.0, 10.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).lk, 0.0);
    let ego = drive(0.0, 0.4, 0.0, 10.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).lk, 1.0);
    // Exactly 0.5 m is not a deviation (strict >).
    let ego = drive(0.0, 0.5, 0.0, 10.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).lk, 1.0);
}

#[test]
fn lk_intersection_steps_do_not_count() {
    // Centre x = 1.461 + k at step k. The intersection x ∈ (10, 35) holds steps 9 … 33; the 16 deviating
    // steps outside it never make 20.
    let ego = drive(0.0, 0.8, 0.0, 10.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons
        .push(rect("x", MapLayer::Intersection, 10.0, -2.0, 35.0, 2.0));
    assert_eq!(score(spec, &ego).lk, 1.0);
}

#[test]
fn lk_intersection_steps_do_not_reset() {
    // Deviating (y = 0.8) except at steps 14 … 28, which are on the centre line and inside the
    // intersection x ∈ (15, 30): 14 + 12 consecutive deviating steps, LK fails. Without the intersection
    // the near steps reset the count and it passes.
    let mut ego = drive(0.0, 0.8, 0.0, 10.0);
    for state in &mut ego[14..=28] {
        state.y = 0.0;
    }
    let mut spec = SceneSpec::road(ego[0]);
    spec.polygons
        .push(rect("x", MapLayer::Intersection, 15.0, -2.0, 30.0, 2.0));
    assert_eq!(score(spec, &ego).lk, 0.0);
    assert_eq!(score(SceneSpec::road(ego[0]), &ego).lk, 1.0);
}

// ---------------------------------------------------------------------------------------------------------
// Progress.

#[test]
fn progress_projects_the_box_centre_and_clamps() {
    let line: Vec<Point> = (0..=10).map(|i| [10.0 * i as f64, 0.0]).collect();
    let with_line = |ego: &SimulatedStates| {
        let mut spec = SceneSpec::road(ego[0]);
        spec.centerline = line.clone();
        score(spec, ego).progress_raw
    };
    // Start at centre x = −8.539 (projects to 0), end at centre −8.539 + 40.
    let ego = drive(-10.0, 0.0, 0.0, 10.0);
    let start_centre = -10.0 + VehicleParameters::pacifica().rear_axle_to_center();
    assert!((with_line(&ego) - (start_centre + 40.0)).abs() < 1e-9);
    // Backwards: max(0, ·).
    let ego = drive(50.0, 0.0, PI, 5.0);
    assert_eq!(with_line(&ego), 0.0);
    // Past the end: clamps at the line's length.
    let ego = drive(90.0, 3.0, 0.0, 10.0);
    let start = 90.0 + VehicleParameters::pacifica().rear_axle_to_center();
    assert!((with_line(&ego) - (100.0 - start)).abs() < 1e-9);
}

// ---------------------------------------------------------------------------------------------------------
// The API.

#[test]
fn prepared_scene_is_shareable_and_scoring_is_repeatable() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<PreparedScene>();
    let ego = drive(0.0, 0.0, 0.0, 10.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.agents = vec![object(
        "lead",
        AgentClass::Vehicle,
        CAR,
        0.0,
        [5.0, 0.0],
        |k| Some([20.0 + 5.0 * t_of(k), 0.0]),
    )];
    let scene = spec.build();
    let prepared = PreparedScene::new(&scene).expect("scene");
    let first = prepared.score(&ego, &scene.ego.vehicle);
    let other = drive(0.0, 4.0, 0.0, 3.0);
    let _ = prepared.score(&other, &scene.ego.vehicle);
    assert_eq!(prepared.score(&ego, &scene.ego.vehicle), first);
}

#[test]
fn red_light_on_a_missing_polygon_is_an_error() {
    let ego = drive(0.0, 0.0, 0.0, 8.0);
    let mut spec = SceneSpec::road(ego[0]);
    spec.route.push("ghost");
    spec.lights = vec![TrafficLight {
        lane_connector_id: "ghost".into(),
        states: vec![LightState::Red; NUM_FRAMES],
    }];
    assert!(matches!(
        PreparedScene::new(&spec.build()),
        Err(Error::InvalidScene { .. })
    ));
}

/// The grid against parry2d's BVH as the map's broad phase, on the real scene with the most map
/// polygons of the benchmark set (NGSIM Lankershim, 200 polygons): the same answer for every point,
/// and the time per query. Needs out/real/val.ztrs (`ztrs_bench::REAL_SET_COMMANDS`); run with
/// `cargo test --release -p ztrs-epdms parry_map_broad_phase -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement on a dataset built from ../shared"]
fn parry_map_broad_phase() {
    use super::map_index::{DRIVABLE, LANE, ParryMap};
    let path = ztrs_testkit::repo_root().join("out/real/val.ztrs");
    let Ok(dataset) = ztrs_scene::Dataset::load(&path) else {
        eprintln!("skipped: {} is missing", path.display());
        return;
    };
    let scene = dataset
        .scenes()
        .find(|s| s.id == "USA_Lanker-2_18_T-1/ego-2979/t2.0")
        .unwrap();
    let prepared = PreparedScene::new(scene).unwrap();
    let parry = ParryMap::new(&prepared.map);
    // Points where the metric asks: around the ego, within the 4 s reach of a vocabulary entry.
    let c = scene.ego.current.pose;
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<Point> = (0..200_000)
        .map(|_| [c.x + (next() - 0.5) * 120.0, c.y + (next() - 0.5) * 120.0])
        .collect();
    for mask in [DRIVABLE, LANE] {
        let time = |f: &dyn Fn(Point) -> bool| {
            let mut best = f64::INFINITY;
            let mut hits = 0;
            for _ in 0..3 {
                let start = std::time::Instant::now();
                hits = points.iter().filter(|&&p| f(p)).count();
                best = best.min(start.elapsed().as_secs_f64());
            }
            (best / points.len() as f64 * 1e9, hits)
        };
        let (grid_ns, grid_hits) = time(&|p| prepared.map.contains_any(p, mask));
        let (bvh_ns, bvh_hits) = time(&|p| parry.contains_any(p, mask));
        for &p in &points {
            assert_eq!(
                prepared.map.contains_any(p, mask),
                parry.contains_any(p, mask),
                "{p:?}"
            );
        }
        assert_eq!(grid_hits, bvh_hits);
        eprintln!(
            "mask {mask}: grid {grid_ns:.1} ns per point, parry2d BVH + exact rings {bvh_ns:.1} ns \
             ({:.1}x), {grid_hits} of {} inside, answers identical",
            bvh_ns / grid_ns,
            points.len()
        );
    }
}
