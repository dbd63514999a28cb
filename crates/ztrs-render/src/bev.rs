//! The BEV raster: a bird's-eye view of the scene at t0, centred on the ego, its heading up.
//!
//! **Frame.** `height_px` rows × `width_px` columns of `metres_per_px` square cells. In the ego's
//! rear-axle frame at t0 (x forward, y left), row `r` holds forward distances
//! `ahead_m − (r + 1)·m … ahead_m − r·m` (row 0 is the farthest ahead, `ahead_m` at its top edge) and
//! column `c` holds lateral offsets `(W/2 − c − 1)·m … (W/2 − c)·m` (the ego's left is the image's left;
//! the rear axle is on the vertical centre line of the image, `W/2` cells from either side), with
//! `m = metres_per_px`, `W = width_px`. Every world point is expressed relative to the ego pose in f64
//! before it becomes a pixel coordinate, so UTM coordinates of millions of metres lose nothing.
//!
//! **Cells.** A polygon covers the cells whose *centres* lie inside it under the even-odd rule (holes
//! are excluded; an edge's left/top side is inside, its right/bottom side outside, so polygons that
//! share an edge never both cover a cell). Lines are 8-connected and one cell wide. Non-finite points
//! are skipped (their neighbours are joined); a ring left with fewer than 3 points draws nothing.
//!
//! **Channels**, one u8 plane each, in the order of [`BevConfig::channels`]:
//! - [`BevChannel::Drivable`]: 255 inside the map polygons of a drivable layer (roadblock, intersection,
//!   car park; [`ztrs_scene::MapLayer::is_drivable`]), 0 elsewhere.
//! - [`BevChannel::Centerlines`]: 255 on the centre line of every lane and lane connector of the map.
//! - [`BevChannel::Route`]: 255 inside the polygon (layer lane or lane connector, same id) of every lane
//!   in `scene.route.lane_ids`.
//! - [`BevChannel::Agents`]: 255 inside every agent's box at frame 0 (t0), whatever its class (static
//!   objects too); agents absent at frame 0 are not drawn.
//! - [`BevChannel::AgentsMinus05`], [`BevChannel::AgentsMinus10`]: 255 inside the boxes of the first
//!   entry of `past` whose `seconds_before_t0` is within 0.05 s of 0.5 s (resp. 1.0 s); all 0 when there
//!   is none.
//! - [`BevChannel::Ego`]: 255 inside the ego's box at t0 (`scene.ego.vehicle.corners` at the rear-axle
//!   pose).
//! - [`BevChannel::RedLights`]: 255 inside the polygon (layer lane connector) of every connector whose
//!   light state at frame 0 is red ([`ztrs_scene::LightState::is_red`]); all 0 when
//!   `scene.source.lights_scorable` is false.
//! - [`BevChannel::LaneDirectionCos`], [`BevChannel::LaneDirectionSin`]: for a cell whose centre lies in
//!   the polygon of a lane or lane connector that has a centre line, `round(128 + 127·cos θ)` and
//!   `round(128 + 127·sin θ)`, θ being the direction of the lane's centre-line segment nearest to the
//!   cell centre, relative to the ego heading (counter-clockwise: sin > 0 points to the ego's left). A
//!   lane along the ego's heading gives (255, 128), the opposite lane (1, 128). Where lanes overlap the
//!   cell takes the lane whose θ is closest to the ego's heading (the largest cos θ; on a tie the first
//!   lane in map order). 128 in both elsewhere. The nearest segment is the first of the smallest
//!   Euclidean distance; zero-length segments have no direction and are skipped.
//!
//! **What it reads.** The map, the route's lane ids, the ego's vehicle parameters and pose at t0, the
//! agents' boxes at frame 0, the lights' states at frame 0, `scene.source.lights_scorable`, and the
//! boxes in `past`. It never reads frames 1..=40 of agents or lights, the ego's history, velocity or
//! recorded future, the route's centre line, the driving command or the reference plan.
//!
//! **Speed.** Polygons and lanes are culled by their bounding boxes against the raster's footprint
//! before anything is transformed; the boxes of a map, an id index and the lane-to-polygon links are
//! built once per map and thread ([`std::sync::Weak`]-keyed, a few maps per thread), which changes no
//! output byte. The lane direction visits lanes by decreasing largest cos and skips a cell's
//! nearest-segment search when the lane (or the segments near the cell) cannot beat what the cell holds;
//! the search itself looks at the segments bucketed near the cell first and at the whole centre line only
//! when none is within 2 m. Both are exact: a test compares them with a brute-force reference.

use crate::config::{BevChannel, BevConfig};
use crate::error::{Error, Result};
use crate::frame::{FrameConfig, SensorFrame};
use crate::raster::{self, Filler, Px};
use std::cell::RefCell;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::Range;
use std::path::Path;
use std::rc::Rc;
use std::sync::{Arc, Weak};
use ztrs_scene::PastAgents;
use ztrs_scene::{Map, MapLayer, MapPolygon, Point, Pose, Scene};

#[cfg(test)]
#[path = "bev_tests.rs"]
mod tests;

/// How far (s) a [`PastAgents`] entry may be from 0.5 s / 1.0 s and still be taken.
const PAST_TOLERANCE_S: f64 = 0.05;
/// The radius (m) of the first, local search for a cell's nearest centre-line segment (about a lane's
/// half width); cells farther from every segment search the whole centre line: the same result, slower.
const DIRECTION_SEARCH_M: f64 = 2.0;
/// Maps whose index is kept per thread.
const CACHED_MAPS: usize = 4;

/// Renders the BEV raster of `scene` at t0, with agent boxes before t0 from `past` (module doc for the
/// frame and each channel).
///
/// # Errors
/// [`Error::Config`] for an invalid `config`; [`Error::Scene`] for a non-finite ego pose
/// (`ego.current.pose`).
pub fn render_bev(scene: &Scene, past: &[PastAgents], config: &BevConfig) -> Result<SensorFrame> {
    config.validate(Path::new("sensor config"))?;
    let pose = scene.ego.current.pose;
    if !pose.is_finite() {
        return Err(Error::Scene {
            scene: scene.id.clone(),
            field: "ego.current.pose".into(),
            reason: "non-finite pose".into(),
        });
    }
    let mut frame = SensorFrame::zeros(
        config.channels.len() as u32,
        config.height_px,
        config.width_px,
        FrameConfig::Bev(config.clone()),
    );
    let index = map_index(&scene.map);
    let mut painter = Painter::new(scene, &index, pose, config);
    let mut direction: Option<(Vec<u8>, Vec<u8>)> = None;
    for (c, channel) in config.channels.iter().enumerate() {
        let plane = frame.plane_mut(c);
        match channel {
            BevChannel::Drivable => painter.drivable(plane),
            BevChannel::Centerlines => painter.centerlines(plane),
            BevChannel::Route => painter.route(plane),
            BevChannel::Agents => painter.agents(plane),
            BevChannel::AgentsMinus05 | BevChannel::AgentsMinus10 => {
                painter.past(plane, past, channel.past_seconds().unwrap_or_default());
            }
            BevChannel::Ego => painter.ego(plane),
            BevChannel::RedLights => painter.red_lights(plane),
            BevChannel::LaneDirectionCos | BevChannel::LaneDirectionSin => {
                let (cos, sin) = direction.get_or_insert_with(|| painter.lane_direction());
                let src = if *channel == BevChannel::LaneDirectionCos {
                    cos
                } else {
                    sin
                };
                plane.copy_from_slice(src);
            }
        }
    }
    Ok(frame)
}

/// An axis-aligned box in the world frame: `[min x, min y, max x, max y]`.
type Bbox = [f64; 4];

/// The box that intersects nothing.
const EMPTY_BOX: Bbox = [
    f64::INFINITY,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
];

fn bbox_of<'a>(points: impl IntoIterator<Item = &'a Point>) -> Bbox {
    let mut b = EMPTY_BOX;
    for p in points {
        if p[0].is_finite() && p[1].is_finite() {
            b[0] = b[0].min(p[0]);
            b[1] = b[1].min(p[1]);
            b[2] = b[2].max(p[0]);
            b[3] = b[3].max(p[1]);
        }
    }
    b
}

fn intersects(a: &Bbox, b: &Bbox) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// What the renderer needs of a map beyond the map itself; a pure function of the map.
#[derive(Debug)]
struct MapIndex {
    /// The box of each polygon's exterior ring.
    polygon_boxes: Vec<Bbox>,
    /// The box of each lane's centre line.
    lane_boxes: Vec<Bbox>,
    /// The first polygon with each id (as [`Map::polygon`]).
    polygon_by_id: HashMap<String, usize, BuildHasherDefault<Fnv>>,
    /// Per lane, its polygon (same id, layer lane or lane connector), if any.
    lane_polygon: Vec<Option<usize>>,
    /// The polygons of a drivable layer, in map order.
    drivable: Vec<usize>,
}

impl MapIndex {
    fn new(map: &Map) -> Self {
        let polygon_boxes = map.polygons.iter().map(|p| bbox_of(&p.exterior)).collect();
        let lane_boxes = map.lanes.iter().map(|l| bbox_of(&l.centerline)).collect();
        let mut polygon_by_id =
            HashMap::with_capacity_and_hasher(map.polygons.len(), BuildHasherDefault::default());
        for (i, p) in map.polygons.iter().enumerate() {
            polygon_by_id.entry(p.id.clone()).or_insert(i);
        }
        let lane_polygon = map
            .lanes
            .iter()
            .map(|lane| {
                polygon_by_id.get(&lane.id).copied().filter(|&i| {
                    matches!(
                        map.polygons[i].layer,
                        MapLayer::Lane | MapLayer::LaneConnector
                    )
                })
            })
            .collect();
        let drivable = map
            .polygons
            .iter()
            .enumerate()
            .filter(|(_, p)| p.layer.is_drivable())
            .map(|(i, _)| i)
            .collect();
        MapIndex {
            polygon_boxes,
            lane_boxes,
            polygon_by_id,
            lane_polygon,
            drivable,
        }
    }
}

/// FNV-1a: a fast, fixed hasher for the id index (lookups only, so its order never shows).
#[derive(Clone, Copy, Debug)]
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Hasher for Fnv {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

thread_local! {
    /// The indices of the maps this thread rendered last, most recent first. A `Weak` keeps the map's
    /// allocation (not its contents) alive, so its address cannot be reused by another map while the
    /// entry exists, and a map changed through `Arc::make_mut` moves to a new address.
    static MAP_INDICES: RefCell<Vec<(Weak<Map>, Rc<MapIndex>)>> = const { RefCell::new(Vec::new()) };
}

fn map_index(map: &Arc<Map>) -> Rc<MapIndex> {
    MAP_INDICES.with(|cache| {
        let mut cache = cache.borrow_mut();
        cache.retain(|(weak, _)| weak.strong_count() > 0);
        if let Some(pos) = cache
            .iter()
            .position(|(weak, _)| std::ptr::eq(weak.as_ptr(), Arc::as_ptr(map)))
        {
            let entry = cache.remove(pos);
            let index = Rc::clone(&entry.1);
            cache.insert(0, entry);
            return index;
        }
        let index = Rc::new(MapIndex::new(map));
        cache.insert(0, (Arc::downgrade(map), Rc::clone(&index)));
        cache.truncate(CACHED_MAPS);
        index
    })
}

/// World → pixel coordinates (`[u, v]`, raster module) for one ego pose and config.
#[derive(Clone, Copy, Debug)]
struct View {
    pose: Pose,
    sin: f64,
    cos: f64,
    px_per_m: f64,
    ahead_px: f64,
    half_width_px: f64,
}

impl View {
    fn new(pose: Pose, config: &BevConfig) -> Self {
        let (sin, cos) = pose.heading.sin_cos();
        View {
            pose,
            sin,
            cos,
            px_per_m: 1.0 / config.metres_per_px,
            ahead_px: config.ahead_m / config.metres_per_px,
            half_width_px: f64::from(config.width_px) / 2.0,
        }
    }

    /// The pixel coordinates of world point `p` (non-finite in, non-finite out).
    fn px(&self, p: &Point) -> Px {
        let dx = p[0] - self.pose.x;
        let dy = p[1] - self.pose.y;
        let forward = self.cos * dx + self.sin * dy;
        let left = -self.sin * dx + self.cos * dy;
        [
            self.half_width_px - left * self.px_per_m,
            self.ahead_px - forward * self.px_per_m,
        ]
    }

    /// The world box around the raster (its four corners), for culling.
    fn footprint(&self, config: &BevConfig) -> Bbox {
        let m = config.metres_per_px;
        let back = config.ahead_m - f64::from(config.height_px) * m;
        let half = f64::from(config.width_px) * m / 2.0;
        let corners = [
            self.pose.offset(config.ahead_m, half),
            self.pose.offset(config.ahead_m, -half),
            self.pose.offset(back, half),
            self.pose.offset(back, -half),
        ];
        let mut b = bbox_of(&corners);
        // A little slack against rounding at the border.
        let slack = m;
        b[0] -= slack;
        b[1] -= slack;
        b[2] += slack;
        b[3] += slack;
        b
    }
}

/// A centre-line segment in pixel coordinates with its direction relative to the ego.
#[derive(Clone, Copy, Debug)]
struct Segment {
    a: Px,
    d: Px,
    inv_len2: f64,
    cos: f64,
    sin: f64,
}

impl Segment {
    fn distance2(&self, p: Px) -> f64 {
        let pa = [p[0] - self.a[0], p[1] - self.a[1]];
        let t = ((pa[0] * self.d[0] + pa[1] * self.d[1]) * self.inv_len2).clamp(0.0, 1.0);
        let e = [pa[0] - self.d[0] * t, pa[1] - self.d[1] * t];
        e[0] * e[0] + e[1] * e[1]
    }

    /// `[u min, v min, u max, v max]`.
    fn bounds(&self) -> [f64; 4] {
        let b = [self.a[0] + self.d[0], self.a[1] + self.d[1]];
        [
            self.a[0].min(b[0]),
            self.a[1].min(b[1]),
            self.a[0].max(b[0]),
            self.a[1].max(b[1]),
        ]
    }
}

/// The first, first-of-smallest-distance segment of `segments` for `p`, and its squared distance.
fn nearest<'s>(segments: impl Iterator<Item = (u32, &'s Segment)>, p: Px) -> (f64, u32) {
    let mut best = f64::INFINITY;
    let mut best_i = u32::MAX;
    for (i, s) in segments {
        let d2 = s.distance2(p);
        if d2 < best {
            best = d2;
            best_i = i;
        }
    }
    (best, best_i)
}

/// Whether direction `cos` of a lane whose segments have keys from `key` on replaces what a cell holds
/// (`held_cos` from the segment with key `held`): a larger cos, or the same from a lane earlier in map
/// order (smaller keys; the lanes' key ranges do not overlap).
fn beats(cos: f64, key: u32, held_cos: f64, held: u32) -> bool {
    cos > held_cos || (cos == held_cos && key < held)
}

/// Columns per bucket of the lane-direction search.
const TILE_COLUMNS: usize = 4;

/// The segments of one lane bucketed by tile (one row × [`TILE_COLUMNS`] columns): each tile lists, in
/// increasing order, at least every segment whose box grown by `r` pixels reaches a cell centre of the
/// tile, with the largest cos among them. Only the tiles some segment reaches are stored.
#[derive(Debug, Default)]
struct Tiles {
    /// First row and first block of the stored region, and its size in blocks.
    row0: usize,
    rows: usize,
    block0: usize,
    blocks: usize,
    /// Per segment, the rows and blocks it reaches (inclusive), if any.
    reach: Vec<Option<[usize; 4]>>,
    start: Vec<usize>,
    cursor: Vec<usize>,
    items: Vec<u32>,
    max_cos: Vec<f64>,
}

impl Tiles {
    fn build(&mut self, segments: &[Segment], r: f64, w: usize, h: usize) {
        let (wf, hf) = (w as f64, h as f64);
        let tile = TILE_COLUMNS as f64;
        let last_block = w.div_ceil(TILE_COLUMNS) - 1;
        // Rows whose centre lies in [v min − r, v max + r]; blocks reaching [u min − r, u max + r].
        self.reach.clear();
        let mut region = [usize::MAX, usize::MAX, 0, 0];
        for s in segments {
            let b = s.bounds();
            let reach = if b[2] + r < 0.0 || b[0] - r > wf || b[3] + r < 0.0 || b[1] - r > hf {
                None
            } else {
                let r0 = raster::ceil_clamped(b[1] - r - 0.5, hf);
                let r1 = raster::floor_nonneg((b[3] + r - 0.5).clamp(0.0, hf)).min(h - 1);
                let b0 = raster::floor_nonneg(((b[0] - r) / tile).clamp(0.0, wf)).min(last_block);
                let b1 = raster::floor_nonneg(((b[2] + r) / tile).clamp(0.0, wf)).min(last_block);
                (r1 >= r0 && r0 < h).then_some([r0, r1, b0, b1])
            };
            if let Some([r0, r1, b0, b1]) = reach {
                region = [
                    region[0].min(r0),
                    region[1].min(b0),
                    region[2].max(r1),
                    region[3].max(b1),
                ];
            }
            self.reach.push(reach);
        }
        if region[0] == usize::MAX {
            (self.row0, self.rows, self.block0, self.blocks) = (0, 0, 0, 0);
            self.start.clear();
            self.start.push(0);
            self.items.clear();
            self.max_cos.clear();
            return;
        }
        self.row0 = region[0];
        self.rows = region[2] - region[0] + 1;
        self.block0 = region[1];
        self.blocks = region[3] - region[1] + 1;
        let n = self.rows * self.blocks;
        self.start.clear();
        self.start.resize(n + 1, 0);
        self.max_cos.clear();
        self.max_cos.resize(n, f64::NEG_INFINITY);
        for (s, reach) in segments.iter().zip(&self.reach) {
            if let Some([r0, r1, b0, b1]) = *reach {
                for row in r0..=r1 {
                    let base = (row - self.row0) * self.blocks;
                    for t in base + b0 - self.block0..=base + b1 - self.block0 {
                        self.start[t + 1] += 1;
                        self.max_cos[t] = self.max_cos[t].max(s.cos);
                    }
                }
            }
        }
        for t in 0..n {
            self.start[t + 1] += self.start[t];
        }
        self.items.clear();
        self.items.resize(self.start[n], 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..n]);
        for (i, reach) in self.reach.iter().enumerate() {
            if let Some([r0, r1, b0, b1]) = *reach {
                for row in r0..=r1 {
                    let base = (row - self.row0) * self.blocks;
                    for slot in &mut self.cursor[base + b0 - self.block0..=base + b1 - self.block0]
                    {
                        self.items[*slot] = i as u32;
                        *slot += 1;
                    }
                }
            }
        }
    }

    /// The tile of cell (row, col): its segments and their largest cos.
    fn of(&self, row: usize, col: usize) -> (&[u32], f64) {
        let block = col / TILE_COLUMNS;
        if row < self.row0
            || row >= self.row0 + self.rows
            || block < self.block0
            || block >= self.block0 + self.blocks
        {
            return (&[], f64::NEG_INFINITY);
        }
        let t = (row - self.row0) * self.blocks + block - self.block0;
        match (self.start.get(t..t + 2), self.max_cos.get(t)) {
            (Some(&[a, b]), Some(&c)) => (self.items.get(a..b).unwrap_or(&[]), c),
            _ => (&[], f64::NEG_INFINITY),
        }
    }
}

/// A lane drawn in the lane-direction channels: its map index, polygon, segments and largest cos.
#[derive(Clone, Debug)]
struct LaneWork {
    lane: u32,
    polygon: usize,
    segments: Range<usize>,
    max_cos: f64,
}

/// Draws the channels of one scene, with reusable scratch space.
struct Painter<'a> {
    scene: &'a Scene,
    index: &'a MapIndex,
    view: View,
    footprint: Bbox,
    width: usize,
    height: usize,
    metres_per_px: f64,
    filler: Filler,
    /// The rings being drawn: points and each ring's range of them.
    points: Vec<Px>,
    rings: Vec<Range<usize>>,
}

impl<'a> Painter<'a> {
    fn new(scene: &'a Scene, index: &'a MapIndex, pose: Pose, config: &BevConfig) -> Self {
        let view = View::new(pose, config);
        Painter {
            scene,
            index,
            view,
            footprint: view.footprint(config),
            width: config.width_px as usize,
            height: config.height_px as usize,
            metres_per_px: config.metres_per_px,
            filler: Filler::default(),
            points: Vec::new(),
            rings: Vec::new(),
        }
    }

    /// Loads the rings of map polygon `i` into `points` / `rings`, or returns `false` if it is culled.
    fn load_polygon(&mut self, i: usize) -> bool {
        let (Some(polygon), Some(bbox)) = (
            self.scene.map.polygons.get(i),
            self.index.polygon_boxes.get(i),
        ) else {
            return false;
        };
        if !intersects(bbox, &self.footprint) {
            return false;
        }
        self.points.clear();
        self.rings.clear();
        let view = self.view;
        for ring in std::iter::once(&polygon.exterior).chain(&polygon.holes) {
            let start = self.points.len();
            self.points.extend(ring.iter().map(|p| view.px(p)));
            self.rings.push(start..self.points.len());
        }
        true
    }

    /// Loads one box (four world corners).
    fn load_box(&mut self, corners: &[Point; 4]) {
        self.points.clear();
        self.rings.clear();
        let view = self.view;
        self.points.extend(corners.iter().map(|p| view.px(p)));
        self.rings.push(0..4);
    }

    /// Fills what is loaded with 255.
    fn fill_loaded(&mut self, plane: &mut [u8]) {
        let points = &self.points;
        self.filler.fill(
            self.rings.iter().map(|r| &points[r.clone()]),
            plane,
            self.width,
            self.height,
            255,
        );
    }

    fn fill_polygon(&mut self, plane: &mut [u8], i: usize) {
        if self.load_polygon(i) {
            self.fill_loaded(plane);
        }
    }

    fn fill_box(&mut self, plane: &mut [u8], corners: &[Point; 4]) {
        self.load_box(corners);
        self.fill_loaded(plane);
    }

    /// The polygon with this id, if its layer is one of `layers`.
    fn polygon_in(&self, id: &str, layers: &[MapLayer]) -> Option<usize> {
        let i = *self.index.polygon_by_id.get(id)?;
        let polygon: &MapPolygon = self.scene.map.polygons.get(i)?;
        layers.contains(&polygon.layer).then_some(i)
    }

    fn drivable(&mut self, plane: &mut [u8]) {
        let index = self.index;
        for &i in &index.drivable {
            self.fill_polygon(plane, i);
        }
    }

    fn centerlines(&mut self, plane: &mut [u8]) {
        let view = self.view;
        for (lane, bbox) in self.scene.map.lanes.iter().zip(&self.index.lane_boxes) {
            if intersects(bbox, &self.footprint) {
                raster::polyline(
                    plane,
                    self.width,
                    self.height,
                    lane.centerline.iter().map(|p| view.px(p)),
                    255,
                );
            }
        }
    }

    fn route(&mut self, plane: &mut [u8]) {
        let scene = self.scene;
        for id in &scene.route.lane_ids {
            if let Some(i) = self.polygon_in(id, &[MapLayer::Lane, MapLayer::LaneConnector]) {
                self.fill_polygon(plane, i);
            }
        }
    }

    fn agents(&mut self, plane: &mut [u8]) {
        let scene = self.scene;
        for agent in &scene.agents {
            if let Some(corners) = agent.corners(0) {
                self.fill_box(plane, &corners);
            }
        }
    }

    fn past(&mut self, plane: &mut [u8], past: &[PastAgents], seconds: f64) {
        let Some(entry) = past
            .iter()
            .find(|p| (p.seconds_before_t0 - seconds).abs() <= PAST_TOLERANCE_S)
        else {
            return;
        };
        for b in &entry.boxes {
            self.fill_box(plane, &b.corners);
        }
    }

    fn ego(&mut self, plane: &mut [u8]) {
        let corners = self.scene.ego.vehicle.corners(&self.view.pose);
        self.fill_box(plane, &corners);
    }

    fn red_lights(&mut self, plane: &mut [u8]) {
        let scene = self.scene;
        if !scene.source.lights_scorable {
            return;
        }
        for light in &scene.traffic_lights {
            if light.states.first().is_some_and(|s| s.is_red())
                && let Some(i) =
                    self.polygon_in(&light.lane_connector_id, &[MapLayer::LaneConnector])
            {
                self.fill_polygon(plane, i);
            }
        }
    }

    /// The cos and sin planes (module doc). Lanes are visited by decreasing largest cos; a cell keeps
    /// the lane with the largest cos, on a tie the first in map order, whatever the visiting order; a
    /// lane or tile whose largest cos cannot beat what a cell holds skips the cell's search.
    fn lane_direction(&mut self) -> (Vec<u8>, Vec<u8>) {
        let (w, h) = (self.width, self.height);
        let n = w * h;
        // Per cell, the segment it takes (an index into `segments`, which are in map order of their
        // lanes, so a smaller index is an earlier lane), u32::MAX for none.
        let mut best = vec![u32::MAX; n];
        let r = (DIRECTION_SEARCH_M / self.metres_per_px).max(1.5);
        let r2 = r * r;
        let scene = self.scene;
        let index = self.index;
        let mut segments: Vec<Segment> = Vec::new();
        let mut work: Vec<LaneWork> = Vec::new();
        for (li, (lane, polygon)) in scene.map.lanes.iter().zip(&index.lane_polygon).enumerate() {
            let Some(polygon) = *polygon else {
                continue;
            };
            if !index
                .polygon_boxes
                .get(polygon)
                .is_some_and(|b| intersects(b, &self.footprint))
            {
                continue;
            }
            let start = segments.len();
            self.lane_segments(&lane.centerline, &mut segments);
            if segments.len() > start {
                let max_cos = segments[start..]
                    .iter()
                    .fold(f64::NEG_INFINITY, |m, s| m.max(s.cos));
                work.push(LaneWork {
                    lane: li as u32,
                    polygon,
                    segments: start..segments.len(),
                    max_cos,
                });
            }
        }
        work.sort_by(|a, b| b.max_cos.total_cmp(&a.max_cos).then(a.lane.cmp(&b.lane)));
        let mut tiles = Tiles::default();
        for job in &work {
            if !self.load_polygon(job.polygon) {
                continue;
            }
            let segs = &segments[job.segments.clone()];
            tiles.build(segs, r, w, h);
            // The key of this lane's segments in `best`.
            let first = job.segments.start as u32;
            let all = &segments;
            // A segment known to be within `r` of the last cell searched: a witness that the
            // nearest segment of a nearby cell is among its tile's.
            let mut witness: Option<u32> = None;
            let points = &self.points;
            self.filler.spans(
                self.rings.iter().map(|range| &points[range.clone()]),
                w,
                h,
                |row, c0, c1| {
                    let v = row as f64 + 0.5;
                    for col in c0..c1 {
                        let cell = row * w + col;
                        let Some(&held) = best.get(cell) else {
                            continue;
                        };
                        let held_cos = all.get(held as usize).map_or(f64::NEG_INFINITY, |s| s.cos);
                        let beats = |cos: f64| beats(cos, first, held_cos, held);
                        if !beats(job.max_cos) {
                            continue;
                        }
                        let p = [col as f64 + 0.5, v];
                        let (candidates, tile_cos) = tiles.of(row, col);
                        if !beats(tile_cos)
                            && witness
                                .and_then(|i| segs.get(i as usize))
                                .is_some_and(|s| s.distance2(p) <= r2)
                        {
                            continue;
                        }
                        let (d2, mut i) = nearest(
                            candidates
                                .iter()
                                .filter_map(|&i| segs.get(i as usize).map(|s| (i, s))),
                            p,
                        );
                        if d2 <= r2 {
                            witness = Some(i);
                        } else {
                            // Nothing within the local radius: search the whole centre line.
                            i = nearest((0u32..).zip(segs), p).1;
                        }
                        if let Some(s) = segs.get(i as usize)
                            && beats(s.cos)
                        {
                            best[cell] = first + i;
                        }
                    }
                },
            );
        }
        // Round half up (= round for these positive values) without a libm call.
        let encode = |v: f64| (128.5 + 127.0 * v).clamp(1.0, 255.0) as u8;
        let mut cos = vec![128u8; n];
        let mut sin = vec![128u8; n];
        for ((c, s), &b) in cos.iter_mut().zip(sin.iter_mut()).zip(&best) {
            if let Some(segment) = segments.get(b as usize) {
                *c = encode(segment.cos);
                *s = encode(segment.sin);
            }
        }
        (cos, sin)
    }

    /// Appends the segments of a centre line in pixel coordinates to `out` (non-finite points
    /// skipped, zero-length segments dropped).
    fn lane_segments(&self, centerline: &[Point], out: &mut Vec<Segment>) {
        let mut prev: Option<Px> = None;
        for p in centerline {
            let q = self.view.px(p);
            if !(q[0].is_finite() && q[1].is_finite()) {
                continue;
            }
            if let Some(a) = prev {
                let d = [q[0] - a[0], q[1] - a[1]];
                let len2 = d[0] * d[0] + d[1] * d[1];
                if len2 > 0.0 && len2.is_finite() {
                    let len = len2.sqrt();
                    // Local frame: forward = −v, left = −u.
                    out.push(Segment {
                        a,
                        d,
                        inv_len2: 1.0 / len2,
                        cos: -d[1] / len,
                        sin: -d[0] / len,
                    });
                }
            }
            prev = Some(q);
        }
    }
}
