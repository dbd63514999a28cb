//! A small synthetic scene for tests of the crates above this one: a straight two-lane road far from the
//! origin and not axis-aligned (as UTM coordinates are), the right lane on the route, an intersection
//! ahead with a red-light connector, a car park with a hole, a car ahead, a pedestrian, a bicycle and a
//! cone; and [`road_recording`], a recording on a longer road of the same frame (two lanes one way, one
//! the other) for the tests that cut scenes and edit recordings. Not used by any production path.

use crate::{
    Agent, AgentClass, AgentState, CutSettings, DrivingCommand, Ego, EgoAlignment, EgoState,
    FrameKey, Lane, LightState, Map, MapLayer, MapPolygon, NUM_FRAMES, ObjectState, PREVIOUS_TICKS,
    Point, Pose, RecordedObject, Recording, RecordingSource, Route, RouteKey, Scene, SceneKey,
    SceneSource, StopLine, TimedEgoState, TrafficLight, TurnDirection, VehicleParameters,
};
use std::sync::Arc;

/// The road's origin (global frame).
pub const ROAD_ORIGIN: Point = [4.0e6 + 123.4, 5.6e5 - 77.7];
/// The road's heading (rad).
pub const ROAD_HEADING: f64 = 0.4;

/// The global point `s` metres along the road and `d` metres to its left.
pub fn at(s: f64, d: f64) -> Point {
    let (sin, cos) = ROAD_HEADING.sin_cos();
    [
        ROAD_ORIGIN[0] + s * cos - d * sin,
        ROAD_ORIGIN[1] + s * sin + d * cos,
    ]
}

/// The pose `s` metres along the road and `d` metres to its left, heading along the road.
pub fn pose(s: f64, d: f64) -> Pose {
    let p = at(s, d);
    Pose::new(p[0], p[1], ROAD_HEADING)
}

/// The rectangle `s0..s1` along the road, `d0..d1` across it.
pub fn rect(s0: f64, s1: f64, d0: f64, d1: f64) -> Vec<Point> {
    vec![at(s0, d0), at(s1, d0), at(s1, d1), at(s0, d1)]
}

/// A map polygon without holes or with the given ones.
pub fn polygon(
    id: &str,
    layer: MapLayer,
    exterior: Vec<Point>,
    holes: Vec<Vec<Point>>,
) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior,
        holes,
    }
}

/// A straight lane (or connector) `s0..s1` along the road, centred `d` to the left, 3.5 m wide.
pub fn lane(id: &str, connector: bool, s0: f64, s1: f64, d: f64) -> Lane {
    let line = |d: f64| {
        (0..=10)
            .map(|i| at(s0 + (s1 - s0) * f64::from(i) / 10.0, d))
            .collect::<Vec<_>>()
    };
    Lane {
        id: id.into(),
        is_connector: connector,
        roadblock_id: if connector { "ix".into() } else { "rb".into() },
        centerline: line(d),
        left_boundary: line(d + 1.75),
        right_boundary: line(d - 1.75),
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(13.9),
        turn: TurnDirection::Straight,
        synthetic: false,
    }
}

/// The ego on the right lane, `s` metres along the road, at 5 m/s.
pub fn ego_state(s: f64) -> EgoState {
    EgoState {
        pose: pose(s, -1.75),
        vx: 5.0,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    }
}

/// An agent `s` along and `d` across the road, driving along it at `speed` (m/s) over all 41 frames;
/// `size` is (length, width).
pub fn agent(id: &str, class: AgentClass, s: f64, d: f64, speed: f64, size: (f64, f64)) -> Agent {
    let frames = (0..NUM_FRAMES)
        .map(|k| {
            let p = at(s + speed * 0.1 * k as f64, d);
            let (sin, cos) = ROAD_HEADING.sin_cos();
            Some(AgentState {
                x: p[0],
                y: p[1],
                heading: ROAD_HEADING,
                vx: speed * cos,
                vy: speed * sin,
            })
        })
        .collect();
    Agent {
        id: id.into(),
        class,
        length: size.0,
        width: size.1,
        frames,
    }
}

/// A straight two-lane road (right lane on the route, the ego on it), an intersection ahead with a
/// red-light connector, a car park with a hole beside the road, a car ahead, a pedestrian, a bicycle
/// and a cone.
pub fn road_scene() -> Scene {
    let map = Map {
        name: "synthetic".into(),
        polygons: vec![
            polygon(
                "rb",
                MapLayer::Roadblock,
                rect(-60.0, 35.0, -3.5, 3.5),
                vec![],
            ),
            polygon(
                "ix",
                MapLayer::Intersection,
                rect(35.0, 50.0, -10.0, 10.0),
                vec![],
            ),
            polygon(
                "cp",
                MapLayer::Carpark,
                rect(-30.0, -8.0, 12.0, 30.0),
                vec![rect(-25.0, -13.0, 17.0, 25.0)],
            ),
            polygon(
                "l_right",
                MapLayer::Lane,
                rect(-60.0, 35.0, -3.5, 0.0),
                vec![],
            ),
            polygon(
                "l_left",
                MapLayer::Lane,
                rect(-60.0, 35.0, 0.0, 3.5),
                vec![],
            ),
            polygon(
                "c1",
                MapLayer::LaneConnector,
                rect(35.0, 50.0, -3.5, 0.0),
                vec![],
            ),
        ],
        lanes: vec![
            lane("l_right", false, -60.0, 35.0, -1.75),
            lane("l_left", false, -60.0, 35.0, 1.75),
            lane("c1", true, 35.0, 50.0, -1.75),
        ],
        stop_lines: vec![StopLine {
            lane_id: "l_right".into(),
            start: at(35.0, -3.5),
            end: at(35.0, 0.0),
        }],
    };
    let history = (0..4)
        .map(|i| TimedEgoState {
            t: -1.5 + 0.5 * f64::from(i),
            state: ego_state(-6.0 + 2.0 * f64::from(i)),
        })
        .collect();
    let future = (1..=40)
        .map(|k| TimedEgoState {
            t: 0.1 * f64::from(k),
            state: ego_state(0.5 * f64::from(k)),
        })
        .collect();
    let route_line = (0..=11)
        .map(|i| at(-60.0 + 10.0 * f64::from(i), -1.75))
        .collect();
    Scene {
        id: "synthetic-road".into(),
        source: SceneSource {
            file: "synthetic".into(),
            group: "test".into(),
            ego_object_id: None,
            t0_s: 0.0,
            lights_scorable: true,
        },
        map: Arc::new(map),
        route: Route {
            lane_ids: vec!["l_right".into(), "c1".into()],
            centerline: route_line,
        },
        ego: Ego {
            vehicle: VehicleParameters::pacifica(),
            current: ego_state(0.0),
            history,
            recorded_future: Some(future),
            command: DrivingCommand::Straight,
        },
        agents: vec![
            agent("car", AgentClass::Vehicle, 20.0, -1.75, 3.0, (4.5, 1.9)),
            agent("walker", AgentClass::Pedestrian, 10.0, 6.0, 0.0, (0.6, 0.6)),
            agent("bike", AgentClass::Bicycle, -15.0, 1.75, 5.0, (1.8, 0.7)),
            agent("cone", AgentClass::TrafficCone, 30.0, -4.2, 0.0, (0.5, 0.5)),
        ],
        traffic_lights: vec![TrafficLight {
            lane_connector_id: "c1".into(),
            states: vec![LightState::Red; NUM_FRAMES],
        }],
        reference_plan: Some((1..=40).map(|k| pose(0.3 * f64::from(k), -1.75)).collect()),
    }
}

/// A car `length` × 1.9 m driving along the road `d` to its left at `speed` m/s, at `s0` at tick 0,
/// for ticks `0..ticks`.
pub fn recorded_car(id: &str, s0: f64, d: f64, speed: f64, ticks: usize) -> RecordedObject {
    RecordedObject {
        id: id.into(),
        kind: "car".into(),
        class: AgentClass::Vehicle,
        length: 4.6,
        width: 1.9,
        first_tick: 0,
        states: (0..ticks)
            .map(|k| {
                let p = at(s0 + speed * 0.1 * k as f64, d);
                ObjectState {
                    x: p[0],
                    y: p[1],
                    heading: ROAD_HEADING,
                    speed,
                    acceleration: 0.0,
                    yaw_rate: 0.0,
                }
            })
            .collect(),
        gaps: vec![],
    }
}

/// A recording on a straight road of 800 m in the frame of [`at`]: lanes `ego` (d = 0) and `right`
/// (d = −3.5) one way, `oncoming` (d = +3.5) the other, one roadblock over all three. Objects: `ego`
/// at s = 50 + 10 m/s · t, `lead` 60 m ahead of it in its lane and `beside` 20 m behind it in the right
/// lane, all at 10 m/s for 20 s. [`road_key`] cuts the ego at a tick.
pub fn road_recording() -> Recording {
    let map = Map {
        name: "synthetic-road".into(),
        polygons: vec![polygon(
            "rb",
            MapLayer::Roadblock,
            rect(0.0, 800.0, -5.25, 5.25),
            vec![],
        )],
        lanes: vec![
            lane("ego", false, 0.0, 800.0, 0.0),
            lane("right", false, 0.0, 800.0, -3.5),
            lane("oncoming", false, 800.0, 0.0, 3.5),
        ],
        stop_lines: vec![],
    };
    Recording {
        name: "synthetic-road".into(),
        source: RecordingSource {
            file: "synthetic-road".into(),
            group: "synthetic".into(),
            lights_scorable: false,
        },
        map: Arc::new(map),
        cut: CutSettings {
            vehicle: VehicleParameters::pacifica(),
            ego_alignment: EgoAlignment::Center,
            agent_radius_m: 100.0,
        },
        objects: vec![
            recorded_car("ego", 50.0, 0.0, 10.0, 200),
            recorded_car("lead", 110.0, 0.0, 10.0, 200),
            recorded_car("beside", 30.0, -3.5, 10.0, 200),
        ],
        lights: vec![],
    }
}

/// The key of [`road_recording`]'s ego at tick `t0` (and its previous frame), route along lane `ego`.
pub fn road_key(t0: i64) -> SceneKey {
    let frame = |id: String, t0_tick: i64| FrameKey {
        id,
        t0_tick,
        route: RouteKey {
            chain: vec![0],
            lanes: vec![0],
        },
        command: DrivingCommand::Straight,
    };
    SceneKey {
        ego: 0,
        scene: frame(format!("road/t{t0}"), t0),
        previous: Some(frame(format!("road/t{t0}/prev"), t0 - PREVIOUS_TICKS)),
    }
}
