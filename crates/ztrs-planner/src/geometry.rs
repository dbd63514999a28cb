//! The planar predicates the leading-object search needs: distances between polygons and from polygons
//! to polylines (zero when they touch or overlap), and point-in-polygon. Plain `f64`; polygons are closed
//! implicitly (the last vertex connects to the first). Nothing here knows about scenes.

use ztrs_scene::Point;

fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn on_segment(p: Point, a: Point, b: Point) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether segments `ab` and `cd` share a point (touching included).
pub(crate) fn segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool {
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(a, c, d))
        || (d2 == 0.0 && on_segment(b, c, d))
        || (d3 == 0.0 && on_segment(c, a, b))
        || (d4 == 0.0 && on_segment(d, a, b))
}

/// The closest point of segment `ab` to `p`, as the fraction along `ab` (0 for a degenerate segment),
/// and its distance to `p`.
pub(crate) fn closest_on_segment(p: Point, a: Point, b: Point) -> (f64, f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let f = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (f, (p[0] - a[0] - f * dx).hypot(p[1] - a[1] - f * dy))
}

/// Distance from `p` to segment `ab`.
pub(crate) fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    closest_on_segment(p, a, b).1
}

fn segment_distance(a: Point, b: Point, c: Point, d: Point) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Whether `p` lies inside the ring (even-odd rule; boundary points may go either way).
pub(crate) fn point_in_ring(p: Point, ring: &[Point]) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn edges(ring: &[Point]) -> impl Iterator<Item = (Point, Point)> + '_ {
    let n = ring.len();
    (0..n).map(move |i| (ring[i], ring[(i + 1) % n]))
}

/// Distance between two polygons given by their exterior rings: 0 if they overlap or one contains the
/// other.
pub(crate) fn polygon_distance(a: &[Point], b: &[Point]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    if point_in_ring(a[0], b) || point_in_ring(b[0], a) {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for (p, q) in edges(a) {
        for (r, s) in edges(b) {
            best = best.min(segment_distance(p, q, r, s));
            if best == 0.0 {
                return 0.0;
            }
        }
    }
    best
}

/// Distance between a polyline and a polygon's exterior ring: 0 if the polyline enters the polygon.
pub(crate) fn polyline_polygon_distance(line: &[Point], ring: &[Point]) -> f64 {
    if line.is_empty() || ring.is_empty() {
        return f64::INFINITY;
    }
    if point_in_ring(line[0], ring) {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for w in line.windows(2) {
        for (r, s) in edges(ring) {
            best = best.min(segment_distance(w[0], w[1], r, s));
            if best == 0.0 {
                return 0.0;
            }
        }
    }
    if line.len() == 1 {
        for (r, s) in edges(ring) {
            best = best.min(point_segment_distance(line[0], r, s));
        }
    }
    best
}

/// The area centroid of a ring (the vertex mean for a degenerate ring).
pub(crate) fn ring_centroid(ring: &[Point]) -> Point {
    let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for (p, q) in edges(ring) {
        let c = p[0] * q[1] - q[0] * p[1];
        a2 += c;
        cx += (p[0] + q[0]) * c;
        cy += (p[1] + q[1]) * c;
    }
    if a2.abs() > 1e-12 {
        [cx / (3.0 * a2), cy / (3.0 * a2)]
    } else {
        let n = ring.len().max(1) as f64;
        let (sx, sy) = ring
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
        [sx / n, sy / n]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<Point> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn polygon_distances() {
        let a = square(0.0, 0.0, 1.0);
        assert_eq!(polygon_distance(&a, &square(3.0, 0.0, 1.0)), 2.0);
        assert_eq!(polygon_distance(&a, &square(1.0, 0.0, 1.0)), 0.0); // touching
        assert_eq!(polygon_distance(&a, &square(0.5, 0.5, 1.0)), 0.0); // overlapping
        assert_eq!(polygon_distance(&square(-1.0, -1.0, 5.0), &a), 0.0); // containing
        let d = polygon_distance(&a, &square(2.0, 2.0, 1.0));
        assert!((d - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn polyline_distances_and_centroids() {
        let ring = square(0.0, 0.0, 2.0);
        assert_eq!(
            polyline_polygon_distance(&[[-3.0, 1.0], [-1.0, 1.0]], &ring),
            1.0
        );
        assert_eq!(
            polyline_polygon_distance(&[[-3.0, 1.0], [5.0, 1.0]], &ring),
            0.0
        );
        assert_eq!(
            polyline_polygon_distance(&[[1.0, 1.0], [1.5, 1.0]], &ring),
            0.0
        );
        assert_eq!(ring_centroid(&ring), [1.0, 1.0]);
        assert!(point_in_ring([1.0, 1.0], &ring) && !point_in_ring([3.0, 1.0], &ring));
    }
}
