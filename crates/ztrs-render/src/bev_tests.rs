//! Tests of the BEV raster on the synthetic road scene.

#![allow(clippy::unwrap_used)]

use super::*;
use crate::config::SensorConfig;
use std::f64::consts::FRAC_PI_2;
use ztrs_scene::PastBox;
use ztrs_scene::synthetic::{self, ROAD_HEADING, agent, at, lane, polygon, rect, road_scene};
use ztrs_scene::{AgentClass, LightState, Map, TimedEgoState, box_corners};

fn config() -> BevConfig {
    SensorConfig::cpu_default().bev
}

fn channel(config: &BevConfig, c: BevChannel) -> usize {
    config.channels.iter().position(|&x| x == c).unwrap()
}

/// The ego-frame (forward, left) metres of cell `(row, col)`'s centre.
fn centre(config: &BevConfig, row: usize, col: usize) -> (f64, f64) {
    let m = config.metres_per_px;
    (
        config.ahead_m - (row as f64 + 0.5) * m,
        (f64::from(config.width_px) / 2.0 - col as f64 - 0.5) * m,
    )
}

/// The cell whose centre is nearest to ego-frame (forward, left).
fn cell(config: &BevConfig, forward: f64, left: f64) -> (usize, usize) {
    let m = config.metres_per_px;
    let row = ((config.ahead_m - forward) / m).floor() as usize;
    let col = (f64::from(config.width_px) / 2.0 - left / m).floor() as usize;
    (row, col)
}

fn value(frame: &SensorFrame, c: BevChannel, forward: f64, left: f64) -> u8 {
    let config = config();
    let (row, col) = cell(&config, forward, left);
    frame.get(channel(&config, c), row, col).unwrap()
}

/// Checks that channel `c` is 255 exactly on the cells whose centre lies in the ego-frame rectangle
/// (forward in `f0..f1`, left in `l0..l1`), 0 elsewhere (cells within 1 mm of an edge are not checked).
fn assert_rectangle(frame: &SensorFrame, c: BevChannel, f0: f64, f1: f64, l0: f64, l1: f64) {
    let config = config();
    let plane = frame.plane(channel(&config, c));
    let w = config.width_px as usize;
    let mut inside = 0;
    for row in 0..config.height_px as usize {
        for col in 0..w {
            let (f, l) = centre(&config, row, col);
            let near = |x: f64, a: f64, b: f64| (x - a).abs() < 1e-3 || (x - b).abs() < 1e-3;
            if near(f, f0, f1) || near(l, l0, l1) {
                continue;
            }
            let expected = f > f0 && f < f1 && l > l0 && l < l1;
            inside += usize::from(expected);
            assert_eq!(
                plane[row * w + col],
                if expected { 255 } else { 0 },
                "{c:?} at row {row}, col {col} (forward {f:.2}, left {l:.2})"
            );
        }
    }
    assert!(inside > 0, "the rectangle covers no cell centre");
}

fn render(scene: &Scene) -> SensorFrame {
    render_bev(scene, &[], &config()).unwrap()
}

/// The road scene with the ego `s` metres along the road (current pose only).
fn scene_at(s: f64) -> Scene {
    let mut scene = road_scene();
    scene.ego.current = synthetic::ego_state(s);
    scene
}

#[test]
fn the_frame_has_the_configured_shape_and_is_deterministic() {
    let scene = road_scene();
    let a = render(&scene);
    assert_eq!(a.shape(), [10, 64, 64]);
    assert_eq!(a.config, FrameConfig::Bev(config()));
    assert_eq!(render(&scene).data, a.data);
    let from_threads: Vec<Vec<u8>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(|| render(&scene).data)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for data in from_threads {
        assert_eq!(data, a.data);
    }
    // A fresh copy of the map (another allocation, so another cache entry) gives the same bytes.
    let mut copy = scene.clone();
    copy.map = Arc::new((*scene.map).clone());
    assert_eq!(render(&copy).data, a.data);
}

#[test]
fn a_map_changed_in_place_is_drawn_as_changed() {
    // The per-thread map index must not outlive a change made through `Arc::make_mut` (the only way to
    // change a map this thread has rendered while nobody else holds it).
    let mut scene = road_scene();
    let before = render(&scene);
    assert_eq!(value(&before, BevChannel::Drivable, 0.0, 0.0), 255);
    let map = Arc::make_mut(&mut scene.map);
    map.polygons.retain(|p| p.id != "rb");
    map.polygons.push(polygon(
        "far",
        MapLayer::Roadblock,
        rect(500.0, 600.0, 0.0, 5.0),
        vec![],
    ));
    let after = render(&scene);
    assert_eq!(value(&after, BevChannel::Drivable, 0.0, 0.0), 0);
    assert_eq!(value(&after, BevChannel::Route, 0.0, 0.0), 255);
    // Rendering many maps in turn (more than the cache holds) changes nothing either.
    let maps: Vec<Scene> = (0..10).map(|_| road_scene()).collect();
    for s in maps.iter().chain(&maps) {
        assert_eq!(render(s).data, before.data);
    }
}

#[test]
fn an_agent_straight_ahead_is_in_the_centre_columns_at_its_distance() {
    let mut scene = road_scene();
    // The ego is on the right lane (d = -1.75); a 4 m x 2 m car 10 m ahead of the rear axle.
    scene.agents = vec![agent(
        "ahead",
        AgentClass::Vehicle,
        10.0,
        -1.75,
        0.0,
        (4.0, 2.0),
    )];
    let frame = render(&scene);
    assert_rectangle(&frame, BevChannel::Agents, 8.0, 12.0, -1.0, 1.0);
    // From the config: rows with centres 8..12 m ahead, the two columns either side of the centre.
    let config = config();
    let plane = frame.plane(channel(&config, BevChannel::Agents));
    let lit: Vec<(usize, usize)> = (0..64 * 64)
        .filter(|&i| plane[i] == 255)
        .map(|i| (i / 64, i % 64))
        .collect();
    let rows = |f: f64| (config.ahead_m - f) / config.metres_per_px - 0.5;
    let (r0, r1) = (rows(12.0).ceil() as usize, rows(8.0).floor() as usize);
    assert_eq!((r0, r1), (27, 31));
    let expected: Vec<(usize, usize)> = (r0..=r1).flat_map(|r| [(r, 31), (r, 32)]).collect();
    assert_eq!(lit, expected);
    // Agents absent at frame 0 are not drawn.
    scene.agents[0].frames[0] = None;
    assert!(
        render(&scene)
            .plane(channel(&config, BevChannel::Agents))
            .iter()
            .all(|&v| v == 0)
    );
}

#[test]
fn the_ego_box_is_around_the_rear_axle() {
    let frame = render(&road_scene());
    let v = scene_vehicle();
    let half = v.width / 2.0;
    assert_rectangle(
        &frame,
        BevChannel::Ego,
        -v.rear_length,
        v.front_length,
        -half,
        half,
    );
    let config = config();
    let plane = frame.plane(channel(&config, BevChannel::Ego));
    // Rows 37..=43 (centres 3.875 m ahead to 0.625 m behind), columns 30..=33 (1.125 m either side).
    for row in 0..64 {
        for col in 0..64 {
            let inside = (37..=43).contains(&row) && (30..=33).contains(&col);
            assert_eq!(plane[row * 64 + col] == 255, inside, "({row}, {col})");
        }
    }
}

fn scene_vehicle() -> ztrs_scene::VehicleParameters {
    road_scene().ego.vehicle
}

#[test]
fn drivable_is_the_road_and_the_car_park_without_its_hole() {
    let frame = render(&road_scene());
    let d = BevChannel::Drivable;
    // The roadblock: d in -3.5..3.5, i.e. left in -1.75..5.25 of the ego (d = -1.75).
    assert_eq!(value(&frame, d, 0.0, 0.0), 255);
    assert_eq!(value(&frame, d, 20.0, 4.5), 255);
    assert_eq!(value(&frame, d, -14.0, -1.2), 255);
    // Off the road.
    assert_eq!(value(&frame, d, 10.0, -5.0), 0);
    assert_eq!(value(&frame, d, 10.0, 8.0), 0);
    // The car park (s -30..-8, d 12..30, so left 13.75..31.75) and its hole (s -25..-13, d 17..25);
    // the raster reaches 16 m behind the rear axle.
    assert_eq!(value(&frame, d, -10.0, 15.0), 255);
    assert_eq!(value(&frame, d, -14.5, 22.0), 0);
    assert_eq!(value(&frame, d, -14.5, 16.0), 255);
    assert_eq!(value(&frame, d, -11.0, 22.0), 255);
    // The straight road edges: both at the expected rectangle within the raster's forward range.
    let config = config();
    let plane = frame.plane(channel(&config, d));
    for row in 0..64 {
        for col in 0..64 {
            let (f, l) = centre(&config, row, col);
            if (l - -1.75).abs() > 0.01 && (l - 5.25).abs() > 0.01 && l < 10.0 {
                assert_eq!(
                    plane[row * 64 + col] == 255,
                    l > -1.75 && l < 5.25,
                    "({f}, {l})"
                );
            }
        }
    }
}

#[test]
fn the_route_covers_the_route_lane_only() {
    let frame = render(&road_scene());
    // l_right (on the route): left -1.75..1.75; l_left: 1.75..5.25; the connector is beyond the top.
    assert_rectangle(&frame, BevChannel::Route, -100.0, 100.0, -1.75, 1.75);
    assert_eq!(value(&frame, BevChannel::Route, 10.0, 3.5), 0);
}

#[test]
fn centre_lines_are_one_cell_wide() {
    let frame = render(&road_scene());
    let config = config();
    let plane = frame.plane(channel(&config, BevChannel::Centerlines));
    // l_left's centre line is 3.5 m left of the ego: u = 32 - 3.5 / 0.75 = 27.33, column 27.
    // l_right's is under the ego: u = 32.0, column 31 or 32 (on the border).
    for row in 0..64 {
        let lit: Vec<usize> = (0..64).filter(|&c| plane[row * 64 + c] == 255).collect();
        assert!(lit.contains(&27), "row {row}: {lit:?}");
        assert!(lit.contains(&31) || lit.contains(&32), "row {row}: {lit:?}");
        assert!(
            lit.iter().all(|c| [27, 31, 32].contains(c)),
            "row {row}: {lit:?}"
        );
    }
}

#[test]
fn red_lights_cover_the_red_connector_only() {
    // The ego 20 m along the road: the connector c1 (s 35..50, right lane) is 15..30 m ahead.
    let scene = scene_at(20.0);
    let frame = render(&scene);
    assert_rectangle(&frame, BevChannel::RedLights, 15.0, 30.0, -1.75, 1.75);
    let red = channel(&config(), BevChannel::RedLights);
    let mut green = scene.clone();
    green.traffic_lights[0].states[0] = LightState::Green;
    assert!(render(&green).plane(red).iter().all(|&v| v == 0));
    // Red later (frame 1 on) is not red at t0.
    let mut later = green.clone();
    for s in &mut later.traffic_lights[0].states[1..] {
        *s = LightState::Red;
    }
    assert!(render(&later).plane(red).iter().all(|&v| v == 0));
    let mut unscorable = scene.clone();
    unscorable.source.lights_scorable = false;
    assert!(render(&unscorable).plane(red).iter().all(|&v| v == 0));
    // A light naming no connector polygon draws nothing.
    let mut unknown = scene.clone();
    unknown.traffic_lights[0].lane_connector_id = "nope".into();
    assert!(render(&unknown).plane(red).iter().all(|&v| v == 0));
}

#[test]
fn nothing_of_the_future_is_read() {
    for s in [0.0, 20.0] {
        let scene = scene_at(s);
        let past = vec![PastAgents::from_previous_frame(&scene, &scene)];
        let before = render_bev(&scene, &past, &config()).unwrap();
        let mut changed = scene.clone();
        for a in &mut changed.agents {
            for (k, f) in a.frames.iter_mut().enumerate().skip(1) {
                *f = (k % 2 == 0)
                    .then(|| agent("x", AgentClass::Vehicle, 1.0, 0.0, 0.0, (1.0, 1.0)).frames[0])
                    .flatten();
            }
        }
        for l in &mut changed.traffic_lights {
            for st in &mut l.states[1..] {
                *st = LightState::Green;
            }
        }
        changed.ego.recorded_future = Some(vec![TimedEgoState {
            t: 0.1,
            state: synthetic::ego_state(-30.0),
        }]);
        changed.reference_plan = Some(vec![synthetic::pose(5.0, 1.75); 40]);
        changed.ego.history.clear();
        changed.route.centerline.clear();
        assert_eq!(
            render_bev(&changed, &past, &config()).unwrap().data,
            before.data
        );
        changed.ego.recorded_future = None;
        changed.reference_plan = None;
        assert_eq!(
            render_bev(&changed, &past, &config()).unwrap().data,
            before.data
        );
    }
}

#[test]
fn a_past_box_is_drawn_in_its_channel_only() {
    let scene = road_scene();
    let plain = render(&scene);
    let c = box_corners(at(6.0, -1.75)[0], at(6.0, -1.75)[1], ROAD_HEADING, 4.0, 2.0);
    let past = |seconds| PastAgents {
        seconds_before_t0: seconds,
        boxes: vec![PastBox {
            id: "car".into(),
            class: AgentClass::Vehicle,
            corners: c,
        }],
    };
    let config = config();
    for (seconds, drawn, empty) in [
        (0.5, BevChannel::AgentsMinus05, BevChannel::AgentsMinus10),
        (1.0, BevChannel::AgentsMinus10, BevChannel::AgentsMinus05),
    ] {
        let frame = render_bev(&scene, &[past(seconds)], &config).unwrap();
        assert_rectangle(&frame, drawn, 4.0, 8.0, -1.0, 1.0);
        assert!(frame.plane(channel(&config, empty)).iter().all(|&v| v == 0));
        for (i, ch) in config.channels.iter().enumerate() {
            if *ch != drawn {
                assert_eq!(frame.plane(i), plain.plane(i), "{ch:?}");
            }
        }
    }
    // Without a matching entry the past channels are empty.
    for ch in [BevChannel::AgentsMinus05, BevChannel::AgentsMinus10] {
        assert!(plain.plane(channel(&config, ch)).iter().all(|&v| v == 0));
    }
    let frame = render_bev(&scene, &[past(1.5)], &config).unwrap();
    assert_eq!(frame.data, plain.data);
}

#[test]
fn lane_direction_follows_the_lanes() {
    let frame = render(&road_scene());
    let (cos, sin) = (BevChannel::LaneDirectionCos, BevChannel::LaneDirectionSin);
    for (f, l) in [(10.0, 0.0), (-14.0, 0.5), (25.0, 3.5)] {
        assert_eq!(value(&frame, cos, f, l), 255, "({f}, {l})");
        assert_eq!(value(&frame, sin, f, l), 128, "({f}, {l})");
    }
    // Off the lanes: 128 in both.
    assert_eq!(value(&frame, cos, 10.0, -5.0), 128);
    assert_eq!(value(&frame, sin, 10.0, -5.0), 128);

    // The ego turned 90° to the left: the lanes point to its right (sin = -1).
    let mut turned = road_scene();
    turned.ego.current.pose.heading += FRAC_PI_2;
    let frame = render(&turned);
    let (row, col) = cell(&config(), 0.0, -10.0);
    let config = config();
    assert_eq!(frame.get(channel(&config, cos), row, col), Some(128));
    assert_eq!(frame.get(channel(&config, sin), row, col), Some(1));

    // The left lane reversed: opposite direction there, (1, 128); the ego's lane unchanged.
    let mut reversed = road_scene();
    let map = Arc::make_mut(&mut reversed.map);
    map.lanes[1].centerline.reverse();
    let frame = render(&reversed);
    assert_eq!(value(&frame, cos, 10.0, 3.5), 1);
    assert_eq!(value(&frame, sin, 10.0, 3.5), 128);
    assert_eq!(value(&frame, cos, 10.0, 0.0), 255);

    // An opposite-direction lane laid over the ego's lane (listed first) does not win the overlap.
    let mut overlap = road_scene();
    let map = Arc::make_mut(&mut overlap.map);
    map.lanes.insert(0, lane("back", false, 35.0, -60.0, -1.75));
    map.polygons.push(polygon(
        "back",
        MapLayer::Lane,
        rect(-60.0, 35.0, -3.5, 0.0),
        vec![],
    ));
    let frame = render(&overlap);
    assert_eq!(value(&frame, cos, 10.0, 0.0), 255);
    // ... but does where it is alone.
    let mut alone = overlap.clone();
    Arc::make_mut(&mut alone.map)
        .lanes
        .retain(|l| l.id != "l_right");
    let frame = render(&alone);
    assert_eq!(value(&frame, cos, 10.0, 0.0), 1);
}

#[test]
fn bad_input_gives_errors_or_well_defined_frames() {
    let mut scene = road_scene();
    scene.ego.current.pose.x = f64::NAN;
    match render_bev(&scene, &[], &config()) {
        Err(Error::Scene { scene, field, .. }) => {
            assert_eq!(scene, "synthetic-road");
            assert_eq!(field, "ego.current.pose");
        }
        other => panic!("expected a scene error, got {other:?}"),
    }
    let mut scene = road_scene();
    scene.ego.current.pose.heading = f64::INFINITY;
    assert!(matches!(
        render_bev(&scene, &[], &config()),
        Err(Error::Scene { .. })
    ));

    let mut bad = config();
    bad.metres_per_px = 0.0;
    assert!(matches!(
        render_bev(&road_scene(), &[], &bad),
        Err(Error::Config { .. })
    ));
    bad = config();
    bad.channels.clear();
    assert!(matches!(
        render_bev(&road_scene(), &[], &bad),
        Err(Error::Config { .. })
    ));

    // An empty map: nothing of the map, agents and ego still drawn, lane direction neutral.
    let mut empty = road_scene();
    empty.map = Arc::new(Map::default());
    let frame = render(&empty);
    let config = config();
    for ch in [
        BevChannel::Drivable,
        BevChannel::Centerlines,
        BevChannel::Route,
        BevChannel::RedLights,
    ] {
        assert!(
            frame.plane(channel(&config, ch)).iter().all(|&v| v == 0),
            "{ch:?}"
        );
    }
    for ch in [BevChannel::LaneDirectionCos, BevChannel::LaneDirectionSin] {
        assert!(
            frame.plane(channel(&config, ch)).iter().all(|&v| v == 128),
            "{ch:?}"
        );
    }
    assert!(
        frame
            .plane(channel(&config, BevChannel::Ego))
            .contains(&255)
    );
    let mut nobody = empty.clone();
    nobody.agents.clear();
    assert!(
        render(&nobody)
            .plane(channel(&config, BevChannel::Agents))
            .iter()
            .all(|&v| v == 0)
    );

    // NaN points in polygons, lanes and agents are skipped.
    let mut nan = road_scene();
    let map = Arc::make_mut(&mut nan.map);
    map.polygons[0].exterior.insert(2, [f64::NAN, 1.0]);
    map.polygons[3].exterior[1] = [f64::INFINITY, f64::NAN];
    map.lanes[0].centerline[3] = [f64::NAN, f64::NAN];
    map.polygons.push(polygon(
        "junk",
        MapLayer::Roadblock,
        vec![[f64::NAN; 2]; 5],
        vec![],
    ));
    nan.agents[0].frames[0].as_mut().unwrap().x = f64::NAN;
    nan.agents[1].length = f64::NAN;
    let frame = render(&nan);
    assert_eq!(value(&frame, BevChannel::Drivable, 0.0, 0.0), 255);
    // l_right lost a corner: the triangle left still has a direction, the rest of the lane not.
    assert_eq!(
        value(&frame, BevChannel::LaneDirectionCos, -10.0, 1.25),
        255
    );
    assert_eq!(
        value(&frame, BevChannel::LaneDirectionCos, 10.0, -1.25),
        128
    );
    let agents = frame.plane(channel(&config, BevChannel::Agents));
    let (row, col) = cell(&config, 20.0, 0.0);
    assert_eq!(agents[row * 64 + col], 0);

    // Another config: a small, coarse, single-channel raster with the ego at the bottom.
    let small = BevConfig {
        height_px: 3,
        width_px: 5,
        metres_per_px: 2.0,
        ahead_m: 6.0,
        channels: vec![BevChannel::Ego],
    };
    let frame = render_bev(&road_scene(), &[], &small).unwrap();
    assert_eq!(frame.shape(), [1, 3, 5]);
    // Row centres 5, 3, 1 m ahead; column centres 4, 2, 0, -2, -4 m to the left.
    assert_eq!(
        frame.data,
        [0, 0, 0, 0, 0, 0, 0, 255, 0, 0, 0, 0, 255, 0, 0]
    );
}

/// The lane-direction planes by brute force: every lane in map order, every cell of its polygon, every
/// segment of its centre line; the largest cos wins, the first lane on a tie.
fn reference_direction(scene: &Scene, config: &BevConfig) -> (Vec<u8>, Vec<u8>) {
    let view = View::new(scene.ego.current.pose, config);
    let (w, h) = (config.width_px as usize, config.height_px as usize);
    let mut best: Vec<Option<(f64, f64)>> = vec![None; w * h];
    let mut filler = Filler::default();
    for lane in &scene.map.lanes {
        let Some(polygon) = scene.map.polygon(&lane.id) else {
            continue;
        };
        if !matches!(polygon.layer, MapLayer::Lane | MapLayer::LaneConnector) {
            continue;
        }
        let points: Vec<Px> = lane
            .centerline
            .iter()
            .map(|p| view.px(p))
            .filter(|q| q[0].is_finite() && q[1].is_finite())
            .collect();
        let segments: Vec<Segment> = points
            .windows(2)
            .filter_map(|ab| {
                let d = [ab[1][0] - ab[0][0], ab[1][1] - ab[0][1]];
                let len2 = d[0] * d[0] + d[1] * d[1];
                (len2 > 0.0).then(|| Segment {
                    a: ab[0],
                    d,
                    inv_len2: 1.0 / len2,
                    cos: -d[1] / len2.sqrt(),
                    sin: -d[0] / len2.sqrt(),
                })
            })
            .collect();
        if segments.is_empty() {
            continue;
        }
        let rings: Vec<Vec<Px>> = std::iter::once(&polygon.exterior)
            .chain(&polygon.holes)
            .map(|r| r.iter().map(|p| view.px(p)).collect())
            .collect();
        let mut cells = Vec::new();
        filler.spans(rings.iter().map(Vec::as_slice), w, h, |row, c0, c1| {
            cells.extend((c0..c1).map(|col| (row, col)));
        });
        for (row, col) in cells {
            let p = [col as f64 + 0.5, row as f64 + 0.5];
            let mut nearest = (f64::INFINITY, 0);
            for (i, s) in segments.iter().enumerate() {
                let d2 = s.distance2(p);
                if d2 < nearest.0 {
                    nearest = (d2, i);
                }
            }
            let s = &segments[nearest.1];
            let cell = &mut best[row * w + col];
            if cell.is_none_or(|(c, _)| s.cos > c) {
                *cell = Some((s.cos, s.sin));
            }
        }
    }
    let encode = |v: f64| (128.0 + 127.0 * v).round() as u8;
    (
        best.iter()
            .map(|b| b.map_or(128, |(c, _)| encode(c)))
            .collect(),
        best.iter()
            .map(|b| b.map_or(128, |(_, s)| encode(s)))
            .collect(),
    )
}

#[test]
fn lane_direction_matches_a_brute_force_reference() {
    let mut scenes = vec![road_scene(), big_scene(300, 150.0), big_scene(60, 80.0)];
    let mut turned = big_scene(200, 120.0);
    for k in 0..6 {
        turned.ego.current.pose.heading = 0.3 + 1.1 * f64::from(k);
        scenes.push(turned.clone());
    }
    let mut fine = config();
    fine.metres_per_px = 0.2;
    fine.ahead_m = 5.0;
    for (k, scene) in scenes.iter().enumerate() {
        for config in [config(), fine.clone()] {
            let frame = render_bev(scene, &[], &config).unwrap();
            let (cos, sin) = reference_direction(scene, &config);
            assert!(cos.iter().any(|&v| v != 128), "scene {k}: no lane drawn");
            assert_eq!(
                frame.plane(channel(&config, BevChannel::LaneDirectionCos)),
                cos,
                "scene {k}"
            );
            assert_eq!(
                frame.plane(channel(&config, BevChannel::LaneDirectionSin)),
                sin,
                "scene {k}"
            );
        }
    }
}

/// A map of many lanes: `n` lanes 60 m long (every other one curved) with points every metre, with roadblocks and
/// connectors, spread over a square of `side` metres around the road origin; used to time rendering.
fn big_scene(n: usize, side: f64) -> Scene {
    let mut scene = road_scene();
    let map = Arc::make_mut(&mut scene.map);
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        let (cx, cy) = ((next() - 0.5) * side, (next() - 0.5) * side);
        let h = next() * std::f64::consts::TAU;
        // Every other lane curves (radius 20 m or more).
        let k = if i % 2 == 0 {
            (next() - 0.5) * 0.1
        } else {
            0.0
        };
        let (s, c) = h.sin_cos();
        let p = |f: f64, l: f64| {
            let o = at(0.0, -1.75);
            // Along an arc of curvature k: the point f along it and l to its left.
            let (x, y, th) = if k.abs() < 1e-9 {
                (f, 0.0, 0.0)
            } else {
                ((k * f).sin() / k, (1.0 - (k * f).cos()) / k, k * f)
            };
            let (f, l) = (x - th.sin() * l, y + th.cos() * l);
            [o[0] + cx + c * f - s * l, o[1] + cy + s * f + c * l]
        };
        let line = |l: f64| {
            (0..=60)
                .map(|k| p(f64::from(k) - 30.0, l))
                .collect::<Vec<_>>()
        };
        let mut ring = line(-1.75);
        ring.extend(line(1.75).into_iter().rev());
        let id = format!("lane{i}");
        let mut l = lane(&id, i % 3 == 0, 0.0, 1.0, 0.0);
        l.centerline = line(0.0);
        map.lanes.push(l);
        let layer = if i % 3 == 0 {
            MapLayer::LaneConnector
        } else {
            MapLayer::Lane
        };
        map.polygons.push(polygon(&id, layer, ring.clone(), vec![]));
        map.polygons.push(polygon(
            &format!("rb{i}"),
            MapLayer::Roadblock,
            ring,
            vec![],
        ));
        if i % 3 == 0 {
            scene.traffic_lights.push(ztrs_scene::TrafficLight {
                lane_connector_id: id.clone(),
                states: vec![LightState::Red; 41],
            });
        }
        if i % 10 == 0 {
            scene.route.lane_ids.push(id);
        }
    }
    scene
}

fn time_per_frame(scene: &Scene, past: &[PastAgents], frames: u32) -> f64 {
    let config = config();
    let start = std::time::Instant::now();
    let mut sum = 0u64;
    for _ in 0..frames {
        let frame = render_bev(scene, past, &config).unwrap();
        sum += u64::from(frame.data[frame.data.len() / 2]);
    }
    std::hint::black_box(sum);
    start.elapsed().as_secs_f64() * 1e6 / f64::from(frames)
}

#[test]
#[ignore = "timing; run with --release -- --ignored --nocapture"]
fn timing() {
    let scene = road_scene();
    let past = vec![
        PastAgents::from_previous_frame(&scene, &scene),
        PastAgents {
            seconds_before_t0: 1.0,
            ..PastAgents::from_previous_frame(&scene, &scene)
        },
    ];
    let us = time_per_frame(&scene, &past, 20_000);
    println!(
        "road_scene, 64x64, 10 channels: {us:.1} µs per frame ({:.0} frames/s)",
        1e6 / us
    );
    for (n, side) in [(3000, 3000.0), (3000, 300.0), (600, 100.0)] {
        let big = big_scene(n, side);
        let us = time_per_frame(&big, &past, 2_000);
        println!(
            "{n} lanes (+{n} roadblocks) over {side} m, 64x64, 10 channels: {us:.1} µs per frame ({:.0} frames/s)",
            1e6 / us
        );
    }
}

#[test]
#[ignore = "timing per channel"]
fn timing_per_channel() {
    let scene = road_scene();
    let big = big_scene(600, 100.0);
    for ch in config().channels {
        let mut c = config();
        c.channels = vec![ch];
        for (name, s) in [("road", &scene), ("dense", &big)] {
            let n = 500;
            let start = std::time::Instant::now();
            for _ in 0..n {
                std::hint::black_box(render_bev(s, &[], &c).unwrap());
            }
            println!(
                "{name} {ch:?}: {:.1} µs",
                start.elapsed().as_secs_f64() * 1e6 / f64::from(n)
            );
        }
    }
}
