//! The ground: map polygons and painted lines projected into each view, clipped at the near plane, and
//! filled (non-zero rule) onto the pixels whose ground lies within range.

use super::fill::Crossings;
use super::map_cache::{MapData, Seg};
use super::tables::{NEAR_M, View};
use ztrs_scene::{Point, Pose};

/// The global frame to the ego's rear-axle frame (positions subtracted in f64 before rotating).
#[derive(Clone, Copy, Debug)]
pub(super) struct EgoFrame {
    x: f64,
    y: f64,
    c: f64,
    s: f64,
}

impl EgoFrame {
    pub(super) fn new(pose: &Pose) -> Self {
        let (s, c) = pose.heading.sin_cos();
        EgoFrame {
            x: pose.x,
            y: pose.y,
            c,
            s,
        }
    }

    /// A global point in the ego frame.
    pub(super) fn local(&self, p: Point) -> [f64; 2] {
        let dx = p[0] - self.x;
        let dy = p[1] - self.y;
        [self.c * dx + self.s * dy, -self.s * dx + self.c * dy]
    }

    /// A global heading relative to the ego's, as (cos, sin).
    pub(super) fn heading(&self, h: f64) -> (f64, f64) {
        let (s, c) = h.sin_cos();
        (c * self.c + s * self.s, s * self.c - c * self.s)
    }

    /// The global box around an ego-frame box (min x, min y, max x, max y).
    pub(super) fn world_box(&self, b: [f64; 4]) -> [f64; 4] {
        let mut out = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for (ex, ey) in [(b[0], b[1]), (b[2], b[1]), (b[0], b[3]), (b[2], b[3])] {
            let x = self.x + self.c * ex - self.s * ey;
            let y = self.y + self.s * ex + self.c * ey;
            out = [out[0].min(x), out[1].min(y), out[2].max(x), out[3].max(y)];
        }
        out
    }
}

fn overlaps(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Reused buffers of one frame.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    pub(super) crossings: Crossings,
    cam: Vec<[f64; 3]>,
    clipped: Vec<[f64; 3]>,
    screen: Vec<[f64; 2]>,
}

/// The view and frame a batch is drawn in.
pub(super) struct Ctx<'a> {
    pub(super) view: &'a View,
    pub(super) ego: EgoFrame,
    pub(super) rows: usize,
}

impl Ctx<'_> {
    fn ground_to_camera(&self, p: Point) -> [f64; 3] {
        let l = self.ego.local(p);
        self.view.to_camera([l[0], l[1], 0.0])
    }

    /// Adds one ring (global points) of a ground polygon to the batch.
    fn add_ring(&self, ring: &[Point], s: &mut Scratch) {
        s.cam.clear();
        s.cam.extend(ring.iter().map(|&p| self.ground_to_camera(p)));
        self.add_camera_ring(s, false);
    }

    /// Clips `s.cam` (camera coordinates) at depth `NEAR_M` (Sutherland-Hodgman), projects it and adds
    /// it to the batch; `solid` rings are wound one way whatever their input order.
    fn add_camera_ring(&self, s: &mut Scratch, solid: bool) {
        s.clipped.clear();
        let Some(&last) = s.cam.last() else {
            return;
        };
        let mut prev = last;
        for &cur in &s.cam {
            let (pin, cin) = (prev[2] >= NEAR_M, cur[2] >= NEAR_M);
            if cin != pin {
                let t = (NEAR_M - prev[2]) / (cur[2] - prev[2]);
                s.clipped.push([
                    prev[0] + (cur[0] - prev[0]) * t,
                    prev[1] + (cur[1] - prev[1]) * t,
                    NEAR_M,
                ]);
            }
            if cin {
                s.clipped.push(cur);
            }
            prev = cur;
        }
        s.screen.clear();
        s.screen
            .extend(s.clipped.iter().map(|&c| self.view.project(c)));
        if solid {
            orient(&mut s.screen);
        }
        s.crossings.add_ring(&s.screen);
    }

    /// Adds the polygons `indices` of `data` that touch `world` (global box) to a new batch.
    pub(super) fn polys(&self, data: &MapData, indices: &[u32], world: &[f64; 4], s: &mut Scratch) {
        s.crossings.reset(self.rows, self.view.width);
        for &k in indices {
            let Some(poly) = data.polys.get(k as usize) else {
                continue;
            };
            if !overlaps(&poly.bbox, world) {
                continue;
            }
            for ring in &poly.rings {
                self.add_ring(ring, s);
            }
        }
    }

    /// Adds a painted segment (global end points) `width_m` wide, at least `min_px` wide on screen:
    /// - `screen_min` false (lane lines): the ground strip, widened at each end so that its width
    ///   across the line of sight is `min_px` at least; lines seen end-on stay visible, lines across the
    ///   view in the distance are as thin as they look (so the horizon does not fill with lines);
    /// - `screen_min` true (stop lines): the ground strip, and with it, up to `min_depth` metres from the
    ///   camera, a screen-space strip `min_px` wide along its centre line, whatever its direction.
    pub(super) fn line(
        &self,
        seg: &Seg,
        width_m: f64,
        min_px: f64,
        screen_min: bool,
        min_depth: f64,
        s: &mut Scratch,
    ) {
        let la = self.ego.local(seg.a);
        let lb = self.ego.local(seg.b);
        let (dx, dy) = (lb[0] - la[0], lb[1] - la[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            return;
        }
        let mut a = self.view.to_camera([la[0], la[1], 0.0]);
        let mut b = self.view.to_camera([lb[0], lb[1], 0.0]);
        if a[2] < NEAR_M && b[2] < NEAR_M {
            return;
        }
        let f = self.view.f;
        if !screen_min {
            let half = |z: f64| (width_m / 2.0).max(min_px / 2.0 * z.max(NEAR_M) / f);
            let (ha, hb) = (half(a[2]), half(b[2]));
            let (ux, uy) = (-dy / len, dx / len);
            s.cam.clear();
            for (p, h) in [(la, ha), (lb, hb), (lb, -hb), (la, -ha)] {
                s.cam
                    .push(self.view.to_camera([p[0] + h * ux, p[1] + h * uy, 0.0]));
            }
            self.add_camera_ring(s, true);
            return;
        }
        // The ground strip, unless the screen strip covers it (its width on screen is at most
        // f * width / depth).
        let wide = |z: f64| f * width_m >= min_px * z;
        if wide(a[2]) || wide(b[2]) || a[2] > min_depth || b[2] > min_depth {
            let (nx, ny) = (-dy / len * width_m / 2.0, dx / len * width_m / 2.0);
            s.cam.clear();
            for (p, side) in [(la, 1.0), (lb, 1.0), (lb, -1.0), (la, -1.0)] {
                s.cam.push(
                    self.view
                        .to_camera([p[0] + side * nx, p[1] + side * ny, 0.0]),
                );
            }
            self.add_camera_ring(s, true);
        }
        // The minimum width on screen.
        let cut = |p: [f64; 3], q: [f64; 3], z: f64| {
            let t = (z - p[2]) / (q[2] - p[2]);
            [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t, z]
        };
        if a[2] < NEAR_M {
            a = cut(a, b, NEAR_M);
        } else if b[2] < NEAR_M {
            b = cut(b, a, NEAR_M);
        }
        if a[2] > min_depth && b[2] > min_depth {
            return;
        }
        if a[2] > min_depth {
            a = cut(a, b, min_depth);
        } else if b[2] > min_depth {
            b = cut(b, a, min_depth);
        }
        let (pa, pb) = (self.view.project(a), self.view.project(b));
        let (ex, ey) = (pb[0] - pa[0], pb[1] - pa[1]);
        let elen = (ex * ex + ey * ey).sqrt();
        if !(elen > 1e-9 && elen.is_finite()) {
            return;
        }
        if a[2] > NEAR_M && b[2] > NEAR_M {
            // The ground strip's half width on screen at an end point (first order).
            let n = self.view.rotate([-dy / len, dx / len, 0.0]);
            let ns = [-ey / elen, ex / elen];
            let half = |p: [f64; 3]| {
                let jx = f / p[2] * (n[0] - p[0] / p[2] * n[2]);
                let jy = f / p[2] * (n[1] - p[1] / p[2] * n[2]);
                (jx * ns[0] + jy * ns[1]).abs() * width_m / 2.0
            };
            if half(a) >= min_px && half(b) >= min_px {
                return;
            }
        }
        let h = min_px / 2.0;
        let (hx, hy) = (-ey / elen * h, ex / elen * h);
        let mut quad = [
            [pa[0] + hx, pa[1] + hy],
            [pb[0] + hx, pb[1] + hy],
            [pb[0] - hx, pb[1] - hy],
            [pa[0] - hx, pa[1] - hy],
        ];
        orient(&mut quad);
        s.crossings.add_ring(&quad);
    }

    /// Fills the batch with `material` on the pixels of this view whose background is ground.
    pub(super) fn fill(
        &self,
        material: u8,
        base: &[u8],
        out: &mut [u8],
        width: usize,
        s: &mut Scratch,
    ) {
        let col0 = self.view.col0;
        s.crossings.fill(|row, c0, c1| {
            let start = row * width + col0;
            for (o, &b) in out[start + c0..start + c1]
                .iter_mut()
                .zip(&base[start + c0..start + c1])
            {
                if b == super::mat::OFFROAD {
                    *o = material;
                }
            }
        });
    }
}

/// Winds a ring with positive signed area (in pixel coordinates).
fn orient(ring: &mut [[f64; 2]]) {
    let n = ring.len();
    let area: f64 = (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if area < 0.0 {
        ring.reverse();
    }
}
