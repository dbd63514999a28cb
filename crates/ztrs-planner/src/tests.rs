//! Behaviour tests on hand-built straight roads along +x: free road, stopped leader, red light, and a
//! static obstacle that the left offset path passes.

use super::*;
use std::sync::Arc;
use ztrs_scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, LightState, Map, MapLayer,
    MapPolygon, Route, SceneSource, TrafficLight, TurnDirection, VehicleParameters,
};

fn rect(id: &str, layer: MapLayer, x0: f64, y0: f64, x1: f64, y1: f64) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        holes: Vec::new(),
    }
}

fn lane(id: &str, roadblock: &str, x0: f64, x1: f64, connector: bool, limit: f64) -> Lane {
    let line = |y: f64| vec![[x0, y], [x1, y]];
    Lane {
        id: id.into(),
        is_connector: connector,
        roadblock_id: roadblock.into(),
        centerline: line(0.0),
        left_boundary: line(2.0),
        right_boundary: line(-2.0),
        successors: Vec::new(),
        predecessors: Vec::new(),
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(limit),
        turn: TurnDirection::Straight,
        synthetic: false,
    }
}

/// A road along +x: roadblock "rb1" x ∈ [−50, 30], an intersection with connector "c" x ∈ [30, 50],
/// roadblock "rb2" x ∈ [50, 400]; lanes y ∈ [−2, 2], roadblocks `half_width` to each side; limit 10 m/s.
/// The ego's rear axle starts at the origin heading +x with speed `v`.
fn road(v: f64, half_width: f64) -> Scene {
    let polygons = vec![
        rect(
            "rb1",
            MapLayer::Roadblock,
            -50.0,
            -half_width,
            30.0,
            half_width,
        ),
        rect("in", MapLayer::Lane, -50.0, -2.0, 30.0, 2.0),
        rect(
            "x",
            MapLayer::Intersection,
            30.0,
            -half_width,
            50.0,
            half_width,
        ),
        rect("c", MapLayer::LaneConnector, 30.0, -2.0, 50.0, 2.0),
        rect(
            "rb2",
            MapLayer::Roadblock,
            50.0,
            -half_width,
            400.0,
            half_width,
        ),
        rect("out", MapLayer::Lane, 50.0, -2.0, 400.0, 2.0),
    ];
    let lanes = vec![
        lane("in", "rb1", -50.0, 30.0, false, 10.0),
        lane("c", "x", 30.0, 50.0, true, 10.0),
        lane("out", "rb2", 50.0, 400.0, false, 10.0),
    ];
    let current = EgoState {
        pose: Pose::new(0.0, 0.0, 0.0),
        vx: v,
        vy: 0.0,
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
            polygons,
            lanes,
            stop_lines: Vec::new(),
        }),
        route: Route {
            lane_ids: vec!["in".into(), "c".into(), "out".into()],
            centerline: vec![[-50.0, 0.0], [30.0, 0.0], [50.0, 0.0], [400.0, 0.0]],
        },
        ego: Ego {
            vehicle: VehicleParameters::pacifica(),
            current,
            history: Vec::new(),
            recorded_future: None,
            command: DrivingCommand::Straight,
        },
        agents: Vec::new(),
        traffic_lights: Vec::new(),
        reference_plan: None,
    }
}

fn standing(id: &str, class: AgentClass, x: f64, y: f64, length: f64, width: f64) -> Agent {
    Agent {
        id: id.into(),
        class,
        length,
        width,
        frames: vec![
            Some(AgentState {
                x,
                y,
                heading: 0.0,
                vx: 0.0,
                vy: 0.0,
            });
            NUM_STATES
        ],
    }
}

fn front_bumper(pose: &Pose) -> f64 {
    pose.x + VehicleParameters::pacifica().front_length
}

fn speed_at(poses: &[Pose], k: usize) -> f64 {
    (poses[k].x - poses[k - 1].x) / 0.1
}

#[test]
fn a_free_road_is_driven_at_the_limit() {
    let scene = road(10.0, 2.0);
    let plan = plan(&scene, &PdmClosedConfig::navsim()).unwrap();
    assert_eq!(plan.poses.len(), 51);
    assert_eq!(plan.speed_limit_mps, 10.0);
    // The fastest policy on the centre line wins.
    assert_eq!(plan.proposal_index, 4, "{:?}", plan.proposal_scores);
    assert!(
        plan.poses
            .iter()
            .all(|p| p.y.abs() < 1e-9 && p.heading.abs() < 1e-9)
    );
    // NAVSIM's first step brakes at 3 m/s² (0.3 m/s), then IDM accelerates back towards the limit.
    assert!(
        (speed_at(&plan.poses, 2) - 9.7).abs() < 1e-9,
        "{}",
        speed_at(&plan.poses, 2)
    );
    let end = speed_at(&plan.poses, 50);
    assert!(end > 9.7 && end <= 10.0 + 1e-9, "end speed {end}");
    assert!(
        plan.poses[50].x > 48.0 && plan.poses[50].x < 50.0,
        "{}",
        plan.poses[50].x
    );
}

#[test]
fn the_fallback_speed_applies_without_a_limit() {
    let mut scene = road(0.0, 2.0);
    let mut map = (*scene.map).clone();
    for lane in &mut map.lanes {
        lane.speed_limit_mps = None;
    }
    scene.map = Arc::new(map);
    let plan = plan(&scene, &PdmClosedConfig::navsim()).unwrap();
    assert_eq!(plan.speed_limit_mps, 15.0);
    // From rest with 1.5 m/s² for 5 s the fastest policy gets to about 7.5 m/s.
    let end = speed_at(&plan.poses, 50);
    assert!(end > 6.5 && end < 7.6, "{end}");
}

#[test]
fn it_stops_behind_a_stopped_leader_with_the_minimum_gap() {
    let mut scene = road(4.0, 2.0);
    // A car standing in the lane, its rear at x = 20.
    scene
        .agents
        .push(standing("lead", AgentClass::Vehicle, 22.25, 0.0, 4.5, 1.9));
    // IDM closes the last metre slowly: unroll the winner for 15 s to see where it comes to rest.
    let mut config = PdmClosedConfig::navsim();
    config.trajectory_steps = 150;
    let plan = plan(&scene, &config).unwrap();
    let gap = 20.0 - front_bumper(&plan.poses[150]);
    assert!(speed_at(&plan.poses, 150).abs() < 0.05, "still moving");
    assert!((gap - 1.0).abs() < 0.1, "gap {gap}");
    assert!(plan.poses.iter().all(|p| front_bumper(p) < 19.0));
}

#[test]
fn it_stops_before_a_red_connector() {
    let mut scene = road(5.0, 2.0);
    scene.traffic_lights.push(TrafficLight {
        lane_connector_id: "c".into(),
        states: vec![LightState::Red; NUM_STATES],
    });
    let mut config = PdmClosedConfig::navsim();
    config.trajectory_steps = 150;
    let plan = plan(&scene, &config).unwrap();
    let front = front_bumper(&plan.poses[150]);
    assert!((front - 29.0).abs() < 0.1, "front bumper at {front}");
    assert!(speed_at(&plan.poses, 150).abs() < 0.05);
    // Green: it drives through.
    let mut green = scene.clone();
    green.traffic_lights[0].states = vec![LightState::Green; NUM_STATES];
    let through = super::plan(&green, &PdmClosedConfig::navsim()).unwrap();
    assert!(front_bumper(&through.poses[50]) > 35.0);
    // Red but synthetic (not scorable, as NGSIM's cycles): ignored, the same plan as on green.
    scene.source.lights_scorable = false;
    assert!(Observation::new(&scene, 100.0, 2).red_lights.is_empty());
    let synthetic = super::plan(&scene, &PdmClosedConfig::navsim()).unwrap();
    assert_eq!(synthetic.poses, through.poses);
}

#[test]
fn a_static_obstacle_partly_in_the_lane_is_passed_on_the_left_offset() {
    // A wide roadblock; an obstacle covering y ∈ [−2.0, −0.6] at x ∈ [24, 26].
    let mut scene = road(8.0, 4.0);
    scene.agents.push(standing(
        "box",
        AgentClass::GenericObject,
        25.0,
        -1.3,
        2.0,
        1.4,
    ));
    let config = PdmClosedConfig::navsim();
    let plan = plan(&scene, &config).unwrap();
    assert_eq!(config.lateral_offset_of(plan.proposal_index), Some(1.0));
    assert!(plan.poses[50].x > 30.0, "it passed the obstacle");
    assert!(plan.poses[10..].iter().all(|p| (p.y - 1.0).abs() < 1e-6));
    // The centre-line proposals stopped behind it.
    let centre_best = plan.proposal_scores[..5]
        .iter()
        .map(|s| s.progress_raw)
        .fold(0.0, f64::max);
    assert!(centre_best < 24.0 - 4.0, "{centre_best}");
}

#[test]
fn bad_input_is_refused() {
    let mut scene = road(5.0, 2.0);
    scene.route.centerline.clear();
    assert!(matches!(
        plan(&scene, &PdmClosedConfig::navsim()),
        Err(Error::NoRoute { .. })
    ));
    let mut config = PdmClosedConfig::navsim();
    config.speed_limit_fractions.clear();
    assert!(matches!(
        plan(&road(5.0, 2.0), &config),
        Err(Error::InvalidConfig { .. })
    ));
    let mut scene = road(5.0, 2.0);
    scene.ego.current.vx = f64::NAN;
    assert!(matches!(
        plan(&scene, &PdmClosedConfig::navsim()),
        Err(Error::InvalidScene { .. })
    ));
    // A route point 50,000 km away is refused before the centre line is resampled (which
    // would allocate gigabytes).
    let mut scene = road(5.0, 2.0);
    scene.route.centerline.push([5e7, 0.0]);
    let started = std::time::Instant::now();
    let err = plan(&scene, &PdmClosedConfig::navsim()).unwrap_err();
    assert!(matches!(err, Error::RouteTooLong { .. }), "{err}");
    assert!(started.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn plans_are_deterministic() {
    let mut scene = road(6.0, 2.0);
    scene
        .agents
        .push(standing("lead", AgentClass::Vehicle, 40.0, 0.5, 4.5, 1.9));
    let a = plan(&scene, &PdmClosedConfig::navsim()).unwrap();
    let b = plan(&scene, &PdmClosedConfig::navsim()).unwrap();
    assert_eq!(a, b);
}
