//! 3D boxes (agents, light markers): each view's screen bounds of the box (edges clipped at the near
//! plane), then a ray-box test per pixel inside them with a depth buffer, so intersecting boxes and any
//! drawing order give the same picture.

use super::tables::{NEAR_M, Tables, fog_level};

/// A box in the ego frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct BoxSpec {
    /// Centre, ego frame.
    pub(super) cx: f64,
    pub(super) cy: f64,
    /// Heading relative to the ego, as cos and sin.
    pub(super) cos: f64,
    pub(super) sin: f64,
    /// Half length and half width.
    pub(super) hl: f64,
    pub(super) hw: f64,
    /// Bottom and top above the ground.
    pub(super) z0: f64,
    pub(super) z1: f64,
    /// Material of the faces: front (+x), rear, left (+y), right, top, bottom.
    pub(super) faces: [u8; 6],
    /// Whether distance fog applies (not to lights).
    pub(super) fogged: bool,
}

/// The per-pixel buffers boxes draw into.
pub(super) struct Target<'a> {
    pub(super) mat: &'a mut [u8],
    pub(super) fog: &'a mut [u8],
    pub(super) depth: &'a mut [f32],
}

const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// Draws `b` into every view.
pub(super) fn draw(b: &BoxSpec, t: &Tables, out: &mut Target<'_>) {
    let mount = match t.views.first() {
        Some(v) => v.mount,
        None => return,
    };
    // Cull by distance: nothing beyond max range is drawn.
    let radius = (b.hl * b.hl + b.hw * b.hw).sqrt();
    let (dx, dy) = (b.cx - mount[0], b.cy - mount[1]);
    if dx.hypot(dy) - radius > t.max_range {
        return;
    }
    let mut corners = [[0f64; 3]; 8];
    for (k, c) in corners.iter_mut().enumerate() {
        let lx = if k & 1 == 0 { -b.hl } else { b.hl };
        let ly = if k & 2 == 0 { -b.hw } else { b.hw };
        let z = if k & 4 == 0 { b.z0 } else { b.z1 };
        *c = [
            b.cx + b.cos * lx - b.sin * ly,
            b.cy + b.sin * lx + b.cos * ly,
            z,
        ];
    }
    // The camera in the box frame (f32 is ample: metres from a nearby box).
    let (ox, oy) = (mount[0] - b.cx, mount[1] - b.cy);
    let o = [
        (b.cos * ox + b.sin * oy) as f32,
        (-b.sin * ox + b.cos * oy) as f32,
        mount[2] as f32,
    ];
    let (cs, sn) = (b.cos as f32, b.sin as f32);
    let lo = [-b.hl as f32, -b.hw as f32, b.z0 as f32];
    let hi = [b.hl as f32, b.hw as f32, b.z1 as f32];
    let max_range = t.max_range as f32;
    for view in &t.views {
        let cam = corners.map(|c| view.to_camera(c));
        let mut bounds = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut add = |c: [f64; 3]| {
            let p = view.project(c);
            bounds = [
                bounds[0].min(p[0]),
                bounds[1].min(p[1]),
                bounds[2].max(p[0]),
                bounds[3].max(p[1]),
            ];
        };
        for c in &cam {
            if c[2] >= NEAR_M {
                add(*c);
            }
        }
        for &(i, j) in &EDGES {
            let (p, q) = (cam[i], cam[j]);
            if (p[2] >= NEAR_M) != (q[2] >= NEAR_M) {
                let s = (NEAR_M - p[2]) / (q[2] - p[2]);
                add([p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s, NEAR_M]);
            }
        }
        if !(bounds[0] <= bounds[2] && bounds[1] <= bounds[3]) {
            continue;
        }
        let all_in_front = cam.iter().all(|c| c[2] >= NEAR_M);
        let screen = cam.map(|c| view.project(c));
        let c0 = bounds[0].floor().clamp(0.0, view.width as f64) as usize;
        let c1 = (bounds[2].ceil() + 1.0).clamp(0.0, view.width as f64) as usize;
        let r0 = bounds[1].floor().clamp(0.0, t.height as f64) as usize;
        let r1 = (bounds[3].ceil() + 1.0).clamp(0.0, t.height as f64) as usize;
        for row in r0..r1 {
            let start = row * t.width + view.col0;
            // With every corner in front, the outline is convex: this row's part of it lies between
            // the outermost crossings of the projected edges with the row (one pixel of margin).
            let (mut c0, mut c1) = (c0, c1);
            if all_in_front {
                let (y0, y1) = (row as f64 - 0.5, row as f64 + 1.5);
                let (mut lo_x, mut hi_x) = (f64::INFINITY, f64::NEG_INFINITY);
                for &(i, j) in &EDGES {
                    let (p, q) = (screen[i], screen[j]);
                    // The part of the edge within the rows y0..y1.
                    let (a, b) = if p[1] <= q[1] { (p, q) } else { (q, p) };
                    if b[1] < y0 || a[1] > y1 {
                        continue;
                    }
                    let dy = b[1] - a[1];
                    let at = |y: f64| {
                        if dy > 1e-12 {
                            a[0] + (b[0] - a[0]) * ((y - a[1]) / dy).clamp(0.0, 1.0)
                        } else {
                            a[0]
                        }
                    };
                    for x in [at(y0.max(a[1])), at(y1.min(b[1]))] {
                        lo_x = lo_x.min(x);
                        hi_x = hi_x.max(x);
                    }
                }
                if lo_x > hi_x {
                    continue;
                }
                c0 = c0.max(lo_x.floor().clamp(0.0, view.width as f64) as usize);
                c1 = c1.min((hi_x.ceil() + 1.0).clamp(0.0, view.width as f64) as usize);
            }
            for i in start + c0..start + c1 {
                let d = t.rays[i];
                let dl = [cs * d[0] + sn * d[1], -sn * d[0] + cs * d[1], d[2]];
                let mut t_near = f32::NEG_INFINITY;
                let mut t_far = f32::INFINITY;
                let mut face = 0usize;
                let mut hit = true;
                for axis in 0..3 {
                    if dl[axis].abs() < 1e-12 {
                        if o[axis] < lo[axis] || o[axis] > hi[axis] {
                            hit = false;
                            break;
                        }
                        continue;
                    }
                    let inv = 1.0 / dl[axis];
                    let ta = (lo[axis] - o[axis]) * inv;
                    let tb = (hi[axis] - o[axis]) * inv;
                    // Entering through the low face when moving up the axis, else the high face.
                    let (enter, exit, f) = if inv > 0.0 {
                        (ta, tb, 2 * axis + 1)
                    } else {
                        (tb, ta, 2 * axis)
                    };
                    if enter > t_near {
                        t_near = enter;
                        face = f;
                    }
                    t_far = t_far.min(exit);
                }
                // Behind, missed, or the camera inside the box (not drawn).
                if !hit || t_near > t_far || t_near <= 0.0 || t_near > max_range {
                    continue;
                }
                if t_near < out.depth[i] {
                    out.depth[i] = t_near;
                    out.mat[i] = b.faces[face];
                    out.fog[i] = if b.fogged {
                        fog_level(f64::from(t_near), t.max_range)
                    } else {
                        0
                    };
                }
            }
        }
    }
}
