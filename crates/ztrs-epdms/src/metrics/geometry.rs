//! Planar predicates with shapely's (GEOS's) boundary semantics, decided exactly.
//!
//! - [`orient`] is the sign of a 2×2 determinant of coordinate differences: a floating-point filter
//!   (Shewchuk's `orient2d` bound) and, when the filter cannot decide, an exact expansion-arithmetic
//!   evaluation. Every predicate below is built on it, so "touching" and "on the boundary" are decided
//!   exactly for the given `f64` coordinates.
//! - "intersects" includes touching (closed sets); point-in-polygon is the strict interior (a point on an
//!   edge or a vertex is outside), holes respected.
//! - [`Obb`] holds the ideal oriented rectangle behind a set of computed corners. Its separating-axis test
//!   is a fast path with a margin: it answers only when the answer cannot differ from the exact predicate on
//!   the computed corners (which lie within rounding of the ideal rectangle), and says [`Tri::Unsure`]
//!   otherwise.
//! - GEOS's own floating-point formulas where the reference's numbers come from them: the point-to-segment
//!   distance, the segment projection factor and the polygon centroid.

/// A point, metres.
pub(crate) type Point = [f64; 2];

/// An axis-aligned box: `[min_x, min_y, max_x, max_y]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Aabb {
    pub(crate) min: Point,
    pub(crate) max: Point,
}

impl Aabb {
    /// The empty box (the identity of [`Aabb::union`]).
    pub(crate) const EMPTY: Aabb = Aabb {
        min: [f64::INFINITY, f64::INFINITY],
        max: [f64::NEG_INFINITY, f64::NEG_INFINITY],
    };

    /// The smallest box holding `points`.
    pub(crate) fn of(points: &[Point]) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in points {
            b.add(*p);
        }
        b
    }

    /// Grows the box to hold `p`. (Plain selects, branch-free: the inputs are finite.)
    #[inline]
    pub(crate) fn add(&mut self, p: Point) {
        self.min[0] = if p[0] < self.min[0] {
            p[0]
        } else {
            self.min[0]
        };
        self.min[1] = if p[1] < self.min[1] {
            p[1]
        } else {
            self.min[1]
        };
        self.max[0] = if p[0] > self.max[0] {
            p[0]
        } else {
            self.max[0]
        };
        self.max[1] = if p[1] > self.max[1] {
            p[1]
        } else {
            self.max[1]
        };
    }

    /// The union of two boxes.
    #[inline]
    pub(crate) fn union(&self, o: &Aabb) -> Aabb {
        let mut u = *self;
        u.add(o.min);
        u.add(o.max);
        u
    }

    /// The box grown by `d` on every side.
    #[inline]
    pub(crate) fn expand(&self, d: f64) -> Aabb {
        Aabb {
            min: [self.min[0] - d, self.min[1] - d],
            max: [self.max[0] + d, self.max[1] + d],
        }
    }

    /// The box moved by `d`. Rounding is monotonic, so this is exactly the bounding box of the moved
    /// points (`min fl(pᵢ + d) = fl(min pᵢ + d)`).
    #[inline]
    pub(crate) fn shift(&self, d: Point) -> Aabb {
        Aabb {
            min: [self.min[0] + d[0], self.min[1] + d[1]],
            max: [self.max[0] + d[0], self.max[1] + d[1]],
        }
    }

    /// Closed boxes overlap (touching counts). Exact: a `false` proves that whatever lies inside the two
    /// boxes is disjoint.
    #[inline]
    pub(crate) fn overlaps(&self, o: &Aabb) -> bool {
        self.min[0] <= o.max[0]
            && o.min[0] <= self.max[0]
            && self.min[1] <= o.max[1]
            && o.min[1] <= self.max[1]
    }

    /// `p` lies in the closed box.
    #[inline]
    pub(crate) fn contains(&self, p: Point) -> bool {
        self.min[0] <= p[0] && p[0] <= self.max[0] && self.min[1] <= p[1] && p[1] <= self.max[1]
    }
}

// ---------------------------------------------------------------------------------------------------------
// Exact orientation.

/// Half an ulp of 1: the unit roundoff of `f64`.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;
/// Shewchuk's `ccwerrboundA`: a bound on the rounding error of the filtered determinant.
const CCW_ERRBOUND_A: f64 = (3.0 + 16.0 * UNIT_ROUNDOFF) * UNIT_ROUNDOFF;
/// Dekker's splitter for 53-bit significands, 2^27 + 1.
const SPLITTER: f64 = 134_217_729.0;

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    let bv = x - a;
    let av = x - bv;
    (x, (a - av) + (b - bv))
}

#[inline]
fn two_diff(a: f64, b: f64) -> (f64, f64) {
    let x = a - b;
    let bv = a - x;
    let av = x + bv;
    (x, (a - av) + (bv - b))
}

#[inline]
fn split(a: f64) -> (f64, f64) {
    let c = SPLITTER * a;
    let big = c - a;
    let hi = c - big;
    (hi, a - hi)
}

#[inline]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let x = a * b;
    let (ahi, alo) = split(a);
    let (bhi, blo) = split(b);
    let err1 = x - ahi * bhi;
    let err2 = err1 - alo * bhi;
    let err3 = err2 - ahi * blo;
    (x, alo * blo - err3)
}

/// Adds `b` to the non-overlapping expansion `e[..n]` (Shewchuk's Grow-Expansion); returns the new length.
#[inline]
fn grow_expansion(e: &mut [f64; 16], n: usize, b: f64) -> usize {
    let mut q = b;
    for component in e.iter_mut().take(n) {
        let (s, h) = two_sum(q, *component);
        *component = h;
        q = s;
    }
    e[n] = q;
    n + 1
}

/// The exact sign of `(a − c) × (b − c)`, by expansion arithmetic (no rounding anywhere).
#[cold]
fn orient_exact(a: Point, b: Point, c: Point) -> i32 {
    let (acx, acx_t) = two_diff(a[0], c[0]);
    let (bcy, bcy_t) = two_diff(b[1], c[1]);
    let (acy, acy_t) = two_diff(a[1], c[1]);
    let (bcx, bcx_t) = two_diff(b[0], c[0]);
    let mut e = [0.0; 16];
    let mut n = 0;
    for (x, y, sign) in [
        (acx, bcy, 1.0),
        (acx, bcy_t, 1.0),
        (acx_t, bcy, 1.0),
        (acx_t, bcy_t, 1.0),
        (acy, bcx, -1.0),
        (acy, bcx_t, -1.0),
        (acy_t, bcx, -1.0),
        (acy_t, bcx_t, -1.0),
    ] {
        let (hi, lo) = two_product(x, y);
        n = grow_expansion(&mut e, n, sign * lo);
        n = grow_expansion(&mut e, n, sign * hi);
    }
    // The components are non-overlapping and ordered by magnitude: the largest non-zero one has the sign
    // of the sum.
    match e[..n].iter().rev().find(|v| **v != 0.0) {
        Some(v) if *v > 0.0 => 1,
        Some(_) => -1,
        None => 0,
    }
}

#[inline]
fn sign(v: f64) -> i32 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// Orientation of the triangle `a, b, c`: +1 counter-clockwise (`c` left of `a → b`), −1 clockwise,
/// 0 collinear. Exact for any finite input.
#[inline]
pub(crate) fn orient(a: Point, b: Point, c: Point) -> i32 {
    let detleft = (a[0] - c[0]) * (b[1] - c[1]);
    let detright = (a[1] - c[1]) * (b[0] - c[0]);
    let det = detleft - detright;
    let detsum = if detleft > 0.0 {
        if detright <= 0.0 {
            return sign(det);
        }
        detleft + detright
    } else if detleft < 0.0 {
        if detright >= 0.0 {
            return sign(det);
        }
        -detleft - detright
    } else {
        return sign(det);
    };
    let errbound = CCW_ERRBOUND_A * detsum;
    if det >= errbound || -det >= errbound {
        return sign(det);
    }
    orient_exact(a, b, c)
}

// ---------------------------------------------------------------------------------------------------------
// Exact predicates on segments, convex quadrilaterals and polygons.

/// The closed segments `p1 p2` and `q1 q2` share a point (touching counts; degenerate segments allowed).
pub(crate) fn segments_intersect(p1: Point, p2: Point, q1: Point, q2: Point) -> bool {
    let o1 = orient(p1, p2, q1);
    let o2 = orient(p1, p2, q2);
    if o1 * o2 > 0 {
        return false;
    }
    let o3 = orient(q1, q2, p1);
    let o4 = orient(q1, q2, p2);
    if o3 * o4 > 0 {
        return false;
    }
    if o1 == 0 && o2 == 0 {
        // Collinear (or a degenerate segment on the other's line): the closed extents must overlap.
        return p1[0].min(p2[0]) <= q1[0].max(q2[0])
            && q1[0].min(q2[0]) <= p1[0].max(p2[0])
            && p1[1].min(p2[1]) <= q1[1].max(q2[1])
            && q1[1].min(q2[1]) <= p1[1].max(p2[1]);
    }
    true
}

/// The sign of the ring's area (+1 counter-clockwise, −1 clockwise, 0 degenerate), for a convex quad.
#[inline]
fn quad_orientation(q: &[Point; 4]) -> i32 {
    let o = orient(q[0], q[1], q[2]);
    if o != 0 { o } else { orient(q[0], q[2], q[3]) }
}

/// Some edge line of the convex quad `a` has every point of `pts` strictly on its outer side.
#[inline]
fn separated_by_quad_edges(a: &[Point; 4], ori: i32, pts: &[Point]) -> bool {
    (0..4).any(|i| {
        let (e0, e1) = (a[i], a[(i + 1) % 4]);
        pts.iter().all(|q| orient(e0, e1, *q) * ori < 0)
    })
}

/// The closed convex quadrilaterals `a` and `b` (corner rings of either orientation) intersect, touching
/// included. Exact separating-axis test: two closed convex polygons are disjoint iff one of their edge
/// lines has the other polygon strictly on its outer side.
pub(crate) fn quads_intersect(a: &[Point; 4], b: &[Point; 4]) -> bool {
    let oa = quad_orientation(a);
    let ob = quad_orientation(b);
    if oa == 0 || ob == 0 {
        return quads_intersect_by_edges(a, b);
    }
    !(separated_by_quad_edges(a, oa, b) || separated_by_quad_edges(b, ob, a))
}

/// The same predicate by edge intersections and containment (used for degenerate quads).
fn quads_intersect_by_edges(a: &[Point; 4], b: &[Point; 4]) -> bool {
    for i in 0..4 {
        for j in 0..4 {
            if segments_intersect(a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4]) {
                return true;
            }
        }
    }
    point_in_convex_quad(a[0], b) || point_in_convex_quad(b[0], a)
}

/// `p` lies strictly inside the convex quad `q` (false for a degenerate quad).
pub(crate) fn point_in_convex_quad(p: Point, q: &[Point; 4]) -> bool {
    let o = quad_orientation(q);
    o != 0 && (0..4).all(|i| orient(q[i], q[(i + 1) % 4], p) * o > 0)
}

/// The closed segment `a b` intersects the closed convex quad `q`, touching included. Exact
/// separating-axis test: the quad's edge lines and the segment's own line are the candidate axes.
pub(crate) fn segment_intersects_quad(a: Point, b: Point, q: &[Point; 4]) -> bool {
    let o = quad_orientation(q);
    if o == 0 {
        return (0..4).any(|i| segments_intersect(a, b, q[i], q[(i + 1) % 4]));
    }
    if separated_by_quad_edges(q, o, &[a, b]) {
        return false;
    }
    if a != b {
        let side: [i32; 4] = std::array::from_fn(|i| orient(a, b, q[i]));
        if side.iter().all(|s| *s > 0) || side.iter().all(|s| *s < 0) {
            return false;
        }
    }
    true
}

/// `p` lies strictly inside the polygon given by its rings (exterior first, then holes; each ring not
/// closed, any orientation). A point on an edge or a vertex of any ring is outside. Even–odd crossing
/// count of a ray towards +x with a half-open straddle rule and exact orientations.
pub(crate) fn point_in_rings(p: Point, rings: &[Vec<Point>]) -> bool {
    let mut inside = false;
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            match crossing(p, ring[i], ring[(i + 1) % n]) {
                Crossing::Boundary => return false,
                Crossing::Crosses => inside = !inside,
                Crossing::None => {}
            }
        }
    }
    inside
}

/// What an edge `a → b` does to the +x ray from `p`.
pub(crate) enum Crossing {
    /// `p` lies on the closed edge.
    Boundary,
    /// The ray crosses the edge (half-open rule in y).
    Crosses,
    /// Neither.
    None,
}

/// The contribution of the edge `a → b` to the crossing count of the +x ray from `p`.
#[inline]
pub(crate) fn crossing(p: Point, a: Point, b: Point) -> Crossing {
    let a_above = a[1] > p[1];
    let b_above = b[1] > p[1];
    if a_above != b_above {
        let o = orient(a, b, p);
        if o == 0 {
            return Crossing::Boundary;
        }
        // Upward edge: the crossing is right of p iff p is left of the edge; downward: iff right of it.
        if (o > 0) == (b[1] > a[1]) {
            Crossing::Crosses
        } else {
            Crossing::None
        }
    } else if a[1] == p[1] && b[1] == p[1] {
        if a[0].min(b[0]) <= p[0] && p[0] <= a[0].max(b[0]) {
            Crossing::Boundary
        } else {
            Crossing::None
        }
    } else if (a[1] == p[1] && a[0] == p[0]) || (b[1] == p[1] && b[0] == p[0]) {
        Crossing::Boundary
    } else {
        Crossing::None
    }
}

/// The polygon (rings as in [`point_in_rings`]) and the closed convex quad `q` intersect, touching
/// included: some polygon edge meets the quad, or (no boundary contact) one contains the other.
/// `quad_aabb` is the quad's bounding box; `fast` an optional ideal rectangle of the quad for the
/// edge tests' fast path.
pub(crate) fn polygon_intersects_quad(
    rings: &[Vec<Point>],
    q: &[Point; 4],
    quad_aabb: &Aabb,
    fast: Option<(&Obb, f64)>,
) -> bool {
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let edge_box = Aabb {
                min: [a[0].min(b[0]), a[1].min(b[1])],
                max: [a[0].max(b[0]), a[1].max(b[1])],
            };
            if !edge_box.overlaps(quad_aabb) {
                continue;
            }
            let hit = match fast.map(|(obb, margin)| obb.segment_test(a, b, margin)) {
                Some(Tri::Yes) => true,
                Some(Tri::No) => false,
                _ => segment_intersects_quad(a, b, q),
            };
            if hit {
                return true;
            }
        }
    }
    // No boundary contact: the quad is inside the polygon's interior, or the polygon inside the quad.
    point_in_rings(q[0], rings)
        || rings
            .first()
            .and_then(|r| r.first())
            .is_some_and(|v| point_in_convex_quad(*v, q))
}

// ---------------------------------------------------------------------------------------------------------
// The ideal rectangle behind computed corners, for margin-guarded fast paths.

/// A three-valued answer of a fast path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tri {
    /// Certainly false for the computed shapes.
    No,
    /// Certainly true for the computed shapes.
    Yes,
    /// Too close to call: use the exact predicate.
    Unsure,
}

/// An oriented rectangle: centre, unit heading vector, half length and half width.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Obb {
    pub(crate) c: Point,
    pub(crate) u: Point,
    pub(crate) hl: f64,
    pub(crate) hw: f64,
}

impl Obb {
    /// The unit lateral vector (left of the heading).
    #[inline]
    fn v(&self) -> Point {
        [-self.u[1], self.u[0]]
    }

    /// The rectangle moved by `d`.
    #[inline]
    pub(crate) fn shifted(&self, d: Point) -> Obb {
        Obb {
            c: [self.c[0] + d[0], self.c[1] + d[1]],
            ..*self
        }
    }

    /// Half the extent of the rectangle's projection on the unit `axis`.
    #[inline]
    fn radius(&self, axis: Point) -> f64 {
        let v = self.v();
        self.hl * (self.u[0] * axis[0] + self.u[1] * axis[1]).abs()
            + self.hw * (v[0] * axis[0] + v[1] * axis[1]).abs()
    }

    /// Separating-axis test of two rectangles with a margin. `margin` must exceed the distance between
    /// the ideal rectangles and the computed corners plus the rounding of this test.
    #[inline]
    pub(crate) fn box_test(&self, o: &Obb, margin: f64) -> Tri {
        let d = [o.c[0] - self.c[0], o.c[1] - self.c[1]];
        let mut certain_overlap = true;
        for axis in [self.u, self.v(), o.u, o.v()] {
            let gap = (d[0] * axis[0] + d[1] * axis[1]).abs() - self.radius(axis) - o.radius(axis);
            if gap > margin {
                return Tri::No;
            }
            if gap > -margin {
                certain_overlap = false;
            }
        }
        if certain_overlap {
            Tri::Yes
        } else {
            Tri::Unsure
        }
    }

    /// Separating-axis test of the rectangle and the segment `a b` with a margin (as [`Obb::box_test`]).
    #[inline]
    pub(crate) fn segment_test(&self, a: Point, b: Point, margin: f64) -> Tri {
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let e = [0.5 * (b[0] - a[0]), 0.5 * (b[1] - a[1])];
        let d = [m[0] - self.c[0], m[1] - self.c[1]];
        let len = e[0].hypot(e[1]);
        let mut certain_overlap = true;
        let mut axes = [self.u, self.v(), [0.0, 0.0]];
        let n_axes = if len > 0.0 {
            axes[2] = [-e[1] / len, e[0] / len];
            3
        } else {
            2
        };
        for axis in &axes[..n_axes] {
            let seg_radius = (e[0] * axis[0] + e[1] * axis[1]).abs();
            let gap = (d[0] * axis[0] + d[1] * axis[1]).abs() - self.radius(*axis) - seg_radius;
            if gap > margin {
                return Tri::No;
            }
            if gap > -margin {
                certain_overlap = false;
            }
        }
        if certain_overlap {
            Tri::Yes
        } else {
            Tri::Unsure
        }
    }
}

/// The corners (front-left, rear-left, rear-right, front-right) of the box with centre `c`, heading `h`
/// (`cos_h`, `sin_h` its cosine and sine), half length `hl` and half width `hw`, computed exactly as
/// nuPlan's `translate_longitudinally_and_laterally` and NAVSIM's `translate_lon_and_lat` do:
/// `c + ((lat · cos(h + π/2)) + (lon · cos h), (lat · sin(h + π/2)) + (lon · sin h))`.
#[inline]
pub(crate) fn box_corners(
    c: Point,
    h: f64,
    cos_h: f64,
    sin_h: f64,
    hl: f64,
    hw: f64,
) -> [Point; 4] {
    let (sin_l, cos_l) = (h + std::f64::consts::FRAC_PI_2).sin_cos();
    let corner = |lon: f64, lat: f64| {
        [
            c[0] + ((lat * cos_l) + (lon * cos_h)),
            c[1] + ((lat * sin_l) + (lon * sin_h)),
        ]
    };
    [
        corner(hl, hw),
        corner(-hl, hw),
        corner(-hl, -hw),
        corner(hl, -hw),
    ]
}

// ---------------------------------------------------------------------------------------------------------
// GEOS's floating-point formulas.

/// GEOS `Distance::pointToSegment`.
#[inline]
pub(crate) fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    if a == b {
        return point_distance(p, a);
    }
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let len2 = dx * dx + dy * dy;
    let r = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
    if r <= 0.0 {
        return point_distance(p, a);
    }
    if r >= 1.0 {
        return point_distance(p, b);
    }
    let s = ((a[1] - p[1]) * dx - (a[0] - p[0]) * dy) / len2;
    s.abs() * len2.sqrt()
}

/// GEOS `Coordinate::distance`.
#[inline]
pub(crate) fn point_distance(p: Point, q: Point) -> f64 {
    let dx = p[0] - q[0];
    let dy = p[1] - q[1];
    (dx * dx + dy * dy).sqrt()
}

/// GEOS `LineSegment::projectionFactor`.
#[inline]
pub(crate) fn projection_factor(p: Point, a: Point, b: Point) -> f64 {
    if p == a {
        return 0.0;
    }
    if p == b {
        return 1.0;
    }
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let len2 = dx * dx + dy * dy;
    ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2
}

/// GEOS `algorithm::Centroid` of the polygon whose closed exterior ring is `c0 c1 c2 c3 c0` (triangle fan
/// from the first vertex), as shapely's `Polygon.centroid` computes it for a box.
pub(crate) fn quad_centroid(c: &[Point; 4]) -> Point {
    let ring = [c[0], c[1], c[2], c[3], c[0]];
    // GEOS signs the triangle areas by the ring's orientation; the sign cancels in the ratio, exactly.
    let base = ring[0];
    let mut cg3 = [0.0_f64; 2];
    let mut areasum2 = 0.0_f64;
    for i in 0..4 {
        let (p1, p2) = (ring[i], ring[i + 1]);
        let tri_x = base[0] + p1[0] + p2[0];
        let tri_y = base[1] + p1[1] + p2[1];
        let a2 = (p1[0] - base[0]) * (p2[1] - base[1]) - (p2[0] - base[0]) * (p1[1] - base[1]);
        cg3[0] += a2 * tri_x;
        cg3[1] += a2 * tri_y;
        areasum2 += a2;
    }
    if areasum2.abs() > 0.0 {
        [cg3[0] / 3.0 / areasum2, cg3[1] / 3.0 / areasum2]
    } else {
        // A degenerate box has no area; GEOS falls back to the line centroid. The mean of the corners is
        // what that gives for a doubled-back segment.
        [
            0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]),
            0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1]),
        ]
    }
}

#[cfg(test)]
/// `x` as f32, rounded towards −∞ (`up = false`) or +∞ (`up = true`): the f32 box of a parry2d broad
/// phase holds the f64 box it stands for, so the broad phase never drops a pair the exact test keeps.
fn f32_outward(x: f64, up: bool) -> f32 {
    let y = x as f32;
    match (up, f64::from(y).partial_cmp(&x)) {
        (true, Some(std::cmp::Ordering::Less)) => y.next_up(),
        (false, Some(std::cmp::Ordering::Greater)) => y.next_down(),
        _ => y,
    }
}

#[cfg(test)]
impl Aabb {
    /// The parry2d (f32) box that contains this one; `None` for an empty or non-finite box.
    pub(crate) fn to_parry(self) -> Option<parry2d::bounding_volume::Aabb> {
        let finite = self.min.iter().chain(&self.max).all(|v| v.is_finite());
        if !finite || self.min[0] > self.max[0] || self.min[1] > self.max[1] {
            return None;
        }
        Some(parry2d::bounding_volume::Aabb::new(
            parry2d::math::Vector::new(
                f32_outward(self.min[0], false),
                f32_outward(self.min[1], false),
            ),
            parry2d::math::Vector::new(
                f32_outward(self.max[0], true),
                f32_outward(self.max[1], true),
            ),
        ))
    }
}
