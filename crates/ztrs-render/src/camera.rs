//! The front camera: a rig of pinhole views drawn from the scene at t0 (the data has no camera logs).
//!
//! # Camera model
//! [`CameraConfig`] gives views stitched left to right, each `width_px` wide and `height_px` tall with
//! square pixels (focal length `(width_px / 2) / tan(hfov / 2)`, principal point at the view's centre),
//! its optical axis turned `yaw_deg` to the left of the ego heading and every view pitched down by
//! `pitch_deg`. All views share one mount point: `mount_x_m` ahead of and `mount_y_m` to the left of the
//! ego's rear axle, `mount_height_m` above the ground (a flat plane at height 0). Pixels are sampled at
//! their centres (no anti-aliasing). Global coordinates (UTM, millions of metres) are turned into the
//! ego frame in f64 before anything else.
//!
//! # What is drawn, in order
//! 1. Background, per configuration: sky where a pixel's ray points at or above the horizon; haze where
//!    it meets the ground beyond `max_range_m` from the camera; off-road ground elsewhere.
//! 2. Ground, per view, onto ground pixels only (non-zero fill of the projected, near-clipped shapes):
//!    the drivable area (polygons of [`ztrs_scene::MapLayer::is_drivable`] layers), the route's lanes
//!    (the polygon of each `route.lane_ids` id, or one made of the lane's boundaries), lane boundaries
//!    (left and right
//!    boundaries of lanes outside intersections, 0.15 m) and centre-line dashes (the same lanes, 2 m on
//!    / 4 m off, 0.12 m), both widened to 1 px at least across the line of sight (so a line seen
//!    end-on never breaks up, and lines across the view in the distance stay as thin as they look),
//!    and stop lines (0.4 m, at least 2 px in every direction).
//! 3. Boxes, with a per-pixel depth buffer (exact ray-box tests, so nearer wins whatever the order):
//!    every agent present at frame 0 (its box from the ground to a height per class: vehicle 1.6 m,
//!    pedestrian 1.8 m, bicycle 1.5 m, static objects 1.0 m), faces shaded (top 100 %, front 90 %,
//!    rear 75 %, sides 60 %); and a 0.8 m light marker cube, 2.2 to 3.0 m above the first centre-line
//!    point of each light's lane connector (over the lane, like an overhead signal), coloured by the state
//!    at frame 0, unshaded and unfogged. When `source.lights_scorable` is false the markers are grey
//!    (unknown): such lights are synthetic and the metric takes no red from them.
//!    Nothing further than `max_range_m` from the camera is drawn, nor a box the camera is inside.
//! 4. Fog: ground and agents blend towards the haze colour by up to 50 % at `max_range_m`, growing with
//!    the square of the distance (16 levels).
//!
//! # Colours (RGB, before shading and fog)
//! | What | RGB |
//! |---|---|
//! | sky | 135, 185, 235 |
//! | haze (ground beyond range) | 200, 204, 210 |
//! | off-road ground | 105, 95, 70 |
//! | drivable area | 70, 70, 78 |
//! | route lanes | 55, 100, 120 |
//! | lane boundary | 220, 220, 220 |
//! | centre-line dash | 210, 180, 60 |
//! | stop line | 255, 255, 255 |
//! | vehicle | 40, 150, 255 |
//! | pedestrian | 235, 60, 200 |
//! | bicycle | 160, 90, 255 |
//! | static object (cone, barrier, sign, other) | 140, 100, 50 |
//! | light red | 255, 0, 0 |
//! | light red-yellow | 255, 110, 0 |
//! | light yellow | 255, 210, 0 |
//! | light green | 0, 230, 60 |
//! | light unknown (or not scorable) | 150, 150, 150 |
//!
//! # What is never read
//! Agent frames 1..=40, the ego's history, recorded future and command, the reference plan, the route
//! centre line, light states after frame 0, and lanes' speed limits and graph. The ego itself is not
//! drawn.
//!
//! # Bad input
//! A non-finite ego pose is an [`crate::Error::Scene`] naming `ego.current.pose`; non-finite map
//! points are dropped, agents with a non-finite or non-positive box and lights whose connector is not
//! in the map are skipped; an empty map gives sky, haze and off-road ground. Nothing panics.
//!
//! # Speed
//! The views, rays and background are tables of the configuration ([`CameraRenderer::new`]); what the
//! camera needs of a map (cleaned polygons with boxes, lane polygons by id, painted lines simplified and
//! cut into short segments in a grid) is prepared once per map and kept by the renderer (keyed by the
//! map's `Arc`, guarded by a `Weak`, behind a mutex), so a frame touches only what its views can see:
//! it projects the polygons and segments whose boxes meet a view's ground footprint, fills them by
//! scanline (cost in crossings and covered pixels, not in map size), ray-casts boxes only inside their
//! projected outlines, and maps materials to RGB through a packed palette. The output is the same with
//! or without that cache, on any thread. Measured on one core of a busy two-core machine (release,
//! 64 x 256, wall clock, so the spread is mostly the machine): 86 to 170 us a frame on
//! `synthetic::road_scene`, 120 to 370 us on the SinD, NGSIM and SUMO fixtures (2,700 to 8,000
//! frames/s); about a quarter of it boxes, a third the ground (projection, crossings, fills), a
//! quarter the per-pixel palette pass. The paper's 512 x 2048 layout takes 4 to 9 ms (per-pixel work
//! dominates).
//! `cargo test -p ztrs-render --release -- --ignored --nocapture camera_speed` prints the figures.

mod boxes;
mod fill;
mod ground;
mod map_cache;
mod tables;

use crate::config::CameraConfig;
use crate::error::{Error, Result};
use crate::frame::{FrameConfig, SensorFrame};
use boxes::BoxSpec;
use ground::{Ctx, EgoFrame, Scratch};
use map_cache::SegKind;
use tables::{FOG_LEVELS, Tables};

const _: () = assert!(FOG_LEVELS == 16 && mat::COUNT * FOG_LEVELS <= PALETTE_LEN);
use ztrs_scene::{AgentClass, LightState, Scene};

/// Material indices (rows of the palette).
mod mat {
    pub(super) const SKY: u8 = 0;
    pub(super) const HAZE: u8 = 1;
    pub(super) const OFFROAD: u8 = 2;
    pub(super) const DRIVABLE: u8 = 3;
    pub(super) const ROUTE: u8 = 4;
    pub(super) const BOUNDARY: u8 = 5;
    pub(super) const CENTRE: u8 = 6;
    pub(super) const STOP: u8 = 7;
    pub(super) const LIGHT_RED: u8 = 8;
    pub(super) const LIGHT_RED_YELLOW: u8 = 9;
    pub(super) const LIGHT_YELLOW: u8 = 10;
    pub(super) const LIGHT_GREEN: u8 = 11;
    pub(super) const LIGHT_UNKNOWN: u8 = 12;
    /// Agents: `AGENT + 5 * class + face` (class: vehicle, pedestrian, bicycle, static; face: top,
    /// front, rear, side, bottom).
    pub(super) const AGENT: u8 = 13;
    pub(super) const COUNT: usize = 33;
}

/// The colour of each non-agent material, by index.
const BASE_COLOURS: [[u8; 3]; 13] = [
    [135, 185, 235],
    [200, 204, 210],
    [105, 95, 70],
    [70, 70, 78],
    [55, 100, 120],
    [220, 220, 220],
    [210, 180, 60],
    [255, 255, 255],
    [255, 0, 0],
    [255, 110, 0],
    [255, 210, 0],
    [0, 230, 60],
    [150, 150, 150],
];
/// Agent colours: vehicle, pedestrian, bicycle, static.
const AGENT_COLOURS: [[u8; 3]; 4] = [
    [40, 150, 255],
    [235, 60, 200],
    [160, 90, 255],
    [140, 100, 50],
];
/// What the camera draws in which colour (before shading and fog), for legends: (name, RGB).
pub const PALETTE: [(&str, [u8; 3]); 17] = [
    ("sky", BASE_COLOURS[0]),
    ("haze beyond range", BASE_COLOURS[1]),
    ("off-road", BASE_COLOURS[2]),
    ("drivable", BASE_COLOURS[3]),
    ("route", BASE_COLOURS[4]),
    ("lane boundary", BASE_COLOURS[5]),
    ("centre line", BASE_COLOURS[6]),
    ("stop line", BASE_COLOURS[7]),
    ("light red", BASE_COLOURS[8]),
    ("light red-yellow", BASE_COLOURS[9]),
    ("light yellow", BASE_COLOURS[10]),
    ("light green", BASE_COLOURS[11]),
    ("light unknown", BASE_COLOURS[12]),
    ("vehicle", AGENT_COLOURS[0]),
    ("pedestrian", AGENT_COLOURS[1]),
    ("bicycle", AGENT_COLOURS[2]),
    ("static object", AGENT_COLOURS[3]),
];
/// Face shading: top, front, rear, side, bottom.
const SHADES: [f64; 5] = [1.0, 0.9, 0.75, 0.6, 0.5];
/// Fog at `max_range_m`.
const FOG_MAX: f64 = 0.5;

/// Line widths (m) and minimum widths on screen (px); whether the minimum holds in every direction (else
/// only across the line of sight).
const BOUNDARY_W: (f64, f64, bool) = (0.15, 1.0, false);
const CENTRE_W: (f64, f64, bool) = (0.12, 1.0, false);
const STOP_W: (f64, f64, bool) = (0.4, 2.0, true);

/// The colour of each material (before fog).
fn material_colour(m: usize) -> [u8; 3] {
    if m < BASE_COLOURS.len() {
        return BASE_COLOURS[m];
    }
    let k = m - mat::AGENT as usize;
    let c = AGENT_COLOURS[(k / 5).min(3)];
    let s = SHADES[k % 5];
    c.map(|v| (f64::from(v) * s).round() as u8)
}

/// Entries of the packed palette (a power of two at least `mat::COUNT * FOG_LEVELS`).
const PALETTE_LEN: usize = 1024;

/// [`palette`] packed as `r | g << 8 | b << 16`, padded with black.
fn packed_palette() -> Box<[u32; PALETTE_LEN]> {
    let mut out = Box::new([0u32; PALETTE_LEN]);
    for (o, c) in out.iter_mut().zip(palette()) {
        *o = u32::from(c[0]) | u32::from(c[1]) << 8 | u32::from(c[2]) << 16;
    }
    out
}

/// `palette[material * FOG_LEVELS + fog]`.
fn palette() -> Vec<[u8; 3]> {
    let haze = BASE_COLOURS[mat::HAZE as usize];
    let mut out = Vec::with_capacity(mat::COUNT * FOG_LEVELS);
    for m in 0..mat::COUNT {
        let c = material_colour(m);
        for level in 0..FOG_LEVELS {
            let a = FOG_MAX * level as f64 / (FOG_LEVELS - 1) as f64;
            out.push(
                [0, 1, 2]
                    .map(|k| (f64::from(c[k]) * (1.0 - a) + f64::from(haze[k]) * a).round() as u8),
            );
        }
    }
    out
}

fn class_index(class: AgentClass) -> u8 {
    match class {
        AgentClass::Vehicle => 0,
        AgentClass::Pedestrian => 1,
        AgentClass::Bicycle => 2,
        _ => 3,
    }
}

/// Box height above the ground, metres, per class.
fn class_height(class: AgentClass) -> f64 {
    match class {
        AgentClass::Vehicle => 1.6,
        AgentClass::Pedestrian => 1.8,
        AgentClass::Bicycle => 1.5,
        _ => 1.0,
    }
}

fn light_material(state: LightState) -> u8 {
    match state {
        LightState::Red => mat::LIGHT_RED,
        LightState::RedYellow => mat::LIGHT_RED_YELLOW,
        LightState::Yellow => mat::LIGHT_YELLOW,
        LightState::Green => mat::LIGHT_GREEN,
        LightState::Unknown => mat::LIGHT_UNKNOWN,
    }
}

/// A camera with its per-configuration tables and its per-map cache; one renderer may be shared by
/// threads.
pub struct CameraRenderer {
    config: CameraConfig,
    tables: Tables,
    palette: Box<[u32; PALETTE_LEN]>,
    cache: map_cache::Cache,
}

impl std::fmt::Debug for CameraRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CameraRenderer")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl CameraRenderer {
    /// Validates the configuration and builds its tables.
    ///
    /// # Errors
    /// [`crate::Error::Config`] for an invalid configuration.
    pub fn new(config: &CameraConfig) -> Result<Self> {
        config.validate(std::path::Path::new("sensor config"))?;
        Ok(CameraRenderer {
            config: config.clone(),
            tables: Tables::new(config),
            palette: packed_palette(),
            cache: map_cache::Cache::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Renders `scene` at t0: 3 channels (R, G, B), `height_px` × the sum of the views' widths.
    ///
    /// # Errors
    /// [`crate::Error::Scene`] naming `ego.current.pose` when the ego pose is not finite. Non-finite map
    /// points, agents and lights are skipped.
    pub fn render(&self, scene: &Scene) -> Result<SensorFrame> {
        let (mat_buf, fog_buf) = self.draw(scene)?;
        let t = &self.tables;
        let n = t.width * t.height;
        let mut data = vec![0u8; 3 * n];
        let (r, gb) = data.split_at_mut(n);
        let (g, b) = gb.split_at_mut(n);
        let palette = &self.palette;
        for ((((r, g), b), &m), &f) in r
            .iter_mut()
            .zip(g.iter_mut())
            .zip(b.iter_mut())
            .zip(&mat_buf)
            .zip(&fog_buf)
        {
            let c = palette[((usize::from(m) << 4) | usize::from(f & 15)) & (PALETTE_LEN - 1)];
            *r = c as u8;
            *g = (c >> 8) as u8;
            *b = (c >> 16) as u8;
        }
        Ok(SensorFrame {
            channels: 3,
            height: t.height as u32,
            width: t.width as u32,
            data,
            config: FrameConfig::Camera(self.config.clone()),
        })
    }

    /// Per-pixel material and fog level.
    fn draw(&self, scene: &Scene) -> Result<(Vec<u8>, Vec<u8>)> {
        let pose = scene.ego.current.pose;
        if !pose.is_finite() {
            return Err(Error::Scene {
                scene: scene.id.clone(),
                field: "ego.current.pose".into(),
                reason: "non-finite value".into(),
            });
        }
        let t = &self.tables;
        let ego = EgoFrame::new(&pose);
        let data = self.cache.get(&scene.map);
        let mut mat_buf = t.base_mat.clone();
        let mut fog_buf = t.base_fog.clone();

        // Route polygons, in route order, once each.
        let mut route: Vec<u32> = Vec::new();
        for id in &scene.route.lane_ids {
            if let Some(&k) = data.lane_poly.get(id)
                && !route.contains(&k)
            {
                route.push(k);
            }
        }
        let mut scratch = Scratch::default();
        let mut segs = Vec::new();
        for view in &t.views {
            let Some(fp) = view.footprint else {
                continue;
            };
            let world = ego.world_box(fp);
            // Lines are widened to a pixel at least: allow for that beyond the footprint.
            let m = 1.0 + t.max_range / view.f * STOP_W.1;
            let wide = ego.world_box([fp[0] - m, fp[1] - m, fp[2] + m, fp[3] + m]);
            let ctx = Ctx {
                view,
                ego,
                rows: t.height,
            };
            ctx.polys(&data, &data.drivable, &world, &mut scratch);
            ctx.fill(
                mat::DRIVABLE,
                &t.base_mat,
                &mut mat_buf,
                t.width,
                &mut scratch,
            );
            ctx.polys(&data, &route, &world, &mut scratch);
            ctx.fill(mat::ROUTE, &t.base_mat, &mut mat_buf, t.width, &mut scratch);
            data.query(wide, &mut segs);
            for (kind, (w, min_px, screen_min), material) in [
                (SegKind::Boundary, BOUNDARY_W, mat::BOUNDARY),
                (SegKind::Centre, CENTRE_W, mat::CENTRE),
                (SegKind::Stop, STOP_W, mat::STOP),
            ] {
                scratch.crossings.reset(t.height, view.width);
                for &k in &segs {
                    let Some(seg) = data.segs.get(k as usize) else {
                        continue;
                    };
                    if seg.kind != kind {
                        continue;
                    }
                    let (x0, x1) = (seg.a[0].min(seg.b[0]), seg.a[0].max(seg.b[0]));
                    let (y0, y1) = (seg.a[1].min(seg.b[1]), seg.a[1].max(seg.b[1]));
                    if x0 > wide[2] || x1 < wide[0] || y0 > wide[3] || y1 < wide[1] {
                        continue;
                    }
                    ctx.line(seg, w, min_px, screen_min, t.max_range, &mut scratch);
                }
                ctx.fill(material, &t.base_mat, &mut mat_buf, t.width, &mut scratch);
            }
        }

        let mut depth = vec![f32::INFINITY; t.width * t.height];
        let mut target = boxes::Target {
            mat: &mut mat_buf,
            fog: &mut fog_buf,
            depth: &mut depth,
        };
        for agent in &scene.agents {
            let Some(Some(s)) = agent.frames.first() else {
                continue;
            };
            let ok = [s.x, s.y, s.heading, agent.length, agent.width]
                .iter()
                .all(|v| v.is_finite())
                && agent.length > 0.0
                && agent.width > 0.0;
            if !ok {
                continue;
            }
            let c = ego.local([s.x, s.y]);
            let (cos, sin) = ego.heading(s.heading);
            let base = mat::AGENT + 5 * class_index(agent.class);
            let spec = BoxSpec {
                cx: c[0],
                cy: c[1],
                cos,
                sin,
                hl: agent.length / 2.0,
                hw: agent.width / 2.0,
                z0: 0.0,
                z1: class_height(agent.class),
                faces: [base + 1, base + 2, base + 3, base + 3, base, base + 4],
                fogged: true,
            };
            boxes::draw(&spec, t, &mut target);
        }
        for light in &scene.traffic_lights {
            let Some(p) = data.lane_start.get(&light.lane_connector_id) else {
                continue;
            };
            let state = if scene.source.lights_scorable {
                light.states.first().copied().unwrap_or(LightState::Unknown)
            } else {
                LightState::Unknown
            };
            let c = ego.local(*p);
            let m = light_material(state);
            let spec = BoxSpec {
                cx: c[0],
                cy: c[1],
                cos: 1.0,
                sin: 0.0,
                hl: 0.4,
                hw: 0.4,
                z0: 2.2,
                z1: 3.0,
                faces: [m; 6],
                fogged: false,
            };
            boxes::draw(&spec, t, &mut target);
        }
        Ok((mat_buf, fog_buf))
    }
}

/// [`CameraRenderer::new`] then [`CameraRenderer::render`].
///
/// # Errors
/// As those.
pub fn render_camera(scene: &Scene, config: &CameraConfig) -> Result<SensorFrame> {
    CameraRenderer::new(config)?.render(scene)
}

#[cfg(test)]
#[path = "camera_tests.rs"]
mod tests;
