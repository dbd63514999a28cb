//! Drawing primitives in pixel space: shapes clipped to the picture, filled or stroked onto a pixmap.

use crate::error::{Error, Result};
use crate::palette::Rgba;
use crate::view::{PxRect, ViewTransform, clip_ring, clip_segment};
use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform,
};
use ztrs_scene::Point;

/// How far outside the picture geometry is kept, pixels (more than the widest stroke, so the edges that
/// clipping adds are never seen).
const CLIP_MARGIN_PX: f64 = 32.0;

/// The picture being drawn and the transform of its view.
pub(crate) struct Canvas {
    pub(crate) pixmap: Pixmap,
    pub(crate) view: ViewTransform,
    clip: PxRect,
    scratch: Vec<[f64; 2]>,
}

/// A line style for [`Canvas::stroke`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line {
    /// Width in pixels.
    pub(crate) width: f32,
    /// `(on, off)` dash lengths in pixels, if dashed.
    pub(crate) dash: Option<(f32, f32)>,
    /// Round caps and joins (otherwise butt caps, miter joins).
    pub(crate) round: bool,
}

impl Line {
    pub(crate) const fn solid(width: f32) -> Self {
        Line {
            width,
            dash: None,
            round: true,
        }
    }
}

impl Canvas {
    pub(crate) fn new(view: ViewTransform, width: u32, height: u32) -> Result<Self> {
        let pixmap = Pixmap::new(width, height).ok_or_else(|| {
            Error::InvalidOptions(format!("cannot allocate a {width}x{height} px picture"))
        })?;
        let m = CLIP_MARGIN_PX;
        let clip = [-m, -m, f64::from(width) + m, f64::from(height) + m];
        Ok(Canvas {
            pixmap,
            view,
            clip,
            scratch: Vec::new(),
        })
    }

    /// The pixel position of one world point, or [`Error::NonFiniteGeometry`] naming `what`.
    pub(crate) fn project_point(
        &self,
        p: Point,
        what: impl FnOnce() -> String,
    ) -> Result<[f64; 2]> {
        let px = self.view.world_to_pixel(p);
        if px[0].is_finite() && px[1].is_finite() {
            Ok(px)
        } else {
            Err(Error::NonFiniteGeometry { what: what() })
        }
    }

    /// Projects `points` into the canvas' scratch buffer and hands it to `use_points`.
    pub(crate) fn with_projected<I, R>(
        &mut self,
        points: I,
        what: impl FnOnce() -> String,
        use_points: impl FnOnce(&[[f64; 2]]) -> R,
    ) -> Result<R>
    where
        I: IntoIterator<Item = Point>,
    {
        let mut buffer = std::mem::take(&mut self.scratch);
        buffer.clear();
        let mut finite = true;
        for p in points {
            let px = self.view.world_to_pixel(p);
            finite &= px[0].is_finite() && px[1].is_finite();
            buffer.push(px);
        }
        let result = if finite {
            Ok(use_points(&buffer))
        } else {
            Err(Error::NonFiniteGeometry { what: what() })
        };
        self.scratch = buffer;
        result
    }

    /// Fills `shape` with `colour`.
    pub(crate) fn fill(&mut self, shape: Shape, colour: Rgba, rule: FillRule) {
        let Some(path) = shape.builder.finish() else {
            return;
        };
        self.pixmap
            .fill_path(&path, &paint(colour), rule, Transform::identity(), None);
    }

    /// Strokes `shape` with `colour` and `line`.
    pub(crate) fn stroke(&mut self, shape: Shape, colour: Rgba, line: Line) {
        let Some(path) = shape.builder.finish() else {
            return;
        };
        let stroke = Stroke {
            width: line.width,
            miter_limit: 4.0,
            line_cap: if line.round {
                LineCap::Round
            } else {
                LineCap::Butt
            },
            line_join: if line.round {
                LineJoin::Round
            } else {
                LineJoin::Miter
            },
            dash: line
                .dash
                .and_then(|(on, off)| StrokeDash::new(vec![on, off], 0.0)),
        };
        self.pixmap
            .stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
    }

    /// An empty shape to add rings, polylines and dots to.
    pub(crate) fn shape(&self) -> Shape {
        Shape {
            builder: PathBuilder::new(),
            clip: self.clip,
        }
    }
}

fn paint(colour: Rgba) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color_rgba8(colour.0, colour.1, colour.2, colour.3);
    paint.anti_alias = true;
    paint
}

/// A path in pixel space under construction; everything added is clipped to the canvas' clip rectangle.
pub(crate) struct Shape {
    builder: PathBuilder,
    clip: PxRect,
}

impl Shape {
    /// Adds a closed ring (clipped as a polygon).
    pub(crate) fn ring(&mut self, points: &[[f64; 2]]) {
        add_ring(&mut self.builder, points, &self.clip);
    }

    /// Adds an open polyline (clipped segment by segment; a polyline that leaves and re-enters the
    /// picture becomes several pieces).
    pub(crate) fn polyline(&mut self, points: &[[f64; 2]]) {
        add_polyline(&mut self.builder, points, &self.clip);
    }

    /// Adds a circle of `radius` pixels around the pixel point `c`, if it can be seen.
    pub(crate) fn circle(&mut self, c: [f64; 2], radius: f64) {
        let r = radius + 1.0;
        let clip = &self.clip;
        if c[0] + r >= clip[0] && c[0] - r <= clip[2] && c[1] + r >= clip[1] && c[1] - r <= clip[3]
        {
            self.builder
                .push_circle(c[0] as f32, c[1] as f32, radius as f32);
        }
    }
}

fn add_ring(builder: &mut PathBuilder, points: &[[f64; 2]], clip: &PxRect) {
    if points.len() < 3 {
        return;
    }
    let ring = clip_ring(points, clip);
    if ring.len() < 3 {
        return;
    }
    builder.move_to(ring[0][0] as f32, ring[0][1] as f32);
    for p in &ring[1..] {
        builder.line_to(p[0] as f32, p[1] as f32);
    }
    builder.close();
}

fn add_polyline(builder: &mut PathBuilder, points: &[[f64; 2]], clip: &PxRect) {
    let mut pen_at_end = false;
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let Some((t0, t1)) = clip_segment(a, b, clip) else {
            pen_at_end = false;
            continue;
        };
        let at = |t: f64| {
            [
                (a[0] + t * (b[0] - a[0])) as f32,
                (a[1] + t * (b[1] - a[1])) as f32,
            ]
        };
        if !(pen_at_end && t0 == 0.0) {
            let s = at(t0);
            builder.move_to(s[0], s[1]);
        }
        let e = at(t1);
        builder.line_to(e[0], e[1]);
        pen_at_end = t1 == 1.0;
    }
}
