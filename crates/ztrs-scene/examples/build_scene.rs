//! Builds a small scene in code (one straight lane in a roadblock, a car ahead and the ego), checks it
//! with `Scene::validate`, stores it in a dataset file, loads the file back and prints what it holds,
//! asserting that the scene read back equals the one built.
//!
//! Run it with `cargo run -p ztrs-scene --example build_scene`.

use std::sync::Arc;
use ztrs_scene::{
    Agent, AgentClass, AgentState, Dataset, DatasetEntry, DrivingCommand, Ego, EgoState, Lane, Map,
    MapLayer, MapPolygon, NUM_FRAMES, Point, Pose, Route, Scene, SceneSource, TimedEgoState,
    TurnDirection, VehicleParameters,
};

/// Points along y = `y` from x = 0 to x = 100 m, every 10 m.
fn line(y: f64) -> Vec<Point> {
    (0..=10).map(|i| [10.0 * f64::from(i), y]).collect()
}

/// The rectangle 0..100 m along x, `y0..y1` across.
fn rect(y0: f64, y1: f64) -> Vec<Point> {
    vec![[0.0, y0], [100.0, y0], [100.0, y1], [0.0, y1]]
}

/// The ego `x` metres along the lane, driving along +x at `speed` m/s (rear-axle pose).
fn ego_at(x: f64, speed: f64) -> EgoState {
    EgoState {
        pose: Pose::new(x, 0.0, 0.0),
        vx: speed,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    }
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The map: one roadblock (the drivable area) tiled by one lane with the same outline.
    let lane = Lane {
        id: "lane-1".into(),
        is_connector: false,
        roadblock_id: "block-1".into(),
        centerline: line(0.0),
        left_boundary: line(1.75),
        right_boundary: line(-1.75),
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(13.9),
        turn: TurnDirection::Unknown,
        synthetic: false,
    };
    let map = Map {
        name: "straight-road".into(),
        polygons: vec![
            MapPolygon {
                id: "block-1".into(),
                layer: MapLayer::Roadblock,
                exterior: rect(-1.75, 1.75),
                holes: vec![],
            },
            MapPolygon {
                id: "lane-1".into(),
                layer: MapLayer::Lane,
                exterior: rect(-1.75, 1.75),
                holes: vec![],
            },
        ],
        lanes: vec![lane],
        stop_lines: vec![],
    };

    // A car 25 m ahead of the ego at 4 m/s, present at all 41 frames (t0 and the 4 s horizon).
    let car = Agent {
        id: "car-7".into(),
        class: AgentClass::Vehicle,
        length: 4.5,
        width: 1.9,
        frames: (0..NUM_FRAMES)
            .map(|k| {
                Some(AgentState {
                    x: 30.0 + 4.0 * 0.1 * k as f64,
                    y: 0.0,
                    heading: 0.0,
                    vx: 4.0,
                    vy: 0.0,
                })
            })
            .collect(),
    };

    // The ego at x = 5 m and 5 m/s, with its 2 Hz history (t = -1.5, -1.0, -0.5, 0 s).
    let history = (0..4)
        .map(|i| {
            let t = -1.5 + 0.5 * f64::from(i);
            TimedEgoState {
                t,
                state: ego_at(5.0 + 5.0 * t, 5.0),
            }
        })
        .collect();
    let ego = Ego {
        vehicle: VehicleParameters::pacifica(),
        current: ego_at(5.0, 5.0),
        history,
        recorded_future: None,
        command: DrivingCommand::Straight,
    };

    let scene = Scene {
        id: "example/straight".into(),
        source: SceneSource {
            file: "built in code".into(),
            group: "example".into(),
            ego_object_id: None,
            t0_s: 0.0,
            lights_scorable: false,
        },
        map: Arc::new(map),
        route: Route {
            lane_ids: vec!["lane-1".into()],
            centerline: line(0.0),
        },
        ego,
        agents: vec![car],
        traffic_lights: vec![],
        reference_plan: None,
    };
    scene.validate()?;

    // A dataset of one standalone sample (no previous frame), saved and read back.
    let mut dataset = Dataset::new();
    dataset.push(DatasetEntry {
        scene: scene.clone(),
        previous: None,
    })?;
    let dir = std::env::temp_dir().join(format!("ztrs-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("example.dataset");
    dataset.save(&path)?;
    let bytes = std::fs::metadata(&path)?.len();
    let loaded = Dataset::load(&path);
    std::fs::remove_dir_all(&dir)?;
    let loaded = loaded?;

    let back = loaded
        .get("example/straight")
        .ok_or("the loaded dataset lacks the scene")?;
    println!(
        "dataset: {} sample(s), {} map(s), format version {}, {bytes} bytes on disk",
        loaded.len(),
        loaded.n_maps(),
        loaded.format_version()
    );
    println!(
        "scene {}: {} lane(s), {} polygon(s), {} agent(s), {} history states, route of {} lane(s)",
        back.id,
        back.map.lanes.len(),
        back.map.polygons.len(),
        back.agents.len(),
        back.ego.history.len(),
        back.route.lane_ids.len()
    );
    let car = back.agents.first().ok_or("the scene lost its agent")?;
    let gap = car
        .frames
        .first()
        .copied()
        .flatten()
        .map(|s| s.x - back.ego.current.pose.x)
        .ok_or("the car is absent at t0")?;
    println!(
        "ego at x = {:.1} m, {:.1} m/s; {} is {gap:.1} m ahead at t0",
        back.ego.current.pose.x, back.ego.current.vx, car.id
    );
    println!("read back equal to the scene built: {}", *back == scene);
    // One sample on one map, the scene unchanged by the round trip (every field, bit for bit).
    assert_eq!((loaded.len(), loaded.n_maps()), (1, 1));
    assert_eq!(
        *back, scene,
        "the scene read back differs from the one built"
    );
    assert_eq!(gap, 25.0, "the car starts 25 m ahead");
    Ok(())
}
