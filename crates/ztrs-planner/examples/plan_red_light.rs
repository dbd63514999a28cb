//! Plans PDM-Closed on a scene built in code: a straight road into an intersection whose lane connector
//! shows red, the ego approaching at 10 m/s. Prints the winning proposal, where the plan ends (it stops
//! short of the red connector) and the plan's EPDMS sub-scores from `ztrs-epdms`.
//!
//! Run it with `cargo run -p ztrs-planner --example plan_red_light`.

use std::sync::Arc;
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer};
use ztrs_planner::{PdmClosedConfig, plan};
use ztrs_scene::{
    DrivingCommand, Ego, EgoState, Lane, LightState, Map, MapLayer, MapPolygon, NUM_FRAMES, Point,
    Pose, Route, Scene, SceneSource, TimedEgoState, TrafficLight, TurnDirection, VehicleParameters,
};

/// Where the intersection starts and ends along x, metres.
const INTERSECTION: (f64, f64) = (40.0, 60.0);

/// Points along y = 0 from `x0` to `x1`, 11 of them.
fn line(x0: f64, x1: f64, y: f64) -> Vec<Point> {
    (0..=10)
        .map(|i| [x0 + (x1 - x0) * f64::from(i) / 10.0, y])
        .collect()
}

/// The rectangle `x0..x1` along x, `y0..y1` across.
fn rect(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<Point> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

/// A 3.5 m wide lane (or lane connector) `x0..x1` along y = 0, its polygon and its lane record.
fn lane(id: &str, group: &str, connector: bool, x0: f64, x1: f64) -> (MapPolygon, Lane) {
    let layer = if connector {
        MapLayer::LaneConnector
    } else {
        MapLayer::Lane
    };
    let polygon = MapPolygon {
        id: id.into(),
        layer,
        exterior: rect(x0, x1, -1.75, 1.75),
        holes: vec![],
    };
    let lane = Lane {
        id: id.into(),
        is_connector: connector,
        roadblock_id: group.into(),
        centerline: line(x0, x1, 0.0),
        left_boundary: line(x0, x1, 1.75),
        right_boundary: line(x0, x1, -1.75),
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(13.9),
        turn: if connector {
            TurnDirection::Straight
        } else {
            TurnDirection::Unknown
        },
        synthetic: false,
    };
    (polygon, lane)
}

/// The ego's rear axle at (`x`, 0), heading +x at 10 m/s.
fn ego_state(x: f64) -> EgoState {
    EgoState {
        pose: Pose::new(x, 0.0, 0.0),
        vx: 10.0,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    }
}

/// Road in (x < 40), intersection (40..60) with a red connector, road out (x > 60); the ego at x = 0.
fn build_scene() -> Scene {
    let (x_in, x_out) = INTERSECTION;
    let (approach_polygon, mut approach) = lane("approach", "rb-in", false, -60.0, x_in);
    let (cross_polygon, mut cross) = lane("cross", "ix", true, x_in, x_out);
    let (exit_polygon, mut exit) = lane("exit", "rb-out", false, x_out, 200.0);
    approach.successors = vec!["cross".into()];
    cross.predecessors = vec!["approach".into()];
    cross.successors = vec!["exit".into()];
    exit.predecessors = vec!["cross".into()];
    let drivable = |id: &str, layer, x0, x1| MapPolygon {
        id: String::from(id),
        layer,
        exterior: rect(x0, x1, -1.75, 1.75),
        holes: vec![],
    };
    let map = Map {
        name: "red-light".into(),
        polygons: vec![
            drivable("rb-in", MapLayer::Roadblock, -60.0, x_in),
            drivable("ix", MapLayer::Intersection, x_in, x_out),
            drivable("rb-out", MapLayer::Roadblock, x_out, 200.0),
            approach_polygon,
            cross_polygon,
            exit_polygon,
        ],
        lanes: vec![approach, cross, exit],
        stop_lines: vec![],
    };
    let history = (0..4)
        .map(|i| {
            let t = -1.5 + 0.5 * f64::from(i);
            TimedEgoState {
                t,
                state: ego_state(10.0 * t),
            }
        })
        .collect();
    let mut centerline = line(-60.0, x_in, 0.0);
    centerline.extend(line(x_in, x_out, 0.0).into_iter().skip(1));
    centerline.extend(line(x_out, 200.0, 0.0).into_iter().skip(1));
    Scene {
        id: "red-light/approach".into(),
        source: SceneSource {
            file: "built in code".into(),
            group: "example".into(),
            ego_object_id: None,
            t0_s: 0.0,
            // Recorded light states: the planner and the metric both take red from them.
            lights_scorable: true,
        },
        map: Arc::new(map),
        route: Route {
            lane_ids: vec!["approach".into(), "cross".into(), "exit".into()],
            centerline,
        },
        ego: Ego {
            vehicle: VehicleParameters::pacifica(),
            current: ego_state(0.0),
            history,
            recorded_future: None,
            command: DrivingCommand::Straight,
        },
        agents: vec![],
        traffic_lights: vec![TrafficLight {
            lane_connector_id: "cross".into(),
            states: vec![LightState::Red; NUM_FRAMES],
        }],
        reference_plan: None,
    }
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = build_scene();
    let config = PdmClosedConfig::navsim();
    let pdm = plan(&scene, &config)?;

    let winner = pdm.proposal_index;
    println!(
        "scene {}: {} proposals, speed limit {:.1} m/s",
        scene.id,
        pdm.proposal_scores.len(),
        pdm.speed_limit_mps
    );
    println!(
        "winner: proposal {winner} (lateral offset {:+.1} m, {:.1} x speed limit), score {:.3} on the forecast",
        config.lateral_offset_of(winner).unwrap_or(f64::NAN),
        config.speed_fraction_of(winner).unwrap_or(f64::NAN),
        pdm.proposal_scores
            .get(winner)
            .map_or(f64::NAN, |s| s.pdm_score)
    );

    // The plan: global rear-axle poses at 0.1 s from t0 (51 with the NAVSIM setting, 0 … 5 s).
    let ego = scene.ego.current.pose;
    assert_eq!(pdm.poses.len(), 51, "0 … 5 s at 0.1 s");
    // It stops short of the red connector: no pose puts the front bumper into it, and the ego slows
    // down (its last second covers less than half of what its first one did).
    for (k, p) in pdm.poses.iter().enumerate() {
        let front = p.x + scene.ego.vehicle.front_length;
        assert!(
            front < INTERSECTION.0,
            "at {:.1} s the front bumper is at x = {front:.2} m, past the red connector at {} m",
            0.1 * k as f64,
            INTERSECTION.0
        );
    }
    let metres = |from: usize, to: usize| pdm.poses[to].x - pdm.poses[from].x;
    assert!(
        metres(40, 50) < 0.5 * metres(0, 10),
        "no braking for the red light: {:.2} m in the first second, {:.2} m in the last",
        metres(0, 10),
        metres(40, 50)
    );
    for k in [20, 40, pdm.poses.len().saturating_sub(1)] {
        if let Some(p) = pdm.poses.get(k) {
            let front = p.x + scene.ego.vehicle.front_length;
            println!(
                "t = {:.1} s: rear axle at x = {:.2} m, y = {:.2} m, heading {:.3} rad \
                 (front bumper {:.2} m before the red connector)",
                0.1 * k as f64,
                p.x,
                p.y,
                p.heading - ego.heading,
                INTERSECTION.0 - front
            );
        }
    }

    // EPDMS of the plan's first 4 s, with the plan itself as the EP reference (so its EP is 1), next
    // to driving on at 10 m/s: the metric takes plans as 40 poses in the ego frame at t0.
    let local: Vec<Pose> = pdm
        .poses
        .iter()
        .skip(1)
        .take(40)
        .map(|p| ego.to_local_pose(p))
        .collect();
    let scorer = Scorer::new(&scene)?;
    let score_config = ScoreConfig {
        progress_mode: ProgressMode::Evaluation,
        human_filter: HumanFilter::Off,
        keep_states: false,
        keep_comfort_series: false,
    };
    let drive_on: Vec<Pose> = (1..=40)
        .map(|k| Pose::new(f64::from(k), 0.0, 0.0))
        .collect();
    let batch = scorer.score_batch(&pdm.poses, &[&local, &drive_on], &score_config)?;
    for (name, s) in ["PDM-Closed", "drive on at 10 m/s"]
        .iter()
        .zip(&batch.proposals)
    {
        println!(
            "{name:<18} EPDMS {:.3}: nc {} dac {} ddc {} tlc {} ep {:.2} ttc {} lk {} hc {}, \
             progress {:.1} m",
            s.pdm_score, s.nc, s.dac, s.ddc, s.tlc, s.ep, s.ttc, s.lk, s.hc, s.progress_raw
        );
    }
    // The metric agrees: the plan obeys the light (TLC 1) and is its own EP reference; driving on
    // runs the red (TLC 0) and scores lower.
    let [planned, driven] = batch.proposals.as_slice() else {
        return Err("expected two scores".into());
    };
    assert_eq!(planned.tlc, 1.0, "PDM-Closed runs the red light");
    assert!(
        (planned.ep - 1.0).abs() < 1e-9,
        "EP against itself is not 1"
    );
    assert_eq!(driven.tlc, 0.0, "driving on at 10 m/s does not run the red");
    assert!(planned.pdm_score > driven.pdm_score);
    Ok(())
}
