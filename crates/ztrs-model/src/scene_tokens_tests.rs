//! Tests of the scene tokens: the ego frame, the padding, no future, the past.

#![allow(clippy::unwrap_used)]

use super::*;
use std::sync::Arc;
use ztrs_scene::synthetic::road_scene;
use ztrs_scene::{PastBox, Scene};

fn config() -> SceneInputConfig {
    SceneInputConfig {
        agents: 6,
        agent_range_m: 60.0,
        map_chunks: 60,
        chunk_points: 5,
        chunk_spacing_m: 3.0,
        map_range_m: 40.0,
        boundaries: true,
        position_scale_m: 40.0,
        speed_scale_mps: 15.0,
        size_scale_m: 10.0,
        encoder_layers: 1,
    }
}

fn rows(scene: &Scene, past: &[PastAgents], config: &SceneInputConfig) -> Vec<f32> {
    let mut out = Vec::new();
    write_scene_tokens(scene, past, config, &mut out);
    out
}

/// The past of the synthetic scene: every agent 0.5 s and 1.0 s back along its velocity.
fn past_of(scene: &Scene) -> Vec<PastAgents> {
    [0.5, 1.0]
        .into_iter()
        .map(|seconds| PastAgents {
            seconds_before_t0: seconds,
            boxes: scene
                .agents
                .iter()
                .filter_map(|a| {
                    let s = a.frames[0]?;
                    Some(PastBox {
                        id: a.id.clone(),
                        class: a.class,
                        corners: ztrs_scene::box_corners(
                            s.x - s.vx * seconds,
                            s.y - s.vy * seconds,
                            s.heading,
                            a.length,
                            a.width,
                        ),
                    })
                })
                .collect(),
        })
        .collect()
}

/// `scene` and `past` moved rigidly: turned by `angle` about the world origin, then shifted.
fn moved(scene: &Scene, past: &[PastAgents], angle: f64, shift: Point) -> (Scene, Vec<PastAgents>) {
    let (s, c) = angle.sin_cos();
    let point = |p: Point| {
        [
            c * p[0] - s * p[1] + shift[0],
            s * p[0] + c * p[1] + shift[1],
        ]
    };
    let vector = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
    let pose = |p: &Pose| {
        let q = point([p.x, p.y]);
        Pose::new(q[0], q[1], p.heading + angle)
    };
    let line = |l: &[Point]| l.iter().map(|&p| point(p)).collect::<Vec<_>>();
    let mut out = scene.clone();
    let mut map = (*scene.map).clone();
    for lane in &mut map.lanes {
        lane.centerline = line(&lane.centerline);
        lane.left_boundary = line(&lane.left_boundary);
        lane.right_boundary = line(&lane.right_boundary);
    }
    for stop in &mut map.stop_lines {
        stop.start = point(stop.start);
        stop.end = point(stop.end);
    }
    for polygon in &mut map.polygons {
        polygon.exterior = line(&polygon.exterior);
    }
    out.map = Arc::new(map);
    out.route.centerline = line(&scene.route.centerline);
    out.ego.current.pose = pose(&scene.ego.current.pose);
    for agent in &mut out.agents {
        for state in agent.frames.iter_mut().flatten() {
            let q = point([state.x, state.y]);
            let (vx, vy) = vector(state.vx, state.vy);
            *state = ztrs_scene::AgentState {
                x: q[0],
                y: q[1],
                heading: state.heading + angle,
                vx,
                vy,
            };
        }
    }
    let past = past
        .iter()
        .map(|p| PastAgents {
            seconds_before_t0: p.seconds_before_t0,
            boxes: p
                .boxes
                .iter()
                .map(|b| PastBox {
                    corners: b.corners.map(point),
                    ..b.clone()
                })
                .collect(),
        })
        .collect();
    (out, past)
}

#[test]
fn the_synthetic_road_gives_its_agents_and_map_nearest_first() {
    let scene = road_scene();
    let config = config();
    let tokens = scene_tokens(&scene, &[], &config);
    let kinds: Vec<TokenKind> = tokens.iter().map(|t| t.kind).collect();
    // The four objects, nearest first: the walker at 10 m (and 6 m left), the bicycle 15 m behind, the
    // car 20 m ahead, the cone 30 m ahead (a static object).
    assert_eq!(
        kinds[..4],
        [
            TokenKind::Agent,
            TokenKind::Agent,
            TokenKind::Agent,
            TokenKind::Static
        ]
    );
    let car = &tokens[2];
    // 20 m straight ahead in the ego frame, at 3 m/s along the road, 4.5 x 1.9 m.
    assert!((car.values[0] - 0.5).abs() < 1e-5, "{:?}", car.values);
    assert!(car.values[1].abs() < 1e-5);
    assert!((car.values[2] - 1.0).abs() < 1e-6 && car.values[3].abs() < 1e-6);
    assert!((car.values[4] - 0.2).abs() < 1e-5 && car.values[5].abs() < 1e-5);
    assert!((car.values[6] - 0.45).abs() < 1e-6 && (car.values[7] - 0.19).abs() < 1e-6);
    // No past given: both history steps marked unseen.
    assert_eq!(car.values[10..], [0.0; 6]);
    // The pedestrian and the bicycle flags.
    assert_eq!(tokens[0].values[8..10], [1.0, 0.0]);
    assert_eq!(tokens[1].values[8..10], [0.0, 1.0]);
    // The map: every kind present, the red connector's chunks carry red, the route lane its flag.
    let map = &tokens[4..];
    assert!(
        map.len() > 20 && map.len() <= config.map_chunks,
        "{}",
        map.len()
    );
    assert!(map.iter().all(|t| t.points.len() == config.chunk_points));
    let p = config.chunk_points;
    let red: Vec<&Token> = map
        .iter()
        .filter(|t| t.light == Some(LightState::Red))
        .collect();
    assert!(!red.is_empty());
    assert!(
        red.iter()
            .all(|t| t.values[2 * p + 2] == 1.0 && t.values[2 * p + 1] == 1.0)
    );
    assert!(map.iter().any(|t| t.kind == TokenKind::Boundary));
    assert!(
        map.iter()
            .any(|t| t.kind == TokenKind::StopLine && t.on_route)
    );
    assert!(
        map.iter()
            .any(|t| t.kind == TokenKind::Centreline && !t.on_route)
    );
    // Nearest first within each group.
    let nearest = |t: &Token| {
        t.points
            .iter()
            .map(|q| q[0].hypot(q[1]))
            .fold(f64::INFINITY, f64::min)
    };
    assert!(
        map.windows(2)
            .all(|w| nearest(&w[0]) <= nearest(&w[1]) + 1e-9)
    );
    assert!(map.iter().all(|t| nearest(t) <= config.map_range_m));
}

#[test]
fn rows_are_k_plus_m_the_real_first_then_zero_padding() {
    let scene = road_scene();
    let mut config = config();
    config.map_chunks = 200; // more than the map has within range
    let layout = SceneLayout::new(&config);
    let out = rows(&scene, &[], &config);
    assert_eq!(out.len(), layout.tokens() * layout.row_width());
    let real = scene_tokens(&scene, &[], &config).len();
    assert!(real < layout.tokens());
    for (i, row) in out.chunks(layout.row_width()).enumerate() {
        let flag = row[layout.row_width() - 1];
        if i < real {
            assert_eq!(flag, 1.0);
            assert_eq!(row[..TYPES].iter().sum::<f32>(), 1.0, "one type");
        } else {
            assert!(row.iter().all(|&v| v == 0.0), "padding row {i}");
        }
    }
}

#[test]
fn a_rigid_motion_of_the_whole_scene_changes_no_token() {
    let scene = road_scene();
    let past = past_of(&scene);
    let config = config();
    let before = rows(&scene, &past, &config);
    for (angle, shift) in [(1.1, [-350.0, 2_000.0]), (-2.7, [1.0e5, -4.0e4])] {
        let (scene2, past2) = moved(&scene, &past, angle, shift);
        let after = rows(&scene2, &past2, &config);
        assert_eq!(before.len(), after.len());
        for (k, (a, b)) in before.iter().zip(&after).enumerate() {
            assert!(
                (a - b).abs() < 2e-5,
                "value {k}: {a} vs {b} (angle {angle})"
            );
        }
    }
}

#[test]
fn nothing_after_t0_reaches_the_tokens() {
    let scene = road_scene();
    let past = past_of(&scene);
    let config = config();
    let before = rows(&scene, &past, &config);
    let mut future = scene.clone();
    for agent in &mut future.agents {
        for state in agent.frames.iter_mut().skip(1).flatten() {
            state.x += 30.0;
            state.vy = -9.0;
            state.heading += 1.0;
        }
        if let Some(last) = agent.frames.last_mut() {
            *last = None;
        }
    }
    for light in &mut future.traffic_lights {
        for state in light.states.iter_mut().skip(1) {
            *state = LightState::Green;
        }
    }
    future.ego.recorded_future = None;
    future.reference_plan = None;
    assert_eq!(rows(&future, &past, &config), before);
}

#[test]
fn the_past_gives_each_agent_its_displacement_per_second() {
    let scene = road_scene();
    let config = config();
    let tokens = scene_tokens(&scene, &past_of(&scene), &config);
    let car = tokens.iter().find(|t| t.values[0] > 0.4).unwrap();
    // Moving 3 m/s straight ahead: 0.2 of the speed scale over both steps, both seen.
    for step in 0..2 {
        let v = &car.values[10 + 3 * step..13 + 3 * step];
        assert!((v[0] - 0.2).abs() < 1e-5 && v[1].abs() < 1e-5, "{v:?}");
        assert_eq!(v[2], 1.0);
    }
    // Lights not scorable: the connector's light is unknown.
    let mut unscorable = scene.clone();
    unscorable.source.lights_scorable = false;
    let tokens = scene_tokens(&unscorable, &[], &config);
    assert!(tokens.iter().all(|t| t.light != Some(LightState::Red)));
    assert!(tokens.iter().any(|t| t.light == Some(LightState::Unknown)));
}
