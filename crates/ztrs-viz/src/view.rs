//! The world → pixel transform of a picture, and clipping in pixel space.

use crate::error::{Error, Result};
use crate::{BevCenter, BevOptions};
use ztrs_scene::{Point, Scene};

/// Largest accepted picture side, pixels.
pub(crate) const MAX_SIDE_PX: u32 = 16_384;
/// Share of the picture left free around the map in [`BevCenter::Fit`] mode (each side).
const FIT_MARGIN: f64 = 0.04;

/// Maps global scene coordinates (metres, f64) to pixel coordinates of one picture.
///
/// The view centre is subtracted in f64 before anything is rounded, so scenes placed at large
/// coordinates (millions of metres, as in UTM frames) keep sub-pixel precision. Pixel `(0, 0)` is the
/// top-left corner of the picture; `x` grows to the right and `y` downwards. The direction `up` of the
/// view (the ego heading for [`BevCenter::Ego`], north = +y for [`BevCenter::Fit`]) points to the top
/// of the picture, and the world's left of it to the picture's left (no mirroring).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewTransform {
    center: Point,
    cos_up: f64,
    sin_up: f64,
    px_per_m: f64,
    half_w: f64,
    half_h: f64,
}

impl ViewTransform {
    /// The transform of `options` for `scene`: where the view centre is, which way is up, and the
    /// scale (for [`BevCenter::Fit`], the scale that fits the map, never finer than
    /// `options.metres_per_px`).
    ///
    /// # Errors
    /// [`Error::InvalidOptions`] for a zero or too large size or a non-finite or non-positive scale;
    /// [`Error::NonFiniteGeometry`] if the ego pose that centres an [`BevCenter::Ego`] view is not
    /// finite.
    pub fn new(scene: &Scene, options: &BevOptions) -> Result<Self> {
        options.validate()?;
        let (w, h) = (f64::from(options.width_px), f64::from(options.height_px));
        let (center, up, mpp) = match options.center {
            BevCenter::Ego => {
                let pose = scene.ego.current.pose;
                if !pose.is_finite() {
                    return Err(Error::NonFiniteGeometry {
                        what: "ego.current.pose".into(),
                    });
                }
                ([pose.x, pose.y], pose.heading, options.metres_per_px)
            }
            BevCenter::Fit => {
                let (lo, hi) = fit_bounds(scene);
                let center = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
                let usable = 1.0 - 2.0 * FIT_MARGIN;
                let mpp = ((hi[0] - lo[0]) / (w * usable))
                    .max((hi[1] - lo[1]) / (h * usable))
                    .max(options.metres_per_px);
                (center, std::f64::consts::FRAC_PI_2, mpp)
            }
        };
        let (sin_up, cos_up) = if options.center == BevCenter::Fit {
            (1.0, 0.0)
        } else {
            up.sin_cos()
        };
        Ok(ViewTransform {
            center,
            cos_up,
            sin_up,
            px_per_m: 1.0 / mpp,
            half_w: w / 2.0,
            half_h: h / 2.0,
        })
    }

    /// The pixel coordinates `[x, y]` of the global point `p`.
    pub fn world_to_pixel(&self, p: Point) -> [f64; 2] {
        let dx = p[0] - self.center[0];
        let dy = p[1] - self.center[1];
        let forward = self.cos_up * dx + self.sin_up * dy;
        let left = -self.sin_up * dx + self.cos_up * dy;
        [
            self.half_w - left * self.px_per_m,
            self.half_h - forward * self.px_per_m,
        ]
    }

    /// The global point at pixel coordinates `[x, y]` (the inverse of [`ViewTransform::world_to_pixel`]).
    pub fn pixel_to_world(&self, px: [f64; 2]) -> Point {
        let left = (self.half_w - px[0]) / self.px_per_m;
        let forward = (self.half_h - px[1]) / self.px_per_m;
        [
            self.center[0] + self.cos_up * forward - self.sin_up * left,
            self.center[1] + self.sin_up * forward + self.cos_up * left,
        ]
    }

    /// Metres per pixel.
    pub fn metres_per_px(&self) -> f64 {
        1.0 / self.px_per_m
    }

    /// Pixels per metre.
    pub fn px_per_metre(&self) -> f64 {
        self.px_per_m
    }

    /// The global point at the centre of the picture.
    pub fn center(&self) -> Point {
        self.center
    }
}

/// The bounding box of what a [`BevCenter::Fit`] view shows: the map (polygons, lane centre lines,
/// stop lines), the route centre line and the ego; the agents at frame 0 only when the map is empty.
/// Non-finite points are skipped here (drawing reports them).
fn fit_bounds(scene: &Scene) -> (Point, Point) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut add = |p: Point| {
        if p[0].is_finite() && p[1].is_finite() {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
    };
    let map = &scene.map;
    map.polygons
        .iter()
        .flat_map(|p| p.exterior.iter())
        .for_each(|p| add(*p));
    map.lanes
        .iter()
        .flat_map(|l| l.centerline.iter())
        .for_each(|p| add(*p));
    map.stop_lines.iter().for_each(|s| {
        add(s.start);
        add(s.end);
    });
    let map_is_empty = map.polygons.is_empty() && map.lanes.is_empty();
    scene.route.centerline.iter().for_each(|p| add(*p));
    let pose = scene.ego.current.pose;
    add([pose.x, pose.y]);
    if map_is_empty {
        for agent in &scene.agents {
            if let Some(Some(s)) = agent.frames.first() {
                add([s.x, s.y]);
            }
        }
    }
    if !(lo[0].is_finite() && hi[0].is_finite()) {
        return ([0.0, 0.0], [0.0, 0.0]);
    }
    (lo, hi)
}

impl BevOptions {
    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |reason: String| Err(Error::InvalidOptions(reason));
        if self.width_px == 0 || self.height_px == 0 {
            return bad(format!(
                "picture size {}x{} px has a zero side",
                self.width_px, self.height_px
            ));
        }
        if self.width_px > MAX_SIDE_PX || self.height_px > MAX_SIDE_PX {
            return bad(format!(
                "picture size {}x{} px exceeds {MAX_SIDE_PX} px per side",
                self.width_px, self.height_px
            ));
        }
        if !(self.metres_per_px.is_finite() && self.metres_per_px > 0.0) {
            return bad(format!(
                "metres_per_px {} is not a positive finite number",
                self.metres_per_px
            ));
        }
        Ok(())
    }
}

/// An axis-aligned rectangle in pixel space: `[x_min, y_min, x_max, y_max]`.
pub(crate) type PxRect = [f64; 4];

/// Clips the segment `a`–`b` to `rect` (Liang–Barsky). Returns the parameters `(t0, t1)` of the part
/// inside, `0 <= t0 <= t1 <= 1`, or `None` when the segment misses the rectangle.
pub(crate) fn clip_segment(a: [f64; 2], b: [f64; 2], rect: &PxRect) -> Option<(f64, f64)> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    let checks = [
        (-d[0], a[0] - rect[0]),
        (d[0], rect[2] - a[0]),
        (-d[1], a[1] - rect[1]),
        (d[1], rect[3] - a[1]),
    ];
    for (p, q) in checks {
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
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((t0, t1))
}

/// Clips a closed ring to `rect` (Sutherland–Hodgman). The result may have edges along the rectangle's
/// border; the renderer's clip rectangle lies outside the picture, so they are never seen.
pub(crate) fn clip_ring(ring: &[[f64; 2]], rect: &PxRect) -> Vec<[f64; 2]> {
    let inside_all = ring
        .iter()
        .all(|p| p[0] >= rect[0] && p[0] <= rect[2] && p[1] >= rect[1] && p[1] <= rect[3]);
    if inside_all {
        return ring.to_vec();
    }
    let mut current = ring.to_vec();
    // Each edge: axis (0 = x, 1 = y), bound, keep the side `>= bound` (true) or `<= bound` (false).
    let edges = [
        (0, rect[0], true),
        (0, rect[2], false),
        (1, rect[1], true),
        (1, rect[3], false),
    ];
    for (axis, bound, keep_above) in edges {
        if current.is_empty() {
            break;
        }
        let inside = |p: &[f64; 2]| {
            if keep_above {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut next = Vec::with_capacity(current.len() + 4);
        for i in 0..current.len() {
            let a = current[i];
            let b = current[(i + 1) % current.len()];
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                next.push(a);
            }
            if ia != ib {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                let mut p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                p[axis] = bound;
                next.push(p);
            }
        }
        current = next;
    }
    current
}
