//! Unit tests: a small synthetic scene drawn and checked pixel by pixel, options and errors, PNG
//! files, speed.

#![allow(clippy::unwrap_used)]

use super::*;
use crate::palette::Rgba;
use std::sync::Arc;
use ztrs_scene::synthetic::{
    ROAD_ORIGIN as ORIGIN, at, lane, polygon, pose, road_scene as test_scene,
};
use ztrs_scene::{
    Agent, AgentClass, AgentState, EgoState, LightState, Map, MapLayer, MapPolygon, NUM_FRAMES,
    Point, Route, StopLine, TimedEgoState, TrafficLight,
};

/// A fan of candidate trajectories from the ego: the lane change to the left scores 1, the swerve off
/// the road to the right scores 0.
fn test_overlay() -> Overlay {
    let fan = |end_d: f64, length: f64, score: f32| {
        let poses = (1..=40)
            .map(|k| {
                let u = f64::from(k) / 40.0;
                let blend = u * u * (3.0 - 2.0 * u);
                pose(length * u, -1.75 + (end_d + 1.75) * blend)
            })
            .collect();
        ScoredTrajectory { poses, score }
    };
    Overlay {
        trajectories: vec![
            fan(1.75, 40.0, 1.0),
            fan(-7.0, 22.0, 0.0),
            fan(-4.5, 26.0, 0.25),
            fan(-1.75, 12.0, 0.5),
            fan(0.0, 30.0, 0.75),
        ],
        shapes: Vec::new(),
    }
}

const SIZE: u32 = 640;
const MPP: f64 = 0.15;

fn ego_options() -> BevOptions {
    BevOptions::ego_view(SIZE, SIZE, MPP)
}

fn rgb(pixmap: &Pixmap, x: u32, y: u32) -> [u8; 3] {
    let p = pixmap
        .pixel(x, y)
        .expect("pixel inside the picture")
        .demultiply();
    [p.red(), p.green(), p.blue()]
}

fn rgb_at(pixmap: &Pixmap, view: &ViewTransform, p: Point) -> [u8; 3] {
    let px = view.world_to_pixel(p);
    rgb(pixmap, px[0].floor() as u32, px[1].floor() as u32)
}

fn close_to(got: [u8; 3], want: Rgba, tolerance: u8) -> bool {
    got[0].abs_diff(want.0) <= tolerance
        && got[1].abs_diff(want.1) <= tolerance
        && got[2].abs_diff(want.2) <= tolerance
}

#[track_caller]
fn assert_colour(got: [u8; 3], want: Rgba, what: &str) {
    assert!(close_to(got, want, 3), "{what}: got {got:?}, want {want:?}");
}

#[test]
fn the_ego_view_puts_each_thing_where_it_is_in_its_colour() {
    let scene = test_scene();
    let overlay = test_overlay();
    let options = ego_options();
    let pixmap = render_bev(&scene, &options, Some(&overlay)).unwrap();
    let view = ViewTransform::new(&scene, &options).unwrap();
    assert_eq!((pixmap.width(), pixmap.height()), (SIZE, SIZE));
    if let Some(path) = std::env::var_os("ZTRS_VIZ_TEST_PNG") {
        let path = std::path::PathBuf::from(path);
        save_png(&pixmap, &path).unwrap();
        let fit = render_bev(&scene, &BevOptions::fit(800, 600), None).unwrap();
        save_png(&fit, &path.with_extension("fit.png")).unwrap();
        let zoom = render_bev(
            &scene,
            &BevOptions::ego_view(640, 640, 0.05),
            Some(&overlay),
        )
        .unwrap();
        save_png(&zoom, &path.with_extension("zoom.png")).unwrap();
    }

    // Ego at the centre, heading up: a point 20 m ahead on the ego's lane is straight above it.
    let centre = view.world_to_pixel(at(0.0, -1.75));
    assert!(
        (centre[0] - 320.0).abs() < 1e-6 && (centre[1] - 320.0).abs() < 1e-6,
        "{centre:?}"
    );
    let ahead = view.world_to_pixel(at(20.0, -1.75));
    assert!(
        (ahead[0] - 320.0).abs() < 1e-6 && (ahead[1] - (320.0 - 20.0 / MPP)).abs() < 1e-6,
        "{ahead:?}"
    );
    let left = view.world_to_pixel(at(0.0, 3.25));
    assert!(
        left[0] < 320.0 - 30.0 && (left[1] - 320.0).abs() < 1e-6,
        "the road's left is the picture's left"
    );
    let back = view.pixel_to_world(ahead);
    assert!(
        (back[0] - at(20.0, -1.75)[0]).abs() < 1e-6 && (back[1] - at(20.0, -1.75)[1]).abs() < 1e-6
    );

    for dy in -3..=3 {
        for dx in -3..=3 {
            let (x, y) = ((320 + dx) as u32, (320 + dy) as u32);
            assert_colour(
                rgb(&pixmap, x, y),
                palette::EGO,
                &format!("ego at ({x}, {y})"),
            );
        }
    }
    // The car ahead: its rear half (the tick runs from the centre to the front).
    assert_colour(
        rgb_at(&pixmap, &view, at(18.8, -1.4)),
        palette::VEHICLE,
        "car",
    );
    // The left lane behind the ego: roadblock only (lane outlines and centre line are elsewhere).
    assert_colour(
        rgb_at(&pixmap, &view, at(-20.0, 0.8)),
        palette::ROADBLOCK,
        "roadblock",
    );
    // Far off the map (top-left corner) and in the car park's hole: background.
    assert_colour(rgb(&pixmap, 4, 4), palette::BACKGROUND, "corner");
    assert_colour(
        rgb_at(&pixmap, &view, at(-19.0, 21.0)),
        palette::BACKGROUND,
        "car park hole",
    );
    assert_colour(
        rgb_at(&pixmap, &view, at(-10.0, 14.0)),
        palette::CARPARK,
        "car park ring",
    );
    assert_colour(
        rgb_at(&pixmap, &view, at(45.0, 7.0)),
        palette::INTERSECTION,
        "intersection",
    );
    // The red light: a red dot at the connector's start and a red outline along its side.
    assert_colour(
        rgb_at(&pixmap, &view, at(35.0, -1.75)),
        palette::LIGHT_RED,
        "light dot",
    );
    let edge = rgb_at(&pixmap, &view, at(42.0, -3.5));
    assert!(
        edge[0] > 200 && edge[1] < 90 && edge[2] < 90,
        "connector outline is red: {edge:?}"
    );
    // The route's lane is tinted blue next to the untinted roadblock.
    let tinted = rgb_at(&pixmap, &view, at(-20.0, -0.8));
    assert!(
        tinted[2] > palette::ROADBLOCK.2 + 15 && !close_to(tinted, palette::ROADBLOCK, 3),
        "route tint {tinted:?}"
    );
    // The route centre line behind the ego is cyan.
    let route = rgb_at(&pixmap, &view, at(-20.0, -1.75));
    assert!(
        route[0] < 80 && route[1] > 180 && route[2] > 180,
        "route line {route:?}"
    );

    // The score-1 trajectory (lane change to the left) is green along its length.
    let greenish = |c: [u8; 3]| c[1] > 170 && c[0] < 110 && c[2] < 130;
    let redish = |c: [u8; 3]| c[0] > 150 && c[1] < 90 && c[2] < 90;
    let near = |p: Point, test: &dyn Fn([u8; 3]) -> bool| {
        let c = view.world_to_pixel(p);
        (-2..=2).any(|dy: i32| {
            (-2..=2).any(|dx: i32| {
                test(rgb(
                    &pixmap,
                    (c[0] as i32 + dx) as u32,
                    (c[1] as i32 + dy) as u32,
                ))
            })
        })
    };
    let on_fan = |end_d: f64, length: f64, s: f64| {
        let u = s / length;
        at(s, -1.75 + (end_d + 1.75) * (u * u * (3.0 - 2.0 * u)))
    };
    for s in [25.0, 30.0, 35.0, 39.0] {
        assert!(
            near(on_fan(1.75, 40.0, s), &greenish),
            "green trajectory at s = {s}"
        );
    }
    // ... and the score-0 swerve is red.
    for s in [15.0, 20.0] {
        assert!(
            near(on_fan(-7.0, 22.0, s), &redish),
            "red trajectory at s = {s}"
        );
    }
    // Without the overlay, the same spot is the lane's plain roadblock grey.
    let plain = render_bev(&scene, &options, None).unwrap();
    assert_colour(
        rgb_at(&plain, &view, at(30.0, 1.0)),
        palette::ROADBLOCK,
        "no overlay",
    );
}

#[test]
fn the_fit_view_shows_the_whole_map_north_up() {
    let scene = test_scene();
    let options = BevOptions::fit(400, 300);
    let view = ViewTransform::new(&scene, &options).unwrap();
    let pixmap = render_bev(&scene, &options, None).unwrap();
    for polygon in &scene.map.polygons {
        for p in &polygon.exterior {
            let px = view.world_to_pixel(*p);
            assert!(
                px[0] >= 0.0 && px[0] <= 400.0 && px[1] >= 0.0 && px[1] <= 300.0,
                "{} at {px:?}",
                polygon.id
            );
        }
    }
    let a = view.world_to_pixel([ORIGIN[0], ORIGIN[1]]);
    let north = view.world_to_pixel([ORIGIN[0], ORIGIN[1] + 10.0]);
    let east = view.world_to_pixel([ORIGIN[0] + 10.0, ORIGIN[1]]);
    assert!(
        north[1] < a[1] && (north[0] - a[0]).abs() < 1e-9,
        "north is up"
    );
    assert!(
        east[0] > a[0] && (east[1] - a[1]).abs() < 1e-9,
        "east is right"
    );
    assert_colour(
        rgb_at(&pixmap, &view, at(-12.0, 0.8)),
        palette::ROADBLOCK,
        "roadblock in the fit view",
    );

    // A scene without a map still renders (the ego and agents are fitted), and the minimum scale holds.
    let mut bare = scene.clone();
    bare.map = Arc::new(Map::default());
    bare.agents.clear();
    bare.route = Route::default();
    let view = ViewTransform::new(&bare, &options).unwrap();
    assert!((view.metres_per_px() - 0.05).abs() < 1e-12);
    assert!(render_bev(&bare, &options, None).is_ok());
}

#[test]
fn geometry_far_beyond_the_picture_is_clipped_not_lost() {
    // A car park reaching 10 000 km in every direction, drawn at 5 cm per pixel.
    let mut scene = test_scene();
    let mut map = Map::clone(&scene.map);
    let huge = vec![at(-1e7, -1e7), at(1e7, -1e7), at(1e7, 1e7), at(-1e7, 1e7)];
    map.polygons
        .insert(0, polygon("huge", MapLayer::Carpark, huge, vec![]));
    map.lanes.push(lane("long", false, -1e6, 1e6, 40.0));
    scene.map = Arc::new(map);
    scene.agents.clear();
    let options = BevOptions::ego_view(200, 200, 0.05);
    let pixmap = render_bev(&scene, &options, None).unwrap();
    assert_colour(
        rgb(&pixmap, 2, 2),
        palette::ROADBLOCK,
        "inside the roadblock at the corner",
    );
    let wide = render_bev(&scene, &BevOptions::ego_view(200, 200, 1.0), None).unwrap();
    assert_colour(
        rgb(&wide, 2, 2),
        palette::CARPARK,
        "the huge car park fills the corner",
    );
}

#[test]
fn invalid_options_and_geometry_are_errors() {
    let scene = test_scene();
    let bad_options = [
        BevOptions::ego_view(0, 100, 0.1),
        BevOptions::ego_view(100, 0, 0.1),
        BevOptions::ego_view(100, 100, 0.0),
        BevOptions::ego_view(100, 100, -1.0),
        BevOptions::ego_view(100, 100, f64::NAN),
        BevOptions::ego_view(100, 100, f64::INFINITY),
        BevOptions::ego_view(100_000, 100, 0.1),
        BevOptions {
            metres_per_px: f64::NAN,
            ..BevOptions::fit(100, 100)
        },
    ];
    for options in bad_options {
        let err = render_bev(&scene, &options, None).unwrap_err();
        assert!(
            matches!(err, Error::InvalidOptions(_)),
            "{options:?}: {err}"
        );
    }

    let mut broken = scene.clone();
    let mut map = Map::clone(&broken.map);
    map.lanes[1].centerline[3] = [f64::NAN, 0.0];
    broken.map = Arc::new(map);
    let err = render_bev(&broken, &ego_options(), None).unwrap_err();
    assert!(
        matches!(&err, Error::NonFiniteGeometry { what } if what.contains("l_left")),
        "{err}"
    );

    let mut lost = scene.clone();
    lost.ego.current.pose.x = f64::INFINITY;
    let err = render_bev(&lost, &ego_options(), None).unwrap_err();
    assert!(
        matches!(&err, Error::NonFiniteGeometry { what } if what == "ego.current.pose"),
        "{err}"
    );

    let mut overlay = test_overlay();
    overlay.trajectories[2].poses[5].y = f64::NAN;
    let err = render_bev(&scene, &ego_options(), Some(&overlay)).unwrap_err();
    assert!(
        matches!(&err, Error::NonFiniteGeometry { what } if what.contains("trajectories[2]")),
        "{err}"
    );
    let mut overlay = test_overlay();
    overlay.trajectories[1].score = f32::NAN;
    let err = render_bev(&scene, &ego_options(), Some(&overlay)).unwrap_err();
    assert!(matches!(err, Error::InvalidScore { index: 1, .. }), "{err}");
    // Scores outside 0..1 are clamped, not refused.
    overlay.trajectories[1].score = 7.0;
    assert!(render_bev(&scene, &ego_options(), Some(&overlay)).is_ok());
}

#[test]
fn save_png_writes_a_png_atomically() {
    let scene = test_scene();
    let pixmap = render_bev(&scene, &BevOptions::ego_view(120, 90, 0.3), None).unwrap();
    let dir = std::env::temp_dir().join(format!("ztrs-viz-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.png");
    save_png(&pixmap, &path).unwrap();
    save_png(&pixmap, &path).unwrap(); // overwriting works too
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("scene.png")],
        "no temporary file is left behind"
    );
    let decoded = Pixmap::decode_png(&bytes).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (120, 90));
    assert_eq!(decoded.data(), pixmap.data());

    let missing = dir.join("no-such-folder").join("scene.png");
    let err = save_png(&pixmap, &missing).unwrap_err();
    assert!(
        matches!(&err, Error::Io { path, .. } if path == &missing),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn small_pictures_and_scores_get_the_right_colours() {
    // Pictures too small for the legend still render.
    let scene = test_scene();
    let tiny = render_bev(&scene, &BevOptions::ego_view(1, 1, 0.1), None).unwrap();
    assert_eq!((tiny.width(), tiny.height()), (1, 1));
    assert_eq!(palette::score(0.0), Rgba::rgb(232, 48, 40));
    assert_eq!(palette::score(1.0), Rgba::rgb(40, 215, 72));
    assert_eq!(palette::score(0.5), Rgba::rgb(245, 215, 40));
    assert_eq!(palette::score(-3.0), palette::score(0.0));
    assert_eq!(
        palette::light(LightState::RedYellow),
        palette::LIGHT_RED_YELLOW
    );
}

/// A grid town: `n × n` blocks, each road two lanes per direction, intersections with connectors,
/// stop lines and lights, and an agent on every other lane.
fn grid_scene(n: usize) -> Scene {
    let block = 80.0;
    let mut polygons = Vec::new();
    let mut lanes = Vec::new();
    let mut stop_lines = Vec::new();
    let mut lights = Vec::new();
    let mut agents = Vec::new();
    let mut route_ids = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x0, y0) = (i as f64 * block, j as f64 * block);
            polygons.push(MapPolygon {
                id: format!("ix{i}_{j}"),
                layer: MapLayer::Intersection,
                exterior: vec![
                    [x0 - 7.0, y0 - 7.0],
                    [x0 + 7.0, y0 - 7.0],
                    [x0 + 7.0, y0 + 7.0],
                    [x0 - 7.0, y0 + 7.0],
                ],
                holes: vec![],
            });
            for (dir, (dx, dy)) in [(1.0, 0.0), (0.0, 1.0)].into_iter().enumerate() {
                let rb = format!("rb{i}_{j}_{dir}");
                let (a, b) = (
                    [x0 + 7.0 * dx, y0 + 7.0 * dy],
                    [x0 + (block - 7.0) * dx, y0 + (block - 7.0) * dy],
                );
                let (nx, ny) = (-dy, dx);
                let off = |p: [f64; 2], d: f64| [p[0] + nx * d, p[1] + ny * d];
                polygons.push(MapPolygon {
                    id: rb.clone(),
                    layer: MapLayer::Roadblock,
                    exterior: vec![off(a, -7.0), off(b, -7.0), off(b, 7.0), off(a, 7.0)],
                    holes: vec![],
                });
                for (k, d) in [-5.25, -1.75, 1.75, 5.25].into_iter().enumerate() {
                    let id = format!("{rb}_l{k}");
                    let line = |dd: f64| {
                        (0..=20)
                            .map(|t| {
                                let u = f64::from(t) / 20.0;
                                off([a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u], dd)
                            })
                            .collect::<Vec<_>>()
                    };
                    polygons.push(MapPolygon {
                        id: id.clone(),
                        layer: MapLayer::Lane,
                        exterior: vec![
                            off(a, d - 1.75),
                            off(b, d - 1.75),
                            off(b, d + 1.75),
                            off(a, d + 1.75),
                        ],
                        holes: vec![],
                    });
                    let mut l = lane(&id, false, 0.0, 1.0, 0.0);
                    l.centerline = line(d);
                    l.left_boundary = line(d + 1.75);
                    l.right_boundary = line(d - 1.75);
                    lanes.push(l);
                    stop_lines.push(StopLine {
                        lane_id: id.clone(),
                        start: off(b, d - 1.75),
                        end: off(b, d + 1.75),
                    });
                    if i == 0 && dir == 0 {
                        route_ids.push(id.clone());
                    }
                    if k % 2 == 0 {
                        let p = off([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0], d);
                        let heading = dy.atan2(dx);
                        let frames = (0..NUM_FRAMES)
                            .map(|f| {
                                let t = 0.1 * f as f64;
                                Some(AgentState {
                                    x: p[0] + 8.0 * t * dx,
                                    y: p[1] + 8.0 * t * dy,
                                    heading,
                                    vx: 8.0 * dx,
                                    vy: 8.0 * dy,
                                })
                            })
                            .collect();
                        agents.push(Agent {
                            id: format!("a{id}"),
                            class: AgentClass::Vehicle,
                            length: 4.6,
                            width: 1.9,
                            frames,
                        });
                    }
                }
                let cid = format!("c{i}_{j}_{dir}");
                let mut c = lane(&cid, true, 0.0, 1.0, 0.0);
                c.centerline = vec![
                    off([x0 - 7.0 * dx, y0 - 7.0 * dy], -1.75),
                    off([x0 + 7.0 * dx, y0 + 7.0 * dy], -1.75),
                ];
                polygons.push(MapPolygon {
                    id: cid.clone(),
                    layer: MapLayer::LaneConnector,
                    exterior: vec![
                        off([x0 - 7.0 * dx, y0 - 7.0 * dy], -3.5),
                        off([x0 + 7.0 * dx, y0 + 7.0 * dy], -3.5),
                        off([x0 + 7.0 * dx, y0 + 7.0 * dy], 0.0),
                        off([x0 - 7.0 * dx, y0 - 7.0 * dy], 0.0),
                    ],
                    holes: vec![],
                });
                lanes.push(c);
                lights.push(TrafficLight {
                    lane_connector_id: cid,
                    states: vec![LightState::Green; NUM_FRAMES],
                });
            }
        }
    }
    let mut scene = test_scene();
    scene.map = Arc::new(Map {
        name: "grid".into(),
        polygons,
        lanes,
        stop_lines,
    });
    scene.agents = agents;
    scene.traffic_lights = lights;
    scene.route.lane_ids = route_ids;
    let centre = block * n as f64 / 2.0;
    let ego = EgoState {
        pose: Pose::new(centre + 20.0, centre - 1.75, 0.0),
        vx: 5.0,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
    };
    scene.ego.current = ego;
    scene.ego.history = vec![TimedEgoState { t: 0.0, state: ego }];
    scene.ego.recorded_future = None;
    scene.reference_plan = None;
    scene.route.centerline = vec![[0.0, centre - 1.75], [2.0 * centre, centre - 1.75]];
    scene
}

/// A map of a few hundred lanes with 2048 trajectories over it renders in every view. (How long it takes
/// is measured by `cargo xtask bench viz`, not asserted here: wall-clock limits are flaky on a loaded
/// machine.)
#[test]
fn a_few_hundred_lanes_render() {
    let scene = grid_scene(6); // 6 × 6 × 2 roads × 4 lanes = 288 lanes, 72 connectors
    assert!(scene.map.lanes.len() > 300);
    let trajectories = (0..2048)
        .map(|i| {
            let curve = (f64::from(i) / 2048.0 - 0.5) * 0.02;
            let p = scene.ego.current.pose;
            let poses = (1..=40)
                .map(|k| {
                    let s = 0.75 * f64::from(k);
                    Pose::new(p.x + s, p.y + curve * s * s, 2.0 * curve * s)
                })
                .collect();
            ScoredTrajectory {
                poses,
                score: i as f32 / 2047.0,
            }
        })
        .collect();
    let overlay = Overlay {
        trajectories,
        shapes: Vec::new(),
    };
    let cases = [
        (
            "ego view 1000x1000 at 0.1 m/px",
            BevOptions::ego_view(1000, 1000, 0.1),
            None,
        ),
        (
            "ego view 1000x1000 at 0.5 m/px",
            BevOptions::ego_view(1000, 1000, 0.5),
            None,
        ),
        ("fit 1200x1200", BevOptions::fit(1200, 1200), None),
        (
            "ego view + 2048 trajectories",
            BevOptions::ego_view(1000, 1000, 0.1),
            Some(&overlay),
        ),
    ];
    for (name, options, overlay) in cases {
        let pixmap = render_bev(&scene, &options, overlay).unwrap();
        assert_eq!(
            (pixmap.width(), pixmap.height()),
            (options.width_px, options.height_px),
            "{name}"
        );
        // Something is drawn: not every pixel has the background colour.
        let first = &pixmap.data()[..4];
        assert!(
            pixmap.data().chunks_exact(4).any(|p| p != first),
            "{name}: a blank picture"
        );
    }
    if let Some(path) = std::env::var_os("ZTRS_VIZ_TEST_PNG") {
        let path = std::path::PathBuf::from(path).with_extension("grid.png");
        save_png(
            &render_bev(&scene, &BevOptions::fit(1000, 1000), None).unwrap(),
            &path,
        )
        .unwrap();
    }
}

/// Pixels of exactly the legend's ink colour inside a rectangle.
fn ink_in(pixmap: &Pixmap, x0: u32, y0: u32, x1: u32, y1: u32) -> usize {
    let ink = palette::LEGEND_INK;
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| rgb(pixmap, x, y) == [ink.0, ink.1, ink.2])
        .count()
}

#[test]
fn pictures_carry_words_the_caption_and_a_labelled_legend() {
    let scene = test_scene();
    let pixmap = render_bev(&scene, &BevOptions::ego_view(1000, 1000, 0.1), None).unwrap();
    // The caption (top left) has the scene id written in it: at 14 px letters, "SYNTHETIC-ROAD" is
    // 14 characters x 12 px wide.
    assert!(
        ink_in(&pixmap, 10, 10, 10 + 14 * 12, 24) > 150,
        "caption text"
    );
    // Nothing of the caption beyond its text width (plus "t0 = 0.0 s  test" on the second line).
    assert_eq!(ink_in(&pixmap, 10 + 20 * 12, 10, 600, 60), 0);
    // The legend (bottom left) has labels after its squares, in both columns.
    let labels = ink_in(&pixmap, 30, 1000 - 200, 500, 1000 - 10);
    assert!(labels > 1000, "legend labels: {labels} ink pixels");
    // Small pictures have 7 px letters.
    let small = render_bev(&scene, &BevOptions::ego_view(400, 400, 0.1), None).unwrap();
    assert!(ink_in(&small, 5, 5, 5 + 14 * 6 + 10, 20) > 50);
}

#[test]
fn annotate_writes_lines_and_keys_on_any_picture() {
    let mut pixmap = Pixmap::new(300, 200).unwrap();
    let annotation = Annotation {
        lines: vec!["camera 64 x 256".into()],
        keys: vec![([255, 0, 0], "red light".into())],
    };
    annotate(&mut pixmap, &annotation, Corner::TopLeft);
    assert!(ink_in(&pixmap, 0, 0, 150, 40) > 80, "the words");
    let red = (0..40u32)
        .flat_map(|y| (0..40u32).map(move |x| (x, y)))
        .filter(|&(x, y)| rgb(&pixmap, x, y) == [255, 0, 0])
        .count();
    assert_eq!(red, 49, "one 7 x 7 key square");
    // Nothing to say: the picture is untouched.
    let mut blank = Pixmap::new(50, 50).unwrap();
    annotate(&mut blank, &Annotation::default(), Corner::BottomLeft);
    assert!(blank.pixels().iter().all(|p| p.alpha() == 0));
}
