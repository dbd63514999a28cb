//! Per-configuration tables: the pinhole views, every pixel's ray, and the background (sky, haze,
//! off-road ground with its fog level) that does not depend on the scene.

use super::mat;
use crate::config::CameraConfig;

/// Points closer than this to a view's image plane (camera depth, metres) are clipped away.
pub(super) const NEAR_M: f64 = 0.05;
/// Fog levels: 0 (none) to `FOG_LEVELS - 1` (at `max_range_m`).
pub(super) const FOG_LEVELS: usize = 16;

/// The fog level of something `range` metres from the camera.
pub(super) fn fog_level(range: f64, max_range: f64) -> u8 {
    let q = (range / max_range).clamp(0.0, 1.0);
    (q * q * (FOG_LEVELS - 1) as f64 + 0.5) as u8
}

/// One pinhole view of the rig.
#[derive(Clone, Debug)]
pub(super) struct View {
    /// First column of this view in the stitched image.
    pub(super) col0: usize,
    /// Columns.
    pub(super) width: usize,
    /// Focal length, pixels.
    pub(super) f: f64,
    /// Principal point, pixels (view-local).
    pub(super) cx: f64,
    pub(super) cy: f64,
    cos_yaw: f64,
    sin_yaw: f64,
    cos_pitch: f64,
    sin_pitch: f64,
    /// Camera position in the ego (rear-axle) frame: x forward, y left, z up.
    pub(super) mount: [f64; 3],
    /// Ego-frame box (min x, min y, max x, max y) of the ground this view sees within range, if any.
    pub(super) footprint: Option<[f64; 4]>,
}

impl View {
    /// An ego-frame direction in camera axes (right, down, depth).
    pub(super) fn rotate(&self, d: [f64; 3]) -> [f64; 3] {
        let fwd = self.cos_yaw * d[0] + self.sin_yaw * d[1];
        let left = -self.sin_yaw * d[0] + self.cos_yaw * d[1];
        let up = d[2];
        [
            -left,
            -fwd * self.sin_pitch - up * self.cos_pitch,
            fwd * self.cos_pitch - up * self.sin_pitch,
        ]
    }

    /// An ego-frame point in camera coordinates (right, down, depth), metres.
    pub(super) fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        self.rotate([
            p[0] - self.mount[0],
            p[1] - self.mount[1],
            p[2] - self.mount[2],
        ])
    }

    /// A camera point (depth > 0) in view pixel coordinates.
    pub(super) fn project(&self, c: [f64; 3]) -> [f64; 2] {
        [
            self.cx + self.f * c[0] / c[2],
            self.cy + self.f * c[1] / c[2],
        ]
    }

    /// The ego-frame direction (unit) of the ray through view pixel coordinates (u, v).
    fn ray(&self, u: f64, v: f64) -> [f64; 3] {
        let xc = (u - self.cx) / self.f;
        let yc = (v - self.cy) / self.f;
        let fwd = self.cos_pitch - yc * self.sin_pitch;
        let up = -self.sin_pitch - yc * self.cos_pitch;
        let left = -xc;
        let d = [
            self.cos_yaw * fwd - self.sin_yaw * left,
            self.sin_yaw * fwd + self.cos_yaw * left,
            up,
        ];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [d[0] / n, d[1] / n, d[2] / n]
    }
}

/// Everything about a configuration that does not depend on the scene.
#[derive(Clone, Debug)]
pub(super) struct Tables {
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) max_range: f64,
    pub(super) views: Vec<View>,
    /// Unit ray per pixel (row-major over the stitched image), ego frame.
    pub(super) rays: Vec<[f32; 3]>,
    /// Background material per pixel: sky, haze or off-road ground (ground within range).
    pub(super) base_mat: Vec<u8>,
    /// Fog level per pixel (of the ground for ground pixels, 0 for sky and haze).
    pub(super) base_fog: Vec<u8>,
}

impl Tables {
    /// Builds the tables of a validated configuration.
    pub(super) fn new(config: &CameraConfig) -> Self {
        let height = config.height_px as usize;
        let width = config.width_px() as usize;
        let mount = [config.mount_x_m, config.mount_y_m, config.mount_height_m];
        let (sin_pitch, cos_pitch) = config.pitch_deg.to_radians().sin_cos();
        let mut views = Vec::with_capacity(config.views.len());
        let mut col0 = 0;
        for v in &config.views {
            let (sin_yaw, cos_yaw) = v.yaw_deg.to_radians().sin_cos();
            let w = v.width_px as usize;
            views.push(View {
                col0,
                width: w,
                f: (w as f64 / 2.0) / (v.hfov_deg.to_radians() / 2.0).tan(),
                cx: w as f64 / 2.0,
                cy: height as f64 / 2.0,
                cos_yaw,
                sin_yaw,
                cos_pitch,
                sin_pitch,
                mount,
                footprint: None,
            });
            col0 += w;
        }
        let n = width * height;
        let mut rays = vec![[0f32; 3]; n];
        let mut base_mat = vec![mat::SKY; n];
        let mut base_fog = vec![0u8; n];
        let max_range = config.max_range_m;
        for view in &mut views {
            let mut fp = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for row in 0..height {
                for c in 0..view.width {
                    let i = row * width + view.col0 + c;
                    let d = view.ray(c as f64 + 0.5, row as f64 + 0.5);
                    rays[i] = [d[0] as f32, d[1] as f32, d[2] as f32];
                    if d[2] >= -1e-9 {
                        continue;
                    }
                    let t = mount[2] / -d[2];
                    if t > max_range {
                        base_mat[i] = mat::HAZE;
                        continue;
                    }
                    base_mat[i] = mat::OFFROAD;
                    base_fog[i] = fog_level(t, max_range);
                    let g = [mount[0] + t * d[0], mount[1] + t * d[1]];
                    fp = [
                        fp[0].min(g[0]),
                        fp[1].min(g[1]),
                        fp[2].max(g[0]),
                        fp[3].max(g[1]),
                    ];
                }
            }
            if fp[0] <= fp[2] {
                view.footprint = Some([fp[0] - 0.5, fp[1] - 0.5, fp[2] + 0.5, fp[3] + 0.5]);
            }
        }
        Tables {
            width,
            height,
            max_range,
            views,
            rays,
            base_mat,
            base_fog,
        }
    }
}
