//! Rasterising primitives in pixel coordinates: an even-odd scanline polygon fill sampled at cell
//! centres, and a one-cell-wide line.
//!
//! Pixel coordinates are continuous `[u, v]`: `u` grows to the right (columns), `v` downwards (rows);
//! cell `(row, col)` covers `[col, col + 1) × [row, row + 1)` and its centre is `(col + 0.5, row + 0.5)`.
//! Callers transform world points into this frame (in f64, relative to the ego) before calling; every
//! function here clips to the grid and skips non-finite points, so no input makes it panic or loop long.

/// A point in pixel coordinates: `[u (column), v (row)]`.
pub(crate) type Px = [f64; 2];

/// Coordinates are clamped to this many pixels outside the grid before they become integers.
const GUARD_PX: f64 = 2.0;

/// An even-odd scanline filler with reusable scratch space.
#[derive(Debug, Default)]
pub(crate) struct Filler {
    /// Edge crossings of the rows' centre lines: (row, u), in the order found.
    crossings: Vec<(u32, f64)>,
    /// The crossings' u, grouped by row (counting sort), then sorted within each row.
    sorted: Vec<f64>,
    /// Per row (from the first row touched), where its crossings start in `sorted`; one more entry
    /// than rows.
    row_start: Vec<usize>,
    /// Per row, the next free slot in `sorted` while scattering.
    cursor: Vec<usize>,
}

impl Filler {
    /// Calls `span(row, c0, c1)` for every run of cells `c0..c1` (exclusive end, non-empty) of the
    /// `width × height` grid whose centres lie inside the rings under the even-odd rule (holes are just
    /// more rings). Rows come in increasing order, spans in a row from left to right. A cell centre is
    /// inside when it is left-closed / right-open and top-closed / bottom-open with respect to the
    /// edges, so polygons that share an edge never both cover a cell. Rings are closed implicitly
    /// (last point to first); non-finite points are dropped; rings of fewer than 3 points add nothing.
    pub(crate) fn spans<'a, I, F>(&mut self, rings: I, width: usize, height: usize, mut span: F)
    where
        I: IntoIterator<Item = &'a [Px]>,
        F: FnMut(usize, usize, usize),
    {
        self.crossings.clear();
        let h = height as f64;
        let w = width as f64;
        for ring in rings {
            let mut points = ring
                .iter()
                .copied()
                .filter(|p| p[0].is_finite() && p[1].is_finite());
            let Some(first) = points.next() else {
                continue;
            };
            let mut count = 1usize;
            let mut prev = first;
            for p in points {
                self.edge(prev, p, w, h);
                prev = p;
                count += 1;
            }
            if count >= 2 {
                // Close the ring. With two points the closing edge is the twin of the one edge added
                // above, and the pair cancels under even-odd, as a degenerate ring should.
                self.edge(prev, first, w, h);
            }
        }
        if self.crossings.is_empty() {
            return;
        }
        // Counting sort by row over the rows touched, then sort each row's few crossings by u.
        let (mut r_lo, mut r_hi) = (u32::MAX, 0u32);
        for &(r, _) in &self.crossings {
            r_lo = r_lo.min(r);
            r_hi = r_hi.max(r);
        }
        let rows = (r_hi - r_lo) as usize + 1;
        self.row_start.clear();
        self.row_start.resize(rows + 1, 0);
        for &(r, _) in &self.crossings {
            self.row_start[(r - r_lo) as usize + 1] += 1;
        }
        for i in 0..rows {
            self.row_start[i + 1] += self.row_start[i];
        }
        self.sorted.clear();
        self.sorted.resize(self.crossings.len(), 0.0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.row_start[..rows]);
        for &(r, x) in &self.crossings {
            let slot = &mut self.cursor[(r - r_lo) as usize];
            self.sorted[*slot] = x;
            *slot += 1;
        }
        for i in 0..rows {
            let (a, b) = (self.row_start[i], self.row_start[i + 1]);
            let xs = &mut self.sorted[a..b];
            sort_small(xs);
            let row = r_lo as usize + i;
            for pair in xs.chunks_exact(2) {
                let c0 = cell_start(pair[0], w);
                let c1 = cell_start(pair[1], w);
                if c1 > c0 {
                    span(row, c0, c1);
                }
            }
        }
    }

    /// Fills the rings with `value` in `plane` (`width × height`, row-major).
    pub(crate) fn fill<'a, I>(
        &mut self,
        rings: I,
        plane: &mut [u8],
        width: usize,
        height: usize,
        value: u8,
    ) where
        I: IntoIterator<Item = &'a [Px]>,
    {
        self.spans(rings, width, height, |row, c0, c1| {
            if let Some(cells) = plane.get_mut(row * width + c0..row * width + c1) {
                cells.fill(value);
            }
        });
    }

    /// Records where edge `a`–`b` crosses the centre lines of rows (half-open in v).
    fn edge(&mut self, a: Px, b: Px, w: f64, h: f64) {
        if a[1] == b[1] {
            return;
        }
        let (top, bottom) = if a[1] < b[1] { (a, b) } else { (b, a) };
        // No row centre (0.5 ..= h - 0.5) in [top.v, bottom.v): the common case for far edges.
        if bottom[1] <= 0.5 || top[1] > h - 0.5 {
            return;
        }
        // Rows whose centre r + 0.5 lies in [top.v, bottom.v).
        let r0 = ceil_clamped(top[1] - 0.5, h);
        let r1 = ceil_clamped(bottom[1] - 0.5, h);
        if r1 <= r0 {
            return;
        }
        let slope = (bottom[0] - top[0]) / (bottom[1] - top[1]);
        let lo = -GUARD_PX;
        let hi = w + GUARD_PX;
        for r in r0..r1 {
            let yc = r as f64 + 0.5;
            let x = (top[0] + (yc - top[1]) * slope).clamp(lo, hi);
            self.crossings.push((r as u32, x));
        }
    }
}

/// Sorts a row's crossings (usually two) in increasing order.
fn sort_small(xs: &mut [f64]) {
    if xs.len() <= 16 {
        for i in 1..xs.len() {
            let mut j = i;
            while j > 0 && xs[j - 1] > xs[j] {
                xs.swap(j - 1, j);
                j -= 1;
            }
        }
    } else {
        xs.sort_unstable_by(f64::total_cmp);
    }
}

/// `ceil(x)` clamped to `0..=max` (`max` at most a few grid sides), without a libm call. NaN gives 0.
pub(crate) fn ceil_clamped(x: f64, max: f64) -> usize {
    let x = x.clamp(0.0, max);
    // In range for i32 (grid sides are at most 8192); `as` truncates towards zero, the floor here.
    let t = x as i32;
    (if f64::from(t) < x { t + 1 } else { t }) as usize
}

/// `floor(x)` for `x` already clamped to `[0, a few grid sides]`; NaN gives 0.
pub(crate) fn floor_nonneg(x: f64) -> usize {
    (x as i32).max(0) as usize
}

/// The first column whose centre is at or right of `x`, clamped to `0..=width`.
fn cell_start(x: f64, w: f64) -> usize {
    ceil_clamped(x - 0.5, w)
}

/// Sets every cell the segment `a`–`b` passes through (sampled at least once per cell along its major
/// axis: an 8-connected line one cell wide) to `value`. The segment is clipped to the grid first.
pub(crate) fn line(plane: &mut [u8], width: usize, height: usize, a: Px, b: Px, value: u8) {
    let (w, h) = (width as f64, height as f64);
    // Both ends beyond the same side: nothing to draw (also the common case for far segments).
    if (a[0] < 0.0 && b[0] < 0.0)
        || (a[1] < 0.0 && b[1] < 0.0)
        || (a[0] > w && b[0] > w)
        || (a[1] > h && b[1] > h)
    {
        return;
    }
    let inside = |p: Px| p[0] >= 0.0 && p[0] <= w && p[1] >= 0.0 && p[1] <= h;
    let (a, b) = if inside(a) && inside(b) {
        (a, b)
    } else {
        match clip(a, b, w, h) {
            Some(ab) => ab,
            None => return,
        }
    };
    let du = b[0] - a[0];
    let dv = b[1] - a[1];
    // The clipped segment lies in the grid, so `n` is at most its diagonal and the loop is short.
    let n = ceil_clamped(du.abs().max(dv.abs()), w + h).max(1);
    let inv = 1.0 / n as f64;
    for i in 0..=n {
        let t = i as f64 * inv;
        let u = floor_nonneg((a[0] + du * t).clamp(0.0, w));
        let v = floor_nonneg((a[1] + dv * t).clamp(0.0, h));
        if u < width && v < height {
            plane[v * width + u] = value;
        }
    }
}

/// Draws the polyline through the finite points of `points` (non-finite ones are skipped: their
/// neighbours are joined).
pub(crate) fn polyline<I>(plane: &mut [u8], width: usize, height: usize, points: I, value: u8)
where
    I: IntoIterator<Item = Px>,
{
    let mut prev: Option<Px> = None;
    for p in points {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        if let Some(q) = prev {
            line(plane, width, height, q, p, value);
        } else {
            // A single point still marks its cell.
            line(plane, width, height, p, p, value);
        }
        prev = Some(p);
    }
}

/// Liang–Barsky clip of `a`–`b` to `[0, w) × [0, h)` (closed box; cells outside are skipped later).
fn clip(a: Px, b: Px, w: f64, h: f64) -> Option<(Px, Px)> {
    if !(a[0].is_finite() && a[1].is_finite() && b[0].is_finite() && b[1].is_finite()) {
        return None;
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-d[0], a[0]),
        (d[0], w - a[0]),
        (-d[1], a[1]),
        (d[1], h - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    Some((
        [a[0] + d[0] * t0, a[1] + d[1] * t0],
        [a[0] + d[0] * t1, a[1] + d[1] * t1],
    ))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn filled(rings: &[Vec<Px>], w: usize, h: usize) -> Vec<u8> {
        let mut plane = vec![0u8; w * h];
        let mut f = Filler::default();
        f.fill(rings.iter().map(Vec::as_slice), &mut plane, w, h, 1);
        plane
    }

    #[test]
    fn a_square_fills_the_cells_whose_centres_it_holds() {
        let plane = filled(
            &[vec![[1.0, 1.0], [3.0, 1.0], [3.0, 4.0], [1.0, 4.0]]],
            5,
            5,
        );
        for row in 0..5 {
            for col in 0..5 {
                let inside = (1..3).contains(&col) && (1..4).contains(&row);
                assert_eq!(plane[row * 5 + col], u8::from(inside), "({row}, {col})");
            }
        }
    }

    #[test]
    fn holes_and_nan_points_and_huge_coordinates() {
        let outer = vec![
            [0.0, 0.0],
            [6.0, 0.0],
            [f64::NAN, 3.0],
            [6.0, 6.0],
            [0.0, 6.0],
        ];
        let hole = vec![[2.0, 2.0], [4.0, 2.0], [4.0, 4.0], [2.0, 4.0]];
        let plane = filled(&[outer, hole], 6, 6);
        assert_eq!(plane.iter().filter(|&&v| v == 1).count(), 36 - 4);
        assert_eq!(plane[2 * 6 + 2], 0);
        let huge = vec![[-1e12, -1e12], [1e12, -1e12], [1e12, 1e12], [-1e12, 1e12]];
        assert!(filled(&[huge], 4, 4).iter().all(|&v| v == 1));
        assert!(
            filled(&[vec![[0.0, 0.0], [f64::INFINITY, 1.0]]], 4, 4)
                .iter()
                .all(|&v| v == 0)
        );
    }

    #[test]
    fn adjacent_squares_do_not_share_cells() {
        let mut plane = [0u8; 16];
        let mut f = Filler::default();
        for ring in [
            vec![[0.0, 0.0], [2.0, 0.0], [2.0, 4.0], [0.0, 4.0]],
            vec![[2.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 4.0]],
        ] {
            f.spans([ring.as_slice()], 4, 4, |row, c0, c1| {
                for c in c0..c1 {
                    plane[row * 4 + c] += 1;
                }
            });
        }
        assert!(plane.iter().all(|&v| v == 1));
    }

    #[test]
    fn lines_are_connected_and_clipped() {
        let mut plane = vec![0u8; 100];
        line(&mut plane, 10, 10, [-5.0, 0.5], [15.0, 0.5], 1);
        assert!(plane[..10].iter().all(|&v| v == 1));
        assert!(plane[10..].iter().all(|&v| v == 0));
        let mut plane = vec![0u8; 100];
        line(&mut plane, 10, 10, [0.5, 0.5], [9.5, 9.5], 1);
        for i in 0..10 {
            assert_eq!(plane[i * 10 + i], 1);
        }
        let mut plane = vec![0u8; 100];
        line(&mut plane, 10, 10, [1e15, -1e15], [-1e15, 1e15], 1);
        line(&mut plane, 10, 10, [f64::NAN, 0.0], [3.0, 3.0], 1);
        assert!(plane.iter().filter(|&&v| v == 1).count() <= 20);
    }
}
