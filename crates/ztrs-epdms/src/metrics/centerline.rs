//! The route centre line: arc-length projection (EP) and distance (LK), as shapely computes them.
//!
//! `project` follows GEOS `LengthIndexOfPoint::indexOfFromStart`: over the segments in order, keep the
//! nearest one (strictly nearer replaces, so the first of equally near segments wins) and return its
//! start measure plus the clamped projection factor times its length, measures accumulated segment by
//! segment. `distance` is the minimum of GEOS `pointToSegment` over the segments.
//!
//! A uniform grid lists, per cell, the segments whose bounding box comes within [`REACH`] of the cell
//! (grown by a margin). When the nearest listed segment is nearer than `REACH − margin`, no unlisted segment
//! can be as near, so the answer equals the full scan's; otherwise the full scan runs. A second, short list
//! per cell holds the segments within [`NEAR_REACH`]: enough to decide `distance > limit` for the LK limit.

use super::geometry::{self, Aabb, Point};

/// How far from a cell its listed segments reach, metres.
const REACH: f64 = 4.0;
/// How far the short lists reach, metres: above the LK limit plus margins.
pub(crate) const NEAR_REACH: f64 = 0.75;
/// The cell side, metres (at least).
const MIN_CELL: f64 = 2.0;
/// At most this many cells.
const MAX_CELLS: f64 = 262_144.0;

/// The indexed polyline.
pub(crate) struct Centerline {
    points: Vec<Point>,
    seg_len: Vec<f64>,
    seg_start: Vec<f64>,
    x0: f64,
    y0: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    cell_start: Vec<u32>,
    segs: Vec<u32>,
    near_start: Vec<u32>,
    near_segs: Vec<u32>,
    margin: f64,
}

impl Centerline {
    /// Indexes `points` over their bounding box clipped to `window`.
    pub(crate) fn new(points: &[Point], window: &Aabb, margin: f64) -> Centerline {
        let n_seg = points.len().saturating_sub(1);
        let mut seg_len = Vec::with_capacity(n_seg);
        let mut seg_start = Vec::with_capacity(n_seg);
        let mut measure = 0.0;
        for w in points.windows(2) {
            let len = geometry::point_distance(w[0], w[1]);
            seg_start.push(measure);
            seg_len.push(len);
            measure += len;
        }
        let mut line = Centerline {
            points: points.to_vec(),
            seg_len,
            seg_start,
            x0: 0.0,
            y0: 0.0,
            inv_cell: 1.0,
            nx: 0,
            ny: 0,
            cell_start: vec![0],
            segs: Vec::new(),
            near_start: vec![0],
            near_segs: Vec::new(),
            margin,
        };
        if n_seg == 0 {
            return line;
        }
        let reach = REACH + margin;
        let bbox = Aabb::of(points).expand(reach);
        let extent = Aabb {
            min: [
                bbox.min[0].max(window.min[0]),
                bbox.min[1].max(window.min[1]),
            ],
            max: [
                bbox.max[0].min(window.max[0]),
                bbox.max[1].min(window.max[1]),
            ],
        };
        if !(extent.min[0] < extent.max[0] && extent.min[1] < extent.max[1]) {
            return line;
        }
        let (w, h) = (extent.max[0] - extent.min[0], extent.max[1] - extent.min[1]);
        let cell = MIN_CELL.max((w * h / MAX_CELLS).sqrt());
        line.x0 = extent.min[0];
        line.y0 = extent.min[1];
        line.inv_cell = 1.0 / cell;
        line.nx = ((w / cell).ceil() as usize).max(1);
        line.ny = ((h / cell).ceil() as usize).max(1);
        let (start, segs) = line.cell_lists(points, cell, reach + margin);
        let (near_start, near_segs) = line.cell_lists(points, cell, NEAR_REACH + 2.0 * margin);
        line.cell_start = start;
        line.segs = segs;
        line.near_start = near_start;
        line.near_segs = near_segs;
        line
    }

    /// Per cell (CSR layout), the segments whose bounding box grown by `reach` meets the cell, ascending.
    fn cell_lists(&self, points: &[Point], cell: f64, reach: f64) -> (Vec<u32>, Vec<u32>) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (i, seg) in points.windows(2).enumerate() {
            let b = Aabb::of(seg).expand(reach);
            let c0 = (((b.min[0] - self.x0) / cell).floor() as i64).max(0);
            let c1 = (((b.max[0] - self.x0) / cell).floor() as i64).min(nx - 1);
            let r0 = (((b.min[1] - self.y0) / cell).floor() as i64).max(0);
            let r1 = (((b.max[1] - self.y0) / cell).floor() as i64).min(ny - 1);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    pairs.push(((r * nx + c) as u32, i as u32));
                }
            }
        }
        pairs.sort_unstable();
        let n_cells = self.nx * self.ny;
        let mut start = vec![0u32; n_cells + 1];
        for (c, _) in &pairs {
            start[*c as usize + 1] += 1;
        }
        for i in 0..n_cells {
            start[i + 1] += start[i];
        }
        (start, pairs.into_iter().map(|(_, s)| s).collect())
    }

    /// `true` when the polyline has at least one segment.
    pub(crate) fn is_valid(&self) -> bool {
        !self.seg_len.is_empty()
    }

    /// The cell of `p`, or `None` outside the grid.
    #[inline]
    fn cell_of(&self, p: Point) -> Option<usize> {
        let fx = (p[0] - self.x0) * self.inv_cell;
        let fy = (p[1] - self.y0) * self.inv_cell;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64) {
            return None;
        }
        Some(fy as usize * self.nx + fx as usize)
    }

    /// The segments listed (within [`REACH`]) for the cell of `p`, ascending, or `None` outside the grid.
    #[inline]
    fn candidates(&self, p: Point) -> Option<&[u32]> {
        let c = self.cell_of(p)?;
        Some(&self.segs[self.cell_start[c] as usize..self.cell_start[c + 1] as usize])
    }

    #[inline]
    fn segment(&self, i: usize) -> (Point, Point) {
        (self.points[i], self.points[i + 1])
    }

    /// GEOS `segmentNearestMeasure`.
    #[inline]
    fn measure_on(&self, i: usize, p: Point) -> f64 {
        let (a, b) = self.segment(i);
        let f = geometry::projection_factor(p, a, b);
        if f <= 0.0 {
            self.seg_start[i]
        } else if f <= 1.0 {
            self.seg_start[i] + f * self.seg_len[i]
        } else {
            self.seg_start[i] + self.seg_len[i]
        }
    }

    /// The arc length of the point of the polyline nearest to `p` (shapely `project`); 0 without a segment.
    pub(crate) fn project(&self, p: Point) -> f64 {
        if !self.is_valid() {
            return 0.0;
        }
        if let Some(cands) = self.candidates(p) {
            let mut best = f64::INFINITY;
            let mut best_seg = usize::MAX;
            for &i in cands {
                let (a, b) = self.segment(i as usize);
                let d = geometry::point_segment_distance(p, a, b);
                if d < best {
                    best = d;
                    best_seg = i as usize;
                }
            }
            if best <= REACH - self.margin {
                return self.measure_on(best_seg, p);
            }
        }
        let mut best = f64::INFINITY;
        let mut best_seg = 0;
        for i in 0..self.seg_len.len() {
            let (a, b) = self.segment(i);
            let d = geometry::point_segment_distance(p, a, b);
            if d < best {
                best = d;
                best_seg = i;
            }
        }
        self.measure_on(best_seg, p)
    }

    /// `distance(p, polyline) > limit` for `limit ≤ NEAR_REACH − margin`; `false` without a segment
    /// (shapely's distance to an empty line is NaN, and NaN > limit is false).
    #[inline]
    pub(crate) fn distance_exceeds(&self, p: Point, limit: f64) -> bool {
        debug_assert!(limit <= NEAR_REACH - self.margin);
        if !self.is_valid() {
            return false;
        }
        match self.cell_of(p) {
            Some(c) => {
                // Unlisted segments are farther than NEAR_REACH − margin ≥ limit.
                let near =
                    &self.near_segs[self.near_start[c] as usize..self.near_start[c + 1] as usize];
                !near.iter().any(|&i| {
                    let (a, b) = self.segment(i as usize);
                    geometry::point_segment_distance(p, a, b) <= limit
                })
            }
            None => self.distance(p) > limit,
        }
    }

    /// The distance from `p` to the polyline (full scan).
    pub(crate) fn distance(&self, p: Point) -> f64 {
        (0..self.seg_len.len())
            .map(|i| {
                let (a, b) = self.segment(i);
                geometry::point_segment_distance(p, a, b)
            })
            .fold(f64::INFINITY, f64::min)
    }
}
