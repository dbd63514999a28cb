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
    /// The crossings grouped by row (counting sort), then by x within each row.
    sorted: Vec<(f32, i8)>,
    row_start: Vec<u32>,
}

/// `ceil(v)` for the small values of a view (no libm call).
fn ceil64(v: f64) -> f64 {
    let t = v as i64 as f64;
    if t < v { t + 1.0 } else { t }
}

/// `ceil(v)` for the small values of a view (no libm call).
fn ceil(v: f32) -> f32 {
    let t = v as i32 as f32;
    if t < v { t + 1.0 } else { t }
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
        let mut prev = ring[n - 1];
        for &p in ring {
            self.add_edge(prev, p);
            prev = p;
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
        let rows = self.rows as f64;
        let r0 = ceil64((lo[1] - 0.5).clamp(-1.0, rows + 1.0)).max(0.0);
        let r1 = ceil64((hi[1] - 0.5).clamp(-1.0, rows + 1.0)).min(rows);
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
        if self.list.is_empty() {
            return;
        }
        self.row_start.clear();
        self.row_start.resize(self.rows + 1, 0);
        for &(r, _, _) in &self.list {
            self.row_start[r as usize + 1] += 1;
        }
        for r in 0..self.rows {
            self.row_start[r + 1] += self.row_start[r];
        }
        self.sorted.clear();
        self.sorted.resize(self.list.len(), (0.0, 0));
        {
            let mut next = self.row_start.clone();
            for &(r, x, dir) in &self.list {
                let k = &mut next[r as usize];
                self.sorted[*k as usize] = (x, dir);
                *k += 1;
            }
        }
        let cols = self.cols as f32;
        for row in 0..self.rows {
            let (a, b) = (
                self.row_start[row] as usize,
                self.row_start[row + 1] as usize,
            );
            if a == b {
                continue;
            }
            let line = &mut self.sorted[a..b];
            if line.len() <= 8 {
                // Insertion sort: most rows hold a few crossings.
                for i in 1..line.len() {
                    let mut j = i;
                    while j > 0 && line[j - 1].0 > line[j].0 {
                        line.swap(j - 1, j);
                        j -= 1;
                    }
                }
            } else {
                line.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            }
            let mut winding = 0i32;
            let mut prev = 0f32;
            for &(x, dir) in line.iter() {
                if winding != 0 {
                    let c0 = ceil(prev - 0.5).clamp(0.0, cols);
                    let c1 = ceil(x - 0.5).clamp(0.0, cols);
                    if c1 > c0 {
                        span(row, c0 as usize, c1 as usize);
                    }
                }
                winding += i32::from(dir);
                prev = x;
            }
        }
    }
}
