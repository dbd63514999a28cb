//! A uniform grid over the kept map polygons for strict point-in-polygon queries by layer.
//!
//! Every cell lists, per polygon whose bounding box reaches it, either **inside** (the whole cell, grown by
//! a margin, lies strictly inside the polygon: no edge comes near it and its centre is inside) or
//! **boundary** with the polygon edges a +x ray from any point of the cell can cross: the edges of the cell's
//! row (their y-range meets the grown row) whose right end is not left of the grown cell. Those are stored
//! once per (polygon, row), sorted by decreasing right end, so a cell's list is a prefix of its row's list.
//! A cell that the polygon neither covers nor touches has no entry. A query maps the point to its cell and
//! runs the exact crossing test ([`geometry::crossing`]) on the boundary entries only, so the answer is the
//! same as the full strict point-in-polygon test, boundary points included.
//!
//! Points outside the grid (it covers the polygons' bounding boxes, clipped to a window around the ego) fall
//! back to the full test on every polygon whose bounding box holds them.

use super::geometry::{self, Aabb, Crossing, Point};

/// The polygon counts for the drivable area (roadblock, intersection, car park).
pub(crate) const DRIVABLE: u8 = 1;
/// The polygon is a lane or lane connector.
pub(crate) const LANE: u8 = 2;
/// The polygon is a lane or lane connector on the route.
pub(crate) const ROUTE: u8 = 4;
/// The polygon is an intersection.
pub(crate) const INTERSECTION: u8 = 8;

/// At most this many cells per grid; the cell side grows beyond 1 m to respect it.
const MAX_CELLS: f64 = 262_144.0;
/// The smallest cell side, metres.
const MIN_CELL: f64 = 1.0;

/// One edge with its bounding box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Edge {
    pub(crate) a: Point,
    pub(crate) b: Point,
}

/// One (cell, polygon) entry.
#[derive(Clone, Copy, Debug)]
struct Entry {
    poly: u32,
    flags: u8,
    inside: bool,
    start: u32,
    count: u32,
}

/// One cell: its entries `entries[start .. start + count]` and the OR of the flags of its inside entries
/// and of all its entries (one 8-byte record, so a lookup touches one cache line before the entries).
#[derive(Clone, Copy, Debug, Default)]
struct Cell {
    start: u32,
    count: u16,
    inside_flags: u8,
    any_flags: u8,
}

/// A kept map polygon.
#[derive(Clone, Debug)]
pub(crate) struct IndexedPolygon {
    pub(crate) flags: u8,
    pub(crate) rings: Vec<Vec<Point>>,
    pub(crate) aabb: Aabb,
}

/// The grid and its polygons.
pub(crate) struct MapIndex {
    polygons: Vec<IndexedPolygon>,
    x0: f64,
    y0: f64,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Cell>,
    entries: Vec<Entry>,
    edges: Vec<Edge>,
}

impl MapIndex {
    /// Indexes `polygons` over their bounding box clipped to `window`; `margin` grows every cell.
    pub(crate) fn new(polygons: Vec<IndexedPolygon>, window: &Aabb, margin: f64) -> MapIndex {
        let mut extent = Aabb::EMPTY;
        for p in &polygons {
            extent = extent.union(&p.aabb);
        }
        let extent = Aabb {
            min: [
                extent.min[0].max(window.min[0]),
                extent.min[1].max(window.min[1]),
            ],
            max: [
                extent.max[0].min(window.max[0]),
                extent.max[1].min(window.max[1]),
            ],
        };
        let mut index = MapIndex {
            polygons,
            x0: 0.0,
            y0: 0.0,
            cell: 1.0,
            inv_cell: 1.0,
            nx: 0,
            ny: 0,
            cells: Vec::new(),
            entries: Vec::new(),
            edges: Vec::new(),
        };
        if !(extent.min[0] <= extent.max[0] && extent.min[1] <= extent.max[1]) {
            return index;
        }
        let extent = extent.expand(4.0 * margin + 1e-3);
        let w = extent.max[0] - extent.min[0];
        let h = extent.max[1] - extent.min[1];
        let cell = MIN_CELL.max((w * h / MAX_CELLS).sqrt());
        index.x0 = extent.min[0];
        index.y0 = extent.min[1];
        index.cell = cell;
        index.inv_cell = 1.0 / cell;
        index.nx = ((w / cell).ceil() as usize).max(1);
        index.ny = ((h / cell).ceil() as usize).max(1);
        index.build(margin);
        index
    }

    fn build(&mut self, margin: f64) {
        let mut pairs: Vec<(u32, Entry)> = Vec::new();
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let col = |x: f64, x0: f64, inv: f64| ((x - x0) * inv).floor() as i64;
        for (pi, poly) in self.polygons.iter().enumerate() {
            let mut poly_edges: Vec<(Edge, Aabb)> = Vec::new();
            for ring in &poly.rings {
                let n = ring.len();
                for i in 0..n {
                    let (a, b) = (ring[i], ring[(i + 1) % n]);
                    poly_edges.push((Edge { a, b }, Aabb::of(&[a, b])));
                }
            }
            let reach = poly.aabb.expand(margin);
            let c0 = col(reach.min[0], self.x0, self.inv_cell).max(0);
            let c1 = col(reach.max[0], self.x0, self.inv_cell).min(nx - 1);
            let r0 = col(reach.min[1], self.y0, self.inv_cell).max(0);
            let r1 = col(reach.max[1], self.y0, self.inv_cell).min(ny - 1);
            if c0 > c1 || r0 > r1 {
                continue;
            }
            for r in r0..=r1 {
                let ry0 = self.y0 + r as f64 * self.cell - margin;
                let ry1 = self.y0 + (r + 1) as f64 * self.cell + margin;
                let mut row: Vec<(Edge, Aabb)> = poly_edges
                    .iter()
                    .filter(|(_, b)| b.min[1] <= ry1 && b.max[1] >= ry0)
                    .copied()
                    .collect();
                row.sort_by(|x, y| y.1.max[0].total_cmp(&x.1.max[0]));
                let start = self.edges.len();
                self.edges.extend(row.iter().map(|(e, _)| *e));
                for c in c0..=c1 {
                    let cx0 = self.x0 + c as f64 * self.cell - margin;
                    let cx1 = self.x0 + (c + 1) as f64 * self.cell + margin;
                    let prefix = row.partition_point(|(_, b)| b.max[0] >= cx0);
                    let boundary = row[..prefix].iter().any(|(_, b)| b.min[0] <= cx1);
                    let cell_index = (r * nx + c) as u32;
                    let entry = if boundary {
                        Some(Entry {
                            poly: pi as u32,
                            flags: poly.flags,
                            inside: false,
                            start: start as u32,
                            count: prefix as u32,
                        })
                    } else {
                        let centre = [
                            self.x0 + (c as f64 + 0.5) * self.cell,
                            self.y0 + (r as f64 + 0.5) * self.cell,
                        ];
                        let edges = &self.edges[start..start + prefix];
                        edges_contain(edges, centre).then_some(Entry {
                            poly: pi as u32,
                            flags: poly.flags,
                            inside: true,
                            start: 0,
                            count: 0,
                        })
                    };
                    if let Some(entry) = entry {
                        pairs.push((cell_index, entry));
                    }
                }
            }
        }
        // Inside entries first, so that "any" queries usually stop at the first entry.
        pairs.sort_by_key(|(cell, e)| (*cell, !e.inside));
        let n_cells = self.nx * self.ny;
        let mut cells = vec![Cell::default(); n_cells];
        for (i, (cell, e)) in pairs.iter().enumerate() {
            let c = &mut cells[*cell as usize];
            if c.count == 0 {
                c.start = i as u32;
            }
            // More than 65535 polygons over one cell is not a map.
            c.count = c.count.saturating_add(1);
            if e.inside {
                c.inside_flags |= e.flags;
            }
            c.any_flags |= e.flags;
        }
        self.cells = cells;
        self.entries = pairs.into_iter().map(|(_, e)| e).collect();
    }

    /// The number of indexed polygons.
    pub(crate) fn len(&self) -> usize {
        self.polygons.len()
    }

    /// The cell holding `p`, or `None` outside the grid.
    #[inline]
    fn cell_of(&self, p: Point) -> Option<usize> {
        let fx = (p[0] - self.x0) * self.inv_cell;
        let fy = (p[1] - self.y0) * self.inv_cell;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64) {
            return None;
        }
        Some(fy as usize * self.nx + fx as usize)
    }

    /// The entries of cell `c`.
    #[inline]
    fn entries_of(&self, c: usize) -> &[Entry] {
        let cell = &self.cells[c];
        let s = cell.start as usize;
        &self.entries[s..s + cell.count as usize]
    }

    #[inline]
    fn entry_contains(&self, entry: &Entry, p: Point) -> bool {
        entry.inside || {
            let s = entry.start as usize;
            edges_contain(&self.edges[s..s + entry.count as usize], p)
        }
    }

    /// Calls `f` with the index of every polygon with a flag in `mask` that holds `p` strictly inside,
    /// in polygon order; stops when `f` returns `true`, and returns whether it did.
    #[inline]
    pub(crate) fn any_containing(&self, p: Point, mask: u8, f: impl FnMut(u32) -> bool) -> bool {
        self.any_containing_in(self.cell_of(p), p, mask, f)
    }

    #[inline]
    fn any_containing_in(
        &self,
        cell: Option<usize>,
        p: Point,
        mask: u8,
        mut f: impl FnMut(u32) -> bool,
    ) -> bool {
        match cell {
            Some(c) => {
                if self.cells[c].any_flags & mask == 0 {
                    return false;
                }
                for entry in self.entries_of(c) {
                    if entry.flags & mask != 0 && self.entry_contains(entry, p) && f(entry.poly) {
                        return true;
                    }
                }
                false
            }
            None => {
                for (i, poly) in self.polygons.iter().enumerate() {
                    if poly.flags & mask != 0
                        && poly.aabb.contains(p)
                        && geometry::point_in_rings(p, &poly.rings)
                        && f(i as u32)
                    {
                        return true;
                    }
                }
                false
            }
        }
    }

    /// Some polygon with a flag in `mask` holds `p` strictly inside.
    #[inline]
    pub(crate) fn contains_any(&self, p: Point, mask: u8) -> bool {
        let cell = self.cell_of(p);
        if let Some(c) = cell
            && self.cells[c].inside_flags & mask != 0
        {
            return true;
        }
        self.any_containing_in(cell, p, mask, |_| true)
    }

    /// Polygon `poly` holds `p` strictly inside.
    pub(crate) fn polygon_contains(&self, poly: u32, p: Point) -> bool {
        match self.cell_of(p) {
            Some(c) => self
                .entries_of(c)
                .iter()
                .find(|e| e.poly == poly)
                .is_some_and(|e| self.entry_contains(e, p)),
            None => {
                let polygon = &self.polygons[poly as usize];
                polygon.aabb.contains(p) && geometry::point_in_rings(p, &polygon.rings)
            }
        }
    }
}

/// The same question as [`MapIndex::contains_any`] asked through parry2d's BVH over the polygons'
/// boxes (f32, rounded outward) with the exact ring test on each proposed polygon: the measured
/// alternative to the grid (`parry_map_broad_phase` in tests.rs), kept for that measurement.
#[cfg(test)]
pub(crate) struct ParryMap<'a> {
    index: &'a MapIndex,
    bvh: parry2d::partitioning::Bvh,
}

#[cfg(test)]
impl<'a> ParryMap<'a> {
    pub(crate) fn new(index: &'a MapIndex) -> Self {
        let leaves: Vec<_> = index
            .polygons
            .iter()
            .map(|p| {
                p.aabb
                    .to_parry()
                    .unwrap_or(parry2d::bounding_volume::Aabb::new_invalid())
            })
            .collect();
        let bvh = parry2d::partitioning::Bvh::from_leaves(
            parry2d::partitioning::BvhBuildStrategy::Binned,
            &leaves,
        );
        ParryMap { index, bvh }
    }

    pub(crate) fn contains_any(&self, p: Point, mask: u8) -> bool {
        let Some(query) = (Aabb { min: p, max: p }).to_parry() else {
            return false;
        };
        self.bvh.intersect_aabb(&query).any(|i| {
            let poly = &self.index.polygons[i as usize];
            poly.flags & mask != 0
                && poly.aabb.contains(p)
                && geometry::point_in_rings(p, &poly.rings)
        })
    }
}

/// The strict point-in-polygon answer from the edges a +x ray from `p` may cross (all of them must be
/// present; extra edges that the ray cannot cross are harmless).
#[inline]
fn edges_contain(edges: &[Edge], p: Point) -> bool {
    let mut inside = false;
    for e in edges {
        match geometry::crossing(p, e.a, e.b) {
            Crossing::Boundary => return false,
            Crossing::Crosses => inside = !inside,
            Crossing::None => {}
        }
    }
    inside
}
