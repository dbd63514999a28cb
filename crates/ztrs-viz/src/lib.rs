//! Bird's-eye-view (BEV) debug pictures of one [`ztrs_scene::Scene`], as PNG (and animated GIF).
//!
//! [`render_bev`] draws a scene top-down into a [`Pixmap`] and [`save_png`] writes it to a file. The
//! picture is for people debugging driving data and plans; an optional [`Overlay`] adds candidate
//! trajectories coloured by score (red 0 → yellow 0.5 → green 1), the highest-scoring one drawn last and
//! thicker.
//!
//! The view is either centred on the ego at t0 with its heading pointing up ([`BevCenter::Ego`]) or fits
//! the whole map, north up ([`BevCenter::Fit`]). Coordinates are transformed in f64, relative to the view
//! centre, so scenes in large global frames (millions of metres) draw without jitter. Geometry outside the
//! picture is clipped.
//!
//! Layers, back to front:
//! 1. background (dark grey);
//! 2. map polygons: car parks, roadblocks and intersections filled in muted grey / blue-grey tones
//!    (even-odd, so holes show), then lane and lane-connector outlines (thin);
//! 3. lane centre lines, faint and dashed, with a small chevron at mid-length pointing in the driving
//!    direction;
//! 4. stop lines (thick white);
//! 5. the route: its lane polygons tinted translucent blue, its centre line in bright cyan;
//! 6. traffic lights at frame 0: the connector polygon outlined and a dot at the connector's start (its
//!    first centre-line point, else the polygon's centroid) in red, orange (red-yellow), yellow, green or
//!    grey (unknown);
//! 7. agents: their future centre positions (frames 1..=40) as thin lines, then their boxes at frame 0
//!    filled by class (vehicle blue, pedestrian lavender, bicycle mint, static objects tan) with a dark
//!    heading tick; boxes under 5 px long become dots;
//! 8. the overlay's trajectories as 1 px polylines in ascending score order, the best one last at
//!    2.5 px, then its outlines (all under the ego);
//! 9. the ego: the reference plan (orange), the recorded future (white), the history (magenta dots,
//!    older ones fainter) and the box at t0 (bright magenta, white outline and heading tick; a magenta
//!    ring marks it when the box is under 8 px long);
//! 10. words (pictures of at least 160 px per side; letters 14 px tall from 900 px on, else 7 px): the
//!     caption in the top-left corner (scene id; t0 and data group) and the legend in the bottom-left
//!     corner: a 10 m scale bar labelled "10 M", and labelled colour squares for vehicle, pedestrian,
//!     bicycle, static object, ego at t0, recorded future, reference plan, route, stop line, lane centre
//!     line, red light and green light, followed by the score gradient ("score 0 .. 1") when an overlay
//!     has trajectories.
//!
//! [`side_by_side`] puts pictures next to each other over a band of words.
//!
//! [`EpisodeFilm`] collects the key frames of a driven episode (the scene the planner saw, the path
//! driven so far in yellow, the plan just made in green) into a strip of panels about one second apart
//! over a band of words ([`EpisodeCaption`]: plain text and numbers from the caller) and, if asked,
//! the frames of an animation; [`save_gif`] writes pictures of one size as a looping animated GIF.
//!
//! [`show_scene`] draws one scene of a dataset, found by id, into a PNG ([`save_scene_png`]): the
//! picture of `cargo xtask show-scene`.
//!
//! [`render_panels`] draws stacked line plots ([`Panel`]s of [`Line`]s) for training curves.
//!
//! [`render_histogram`] draws a [`Histogram`] (stacked series over fixed bins, with axes, labels and
//! markers in a built-in pixel font) for evidence plots such as the stop positions of docs/scene-import.md.
//!
//! [`annotate`] writes lines and labelled colour squares on any [`Pixmap`] (e.g. a sensor frame's picture).
//! All words use a built-in 5 × 7 pixel font (no font file).
//!
//! What this crate does not do: write any format other than PNG and GIF, drive or score episodes and
//! trajectories, or depend on the metric, closed-loop or model crates; the scores it colours and the
//! words it writes come from its caller.

mod animation;
mod canvas;
mod compose;
mod curves;
mod episode;
mod error;
mod font;
mod histogram;
mod legend;
mod palette;
mod render;
mod show;
mod view;

use std::path::Path;

pub use animation::save_gif;
pub use compose::side_by_side;
pub use curves::{Line, Panel, render_panels};
pub use episode::{EpisodeCaption, EpisodeFilm, SavedFilm};
pub use error::{Error, Result};
pub use histogram::{Histogram, Series, render_histogram};
pub use legend::{Annotation, Corner, annotate};
pub use palette::score_rgb;
pub use show::{ShowOptions, Shown, save_scene_png, show_scene};
pub use tiny_skia::Pixmap;
pub use view::ViewTransform;
use ztrs_scene::{Pose, Scene};

/// Where the view is centred and which way is up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BevCenter {
    /// Centred on the ego's rear axle at t0, the ego heading pointing up; the scale is
    /// [`BevOptions::metres_per_px`].
    Ego,
    /// The whole map (polygons, lanes, stop lines), the route and the ego in view, north (+y) up; the
    /// scale is chosen to fit, but never finer than [`BevOptions::metres_per_px`].
    Fit,
}

/// The size, scale and framing of a picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BevOptions {
    /// Width, pixels (1 ..= 16384).
    pub width_px: u32,
    /// Height, pixels (1 ..= 16384).
    pub height_px: u32,
    /// Metres per pixel (finite, positive). For [`BevCenter::Fit`], the finest scale the fit may use.
    pub metres_per_px: f64,
    /// Framing.
    pub center: BevCenter,
}

impl BevOptions {
    /// A view centred on the ego, heading up, at `metres_per_px` (0.1 shows ±40 m in 800 px).
    pub fn ego_view(width_px: u32, height_px: u32, metres_per_px: f64) -> Self {
        BevOptions {
            width_px,
            height_px,
            metres_per_px,
            center: BevCenter::Ego,
        }
    }

    /// A north-up view that fits the whole map, never finer than 0.05 m per pixel.
    pub fn fit(width_px: u32, height_px: u32) -> Self {
        BevOptions {
            width_px,
            height_px,
            metres_per_px: 0.05,
            center: BevCenter::Fit,
        }
    }
}

/// Extra things drawn on top of the scene (under the ego): candidate trajectories with scores, and
/// outlines in colours of the caller's choosing (the scene tokens a model sees).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlay {
    /// The trajectories, drawn in ascending score order so the best lie on top.
    pub trajectories: Vec<ScoredTrajectory>,
    /// Outlines, drawn after the trajectories in their order.
    pub shapes: Vec<OverlayShape>,
}

/// One outline of an [`Overlay`].
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayShape {
    /// Global points.
    pub points: Vec<ztrs_scene::Point>,
    /// Whether the last point joins the first (a box) or not (a polyline).
    pub closed: bool,
    /// Colour.
    pub rgb: [u8; 3],
    /// Line width, pixels (finite, positive).
    pub width_px: f32,
    /// Also a dot on every point.
    pub dots: bool,
}

/// One candidate trajectory and its score.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoredTrajectory {
    /// Global rear-axle poses, in time order (drawn as a polyline through the positions; the ego's
    /// current pose is not prepended).
    pub poses: Vec<Pose>,
    /// Score in 0..=1 (values outside are clamped; it must be finite): red at 0, yellow at 0.5, green
    /// at 1.
    pub score: f32,
}

/// Draws the bird's-eye view of `scene`, with `overlay` if given.
///
/// # Errors
/// [`Error::InvalidOptions`] for options that describe no picture; [`Error::NonFiniteGeometry`] naming
/// the first element that has a non-finite point; [`Error::InvalidScore`] for a non-finite overlay score.
pub fn render_bev(
    scene: &Scene,
    options: &BevOptions,
    overlay: Option<&Overlay>,
) -> Result<Pixmap> {
    let view = ViewTransform::new(scene, options)?;
    if let Some(overlay) = overlay {
        render::validate_overlay(overlay)?;
    }
    let mut canvas = canvas::Canvas::new(view, options.width_px, options.height_px)?;
    render::draw_scene(&mut canvas, scene, overlay)?;
    Ok(canvas.pixmap)
}

/// A picture from 8-bit RGB pixels (rows top to bottom, interleaved), opaque, for [`annotate`] and
/// [`save_png`].
///
/// # Errors
/// [`Error::InvalidOptions`] when a side is zero or `rgb` is not `width × height × 3` bytes.
pub fn pixmap_from_rgb(width: u32, height: u32, rgb: &[u8]) -> Result<Pixmap> {
    let mut pixmap = Pixmap::new(width, height).ok_or_else(|| {
        Error::InvalidOptions(format!(
            "a {width} x {height} picture: a side is 0 or too large"
        ))
    })?;
    if rgb.len() != width as usize * height as usize * 3 {
        return Err(Error::InvalidOptions(format!(
            "{} bytes of RGB for {width} x {height} pixels",
            rgb.len()
        )));
    }
    for (p, c) in pixmap.pixels_mut().iter_mut().zip(rgb.chunks_exact(3)) {
        if let Some(q) = tiny_skia::PremultipliedColorU8::from_rgba(c[0], c[1], c[2], 255) {
            *p = q;
        }
    }
    Ok(pixmap)
}

/// The 8-bit RGB pixels of a picture (rows top to bottom, interleaved, premultiplied alpha undone):
/// the inverse of [`pixmap_from_rgb`] for opaque pictures.
#[must_use]
pub fn rgb_from_pixmap(pixmap: &Pixmap) -> Vec<u8> {
    pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue()]
        })
        .collect()
}

/// Writes `pixmap` to `path` as PNG, atomically (the bytes are encoded first, then written to a
/// temporary file beside `path` and renamed), so a reader never sees a half-written picture.
///
/// # Errors
/// [`Error::PngEncode`] or [`Error::Io`], naming the path.
pub fn save_png(pixmap: &Pixmap, path: &Path) -> Result<()> {
    let bytes = pixmap.encode_png().map_err(|e| Error::PngEncode {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    write_file(path, &bytes)
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, renamed).
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    ztrs_scene::write_atomically(path, bytes).map_err(|e| match e {
        ztrs_scene::Error::Io { path, source } => Error::Io { path, source },
        other => Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(other.to_string()),
        },
    })
}

#[cfg(test)]
mod tests;
