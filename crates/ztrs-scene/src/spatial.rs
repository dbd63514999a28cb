//! Spatial queries on scenes that placement and driving checks share (the long-tail generator, the
//! closed-loop simulator, reactive traffic): a Frenet frame along a polyline (also an agent's path),
//! the box of the ego vehicle at a rear-axle pose, oriented-box overlap (separating axes;
//! touching counts as overlap, as the metric's "intersects"), and point queries on a map's drivable
//! area (inside, distance). They decide no sub-score: the metric has its own exact predicates.

use crate::geometry::{Point, Pose, box_corners};
use crate::scene::{Map, MapPolygon, VehicleParameters};

/// Arc length and left offset along a polyline, extended straight past both ends.
#[derive(Clone, Debug)]
pub struct PolylineFrame {
    points: Vec<Point>,
    arc: Vec<f64>,
}

impl PolylineFrame {
    /// The frame of `centerline`; `None` with fewer than two distinct points.
    pub fn new(centerline: &[Point]) -> Option<PolylineFrame> {
        let points = distinct(centerline);
        (points.len() >= 2).then(|| PolylineFrame::of(points))
    }

    /// The frame of `points` continued straight for `metres` past its last distinct point along
    /// `heading` (a path that an object may run past its recorded end); never empty for `metres > 0`.
    pub fn extended(points: &[Point], heading: f64, metres: f64) -> PolylineFrame {
        let mut points = distinct(points);
        let last = points.last().copied().unwrap_or([0.0, 0.0]);
        points.push([
            last[0] + metres * heading.cos(),
            last[1] + metres * heading.sin(),
        ]);
        PolylineFrame::of(points)
    }

    fn of(points: Vec<Point>) -> PolylineFrame {
        let mut arc = vec![0.0];
        for w in points.windows(2) {
            let last = arc[arc.len() - 1];
            arc.push(last + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
        }
        PolylineFrame { points, arc }
    }

    /// The length of the centre line.
    pub fn length(&self) -> f64 {
        self.arc[self.arc.len() - 1]
    }

    fn segment(&self, s: f64) -> usize {
        self.arc
            .partition_point(|&a| a <= s)
            .clamp(1, self.points.len() - 1)
    }

    /// The heading of the centre line at `s`.
    pub fn heading(&self, s: f64) -> f64 {
        let i = self.segment(s);
        let (a, b) = (self.points[i - 1], self.points[i]);
        (b[1] - a[1]).atan2(b[0] - a[0])
    }

    /// The point on the line at progress `s` (on the first or last segment's extension outside it).
    pub fn point(&self, s: f64) -> Point {
        let i = self.segment(s);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let t = (s - self.arc[i - 1]) / (self.arc[i] - self.arc[i - 1]);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// Progress and (unsigned) distance of the closest point to `p` among the line's points with
    /// progress in `[from, to]` (segments are not extended); `None` when no segment reaches there.
    pub fn project_within(&self, p: Point, from: f64, to: f64) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        for i in 1..self.points.len() {
            if self.arc[i] < from || self.arc[i - 1] > to {
                continue;
            }
            let (a, b) = (self.points[i - 1], self.points[i]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
            let d = (p[0] - qx).hypot(p[1] - qy);
            let s = self.arc[i - 1] + t * len2.sqrt();
            if (from..=to).contains(&s) && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((s, d));
            }
        }
        best
    }

    /// The point at progress `s` and left offset `l`.
    pub fn to_global(&self, s: f64, l: f64) -> Point {
        let i = self.segment(s);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let len = self.arc[i] - self.arc[i - 1];
        let t = (s - self.arc[i - 1]) / len;
        let (ux, uy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
        [
            a[0] + t * (b[0] - a[0]) - l * uy,
            a[1] + t * (b[1] - a[1]) + l * ux,
        ]
    }

    /// Progress and signed left offset of the closest point to `p`.
    pub fn project(&self, p: Point) -> (f64, f64) {
        let mut best = (0.0, f64::INFINITY, 0.0);
        for i in 1..self.points.len() {
            let (a, b) = (self.points[i - 1], self.points[i]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let first = i == 1;
            let last = i == self.points.len() - 1;
            let mut t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
            if !first {
                t = t.max(0.0);
            }
            if !last {
                t = t.min(1.0);
            }
            let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
            let d = (p[0] - qx).hypot(p[1] - qy);
            if d < best.1 {
                let cross = dx * (p[1] - a[1]) - dy * (p[0] - a[0]);
                best = (
                    self.arc[i - 1] + t * len2.sqrt(),
                    d,
                    if cross >= 0.0 { d } else { -d },
                );
            }
        }
        (best.0, best.2)
    }
}

/// Points with every point within 1 µm of the one before it dropped.
fn distinct(points: &[Point]) -> Vec<Point> {
    let mut kept: Vec<Point> = Vec::with_capacity(points.len());
    for p in points {
        if kept
            .last()
            .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-6)
        {
            kept.push(*p);
        }
    }
    kept
}

/// The box (centre x, y, heading, length, width) of `vehicle` with its rear axle at `axle`, for
/// [`boxes_overlap`].
pub fn vehicle_box(vehicle: &VehicleParameters, axle: &Pose) -> (f64, f64, f64, f64, f64) {
    let c = axle.offset(vehicle.rear_axle_to_center(), 0.0);
    (c[0], c[1], axle.heading, vehicle.length(), vehicle.width)
}

/// `true` when two oriented boxes (centre x, y, heading, length, width) overlap or touch.
pub fn boxes_overlap(a: (f64, f64, f64, f64, f64), b: (f64, f64, f64, f64, f64)) -> bool {
    let ca = box_corners(a.0, a.1, a.2, a.3, a.4);
    let cb = box_corners(b.0, b.1, b.2, b.3, b.4);
    for heading in [
        a.2,
        a.2 + std::f64::consts::FRAC_PI_2,
        b.2,
        b.2 + std::f64::consts::FRAC_PI_2,
    ] {
        let (s, c) = heading.sin_cos();
        let range = |corners: &[Point; 4]| {
            corners
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let v = p[0] * c + p[1] * s;
                    (lo.min(v), hi.max(v))
                })
        };
        let (alo, ahi) = range(&ca);
        let (blo, bhi) = range(&cb);
        if ahi < blo || bhi < alo {
            return false;
        }
    }
    true
}

fn ring_contains(ring: &[Point], p: Point) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + n - 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The drivable polygons of a map with their bounding boxes, for point queries.
pub struct DrivableArea<'a> {
    polygons: Vec<(&'a MapPolygon, [f64; 4])>,
}

impl<'a> DrivableArea<'a> {
    /// The drivable layers of `map` (roadblocks, intersections, car parks).
    pub fn new(map: &'a Map) -> DrivableArea<'a> {
        let polygons = map
            .polygons
            .iter()
            .filter(|p| p.layer.is_drivable() && p.exterior.len() >= 3)
            .map(|p| {
                let bounds = p.exterior.iter().fold(
                    [
                        f64::INFINITY,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::NEG_INFINITY,
                    ],
                    |b, q| {
                        [
                            b[0].min(q[0]),
                            b[1].min(q[1]),
                            b[2].max(q[0]),
                            b[3].max(q[1]),
                        ]
                    },
                );
                (p, bounds)
            })
            .collect();
        DrivableArea { polygons }
    }

    /// `true` when `p` is inside some drivable polygon (outside its holes).
    pub fn contains(&self, p: Point) -> bool {
        self.polygons.iter().any(|(poly, b)| {
            p[0] >= b[0]
                && p[0] <= b[2]
                && p[1] >= b[1]
                && p[1] <= b[3]
                && ring_contains(&poly.exterior, p)
                && !poly.holes.iter().any(|h| ring_contains(h, p))
        })
    }
}

impl DrivableArea<'_> {
    /// The distance from `p` to the drivable area: 0 inside, else to the nearest polygon edge.
    pub fn distance(&self, p: Point) -> f64 {
        if self.contains(p) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for (poly, _) in &self.polygons {
            let ring = &poly.exterior;
            for i in 0..ring.len() {
                let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len2 = dx * dx + dy * dy;
                let t = if len2 > 0.0 {
                    (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                best = best.min((p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy));
            }
        }
        best
    }
}
