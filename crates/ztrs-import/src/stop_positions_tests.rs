//! Unit tests of the stop-event extraction on a hand-built recording: a straight approach lane, a
//! connector with a light that is red until tick 200, and cars stopping at known bumper positions.

use super::*;
use std::sync::Arc;
use ztrs_scene::{
    CutSettings, EgoAlignment, FrameKey, Lane, MapLayer, MapPolygon, ObjectState, RecordingSource,
    RouteKey, VehicleParameters,
};

const CAR_LENGTH: f64 = 4.5;
const GREEN_AT: i64 = 200;

fn lane(id: &str, x0: f64, x1: f64, connector: bool) -> Lane {
    Lane {
        id: id.into(),
        is_connector: connector,
        roadblock_id: format!("rb-{id}"),
        centerline: vec![[x0, 0.0], [(x0 + x1) / 2.0, 0.0], [x1, 0.0]],
        left_boundary: vec![[x0, 1.75], [x1, 1.75]],
        right_boundary: vec![[x0, -1.75], [x1, -1.75]],
        successors: vec![],
        predecessors: vec![],
        left_neighbour: None,
        right_neighbour: None,
        speed_limit_mps: Some(14.0),
        turn: if connector {
            TurnDirection::Straight
        } else {
            TurnDirection::Unknown
        },
        synthetic: false,
    }
}

fn rect(id: &str, layer: MapLayer, x0: f64, x1: f64) -> MapPolygon {
    MapPolygon {
        id: id.into(),
        layer,
        exterior: vec![[x0, -1.75], [x1, -1.75], [x1, 1.75], [x0, 1.75]],
        holes: vec![],
    }
}

fn map() -> Map {
    let mut a = lane("a", -60.0, 0.0, false);
    let mut c = lane("c", 0.0, 20.0, true);
    let mut b = lane("b", 20.0, 80.0, false);
    a.successors = vec!["c".into()];
    c.predecessors = vec!["a".into()];
    c.successors = vec!["b".into()];
    b.predecessors = vec!["c".into()];
    Map {
        name: "junction".into(),
        polygons: vec![
            rect("a", MapLayer::Lane, -60.0, 0.0),
            rect("c", MapLayer::LaneConnector, 0.0, 20.0),
            rect("b", MapLayer::Lane, 20.0, 80.0),
        ],
        lanes: vec![a, c, b],
        stop_lines: vec![],
    }
}

/// A car whose front bumper follows `bumper(tick)` for ticks 0..=300 along y = 0, heading +x, with the
/// speed of the difference to the next tick.
fn car(id: &str, class: AgentClass, bumper: impl Fn(i64) -> f64) -> RecordedObject {
    let states = (0..=300)
        .map(|t| {
            let x = bumper(t) - CAR_LENGTH / 2.0;
            let speed = (bumper(t + 1) - bumper(t)) / TICK_S;
            ObjectState {
                x,
                y: 0.0,
                heading: 0.0,
                speed,
                acceleration: 0.0,
                yaw_rate: 0.0,
            }
        })
        .collect();
    RecordedObject {
        id: id.into(),
        kind: "car".into(),
        class,
        length: CAR_LENGTH,
        width: 1.8,
        first_tick: 0,
        states,
        gaps: vec![],
    }
}

/// Drives at 0.8 m per tick until its bumper reaches `stop`, waits until tick 205, then drives on at
/// 1 m per tick.
fn stopping_at(stop: f64) -> impl Fn(i64) -> f64 {
    move |t: i64| {
        let arrive = stop - 0.8 * (50 - t.min(50)) as f64;
        if t <= 205 {
            arrive
        } else {
            stop + (t - 205) as f64
        }
    }
}

fn recording() -> Recording {
    Recording {
        name: "rec".into(),
        source: RecordingSource {
            file: "data/junction.xml".into(),
            group: "sind".into(),
            lights_scorable: true,
        },
        map: Arc::new(map()),
        cut: CutSettings {
            vehicle: VehicleParameters::pacifica(),
            ego_alignment: EgoAlignment::FrontBumper,
            agent_radius_m: 50.0,
        },
        objects: vec![
            car("past", AgentClass::Vehicle, stopping_at(0.4)),
            car("before", AgentClass::Vehicle, stopping_at(-2.0)),
            // Through on green, never slow.
            car("through", AgentClass::Vehicle, |t| -80.0 + 0.5 * t as f64),
            // Deep inside the connector.
            car("inside", AgentClass::Vehicle, stopping_at(8.0)),
            // Not a vehicle.
            car("walker", AgentClass::Pedestrian, stopping_at(-1.0)),
        ],
        lights: vec![LightTimeline {
            lane_connector_id: "c".into(),
            changes: vec![(0, LightState::Red), (GREEN_AT, LightState::Green)],
        }],
    }
}

#[test]
fn stop_events_come_out_as_constructed() {
    let events = stop_events(&recording(), &StopSettings::sind_evidence()).unwrap();
    let ids: Vec<&str> = events.iter().map(|e| e.object_id.as_str()).collect();
    assert_eq!(ids, ["past", "before", "inside"]);
    for (event, position) in events.iter().zip([0.4, -2.0, 8.0]) {
        assert!(
            (event.position_m - position).abs() < 1e-9,
            "{}: {} != {position}",
            event.object_id,
            event.position_m
        );
        assert!((event.rest_position_m - position).abs() < 1e-9);
        assert_eq!(event.file, "data/junction.xml");
        assert_eq!(event.map, "junction");
        assert_eq!(event.approach_lane_id, "a");
        assert_eq!(event.connector_id, "c");
        assert_eq!(event.turn, TurnDirection::Straight);
        assert!(event.at_red && event.connector_taken);
        assert_eq!(event.light_at_rest, LightState::Red);
        // Arrives at tick 50 (the speed of tick 49 is the step to tick 50), moves at tick 205.
        assert_eq!((event.tick, event.end_tick), (50, 204));
        assert_eq!(event.red_end_tick, Some(GREEN_AT));
        assert_eq!(event.move_off_tick, Some(205));
        assert!(event.arrived);
    }
    // "past" crosses the connector start between ticks 49 (-0.4) and 50 (0.4), on red.
    assert_eq!(events[0].entry_tick, Some(50));
    assert_eq!(events[0].light_at_entry, Some(LightState::Red));
    assert_eq!(events[1].entry_tick, None);
    // "inside" crosses it at tick 41 (8.0 - 0.8 * 9 = 0.8).
    assert_eq!(events[2].entry_tick, Some(41));
    assert_eq!(
        events
            .iter()
            .map(|e| e.inside_connector)
            .collect::<Vec<_>>(),
        [false, false, true]
    );
}

#[test]
fn a_creeping_car_is_measured_at_its_furthest_red_position() {
    let mut rec = recording();
    // Stops at -1.0 at tick 50, creeps 0.01 m per tick (0.1 m/s) to +0.5 by tick 200, then waits.
    rec.objects = vec![car("creeper", AgentClass::Vehicle, |t| {
        if t <= 50 {
            -1.0 - 0.8 * (50 - t) as f64
        } else if t <= 200 {
            -1.0 + 0.01 * (t - 50) as f64
        } else if t <= 250 {
            0.5
        } else {
            0.5 + (t - 250) as f64
        }
    })];
    let events = stop_events(&rec, &StopSettings::sind_evidence()).unwrap();
    assert_eq!(events.len(), 1);
    // The last red tick is 199: -1.0 + 1.49.
    assert!((events[0].position_m - 0.49).abs() < 1e-9);
    assert!((events[0].rest_position_m + 1.0).abs() < 1e-9);
}

#[test]
fn a_stop_on_green_is_not_at_red_and_a_car_that_never_moves_on_still_counts() {
    let mut rec = recording();
    rec.lights[0].changes = vec![(0, LightState::Green)];
    rec.objects.truncate(1);
    rec.objects.push(car("waits", AgentClass::Vehicle, |t| {
        -3.0 - 0.8 * (50 - t.min(50)) as f64
    }));
    let events = stop_events(&rec, &StopSettings::sind_evidence()).unwrap();
    assert_eq!(events.len(), 2);
    assert!(events.iter().all(|e| !e.at_red && e.red_end_tick.is_none()));
    assert!(events[0].connector_taken);
    assert!(!events[1].connector_taken);
    assert_eq!(events[1].move_off_tick, None);
    assert!(events[1].arrived);
    assert!((events[1].position_m + 3.0).abs() < 1e-9);
}

#[test]
fn invalid_settings_are_a_config_error() {
    let settings = StopSettings {
        min_stop_s: f64::NAN,
        ..StopSettings::sind_evidence()
    };
    let error = stop_events(&recording(), &settings).unwrap_err();
    assert!(error.to_string().contains("min_stop_s"), "{error}");
}

#[test]
fn the_ego_over_a_red_connector_at_t0_is_found_with_its_overshoot() {
    let rec = recording();
    let key = |t0: i64| FrameKey {
        id: format!("s{t0}"),
        t0_tick: t0,
        route: RouteKey {
            chain: vec![0, 1, 2],
            lanes: vec![0, 1, 2],
        },
        command: ztrs_scene::DrivingCommand::Straight,
    };
    // "past" waits with its bumper 0.4 m inside the red connector; the Pacifica's front bumper is put on
    // it.
    let scene = rec.cut(0, &key(100)).unwrap();
    let overlaps = ego_over_red_at_t0(&scene);
    assert_eq!(overlaps.len(), 1);
    assert_eq!(overlaps[0].connector_id, "c");
    assert_eq!(overlaps[0].first_red_frame, 0);
    assert!((overlaps[0].front_bumper_past_start_m - 0.4).abs() < 1e-9);
    // "before" waits 2 m short of it.
    assert!(ego_over_red_at_t0(&rec.cut(1, &key(100)).unwrap()).is_empty());
    // On green nothing is red.
    assert!(ego_over_red_at_t0(&rec.cut(0, &key(GREEN_AT)).unwrap()).is_empty());
    // Green first, red from frame 10 on: the overlap is found with its first red frame.
    let mut rec = rec;
    rec.lights[0].changes = vec![(0, LightState::Green), (110, LightState::Red)];
    let overlaps = ego_over_red_at_t0(&rec.cut(0, &key(100)).unwrap());
    assert_eq!(overlaps.len(), 1);
    assert_eq!(overlaps[0].first_red_frame, 10);
}
