//! Evaluates rule-based planners on a small dataset made in code: a recording of a straight two-lane
//! road where the ego brakes from 10 m/s to 2 m/s behind a slow car, cut into three samples (each with
//! its frame 0.5 s earlier, so EC is scored). Constant velocity and PDM-Closed go through the protocol
//! (EP against PDM-Closed's reference plan, planned on the fly); the report's EPDMS, mean sub-scores and
//! per-scene rows are printed.
//!
//! Run it with `cargo run -p ztrs-eval --example evaluate_planner`.

use std::sync::Arc;
use ztrs_eval::{Column, ConstantVelocity, EvalOptions, PdmClosed, Planner, Traffic, evaluate};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{
    AgentClass, CutSettings, Dataset, DrivingCommand, EgoAlignment, FrameKey, Lane, Map, MapLayer,
    MapPolygon, ObjectState, Point, RecordedObject, Recording, RecordingSource, RouteKey, SceneKey,
    TurnDirection, VehicleParameters,
};

/// Ticks (0.1 s) in the recording: 10 s.
const TICKS: usize = 101;

/// Points along y = `y` from x = 0 to x = 300 m, every 20 m.
fn line(y: f64) -> Vec<Point> {
    (0..=15).map(|i| [20.0 * f64::from(i), y]).collect()
}

/// A 3.5 m wide lane along +x centred on y = `y`.
fn lane(id: &str, y: f64) -> Lane {
    Lane {
        id: id.into(),
        is_connector: false,
        roadblock_id: "rb".into(),
        centerline: line(y),
        left_boundary: line(y + 1.75),
        right_boundary: line(y - 1.75),
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(13.9),
        turn: TurnDirection::Unknown,
        synthetic: false,
    }
}

/// A polygon 0..300 m along the road, `y0..y1` across.
fn rect(id: &str, layer: MapLayer, y0: f64, y1: f64) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior: vec![[0.0, y0], [300.0, y0], [300.0, y1], [0.0, y1]],
        holes: vec![],
    }
}

/// A car on y = 0 whose speed at time t (s) is `speed(t)`, starting at `x0`; positions integrate
/// the speed tick by tick.
fn car(id: &str, x0: f64, speed: impl Fn(f64) -> f64) -> RecordedObject {
    let mut x = x0;
    let states = (0..TICKS)
        .map(|k| {
            let t = 0.1 * k as f64;
            let v = speed(t);
            let state = ObjectState {
                x,
                y: 0.0,
                heading: 0.0,
                speed: v,
                acceleration: (speed(t + 0.1) - v) / 0.1,
                yaw_rate: 0.0,
            };
            x += 0.5 * (v + speed(t + 0.1)) * 0.1;
            state
        })
        .collect();
    RecordedObject {
        id: id.into(),
        kind: "car".into(),
        class: AgentClass::Vehicle,
        length: 4.6,
        width: 1.9,
        first_tick: 0,
        states,
        gaps: vec![],
    }
}

/// The recording: lanes `main` (y = 0) and `left` (y = 3.5) in one roadblock; the ego (object 0)
/// drives at 10 m/s and brakes at 2 m/s² from t = 2 s to 6 s, down to the 2 m/s of the car that
/// started 50 m ahead of it.
fn recording() -> Recording {
    let map = Map {
        name: "two-lane-road".into(),
        polygons: vec![
            rect("rb", MapLayer::Roadblock, -1.75, 5.25),
            rect("main", MapLayer::Lane, -1.75, 1.75),
            rect("left", MapLayer::Lane, 1.75, 5.25),
        ],
        lanes: vec![lane("main", 0.0), lane("left", 3.5)],
        stop_lines: vec![],
    };
    let ego_speed = |t: f64| (10.0 - 2.0 * (t - 2.0).max(0.0)).max(2.0);
    Recording {
        name: "two-lane-road".into(),
        source: RecordingSource {
            file: "built in code".into(),
            group: "example".into(),
            lights_scorable: false,
        },
        map: Arc::new(map),
        cut: CutSettings {
            vehicle: VehicleParameters::pacifica(),
            ego_alignment: EgoAlignment::Center,
            agent_radius_m: 100.0,
        },
        objects: vec![car("ego", 20.0, ego_speed), car("slow-car", 70.0, |_| 2.0)],
        lights: vec![],
    }
}

/// The sample of the ego at tick `t0` with its previous frame (tick `t0` − 5); the route follows
/// `main`, with both lanes of the roadblock on it.
fn key(t0: i64) -> SceneKey {
    let frame = |id: String, t0_tick: i64| FrameKey {
        id,
        t0_tick,
        route: RouteKey {
            chain: vec![0],
            lanes: vec![0, 1],
        },
        command: DrivingCommand::Straight,
    };
    SceneKey {
        ego: 0,
        scene: frame(format!("road/t{t0}"), t0),
        previous: Some(frame(format!("road/t{t0}/previous"), t0 - 5)),
    }
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut dataset = Dataset::new();
    dataset.push_recording(Arc::new(recording()), vec![key(20), key(40), key(60)])?;

    let reference_config = PdmClosedConfig::navsim();
    let options = EvalOptions {
        reference_config: &reference_config,
        group: None,
        traffic: Traffic::LogReplay,
    };
    let planners: [&dyn Planner; 2] =
        [&ConstantVelocity, &PdmClosed::new(reference_config.clone())];
    let mut evaluations = Vec::new();
    for planner in planners {
        let evaluation = evaluate(planner, &dataset, "two-lane-road (in code)", &options)?;
        let report = &evaluation.report;
        println!(
            "{}: EPDMS {:.3} over {} scenes ({} skipped)",
            report.planner,
            report.epdms,
            report.scenes,
            report.skipped_total()
        );
        let means: Vec<String> = Column::ALL
            .iter()
            .filter_map(|&c| Some(format!("{} {:.2}", c.key(), report.overall().mean(c)?)))
            .collect();
        println!("  means: {}", means.join(", "));
        for row in &evaluation.rows {
            println!(
                "  {:<9} EPDMS {:.3}  nc {} ttc {} ep {:.2} ec {}",
                row.id,
                row.epdms,
                row.nc,
                row.ttc,
                row.ep,
                row.ec.map_or("-".to_string(), |ec| ec.to_string())
            );
        }
        // Every sample scored, none skipped, EC too (each has its previous frame).
        assert_eq!((report.scenes, report.skipped_total()), (3, 0));
        assert_eq!(evaluation.rows.len(), 3);
        assert!(evaluation.rows.iter().all(|row| row.ec.is_some()));
        evaluations.push(evaluation);
    }
    let [constant, pdm] = evaluations.as_slice() else {
        return Err("two evaluations expected".into());
    };
    // PDM-Closed is the EP reference (EP 1) and brakes behind the slow car; keeping 10 m/s runs
    // into it in some scene, and scores lower.
    assert!(
        pdm.rows
            .iter()
            .all(|row| row.nc == 1.0 && (row.ep - 1.0).abs() < 1e-9)
    );
    assert!(constant.rows.iter().any(|row| row.nc == 0.0));
    assert!(pdm.report.epdms > constant.report.epdms);
    Ok(())
}
