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
    /// Edge crossings of the rows' centre lines: (row, u).
    crossings: Vec<(u32, f64)>,
}

impl Filler {
    /// Calls `span(row, c0, c1)` for every run of cells `c0..c1` (exclusive end, non-empty) of the
    /// `width × height` grid whose centres lie inside the rings under the even-odd rule (holes are just
    /// more rings). Rows come in increasing order, spans in a row from left to right. A cell centre is
    /// inside when it is left-closed / right-open and top-closed / bottom-open with respect to the
    /// edges, so polygons that share an edge never both cover a cell. Rings are closed implicitly
    /// (last point to first); non-finite points are dropped; rings of fewer than 3 points are ignored.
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
        self.crossings
            .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut i = 0;
        while i + 1 < self.crossings.len() {
            let (row, xa) = self.crossings[i];
            let (row_b, xb) = self.crossings[i + 1];
            if row_b != row {
                // Unpaired crossing (cannot happen for closed rings; be safe).
                i += 1;
                continue;
            }
            let c0 = cell_start(xa, w);
            let c1 = cell_start(xb, w);
            if c1 > c0 {
                span(row as usize, c0, c1);
            }
            i += 2;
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
        // Rows whose centre r + 0.5 lies in [top.v, bottom.v).
        let r0 = (top[1] - 0.5).ceil().clamp(0.0, h);
        let r1 = (bottom[1] - 0.5).ceil().clamp(0.0, h);
        if r1 <= r0 {
            return;
        }
        let slope = (bottom[0] - top[0]) / (bottom[1] - top[1]);
        let lo = -GUARD_PX;
        let hi = w + GUARD_PX;
        let mut r = r0;
        while r < r1 {
            let yc = r + 0.5;
            let x = (top[0] + (yc - top[1]) * slope).clamp(lo, hi);
            self.crossings.push((r as u32, x));
            r += 1.0;
        }
    }
}

/// The first column whose centre is at or right of `x`, clamped to `0..=width`.
fn cell_start(x: f64, w: f64) -> usize {
    (x - 0.5).ceil().clamp(0.0, w) as usize
}

/// Sets every cell the segment `a`–`b` passes through (sampled at least once per cell along its major
/// axis: an 8-connected line one cell wide) to `value`. The segment is clipped to the grid first.
pub(crate) fn line(plane: &mut [u8], width: usize, height: usize, a: Px, b: Px, value: u8) {
    let Some((a, b)) = clip(a, b, width as f64, height as f64) else {
        return;
    };
    let du = b[0] - a[0];
    let dv = b[1] - a[1];
    let n = du.abs().max(dv.abs()).ceil().max(1.0);
    // `n` is at most the grid's diagonal plus the guard, so the loop is short.
    let steps = n as usize;
    for i in 0..=steps {
        let t = i as f64 / n;
        let u = (a[0] + du * t).floor();
        let v = (a[1] + dv * t).floor();
        if u >= 0.0 && v >= 0.0 && u < width as f64 && v < height as f64 {
            let idx = v as usize * width + u as usize;
            if let Some(cell) = plane.get_mut(idx) {
                *cell = value;
            }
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
