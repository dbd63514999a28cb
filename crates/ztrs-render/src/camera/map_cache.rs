//! What the camera needs of a map, prepared once per map and shared: polygons with finite points and
//! normalised winding (exterior counter-clockwise, holes clockwise) and their boxes, the lane polygons by
//! id, the lane starts, and the painted lines (lane boundaries, centre-line dashes, stop lines) as short
//! segments in a uniform grid.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, Weak};
use ztrs_scene::{Map, Point};

/// Longest centre-line dash, metres, then this gap.
const DASH_M: f64 = 2.0;
const GAP_M: f64 = 4.0;
/// The longest polyline piece that gets dashes, metres.
const MAX_DASHED_M: f64 = 20_000.0;
/// Maps kept by one renderer.
const CACHED_MAPS: usize = 8;

/// A polygon: finite rings, exterior first, winding normalised.
#[derive(Debug)]
pub(super) struct Poly {
    /// min x, min y, max x, max y.
    pub(super) bbox: [f64; 4],
    pub(super) rings: Vec<Vec<Point>>,
}

/// What a painted segment is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SegKind {
    /// A lane's left or right boundary (lanes outside intersections).
    Boundary,
    /// A dash of a lane's centre line (lanes outside intersections).
    Centre,
    /// A stop line.
    Stop,
}

/// A painted segment.
#[derive(Clone, Copy, Debug)]
pub(super) struct Seg {
    pub(super) a: Point,
    pub(super) b: Point,
    pub(super) kind: SegKind,
}

/// The camera's view of one map.
#[derive(Debug)]
pub(super) struct MapData {
    pub(super) polys: Vec<Poly>,
    /// Indices of the drivable polygons.
    pub(super) drivable: Vec<u32>,
    /// Lane id -> polygon (the map polygon of that id, else one made of the lane's boundaries).
    pub(super) lane_poly: HashMap<String, u32>,
    /// Lane id -> first finite centre-line point.
    pub(super) lane_start: HashMap<String, Point>,
    pub(super) segs: Vec<Seg>,
    grid: Grid,
}

#[derive(Debug)]
struct Grid {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: cell k holds `items[start[k]..start[k + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

fn finite(p: &Point) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

fn signed_area(ring: &[Point]) -> f64 {
    let n = ring.len();
    let (ox, oy) = (ring[0][0], ring[0][1]);
    (0..n)
        .map(|i| {
            let a = ring[i];
            let b = ring[(i + 1) % n];
            (a[0] - ox) * (b[1] - oy) - (b[0] - ox) * (a[1] - oy)
        })
        .sum::<f64>()
        / 2.0
}

/// Finite points of a ring, wound counter-clockwise (`ccw`) or clockwise; `None` with fewer than 3.
fn clean_ring(ring: &[Point], ccw: bool) -> Option<Vec<Point>> {
    let mut r: Vec<Point> = ring.iter().copied().filter(finite).collect();
    if r.len() < 3 {
        return None;
    }
    let area = signed_area(&r);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    if (area > 0.0) != ccw {
        r.reverse();
    }
    Some(r)
}

fn make_poly(exterior: &[Point], holes: &[Vec<Point>]) -> Option<Poly> {
    let ext = clean_ring(exterior, true)?;
    let mut bbox = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in &ext {
        bbox = [
            bbox[0].min(p[0]),
            bbox[1].min(p[1]),
            bbox[2].max(p[0]),
            bbox[3].max(p[1]),
        ];
    }
    let mut rings = vec![ext];
    rings.extend(holes.iter().filter_map(|h| clean_ring(h, false)));
    Some(Poly { bbox, rings })
}

/// Points off the chord by less than this (m) are dropped from painted lines.
const SIMPLIFY_M: f64 = 0.02;

/// The finite points of a polyline, simplified (Douglas-Peucker, `SIMPLIFY_M`).
fn simplify(line: &[Point]) -> Vec<Point> {
    let pts: Vec<Point> = line.iter().copied().filter(finite).collect();
    if pts.len() < 3 {
        return pts;
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0, pts.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        let (a, b) = (pts[i], pts[j]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let mut worst = (0.0, 0);
        for (k, p) in pts.iter().enumerate().take(j).skip(i + 1) {
            let (px, py) = (p[0] - a[0], p[1] - a[1]);
            let d = if len > 0.0 {
                (px * dy - py * dx).abs() / len
            } else {
                (px * px + py * py).sqrt()
            };
            if d > worst.0 {
                worst = (d, k);
            }
        }
        if worst.0 > SIMPLIFY_M {
            keep[worst.1] = true;
            stack.push((i, worst.1));
            stack.push((worst.1, j));
        }
    }
    pts.into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// Dashes along a polyline: `DASH_M` on, `GAP_M` off, from its start.
fn dashes(line: &[Point], out: &mut Vec<(Point, Point)>) {
    let period = DASH_M + GAP_M;
    let mut s = 0.0; // arc length at the start of the current piece
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        // (A piece longer than any road is bad data: no dashes on it.)
        if !(len > 0.0 && len <= MAX_DASHED_M) {
            s += if len.is_finite() { len } else { 0.0 };
            continue;
        }
        let at = |t: f64| {
            let q = (t - s) / len;
            [a[0] + (b[0] - a[0]) * q, a[1] + (b[1] - a[1]) * q]
        };
        // The first dash that may overlap [s, s + len].
        let mut k = (s / period).floor();
        loop {
            let d0 = k * period;
            let d1 = d0 + DASH_M;
            if d0 >= s + len {
                break;
            }
            let (t0, t1) = (d0.max(s), d1.min(s + len));
            if t1 > t0 {
                out.push((at(t0), at(t1)));
            }
            k += 1.0;
        }
        s += len;
    }
}

impl MapData {
    fn new(map: &Map) -> Self {
        let mut polys = Vec::new();
        let mut drivable = Vec::new();
        let mut by_id: HashMap<&str, u32> = HashMap::new();
        for p in &map.polygons {
            if let Some(poly) = make_poly(&p.exterior, &p.holes) {
                let k = polys.len() as u32;
                if p.layer.is_drivable() {
                    drivable.push(k);
                }
                by_id.entry(p.id.as_str()).or_insert(k);
                polys.push(poly);
            }
        }
        let mut lane_poly = HashMap::new();
        let mut lane_start = HashMap::new();
        let mut segs = Vec::new();
        let mut seen: HashSet<[i64; 4]> = HashSet::new();
        let key = |a: Point, b: Point| {
            let q = |v: f64| (v * 100.0).round() as i64;
            let (a, b) = if (a[0], a[1]) <= (b[0], b[1]) {
                (a, b)
            } else {
                (b, a)
            };
            [q(a[0]), q(a[1]), q(b[0]), q(b[1])]
        };
        let mut dash = Vec::new();
        for lane in &map.lanes {
            if let Some(&k) = by_id.get(lane.id.as_str()) {
                lane_poly.insert(lane.id.clone(), k);
            } else {
                let mut ring = lane.left_boundary.clone();
                ring.extend(lane.right_boundary.iter().rev().copied());
                if let Some(poly) = make_poly(&ring, &[]) {
                    lane_poly.insert(lane.id.clone(), polys.len() as u32);
                    polys.push(poly);
                }
            }
            if let Some(p) = lane.centerline.iter().find(|p| finite(p)) {
                lane_start.insert(lane.id.clone(), *p);
            }
            if !lane.is_connector {
                for line in [&lane.left_boundary, &lane.right_boundary] {
                    for w in simplify(line).windows(2) {
                        if seen.insert(key(w[0], w[1])) {
                            segs.push(Seg {
                                a: w[0],
                                b: w[1],
                                kind: SegKind::Boundary,
                            });
                        }
                    }
                }
                dash.clear();
                dashes(&simplify(&lane.centerline), &mut dash);
                segs.extend(dash.iter().map(|&(a, b)| Seg {
                    a,
                    b,
                    kind: SegKind::Centre,
                }));
            }
        }
        for stop in &map.stop_lines {
            if finite(&stop.start) && finite(&stop.end) {
                segs.push(Seg {
                    a: stop.start,
                    b: stop.end,
                    kind: SegKind::Stop,
                });
            }
        }
        let (grid, segs) = Grid::new(segs);
        MapData {
            polys,
            drivable,
            lane_poly,
            lane_start,
            segs,
            grid,
        }
    }

    /// Indices of the segments that may touch the box (min x, min y, max x, max y).
    pub(super) fn query(&self, bbox: [f64; 4], out: &mut Vec<u32>) {
        self.grid.query(bbox, out);
    }
}

impl Grid {
    /// Splits the segments into pieces no longer than a cell and files each by its midpoint.
    fn new(segs: Vec<Seg>) -> (Grid, Vec<Seg>) {
        let mut bbox = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for s in &segs {
            for p in [s.a, s.b] {
                bbox = [
                    bbox[0].min(p[0]),
                    bbox[1].min(p[1]),
                    bbox[2].max(p[0]),
                    bbox[3].max(p[1]),
                ];
            }
        }
        if segs.is_empty() {
            bbox = [0.0, 0.0, 0.0, 0.0];
        }
        let extent = (bbox[2] - bbox[0]).max(bbox[3] - bbox[1]);
        let cell = (extent / 256.0).max(32.0);
        let nx = ((bbox[2] - bbox[0]) / cell).floor() as usize + 1;
        let ny = ((bbox[3] - bbox[1]) / cell).floor() as usize + 1;
        let mut pieces = Vec::with_capacity(segs.len());
        for s in segs {
            let len = (s.b[0] - s.a[0]).hypot(s.b[1] - s.a[1]);
            let n = ((len / cell).ceil() as usize).clamp(1, 1 << 16);
            for i in 0..n {
                let t0 = i as f64 / n as f64;
                let t1 = (i + 1) as f64 / n as f64;
                let at = |t: f64| {
                    [
                        s.a[0] + (s.b[0] - s.a[0]) * t,
                        s.a[1] + (s.b[1] - s.a[1]) * t,
                    ]
                };
                pieces.push(Seg {
                    a: if i == 0 { s.a } else { at(t0) },
                    b: if i + 1 == n { s.b } else { at(t1) },
                    kind: s.kind,
                });
            }
        }
        let cell_of = |s: &Seg| {
            let mx = (s.a[0] + s.b[0]) / 2.0;
            let my = (s.a[1] + s.b[1]) / 2.0;
            let ix = (((mx - bbox[0]) / cell).floor().max(0.0) as usize).min(nx - 1);
            let iy = (((my - bbox[1]) / cell).floor().max(0.0) as usize).min(ny - 1);
            iy * nx + ix
        };
        let mut count = vec![0u32; nx * ny + 1];
        for s in &pieces {
            count[cell_of(s) + 1] += 1;
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![0u32; pieces.len()];
        for (i, s) in pieces.iter().enumerate() {
            let c = cell_of(s);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        (
            Grid {
                x0: bbox[0],
                y0: bbox[1],
                cell,
                nx,
                ny,
                start,
                items,
            },
            pieces,
        )
    }

    fn query(&self, bbox: [f64; 4], out: &mut Vec<u32>) {
        out.clear();
        let h = self.cell / 2.0;
        let range = |lo: f64, hi: f64, o: f64, n: usize| {
            let a = ((lo - h - o) / self.cell).floor();
            let b = ((hi + h - o) / self.cell).floor();
            if !(a.is_finite() && b.is_finite()) || b < 0.0 || a > (n - 1) as f64 {
                return None;
            }
            Some((a.max(0.0) as usize, (b as usize).min(n - 1)))
        };
        let (Some((x0, x1)), Some((y0, y1))) = (
            range(bbox[0], bbox[2], self.x0, self.nx),
            range(bbox[1], bbox[3], self.y0, self.ny),
        ) else {
            return;
        };
        for iy in y0..=y1 {
            let row = iy * self.nx;
            let (a, b) = (
                self.start[row + x0] as usize,
                self.start[row + x1 + 1] as usize,
            );
            out.extend_from_slice(&self.items[a..b]);
        }
    }
}

/// The maps a renderer has seen, keyed by the `Arc` they are shared by; a `Weak` guards against a freed
/// map whose address is reused, and against a map changed in place (`Arc::make_mut` disassociates it).
#[derive(Debug, Default)]
pub(super) struct Cache {
    entries: Mutex<Vec<(Weak<Map>, Arc<MapData>)>>,
}

impl Cache {
    /// The prepared data of `map`, built on first use.
    pub(super) fn get(&self, map: &Arc<Map>) -> Arc<MapData> {
        let mut entries = self
            .entries
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        entries.retain(|(w, _)| w.strong_count() > 0);
        if let Some((_, data)) = entries
            .iter()
            .find(|(w, _)| w.upgrade().is_some_and(|m| Arc::ptr_eq(&m, map)))
        {
            return Arc::clone(data);
        }
        let data = Arc::new(MapData::new(map));
        if entries.len() >= CACHED_MAPS {
            entries.remove(0);
        }
        entries.push((Arc::downgrade(map), Arc::clone(&data)));
        data
    }
}
