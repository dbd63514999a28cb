//! Scores a batch of candidate trajectories with EPDMS on a scene built in code: a straight two-lane
//! road (both lanes one way), the ego in the right lane at 10 m/s and a slow car 25 m ahead of it.
//! Five candidates in the ego frame (keep speed, follow, change lane, swerve off the road, stop) go
//! through the batch scorer in one call; each one's EPDMS and sub-scores are printed.
//!
//! Run it with `cargo run -p ztrs-epdms --example score_trajectories`.

use std::sync::Arc;
use ztrs_epdms::SubScore;
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer, pdm_score};
use ztrs_epdms::simulation::compose_plan;
use ztrs_scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, Lane, Map, MapLayer, MapPolygon,
    NUM_FRAMES, Point, Pose, Route, Scene, SceneSource, TimedEgoState, TurnDirection,
    VehicleParameters,
};

/// Ego speed at t0, m/s.
const EGO_SPEED: f64 = 10.0;

/// Points along y = `y` from x = −50 to x = 250 m, every 10 m.
fn line(y: f64) -> Vec<Point> {
    (0..=30).map(|i| [-50.0 + 10.0 * f64::from(i), y]).collect()
}

/// The rectangle −50..250 m along x, `y0..y1` across.
fn rect(y0: f64, y1: f64) -> Vec<Point> {
    vec![[-50.0, y0], [250.0, y0], [250.0, y1], [-50.0, y1]]
}

/// A 3.5 m wide lane along +x centred on y = `y`, in roadblock `rb`.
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
        speed_limit_mps: Some(15.0),
        turn: TurnDirection::Unknown,
        synthetic: false,
    }
}

/// A map polygon without holes.
fn polygon(id: &str, layer: MapLayer, exterior: Vec<Point>) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior,
        holes: vec![],
    }
}

/// The ego's rear axle at (`x`, −1.75), driving along +x at constant speed.
fn ego_state(x: f64) -> EgoState {
    EgoState {
        pose: Pose::new(x, -1.75, 0.0),
        vx: EGO_SPEED,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    }
}

/// The scene: the road, the route along the right lane, the ego with 1.5 s of history and a car that
/// starts 25 m ahead in the same lane at 3 m/s (box centre, 41 frames at 0.1 s).
fn build_scene() -> Scene {
    let mut right = lane("right", -1.75);
    let mut left = lane("left", 1.75);
    right.left_neighbour = Some("left".into());
    left.right_neighbour = Some("right".into());
    let map = Map {
        name: "straight-road".into(),
        polygons: vec![
            polygon("rb", MapLayer::Roadblock, rect(-3.5, 3.5)),
            polygon("right", MapLayer::Lane, rect(-3.5, 0.0)),
            polygon("left", MapLayer::Lane, rect(0.0, 3.5)),
        ],
        lanes: vec![right, left],
        stop_lines: vec![],
    };
    let history = (0..4)
        .map(|i| {
            let t = -1.5 + 0.5 * f64::from(i);
            TimedEgoState {
                t,
                state: ego_state(EGO_SPEED * t),
            }
        })
        .collect();
    let lead_speed = 3.0;
    let lead = Agent {
        id: "slow-car".into(),
        class: AgentClass::Vehicle,
        length: 4.5,
        width: 1.9,
        frames: (0..NUM_FRAMES)
            .map(|k| {
                Some(AgentState {
                    x: 25.0 + lead_speed * 0.1 * k as f64,
                    y: -1.75,
                    heading: 0.0,
                    vx: lead_speed,
                    vy: 0.0,
                })
            })
            .collect(),
    };
    Scene {
        id: "straight-road/slow-car".into(),
        source: SceneSource {
            file: "built in code".into(),
            group: "example".into(),
            ego_object_id: None,
            t0_s: 0.0,
            lights_scorable: false,
        },
        map: Arc::new(map),
        route: Route {
            // Every lane of the route's roadblock: a lane off the route counts as oncoming traffic.
            lane_ids: vec!["right".into(), "left".into()],
            centerline: line(-1.75),
        },
        ego: Ego {
            vehicle: VehicleParameters::pacifica(),
            current: ego_state(0.0),
            history,
            recorded_future: None,
            command: DrivingCommand::Straight,
        },
        agents: vec![lead],
        traffic_lights: vec![],
        reference_plan: None,
    }
}

/// A plan in the ego frame at t0: 40 poses at t = 0.1 … 4.0 s from a longitudinal position x(t) and a
/// lateral offset y(t) (metres, left positive); headings follow the path.
fn plan(x: impl Fn(f64) -> f64, y: impl Fn(f64) -> f64) -> Vec<Pose> {
    (1..=40)
        .map(|k| {
            let t = 0.1 * f64::from(k);
            let dt = 0.01;
            let heading = (y(t + dt) - y(t - dt)).atan2(x(t + dt) - x(t - dt));
            Pose::new(x(t), y(t), heading)
        })
        .collect()
}

/// Position along x after `t` s when braking at `decel` m/s² from 10 m/s down to `floor` m/s.
fn braking(t: f64, decel: f64, floor: f64) -> f64 {
    let t_floor = (EGO_SPEED - floor) / decel;
    let tb = t.min(t_floor);
    EGO_SPEED * tb - 0.5 * decel * tb * tb + floor * (t - tb).max(0.0)
}

/// 0 → 1 smoothly over `duration` s.
fn smoothstep(t: f64, duration: f64) -> f64 {
    let u = (t / duration).clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = build_scene();
    scene.validate()?;

    // EP (ego progress) is normalised by a reference plan: 41 global rear-axle poses from t0 on. In
    // the project that is PDM-Closed (the `ztrs-planner` crate); any plan of your own works, here the
    // "follow the car" candidate composed into the global frame (pose 0 is the ego's pose).
    let follow = plan(|t| braking(t, 2.0, 3.0), |_| 0.0);
    let reference = compose_plan(&scene.ego.current.pose, &follow, 0.1);

    let candidates: Vec<(&str, Vec<Pose>)> = vec![
        ("keep speed", plan(|t| EGO_SPEED * t, |_| 0.0)),
        ("follow the car", follow),
        (
            "change lane left",
            plan(|t| EGO_SPEED * t, |t| 3.5 * smoothstep(t, 4.0)),
        ),
        (
            "swerve off road",
            plan(|t| EGO_SPEED * t, |t| -4.0 * smoothstep(t, 2.5)),
        ),
        ("stop", plan(|t| braking(t, 4.0, 0.0), |_| 0.0)),
    ];

    let scorer = Scorer::new(&scene)?;
    let config = ScoreConfig {
        progress_mode: ProgressMode::Evaluation,
        human_filter: HumanFilter::Off,
        keep_states: false,
        keep_comfort_series: false,
    };
    let plans: Vec<&[Pose]> = candidates.iter().map(|(_, p)| p.as_slice()).collect();
    let batch = scorer.score_batch(&reference, &plans, &config)?;

    println!(
        "scene {}: {} candidates, {} other road user, EP reference: the \"follow the car\" plan",
        scene.id,
        plans.len(),
        scene.agents.len()
    );
    // One frame has no EC (it compares with the previous frame's plan): EPDMS is the /14 aggregate.
    let mut header = format!("{:<18} {:>6}", "candidate", "EPDMS");
    for sub in SubScore::SINGLE_FRAME {
        header.push_str(&format!(" {:>5}", sub.key()));
    }
    println!("{header}  progress");
    for ((name, _), score) in candidates.iter().zip(&batch.proposals) {
        let mut line = format!("{name:<18} {:>6.3}", score.pdm_score);
        for sub in SubScore::SINGLE_FRAME {
            let value = sub.of(score).unwrap_or(f64::NAN);
            line.push_str(&format!(" {value:>5.2}"));
        }
        line.push_str(&format!("  {:>6.1} m", score.progress_raw));
        if let Some(k) = score.collision_time_idx {
            line.push_str(&format!(", collides at {:.1} s", 0.1 * k as f64));
        }
        println!("{line}");
    }
    let best = candidates
        .iter()
        .zip(&batch.proposals)
        .max_by(|a, b| a.1.pdm_score.total_cmp(&b.1.pdm_score));
    if let Some(((name, _), score)) = best {
        println!(
            "best: {name} (EPDMS {:.3}, NC {}, TTC {}, EP {:.3})",
            score.pdm_score, score.nc, score.ttc, score.ep
        );
    }

    // What the table shows, checked: every EPDMS is the /14 aggregate of its sub-scores; keeping the
    // speed hits the slow car and swerving leaves the road (both 0); following it is best; changing
    // lanes (LK) and the hard stop (EP, HC) lose only weighted terms, in that order.
    for score in &batch.proposals {
        let aggregate = pdm_score(score.multiplier, score.ep, score.ttc, score.lk, score.hc);
        assert!((score.pdm_score - aggregate).abs() < 1e-12);
    }
    let [keep, follow, change, swerve, stop] = batch.proposals.as_slice() else {
        return Err("one score per candidate expected".into());
    };
    assert!(keep.nc == 0.0 && keep.collision_time_idx.is_some() && keep.pdm_score == 0.0);
    assert!(swerve.dac == 0.0 && swerve.pdm_score == 0.0);
    assert!(
        (follow.pdm_score - 1.0).abs() < 1e-9,
        "following scores {}",
        follow.pdm_score
    );
    assert!(change.lk == 0.0 && stop.hc == 0.0 && stop.ep < 1.0);
    assert!(follow.pdm_score > change.pdm_score && change.pdm_score > stop.pdm_score);
    assert!(stop.pdm_score > 0.0);
    Ok(())
}
