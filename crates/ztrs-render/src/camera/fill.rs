//! Scanline fill of screen-space polygons with the non-zero winding rule, sampled at pixel centres.
//!
//! Every ring of a batch is added, then the batch is filled once: the union of the batch's polygons
//! (exteriors and holes wound oppositely, as the map cache makes them) without cracks between pieces.

/// The crossings of a batch's edges with the pixel-centre lines of one view.
#[derive(Debug, Default)]
pub(super) struct Crossings {
    rows: usize,
    cols: usize,
    /// (row, x, winding direction).
    list: Vec<(u32, f32, i8)>,
}

impl Crossings {
    /// Starts a batch for a view of `rows` × `cols` pixels.
    pub(super) fn reset(&mut self, rows: usize, cols: usize) {
        self.rows = rows;
        self.cols = cols;
        self.list.clear();
    }

    /// Adds a closed ring (the last point connects to the first) in view pixel coordinates.
    pub(super) fn add_ring(&mut self, ring: &[[f64; 2]]) {
        let n = ring.len();
        if n < 3 {
            return;
        }
        for i in 0..n {
            self.add_edge(ring[i], ring[(i + 1) % n]);
        }
    }

    fn add_edge(&mut self, a: [f64; 2], b: [f64; 2]) {
        if !(a[0].is_finite() && a[1].is_finite() && b[0].is_finite() && b[1].is_finite()) {
            return;
        }
        if a[1] == b[1] {
            return;
        }
        let (dir, lo, hi) = if b[1] > a[1] { (1, a, b) } else { (-1, b, a) };
        // Rows whose centre y = r + 0.5 lies in [lo.y, hi.y).
        let r0 = (lo[1] - 0.5).ceil().max(0.0);
        let r1 = (hi[1] - 0.5).ceil().min(self.rows as f64);
        if r0 >= r1 {
            return;
        }
        let slope = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        let limit = self.cols as f64 + 1.0;
        for r in r0 as usize..r1 as usize {
            let y = r as f64 + 0.5;
            let x = (lo[0] + (y - lo[1]) * slope).clamp(-1.0, limit);
            self.list.push((r as u32, x as f32, dir));
        }
    }

    /// Fills the batch: calls `span(row, first_col, end_col)` for each run of covered pixel centres.
    pub(super) fn fill(&mut self, mut span: impl FnMut(usize, usize, usize)) {
        self.list
            .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let cols = self.cols as f32;
        let mut i = 0;
        while i < self.list.len() {
            let row = self.list[i].0;
            let mut winding = 0i32;
            let mut prev = 0f32;
            while i < self.list.len() && self.list[i].0 == row {
                let (_, x, dir) = self.list[i];
                if winding != 0 {
                    let c0 = (prev - 0.5).ceil().clamp(0.0, cols);
                    let c1 = (x - 0.5).ceil().clamp(0.0, cols);
                    if c1 > c0 {
                        span(row as usize, c0 as usize, c1 as usize);
                    }
                }
                winding += i32::from(dir);
                prev = x;
                i += 1;
            }
        }
    }
}
