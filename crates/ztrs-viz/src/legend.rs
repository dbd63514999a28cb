//! The legend: a 10 m scale bar and one colour square per kind of object (no text: tiny-skia draws
//! none).

use crate::canvas::{Canvas, Line};
use crate::palette::{self, Rgba};
use tiny_skia::FillRule;

/// Side of a legend square, pixels.
const SQUARE: f64 = 10.0;
/// Gap between legend items and around the panel, pixels.
const GAP: f64 = 5.0;
/// Length of the scale bar, metres.
pub(crate) const SCALE_BAR_M: f64 = 10.0;
/// The legend is left out of pictures smaller than this (either side), pixels.
pub(crate) const MIN_SIDE_FOR_LEGEND: u32 = 160;

/// The colour squares, left to right.
pub(crate) const SQUARES: [Rgba; 8] = [
    palette::VEHICLE,
    palette::PEDESTRIAN,
    palette::BICYCLE,
    palette::STATIC_OBJECT,
    palette::EGO,
    palette::ROUTE_LINE,
    palette::REFERENCE_PLAN,
    palette::EGO_FUTURE,
];

fn rect(canvas: &Canvas, x: f64, y: f64, w: f64, h: f64) -> crate::canvas::Shape {
    let mut shape = canvas.shape();
    shape.ring(&[[x, y], [x + w, y], [x + w, y + h], [x, y + h]]);
    shape
}

/// Draws the legend in the bottom-left corner: the scale bar on top, the squares below, and the score
/// gradient (red → yellow → green) after them when `with_scores`.
pub(crate) fn draw_legend(canvas: &mut Canvas, with_scores: bool) {
    let (w, h) = (canvas.pixmap.width(), canvas.pixmap.height());
    if w < MIN_SIDE_FOR_LEGEND || h < MIN_SIDE_FOR_LEGEND {
        return;
    }
    let (w, h) = (f64::from(w), f64::from(h));
    let bar = (SCALE_BAR_M * canvas.view.px_per_metre()).min(w - 4.0 * GAP);
    let gradient = if with_scores { 6.0 * SQUARE } else { 0.0 };
    let squares_w = SQUARES.len() as f64 * (SQUARE + GAP) - GAP
        + if with_scores { GAP + gradient } else { 0.0 };
    let panel_w = bar.max(squares_w) + 2.0 * GAP;
    let panel_h = 3.0 * GAP + 8.0 + SQUARE;
    let (x0, y0) = (GAP, h - GAP - panel_h);
    let panel = rect(canvas, x0, y0, panel_w, panel_h);
    canvas.fill(panel, palette::LEGEND_PANEL, FillRule::Winding);

    // Scale bar: a 3 px bar with end ticks, exactly SCALE_BAR_M long.
    let (bx, by) = (x0 + GAP, y0 + GAP + 4.0);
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

    let sy = by + 4.0 + GAP;
    let mut x = x0 + GAP;
    for colour in SQUARES {
        let square = rect(canvas, x, sy, SQUARE, SQUARE);
        canvas.fill(square, colour, FillRule::Winding);
        x += SQUARE + GAP;
    }
    if with_scores {
        let steps = 12;
        let step_w = gradient / f64::from(steps);
        for i in 0..steps {
            let s = i as f32 / (steps - 1) as f32;
            let cell = rect(canvas, x + f64::from(i) * step_w, sy, step_w + 0.5, SQUARE);
            canvas.fill(cell, palette::score(s), FillRule::Winding);
        }
    }
}
