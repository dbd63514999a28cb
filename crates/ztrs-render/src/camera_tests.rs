//! Tests of the camera on `ztrs_scene::synthetic::road_scene`.
#![allow(clippy::unwrap_used)]

use super::*;
use crate::config::{CameraView, SensorConfig};
use std::sync::Arc;
use ztrs_scene::synthetic::{agent, road_scene};
use ztrs_scene::{AgentClass, LightState, Map, MapLayer, Pose, Scene};

fn default_config() -> CameraConfig {
    SensorConfig::cpu_default().camera
}

fn paper_config() -> CameraConfig {
    CameraConfig {
        height_px: 512,
        views: [(60.0, 683), (0.0, 682), (-60.0, 683)]
            .iter()
            .map(|&(yaw_deg, width_px)| CameraView {
                yaw_deg,
                hfov_deg: 60.0,
                width_px,
            })
            .collect(),
        ..default_config()
    }
}

/// The material drawn at a pixel (identified by its colour in the palette).
fn material_at(frame: &SensorFrame, row: usize, col: usize) -> usize {
    let rgb = [0, 1, 2].map(|c| frame.get(c, row, col).unwrap());
    static BY_COLOUR: std::sync::OnceLock<std::collections::HashMap<[u8; 3], usize>> =
        std::sync::OnceLock::new();
    let by_colour = BY_COLOUR.get_or_init(|| {
        let mut map = std::collections::HashMap::new();
        for (k, c) in palette().into_iter().enumerate() {
            map.entry(c).or_insert(k / FOG_LEVELS);
        }
        map
    });
    *by_colour
        .get(&rgb)
        .unwrap_or_else(|| panic!("colour {rgb:?} at ({row}, {col}) is not in the palette"))
}

/// The agent class index (vehicle 0, pedestrian 1, bicycle 2, static 3) drawn at a pixel, if any.
fn class_at(frame: &SensorFrame, row: usize, col: usize) -> Option<usize> {
    class_of(material_at(frame, row, col))
}

fn count(frame: &SensorFrame, cols: std::ops::Range<usize>, pred: impl Fn(usize) -> bool) -> usize {
    let mut n = 0;
    for row in 0..frame.height as usize {
        for col in cols.clone() {
            n += usize::from(pred(material_at(frame, row, col)));
        }
    }
    n
}

/// The agent class index of a material, if it is an agent's.
fn class_of(m: usize) -> Option<usize> {
    (m >= usize::from(mat::AGENT)).then(|| (m - usize::from(mat::AGENT)) / 5)
}

fn is_agent(m: usize) -> bool {
    m >= usize::from(mat::AGENT)
}

#[test]
fn palette_colours_identify_their_material() {
    let p = palette();
    assert_eq!(p.len(), mat::COUNT * FOG_LEVELS);
    for (k, c) in p.iter().enumerate() {
        let first = p.iter().position(|x| x == c).unwrap();
        assert_eq!(
            first / FOG_LEVELS,
            k / FOG_LEVELS,
            "{c:?} is shared by two materials"
        );
    }
}

#[test]
fn renders_the_same_bytes_every_time_and_on_every_thread() {
    let scene = road_scene();
    let renderer = CameraRenderer::new(&default_config()).unwrap();
    let a = renderer.render(&scene).unwrap();
    assert_eq!(a.shape(), [3, 64, 256]);
    assert!(matches!(a.config, FrameConfig::Camera(_)));
    assert_eq!(renderer.render(&scene).unwrap().data, a.data);
    // A fresh renderer (nothing cached) draws the same.
    assert_eq!(
        render_camera(&scene, &default_config()).unwrap().data,
        a.data
    );
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|_| s.spawn(|| renderer.render(&scene).unwrap().data))
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), a.data);
        }
    });
}

#[test]
fn an_agent_straight_ahead_is_in_the_centre_columns() {
    let mut scene = road_scene();
    scene.agents = vec![agent(
        "car",
        AgentClass::Vehicle,
        15.0,
        -1.75,
        0.0,
        (4.5, 1.9),
    )];
    let frame = render_camera(&scene, &default_config()).unwrap();
    let centre = count(&frame, 120..136, |m| class_of(m) == Some(0));
    assert!(centre > 50, "{centre} vehicle pixels in the centre columns");
    assert_eq!(count(&frame, 0..32, is_agent), 0);
    assert_eq!(count(&frame, 224..256, is_agent), 0);
    // Its class colour, top face or shaded faces.
    assert_eq!(class_at(&frame, 30, 128), Some(0));
}

#[test]
fn a_near_box_hides_a_far_one() {
    let mut scene = road_scene();
    let near = agent("near", AgentClass::Vehicle, 10.0, -1.75, 0.0, (4.5, 1.9));
    let far = agent("far", AgentClass::Bicycle, 25.0, -1.75, 0.0, (1.8, 0.7));
    let config = default_config();
    // The far one first and last in the list: the depth buffer decides, not the order.
    for agents in [
        vec![far.clone(), near.clone()],
        vec![near.clone(), far.clone()],
    ] {
        scene.agents = agents;
        let both = render_camera(&scene, &config).unwrap();
        scene.agents = vec![far.clone()];
        let alone = render_camera(&scene, &config).unwrap();
        let rows: Vec<usize> = (0..64)
            .filter(|&r| class_at(&alone, r, 128) == Some(2))
            .collect();
        assert!(!rows.is_empty(), "the far bicycle is visible alone");
        for &r in &rows {
            assert_eq!(class_at(&both, r, 128), Some(0), "row {r}: the near car");
        }
        assert_eq!(count(&both, 0..256, |m| class_of(m) == Some(2)), 0);
    }
}

#[test]
fn lights_are_coloured_by_their_state_at_frame_0() {
    let mut scene = road_scene();
    scene.agents.clear();
    let config = default_config();
    let red = render_camera(&scene, &config).unwrap();
    let n_red = count(&red, 0..256, |m| m == usize::from(mat::LIGHT_RED));
    assert!(n_red > 0, "red marker pixels");
    // The marker is ahead, on the ego's lane (connector c1 starts 35 m ahead).
    let cols: Vec<usize> = (0..256)
        .filter(|&c| (0..64).any(|r| material_at(&red, r, c) == usize::from(mat::LIGHT_RED)))
        .collect();
    assert!(cols.iter().all(|&c| (118..138).contains(&c)), "{cols:?}");

    scene.traffic_lights[0].states = vec![LightState::Green; ztrs_scene::NUM_FRAMES];
    let green = render_camera(&scene, &config).unwrap();
    assert_eq!(
        count(&green, 0..256, |m| m == usize::from(mat::LIGHT_RED)),
        0
    );
    assert_eq!(
        count(&green, 0..256, |m| m == usize::from(mat::LIGHT_GREEN)),
        n_red
    );

    // Only frame 0 counts.
    scene.traffic_lights[0].states[0] = LightState::Red;
    let red_again = render_camera(&scene, &config).unwrap();
    assert_eq!(red_again.data, red.data);

    // Lights that are not scorable are unknown (grey).
    scene.source.lights_scorable = false;
    let grey = render_camera(&scene, &config).unwrap();
    assert_eq!(
        count(&grey, 0..256, |m| m == usize::from(mat::LIGHT_UNKNOWN)),
        n_red
    );
}

#[test]
fn sky_is_above_the_horizon_and_the_road_below() {
    let scene = road_scene();
    for pitch in [0.0, 2.5, 5.0, 10.0] {
        let config = CameraConfig {
            pitch_deg: pitch,
            ..default_config()
        };
        let frame = render_camera(&scene, &config).unwrap();
        for col in 0..256 {
            let m = material_at(&frame, 0, col);
            assert!(
                m == usize::from(mat::SKY) || is_agent(m),
                "pitch {pitch}, col {col}: {m}"
            );
        }
        let bottom = 63;
        let route = (100..156)
            .filter(|&c| material_at(&frame, bottom, c) == usize::from(mat::ROUTE))
            .count();
        assert!(
            route > 20,
            "pitch {pitch}: {route} route pixels in the bottom row"
        );
        assert!(count(&frame, 0..256, |m| m == usize::from(mat::DRIVABLE)) > 0);
        for col in 0..256 {
            assert_ne!(material_at(&frame, bottom, col), usize::from(mat::SKY));
        }
    }
    // Looking up: more sky; the haze band lies between sky and ground.
    let frame = render_camera(&scene, &default_config()).unwrap();
    let haze = count(&frame, 0..256, |m| m == usize::from(mat::HAZE));
    assert!(haze > 0);
}

#[test]
fn paints_lines_and_the_stop_line() {
    let mut scene = road_scene();
    scene.agents.clear();
    let frame = render_camera(&scene, &default_config()).unwrap();
    for m in [mat::BOUNDARY, mat::CENTRE, mat::STOP, mat::OFFROAD] {
        assert!(
            count(&frame, 0..256, |x| x == usize::from(m)) > 0,
            "material {m}"
        );
    }
}

#[test]
fn the_future_is_never_read() {
    let mut scene = road_scene();
    let renderer = CameraRenderer::new(&default_config()).unwrap();
    let before = renderer.render(&scene).unwrap();
    for a in &mut scene.agents {
        for f in a.frames.iter_mut().skip(1) {
            *f = f.map(|mut s| {
                s.x += 3.0;
                s.y -= 7.0;
                s.heading += 1.0;
                s
            });
        }
    }
    scene.ego.recorded_future = Some(vec![]);
    scene.reference_plan = Some(vec![Pose::new(0.0, 0.0, 0.0)]);
    for light in &mut scene.traffic_lights {
        for s in light.states.iter_mut().skip(1) {
            *s = LightState::Green;
        }
    }
    assert_eq!(renderer.render(&scene).unwrap().data, before.data);
    scene.ego.recorded_future = None;
    scene.reference_plan = None;
    assert_eq!(renderer.render(&scene).unwrap().data, before.data);
}

#[test]
fn the_paper_layout_renders() {
    let scene = road_scene();
    let frame = render_camera(&scene, &paper_config()).unwrap();
    assert_eq!(frame.shape(), [3, 512, 2048]);
    // The car 20 m ahead is in the middle view; the sky is at the top of every view.
    assert!(count(&frame, 683..1365, |m| class_of(m) == Some(0)) > 100);
    for col in [0, 700, 2047] {
        assert_eq!(material_at(&frame, 0, col), usize::from(mat::SKY));
    }
}

#[test]
fn an_empty_map_gives_sky_and_off_road() {
    let mut scene = road_scene();
    scene.map = Arc::new(Map::default());
    scene.agents.clear();
    scene.traffic_lights.clear();
    let frame = render_camera(&scene, &default_config()).unwrap();
    let allowed = [mat::SKY, mat::HAZE, mat::OFFROAD].map(usize::from);
    assert_eq!(count(&frame, 0..256, |m| !allowed.contains(&m)), 0);
    assert!(count(&frame, 0..256, |m| m == usize::from(mat::OFFROAD)) > 0);
}

#[test]
fn bad_input_is_skipped_or_named() {
    let config = default_config();
    let mut scene = road_scene();
    let clean = render_camera(&scene, &config).unwrap();
    let mut bad = agent("nan", AgentClass::Vehicle, 12.0, -1.75, 0.0, (4.5, 1.9));
    bad.frames[0] = bad.frames[0].map(|mut s| {
        s.x = f64::NAN;
        s
    });
    let mut gone = agent("gone", AgentClass::Vehicle, 12.0, -1.75, 0.0, (4.5, 1.9));
    gone.frames[0] = None;
    let mut wide = agent(
        "wide",
        AgentClass::Vehicle,
        12.0,
        -1.75,
        0.0,
        (4.5, f64::NAN),
    );
    wide.width = f64::NAN;
    scene.agents.extend([bad, gone, wide]);
    let mut map = (*scene.map).clone();
    map.polygons[0].exterior.push([f64::NAN, 1.0]);
    map.lanes[0].left_boundary.push([f64::INFINITY, 0.0]);

    scene.map = Arc::new(map);
    assert_eq!(render_camera(&scene, &config).unwrap().data, clean.data);

    // A point far out (finite): a piece of a billion kilometres (not dashed) still renders, quickly.
    let mut map = (*scene.map).clone();
    let mut far = ztrs_scene::synthetic::lane("far", false, 500.0, 600.0, -100.0);
    far.centerline.push([1.0e12, 1.0e12]);
    far.left_boundary.push([1.0e12, 1.0e12]);
    map.lanes.push(far);
    map.polygons[0].exterior.push([-1.0e12, 3.0e12]);
    let mut far_scene = scene.clone();
    far_scene.map = Arc::new(map);
    assert_eq!(
        render_camera(&far_scene, &config).unwrap().shape(),
        clean.shape()
    );

    scene.ego.current.pose.heading = f64::NAN;
    match render_camera(&scene, &config) {
        Err(Error::Scene {
            scene: id, field, ..
        }) => {
            assert_eq!(id, "synthetic-road");
            assert_eq!(field, "ego.current.pose");
        }
        other => panic!("expected a scene error, got {other:?}"),
    }
}

#[test]
fn bad_configs_are_refused() {
    for edit in [
        |c: &mut CameraConfig| c.pitch_deg = 90.0,
        |c: &mut CameraConfig| c.pitch_deg = f64::NAN,
        |c: &mut CameraConfig| c.views[0].hfov_deg = 0.0,
        |c: &mut CameraConfig| c.views[0].hfov_deg = 175.0,
        |c: &mut CameraConfig| c.views.clear(),
    ] {
        let mut config = default_config();
        edit(&mut config);
        assert!(matches!(
            CameraRenderer::new(&config),
            Err(Error::Config { .. })
        ));
    }
}

#[test]
fn a_map_changed_in_place_is_drawn_anew() {
    let mut scene = road_scene();
    let renderer = CameraRenderer::new(&default_config()).unwrap();
    let before = renderer.render(&scene).unwrap();
    Arc::make_mut(&mut scene.map).polygons.clear();
    let after = renderer.render(&scene).unwrap();
    assert_ne!(after.data, before.data);
    assert_eq!(
        after.data,
        render_camera(&scene, &default_config()).unwrap().data
    );
}

#[test]
fn holes_are_not_drivable() {
    // The ego looks along the car park (s -30..-8, d 12..30) through its hole (s -25..-13, d 17..25).
    let mut scene = road_scene();
    scene.ego.current.pose = ztrs_scene::synthetic::pose(-40.0, 21.0);
    scene.agents.clear();
    let frame = render_camera(&scene, &default_config()).unwrap();
    let mut seen = Vec::new();
    for row in (0..64).rev() {
        let m = material_at(&frame, row, 128);
        if seen.last() != Some(&m) {
            seen.push(m);
        }
    }
    let [off, drv] = [mat::OFFROAD, mat::DRIVABLE].map(usize::from);
    let at = seen.iter().position(|&m| m == drv).unwrap();
    assert_eq!(
        &seen[at - 1..at + 4],
        &[off, drv, off, drv, off],
        "{seen:?}"
    );
}

#[test]
fn a_car_beside_the_ego_is_in_the_left_view_of_the_paper_layout() {
    let mut scene = road_scene();
    scene.agents = vec![agent(
        "beside",
        AgentClass::Vehicle,
        0.0,
        1.75,
        0.0,
        (4.5, 1.9),
    )];
    let frame = render_camera(&scene, &paper_config()).unwrap();
    assert!(count(&frame, 0..683, |m| class_of(m) == Some(0)) > 1000);
    assert_eq!(count(&frame, 683..2048, |m| class_of(m) == Some(0)), 0);
}

#[test]
fn odd_rigs_and_boxes_around_the_camera_do_not_panic() {
    let mut scene = road_scene();
    // Boxes on, around and behind the camera, huge and tiny.
    scene.agents.extend([
        agent("on", AgentClass::Vehicle, 1.6, -1.75, 0.0, (4.5, 1.9)),
        agent("huge", AgentClass::Barrier, 5.0, -1.75, 0.0, (1.0e4, 1.0e4)),
        agent(
            "tiny",
            AgentClass::Pedestrian,
            3.0,
            -1.75,
            0.0,
            (1e-6, 1e-6),
        ),
        agent("behind", AgentClass::Bicycle, -3.0, -1.75, 0.0, (1.8, 0.7)),
    ]);
    let base = default_config();
    let configs = [
        CameraConfig {
            pitch_deg: -30.0,
            ..base.clone()
        },
        CameraConfig {
            pitch_deg: 60.0,
            mount_height_m: 20.0,
            ..base.clone()
        },
        CameraConfig {
            views: vec![CameraView {
                yaw_deg: 180.0,
                hfov_deg: 169.0,
                width_px: 7,
            }],
            height_px: 1,
            ..base.clone()
        },
        CameraConfig {
            max_range_m: 1000.0,
            mount_x_m: -20.0,
            mount_y_m: 20.0,
            ..base.clone()
        },
    ];
    for config in &configs {
        let frame = render_camera(&scene, config).unwrap();
        assert_eq!(
            frame.data.len(),
            3 * (config.height_px * config.width_px()) as usize
        );
        // Every colour comes from the palette.
        for row in 0..frame.height as usize {
            for col in 0..frame.width as usize {
                let _ = material_at(&frame, row, col);
            }
        }
    }
}

fn speed(name: &str, config: &CameraConfig, scene: &Scene, n: u32) {
    let renderer = CameraRenderer::new(config).unwrap();
    let _ = renderer.render(scene).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(renderer.render(std::hint::black_box(scene)).unwrap());
    }
    let us = t.elapsed().as_secs_f64() * 1e6 / f64::from(n);
    println!("camera {name}: {us:.1} us/frame ({:.0} frames/s)", 1e6 / us);
}

/// `cargo test -p ztrs-render --release -- --ignored --nocapture camera_speed`
#[test]
#[ignore]
fn camera_speed_default() {
    speed(
        "default 64x256, road_scene",
        &default_config(),
        &road_scene(),
        20_000,
    );
}

/// `cargo test -p ztrs-render --release -- --ignored --nocapture camera_speed`
#[test]
#[ignore]
fn camera_speed_paper() {
    speed(
        "paper 512x2048, road_scene",
        &paper_config(),
        &road_scene(),
        200,
    );
}

/// A city-sized map: 20 × 20 roads 50 m apart over 1 km, cut into 25 m roadblocks of two lanes each
/// (boundaries every metre): about 5,000 polygons and 3,200 lanes; the ego in the middle.
fn city_scene() -> Scene {
    use ztrs_scene::synthetic::{at, lane, polygon, rect};
    let mut scene = road_scene();
    let mut map = Map::default();
    for road in 0..20 {
        let d = -500.0 + 50.0 * f64::from(road) - 1.75;
        for piece in 0..40 {
            let s0 = -500.0 + 25.0 * f64::from(piece);
            let s1 = s0 + 25.0;
            let id = format!("{road}-{piece}");
            map.polygons.push(polygon(
                &format!("rb{id}"),
                MapLayer::Roadblock,
                rect(s0, s1, d - 3.5, d + 3.5),
                vec![],
            ));
            for (side, dd) in [("r", -1.75), ("l", 1.75)] {
                let mut l = lane(&format!("{side}{id}"), false, s0, s1, d + dd);
                let line = |off: f64| {
                    (0..=25)
                        .map(|k| at(s0 + f64::from(k), d + dd + off))
                        .collect::<Vec<_>>()
                };
                l.centerline = line(0.0);
                l.left_boundary = line(1.75);
                l.right_boundary = line(-1.75);
                map.polygons.push(polygon(
                    &l.id,
                    MapLayer::Lane,
                    rect(s0, s1, d + dd - 1.75, d + dd + 1.75),
                    vec![],
                ));
                map.lanes.push(l);
            }
            // Cross roads (rotated a quarter turn about the road origin).
            let cross = |p: [f64; 2]| {
                let o = at(0.0, 0.0);
                let (u, v) = (p[0] - o[0], p[1] - o[1]);
                [o[0] - v, o[1] + u]
            };
            let ring = rect(s0, s1, d - 3.5, d + 3.5)
                .into_iter()
                .map(cross)
                .collect();
            map.polygons.push(polygon(
                &format!("xb{id}"),
                MapLayer::Roadblock,
                ring,
                vec![],
            ));
        }
    }
    scene.route.lane_ids = (0..40).map(|piece| format!("r10-{piece}")).collect();
    scene.map = Arc::new(map);
    scene
}

/// `cargo test -p ztrs-render --release -- --ignored --nocapture camera_speed`
#[test]
#[ignore]
fn camera_speed_city() {
    let scene = city_scene();
    println!(
        "city: {} polygons, {} lanes",
        scene.map.polygons.len(),
        scene.map.lanes.len()
    );
    speed("default 64x256, city", &default_config(), &scene, 5_000);
    speed("paper 512x2048, city", &paper_config(), &scene, 50);
    let frame = render_camera(&scene, &default_config()).unwrap();
    let path = std::env::temp_dir().join("ztrs-camera-city.png");
    frame.to_rgb().upscaled(4).save_png(&path).unwrap();
}

/// Writes pictures to the temporary directory for people to look at.
#[test]
#[ignore]
fn camera_pictures() {
    let scene = road_scene();
    for (name, config, scale) in [
        ("default", default_config(), 4),
        ("paper", paper_config(), 1),
    ] {
        let frame = render_camera(&scene, &config).unwrap();
        let path = std::env::temp_dir().join(format!("ztrs-camera-{name}.png"));
        frame.to_rgb().upscaled(scale).save_png(&path).unwrap();
        println!("{}", path.display());
    }
}
