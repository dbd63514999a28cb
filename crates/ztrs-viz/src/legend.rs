//! Words on pictures: the BEV legend (a labelled 10 m scale bar and one labelled colour square per kind of
//! thing drawn), the caption (scene id, t0, group), and [`annotate`] for pictures drawn elsewhere.

use crate::canvas::{Canvas, Line};
use crate::font::{GLYPH_HEIGHT, draw_text_at, text_width_at};
use crate::palette::{self, Rgba};
use tiny_skia::{FillRule, Paint, Pixmap, Rect, Transform};
use ztrs_scene::Scene;

/// Gap between legend items and around the panel, pixels (at font scale 1).
const GAP: f64 = 5.0;
/// Length of the scale bar, metres.
pub(crate) const SCALE_BAR_M: f64 = 10.0;
/// The legend is left out of pictures smaller than this (either side), pixels.
pub(crate) const MIN_SIDE_FOR_LEGEND: u32 = 160;

/// The labelled colour squares, in reading order (two columns).
pub(crate) const ITEMS: [(Rgba, &str); 12] = [
    (palette::VEHICLE, "vehicle"),
    (palette::PEDESTRIAN, "pedestrian"),
    (palette::BICYCLE, "bicycle"),
    (palette::STATIC_OBJECT, "static object"),
    (palette::EGO, "ego at t0"),
    (palette::EGO_FUTURE, "recorded future"),
    (palette::REFERENCE_PLAN, "reference plan"),
    (palette::ROUTE_LINE, "route"),
    (palette::STOP_LINE, "stop line"),
    (palette::CENTERLINE_ARROW, "lane centre line"),
    (palette::LIGHT_RED, "red light"),
    (palette::LIGHT_GREEN, "green light"),
];

/// Font scale for a picture: 2 (14 px letters) from 900 px on, else 1 (7 px).
pub(crate) fn font_scale(width: u32, height: u32) -> f32 {
    if width.min(height) >= 900 { 2.0 } else { 1.0 }
}

fn rect(canvas: &Canvas, x: f64, y: f64, w: f64, h: f64) -> crate::canvas::Shape {
    let mut shape = canvas.shape();
    shape.ring(&[[x, y], [x + w, y], [x + w, y + h], [x, y + h]]);
    shape
}

fn rgb(c: Rgba) -> [u8; 3] {
    [c.0, c.1, c.2]
}

/// Draws the legend in the bottom-left corner: the scale bar with its length written beside it, then the
/// labelled squares in two columns, and the score gradient (red → yellow → green, "score 0 .. 1") when
/// `with_scores`; and the caption (scene id; t0 and group) in the top-left corner.
pub(crate) fn draw_legend(canvas: &mut Canvas, scene: &Scene, with_scores: bool) {
    let (w, h) = (canvas.pixmap.width(), canvas.pixmap.height());
    if w < MIN_SIDE_FOR_LEGEND || h < MIN_SIDE_FOR_LEGEND {
        return;
    }
    let scale = font_scale(w, h);
    let s = f64::from(scale);
    let (gap, text_h) = (GAP * s, f64::from(GLYPH_HEIGHT * scale));
    let square = text_h;
    let (wf, hf) = (f64::from(w), f64::from(h));

    // Caption.
    let caption = [
        scene.id.clone(),
        format!("t0 = {:.1} s  {}", scene.source.t0_s, scene.source.group),
    ];
    let caption_w = caption
        .iter()
        .map(|l| f64::from(text_width_at(l, scale)))
        .fold(0.0, f64::max)
        .min(wf - 2.0 * gap);
    let panel = rect(
        canvas,
        gap,
        gap,
        caption_w + 2.0 * gap,
        2.0 * text_h + 3.0 * gap,
    );
    canvas.fill(panel, palette::LEGEND_PANEL, FillRule::Winding);
    for (i, line) in caption.iter().enumerate() {
        draw_text_at(
            &mut canvas.pixmap,
            line,
            (2.0 * gap) as f32,
            (2.0 * gap + i as f64 * (text_h + gap)) as f32,
            rgb(palette::LEGEND_INK),
            scale,
        );
    }

    // Legend panel.
    let label = |text: &str| f64::from(text_width_at(text, scale));
    let column_w = ITEMS
        .iter()
        .map(|(_, t)| square + gap + label(t))
        .fold(0.0, f64::max);
    let rows = ITEMS.len().div_ceil(2) + usize::from(with_scores);
    let bar = (SCALE_BAR_M * canvas.view.px_per_metre()).min(wf - 8.0 * gap);
    let bar_label = format!("{SCALE_BAR_M:.0} m");
    let panel_w = (2.0 * column_w + 3.0 * gap).max(bar + label(&bar_label) + 3.0 * gap) + gap;
    let panel_h = gap + text_h + gap + rows as f64 * (square + gap) + gap;
    let (x0, y0) = (gap, hf - gap - panel_h);
    let panel = rect(canvas, x0, y0, panel_w, panel_h);
    canvas.fill(panel, palette::LEGEND_PANEL, FillRule::Winding);

    // Scale bar: a 3 px bar with end ticks, exactly SCALE_BAR_M long, its length written after it.
    let (bx, by) = (x0 + gap, y0 + gap + text_h / 2.0);
    let bar_shape = rect(canvas, bx, by - 1.5, bar, 3.0);
    canvas.fill(bar_shape, palette::LEGEND_INK, FillRule::Winding);
    let mut ticks = canvas.shape();
    ticks.polyline(&[[bx + 0.5, by - 4.0], [bx + 0.5, by + 4.0]]);
    ticks.polyline(&[[bx + bar - 0.5, by - 4.0], [bx + bar - 0.5, by + 4.0]]);
    canvas.stroke(
        ticks,
        palette::LEGEND_INK,
        Line {
            width: 1.0,
            dash: None,
            round: false,
        },
    );
    draw_text_at(
        &mut canvas.pixmap,
        &bar_label,
        (bx + bar + gap) as f32,
        (by - text_h / 2.0) as f32,
        rgb(palette::LEGEND_INK),
        scale,
    );

    let top = y0 + gap + text_h + gap;
    for (i, (colour, text)) in ITEMS.iter().enumerate() {
        let (col, row) = (i % 2, i / 2);
        let x = x0 + gap + col as f64 * (column_w + gap);
        let y = top + row as f64 * (square + gap);
        let shape = rect(canvas, x, y, square, square);
        canvas.fill(shape, *colour, FillRule::Winding);
        draw_text_at(
            &mut canvas.pixmap,
            text,
            (x + square + gap) as f32,
            y as f32,
            rgb(palette::LEGEND_INK),
            scale,
        );
    }
    if with_scores {
        let y = top + (ITEMS.len().div_ceil(2)) as f64 * (square + gap);
        let steps = 12;
        let gradient = 6.0 * square;
        let step_w = gradient / f64::from(steps);
        for i in 0..steps {
            let t = i as f32 / (steps - 1) as f32;
            let cell = rect(
                canvas,
                x0 + gap + f64::from(i) * step_w,
                y,
                step_w + 0.5,
                square,
            );
            canvas.fill(cell, palette::score(t), FillRule::Winding);
        }
        draw_text_at(
            &mut canvas.pixmap,
            "score 0 .. 1",
            (x0 + 2.0 * gap + gradient) as f32,
            y as f32,
            rgb(palette::LEGEND_INK),
            scale,
        );
    }
}

/// Where [`annotate`] puts its panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    /// Top left.
    TopLeft,
    /// Bottom left.
    BottomLeft,
}

/// Words for a picture drawn elsewhere (a sensor frame, say): lines of text, and labelled colour squares.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Annotation {
    /// Plain lines, first at the top.
    pub lines: Vec<String>,
    /// (colour, label) squares after the lines, one per row.
    pub keys: Vec<([u8; 3], String)>,
}

/// Draws `annotation` on a dark translucent panel in `corner` of `pixmap` (letters 7 px tall below
/// 900 px, else 14 px). Text that does not fit is cut at the picture's edge.
pub fn annotate(pixmap: &mut Pixmap, annotation: &Annotation, corner: Corner) {
    let (w, h) = (pixmap.width(), pixmap.height());
    let scale = font_scale(w, h);
    let gap = GAP as f32 * scale;
    let text_h = GLYPH_HEIGHT * scale;
    let rows = annotation.lines.len() + annotation.keys.len();
    if rows == 0 {
        return;
    }
    let width = annotation
        .lines
        .iter()
        .map(|l| text_width_at(l, scale))
        .chain(
            annotation
                .keys
                .iter()
                .map(|(_, l)| text_h + gap + text_width_at(l, scale)),
        )
        .fold(0.0, f32::max)
        + 2.0 * gap;
    let height = rows as f32 * (text_h + gap) + gap;
    let (x0, y0) = match corner {
        Corner::TopLeft => (gap, gap),
        Corner::BottomLeft => (gap, h as f32 - gap - height),
    };
    let c = palette::LEGEND_PANEL;
    let mut paint = Paint::default();
    paint.set_color_rgba8(c.0, c.1, c.2, c.3);
    if let Some(r) = Rect::from_xywh(x0, y0.max(0.0), width.min(w as f32 - x0), height) {
        pixmap.fill_rect(r, &paint, Transform::identity(), None);
    }
    let ink = rgb(palette::LEGEND_INK);
    let mut y = y0 + gap;
    for line in &annotation.lines {
        draw_text_at(pixmap, line, x0 + gap, y, ink, scale);
        y += text_h + gap;
    }
    for (colour, label) in &annotation.keys {
        crate::font::fill(pixmap, x0 + gap, y, text_h, text_h, *colour);
        draw_text_at(pixmap, label, x0 + 2.0 * gap + text_h, y, ink, scale);
        y += text_h + gap;
    }
}
