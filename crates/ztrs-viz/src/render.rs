//! The layers of the bird's-eye view, drawn back to front.

use crate::Overlay;
use crate::canvas::{Canvas, Line, Shape};
use crate::error::{Error, Result};
use crate::palette::{self, Rgba};
use std::collections::HashMap;
use tiny_skia::FillRule;
use ztrs_scene::{Lane, LightState, MapLayer, MapPolygon, Point, Pose, Scene};

/// Number of colour steps the overlay's scores are grouped into (one stroke per step keeps thousands
/// of candidate trajectories fast).
const SCORE_STEPS: usize = 64;

/// Index of the map by id, built once per picture.
struct MapIndex<'a> {
    polygons: HashMap<&'a str, &'a MapPolygon>,
    lanes: HashMap<&'a str, &'a Lane>,
}

impl<'a> MapIndex<'a> {
    fn new(scene: &'a Scene) -> Self {
        MapIndex {
            polygons: scene
                .map
                .polygons
                .iter()
                .map(|p| (p.id.as_str(), p))
                .collect(),
            lanes: scene.map.lanes.iter().map(|l| (l.id.as_str(), l)).collect(),
        }
    }
}

/// Draws every layer of `scene` (and `overlay`) onto `canvas`.
pub(crate) fn draw_scene(
    canvas: &mut Canvas,
    scene: &Scene,
    overlay: Option<&Overlay>,
) -> Result<()> {
    let index = MapIndex::new(scene);
    canvas.pixmap.fill(color(palette::BACKGROUND));
    draw_map_polygons(canvas, scene)?;
    draw_centerlines(canvas, scene)?;
    draw_stop_lines(canvas, scene)?;
    draw_route(canvas, scene, &index)?;
    draw_traffic_lights(canvas, scene, &index)?;
    draw_agents(canvas, scene)?;
    if let Some(overlay) = overlay {
        draw_overlay(canvas, overlay)?;
    }
    draw_ego(canvas, scene)?;
    crate::legend::draw_legend(
        canvas,
        scene,
        overlay.is_some_and(|o| !o.trajectories.is_empty()),
    );
    Ok(())
}

pub(crate) fn color(c: Rgba) -> tiny_skia::Color {
    tiny_skia::Color::from_rgba8(c.0, c.1, c.2, c.3)
}

fn polygon_what(polygon: &MapPolygon) -> String {
    format!("map.polygons[{}]", polygon.id)
}

/// Adds the exterior and holes of `polygon` to `shape`.
fn add_polygon(canvas: &mut Canvas, shape: &mut Shape, polygon: &MapPolygon) -> Result<()> {
    for ring in std::iter::once(&polygon.exterior).chain(polygon.holes.iter()) {
        canvas.with_projected(
            ring.iter().copied(),
            || polygon_what(polygon),
            |px| shape.ring(px),
        )?;
    }
    Ok(())
}

fn draw_map_polygons(canvas: &mut Canvas, scene: &Scene) -> Result<()> {
    let fills = [
        (MapLayer::Carpark, palette::CARPARK),
        (MapLayer::Roadblock, palette::ROADBLOCK),
        (MapLayer::Intersection, palette::INTERSECTION),
    ];
    for (layer, colour) in fills {
        for polygon in scene.map.polygons.iter().filter(|p| p.layer == layer) {
            // One fill per polygon: even-odd within a polygon shows its holes, and overlapping
            // polygons of one layer do not cancel each other out.
            let mut shape = canvas.shape();
            add_polygon(canvas, &mut shape, polygon)?;
            canvas.fill(shape, colour, FillRule::EvenOdd);
        }
    }
    let outlines = [
        (MapLayer::Lane, palette::LANE_OUTLINE),
        (MapLayer::LaneConnector, palette::CONNECTOR_OUTLINE),
    ];
    for (layer, colour) in outlines {
        let mut shape = canvas.shape();
        for polygon in scene.map.polygons.iter().filter(|p| p.layer == layer) {
            add_polygon(canvas, &mut shape, polygon)?;
        }
        canvas.stroke(
            shape,
            colour,
            Line {
                width: 1.0,
                dash: None,
                round: false,
            },
        );
    }
    Ok(())
}

/// The point at half the length of a pixel polyline and the unit direction there; `None` if it is
/// shorter than `min_len` pixels.
fn midpoint_and_direction(px: &[[f64; 2]], min_len: f64) -> Option<([f64; 2], [f64; 2])> {
    let seg_len = |w: &[[f64; 2]]| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
    let total: f64 = px.windows(2).map(seg_len).sum();
    if total < min_len {
        return None;
    }
    let mut remaining = total / 2.0;
    for w in px.windows(2) {
        let len = seg_len(w);
        if len > 0.0 && remaining <= len {
            let t = remaining / len;
            let dir = [(w[1][0] - w[0][0]) / len, (w[1][1] - w[0][1]) / len];
            return Some((
                [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ],
                dir,
            ));
        }
        remaining -= len;
    }
    None
}

fn draw_centerlines(canvas: &mut Canvas, scene: &Scene) -> Result<()> {
    let arrow = (1.4 * canvas.view.px_per_metre()).clamp(4.0, 9.0);
    let mut lines = canvas.shape();
    let mut arrows = canvas.shape();
    let (w, h) = (
        f64::from(canvas.pixmap.width()),
        f64::from(canvas.pixmap.height()),
    );
    for lane in &scene.map.lanes {
        let what = || format!("map.lanes[{}].centerline", lane.id);
        canvas.with_projected(lane.centerline.iter().copied(), what, |px| {
            lines.polyline(px);
            if let Some((m, d)) = midpoint_and_direction(px, 3.0 * arrow)
                && m[0] >= -arrow
                && m[1] >= -arrow
                && m[0] <= w + arrow
                && m[1] <= h + arrow
            {
                // A chevron at mid-length pointing along the lane.
                let n = [-d[1], d[0]];
                let half = arrow * 0.5;
                let tip = [m[0] + d[0] * half, m[1] + d[1] * half];
                let back = |side: f64| {
                    [
                        m[0] - d[0] * half + side * n[0] * half,
                        m[1] - d[1] * half + side * n[1] * half,
                    ]
                };
                arrows.polyline(&[back(1.0), tip, back(-1.0)]);
            }
        })?;
    }
    canvas.stroke(
        lines,
        palette::CENTERLINE,
        Line {
            width: 1.0,
            dash: Some((5.0, 5.0)),
            round: false,
        },
    );
    canvas.stroke(arrows, palette::CENTERLINE_ARROW, Line::solid(1.3));
    Ok(())
}

fn draw_stop_lines(canvas: &mut Canvas, scene: &Scene) -> Result<()> {
    let mut shape = canvas.shape();
    for (i, stop) in scene.map.stop_lines.iter().enumerate() {
        let what = || format!("map.stop_lines[{i}] (lane {})", stop.lane_id);
        canvas.with_projected([stop.start, stop.end], what, |px| shape.polyline(px))?;
    }
    let width = (0.5 * canvas.view.px_per_metre()).clamp(2.5, 10.0) as f32;
    canvas.stroke(
        shape,
        palette::STOP_LINE,
        Line {
            width,
            dash: None,
            round: false,
        },
    );
    Ok(())
}

fn draw_route(canvas: &mut Canvas, scene: &Scene, index: &MapIndex<'_>) -> Result<()> {
    for id in &scene.route.lane_ids {
        let mut shape = canvas.shape();
        if let Some(polygon) = index.polygons.get(id.as_str()) {
            add_polygon(canvas, &mut shape, polygon)?;
        } else if let Some(lane) = index.lanes.get(id.as_str()) {
            // No polygon: the area between the lane's boundaries.
            let ring = lane
                .left_boundary
                .iter()
                .chain(lane.right_boundary.iter().rev())
                .copied();
            let what = || format!("map.lanes[{}] boundaries", lane.id);
            canvas.with_projected(ring, what, |px| shape.ring(px))?;
        }
        canvas.fill(shape, palette::ROUTE_TINT, FillRule::EvenOdd);
    }
    let mut line = canvas.shape();
    canvas.with_projected(
        scene.route.centerline.iter().copied(),
        || "route.centerline".into(),
        |px| {
            line.polyline(px);
        },
    )?;
    canvas.stroke(line, palette::ROUTE_LINE.alpha(235), Line::solid(2.5));
    Ok(())
}

/// The area centroid of a ring (the vertex mean for a degenerate ring).
fn centroid(ring: &[Point]) -> Point {
    let n = ring.len();
    if n == 0 {
        return [f64::NAN, f64::NAN];
    }
    let origin = ring[0];
    let (mut area2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let a = [ring[i][0] - origin[0], ring[i][1] - origin[1]];
        let b = [
            ring[(i + 1) % n][0] - origin[0],
            ring[(i + 1) % n][1] - origin[1],
        ];
        let cross = a[0] * b[1] - b[0] * a[1];
        area2 += cross;
        cx += (a[0] + b[0]) * cross;
        cy += (a[1] + b[1]) * cross;
    }
    if area2.abs() > 1e-12 {
        [
            origin[0] + cx / (3.0 * area2),
            origin[1] + cy / (3.0 * area2),
        ]
    } else {
        let mean = |k: usize| ring.iter().map(|p| p[k]).sum::<f64>() / n as f64;
        [mean(0), mean(1)]
    }
}

fn draw_traffic_lights(canvas: &mut Canvas, scene: &Scene, index: &MapIndex<'_>) -> Result<()> {
    let radius = (0.9 * canvas.view.px_per_metre()).clamp(3.5, 7.0);
    for light in &scene.traffic_lights {
        let id = light.lane_connector_id.as_str();
        let colour = palette::light(light.states.first().copied().unwrap_or(LightState::Unknown));
        let polygon = index.polygons.get(id);
        if let Some(polygon) = polygon {
            let mut outline = canvas.shape();
            add_polygon(canvas, &mut outline, polygon)?;
            canvas.stroke(outline, colour.alpha(210), Line::solid(2.0));
        }
        let start = match (
            index.lanes.get(id).and_then(|l| l.centerline.first()),
            polygon,
        ) {
            (Some(first), _) => *first,
            (None, Some(polygon)) => centroid(&polygon.exterior),
            (None, None) => continue,
        };
        let c = canvas.project_point(start, || format!("traffic_lights[{id}] position"))?;
        let mut dot = canvas.shape();
        dot.circle(c, radius);
        let mut rim = canvas.shape();
        rim.circle(c, radius);
        canvas.fill(dot, colour, FillRule::Winding);
        canvas.stroke(rim, palette::BACKGROUND, Line::solid(1.2));
    }
    Ok(())
}

fn draw_agents(canvas: &mut Canvas, scene: &Scene) -> Result<()> {
    // Futures first, so every box lies on top of every line.
    for agent in &scene.agents {
        let mut shape = canvas.shape();
        let mut piece: Vec<Point> = Vec::new();
        let mut flush = |canvas: &mut Canvas, piece: &mut Vec<Point>| -> Result<()> {
            if piece.len() >= 2 {
                let what = || format!("agents[{}] future", agent.id);
                canvas.with_projected(piece.iter().copied(), what, |px| shape.polyline(px))?;
            }
            piece.clear();
            Ok(())
        };
        for frame in &agent.frames {
            match frame {
                Some(s) => piece.push([s.x, s.y]),
                None => flush(canvas, &mut piece)?,
            }
        }
        flush(canvas, &mut piece)?;
        canvas.stroke(
            shape,
            palette::agent(agent.class).alpha(170),
            Line::solid(1.2),
        );
    }
    let ppm = canvas.view.px_per_metre();
    for agent in &scene.agents {
        let (Some(Some(s)), Some(corners)) = (agent.frames.first(), agent.corners(0)) else {
            continue;
        };
        let colour = palette::agent(agent.class);
        let what = || format!("agents[{}] box at frame 0", agent.id);
        let centre = canvas.project_point([s.x, s.y], what)?;
        if agent.length.max(agent.width) * ppm < 5.0 {
            // Too small to see as a box: a dot.
            let mut dot = canvas.shape();
            dot.circle(centre, 2.5);
            canvas.fill(dot, colour, FillRule::Winding);
            continue;
        }
        let mut body = canvas.shape();
        canvas.with_projected(corners, what, |px| body.ring(px))?;
        canvas.fill(body, colour, FillRule::Winding);
        let front = [
            (corners[0][0] + corners[3][0]) / 2.0,
            (corners[0][1] + corners[3][1]) / 2.0,
        ];
        let mut tick = canvas.shape();
        canvas.with_projected([[s.x, s.y], front], what, |px| tick.polyline(px))?;
        canvas.stroke(tick, palette::AGENT_TICK, Line::solid(1.5));
    }
    Ok(())
}

fn pose_points(poses: &[Pose]) -> impl Iterator<Item = Point> + '_ {
    poses.iter().map(|p| [p.x, p.y])
}

fn draw_overlay(canvas: &mut Canvas, overlay: &Overlay) -> Result<()> {
    let mut steps: Vec<Option<Shape>> = (0..SCORE_STEPS).map(|_| None).collect();
    let mut best: Option<(usize, f32)> = None;
    for (i, trajectory) in overlay.trajectories.iter().enumerate() {
        let score = trajectory.score.clamp(0.0, 1.0);
        if best.is_none_or(|(_, b)| score > b) {
            best = Some((i, score));
        }
        let step = (score * (SCORE_STEPS - 1) as f32).round() as usize;
        let mut shape = steps[step].take().unwrap_or_else(|| canvas.shape());
        let what = || format!("overlay.trajectories[{i}].poses");
        canvas.with_projected(pose_points(&trajectory.poses), what, |px| {
            shape.polyline(px)
        })?;
        steps[step] = Some(shape);
    }
    for (step, shape) in steps.into_iter().enumerate() {
        if let Some(shape) = shape {
            let colour = palette::score(step as f32 / (SCORE_STEPS - 1) as f32);
            canvas.stroke(
                shape,
                colour.alpha(200),
                Line {
                    width: 1.0,
                    dash: None,
                    round: false,
                },
            );
        }
    }
    if let Some((i, score)) = best {
        let mut shape = canvas.shape();
        let what = || format!("overlay.trajectories[{i}].poses");
        canvas.with_projected(pose_points(&overlay.trajectories[i].poses), what, |px| {
            shape.polyline(px)
        })?;
        canvas.stroke(shape, palette::score(score), Line::solid(2.5));
    }
    for (i, outline) in overlay.shapes.iter().enumerate() {
        let mut shape = canvas.shape();
        let what = || format!("overlay.shapes[{i}].points");
        let radius = f64::from(outline.width_px) * 1.2;
        canvas.with_projected(outline.points.iter().copied(), what, |px| {
            if outline.closed {
                shape.ring(px);
            } else {
                shape.polyline(px);
            }
            if outline.dots {
                for &p in px {
                    shape.circle(p, radius);
                }
            }
        })?;
        let [r, g, b] = outline.rgb;
        canvas.stroke(
            shape,
            palette::Rgba(r, g, b, 255),
            Line::solid(outline.width_px),
        );
    }
    Ok(())
}

fn draw_ego(canvas: &mut Canvas, scene: &Scene) -> Result<()> {
    let ego = &scene.ego;
    let current = ego.current.pose;
    let start = [current.x, current.y];
    if let Some(plan) = &scene.reference_plan {
        let mut shape = canvas.shape();
        let points = std::iter::once(start).chain(pose_points(plan));
        canvas.with_projected(points, || "reference_plan".into(), |px| shape.polyline(px))?;
        canvas.stroke(shape, palette::REFERENCE_PLAN.alpha(230), Line::solid(3.0));
    }
    if let Some(future) = &ego.recorded_future {
        let mut shape = canvas.shape();
        let points =
            std::iter::once(start).chain(future.iter().map(|s| [s.state.pose.x, s.state.pose.y]));
        canvas.with_projected(
            points,
            || "ego.recorded_future".into(),
            |px| shape.polyline(px),
        )?;
        canvas.stroke(shape, palette::EGO_FUTURE, Line::solid(1.5));
    }
    let n = ego.history.len();
    for (i, past) in ego.history.iter().enumerate() {
        let p = past.state.pose;
        let c = canvas.project_point([p.x, p.y], || format!("ego.history[{i}]"))?;
        let alpha = 110 + (145 * (i + 1) / n.max(1)) as u8;
        let mut dot = canvas.shape();
        dot.circle(c, 2.5);
        canvas.fill(dot, palette::EGO.alpha(alpha), FillRule::Winding);
    }
    let corners = ego.vehicle.corners(&current);
    let mut body = canvas.shape();
    canvas.with_projected(corners, || "ego box".into(), |px| body.ring(px))?;
    let mut rim = canvas.shape();
    canvas.with_projected(corners, || "ego box".into(), |px| rim.ring(px))?;
    canvas.fill(body, palette::EGO, FillRule::Winding);
    canvas.stroke(
        rim,
        palette::EGO_OUTLINE,
        Line {
            width: 1.0,
            dash: None,
            round: false,
        },
    );
    let centre = current.offset(ego.vehicle.rear_axle_to_center(), 0.0);
    let front = current.offset(ego.vehicle.front_length, 0.0);
    let mut tick = canvas.shape();
    canvas.with_projected([centre, front], || "ego box".into(), |px| tick.polyline(px))?;
    canvas.stroke(tick, palette::EGO_OUTLINE, Line::solid(2.0));
    if ego.vehicle.length() * canvas.view.px_per_metre() < 8.0 {
        // Zoomed far out: a ring keeps the ego findable.
        let c = canvas.project_point(start, || "ego.current.pose".into())?;
        let mut ring = canvas.shape();
        ring.circle(c, 7.0);
        canvas.stroke(ring, palette::EGO, Line::solid(1.5));
    }
    Ok(())
}

/// Checks the overlay before anything is drawn.
pub(crate) fn validate_overlay(overlay: &Overlay) -> Result<()> {
    for (index, trajectory) in overlay.trajectories.iter().enumerate() {
        if !trajectory.score.is_finite() {
            return Err(Error::InvalidScore {
                index,
                score: trajectory.score,
            });
        }
    }
    for (index, shape) in overlay.shapes.iter().enumerate() {
        if !(shape.width_px.is_finite() && shape.width_px > 0.0) {
            return Err(Error::InvalidOptions(format!(
                "overlay.shapes[{index}].width_px is {}, expected a finite width above 0",
                shape.width_px
            )));
        }
    }
    Ok(())
}
