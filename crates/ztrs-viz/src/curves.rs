//! Line plots as PNG: panels stacked top to bottom, each with its title, axes, tick labels, grid and
//! one polyline (with dots at its points) per series, in the built-in pixel font of [`crate::Histogram`].
//! Made for training curves (loss, reward, validation score against the step).
//!
//! Non-finite points are left out; a series with one point is drawn as a dot; a panel without any
//! finite point shows its title and "no data".

use crate::error::{Error, Result};
use crate::font::fill;
use crate::histogram::{GRID, INK, PlotArea, draw_axes, format_tick, nice_step};
use tiny_skia::{Color, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// One series of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// The legend entry.
    pub label: String,
    /// Opaque RGB colour.
    pub rgb: [u8; 3],
    /// (x, y) points, drawn in the order given.
    pub points: Vec<(f64, f64)>,
}

/// One panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Drawn above the plot.
    pub title: String,
    /// Under the x axis.
    pub x_label: String,
    /// The series.
    pub lines: Vec<Line>,
}

const SCALE: f32 = 2.0;

fn draw_text(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, rgb: [u8; 3]) {
    crate::font::draw_text_at(pixmap, text, x, y, rgb, SCALE);
}

fn text_width(text: &str) -> f32 {
    crate::font::text_width_at(text, SCALE)
}

/// The (min, max) of the finite values, widened when they are equal.
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 {
        let pad = lo.abs().max(1.0) * 0.05;
        return Some((lo - pad, hi + pad));
    }
    Some((lo, hi))
}

/// Draws `panels` stacked on a white picture `width_px` wide, `panel_height_px` per panel.
///
/// # Errors
/// [`Error::InvalidOptions`] for no panel, a width under 320 or over 8192 px, or a panel height under
/// 160 or over 4096 px.
pub fn render_panels(panels: &[Panel], width_px: u32, panel_height_px: u32) -> Result<Pixmap> {
    if panels.is_empty()
        || !(320..=8192).contains(&width_px)
        || !(160..=4096).contains(&panel_height_px)
        || panels.len() > 16
    {
        return Err(Error::InvalidOptions(format!(
            "{} panels of {width_px} x {panel_height_px} px (1..=16 panels, 320..=8192 x 160..=4096)",
            panels.len()
        )));
    }
    let height = panel_height_px * panels.len() as u32;
    let mut pixmap = Pixmap::new(width_px, height)
        .ok_or_else(|| Error::InvalidOptions("cannot allocate the picture".into()))?;
    pixmap.fill(Color::WHITE);
    for (i, panel) in panels.iter().enumerate() {
        draw_panel(
            &mut pixmap,
            panel,
            (i as u32 * panel_height_px) as f32,
            width_px as f32,
            panel_height_px as f32,
        );
    }
    Ok(pixmap)
}

fn draw_panel(pixmap: &mut Pixmap, panel: &Panel, y0: f32, w: f32, h: f32) {
    let line_h = 7.0 * SCALE + 8.0;
    let left = 90.0;
    let right = w - 20.0;
    let top = y0 + 12.0 + line_h * (1.0 + panel.lines.len() as f32);
    let bottom = y0 + h - 16.0 - 2.0 * line_h;
    draw_text(pixmap, &panel.title, left, y0 + 12.0, INK);
    for (k, line) in panel.lines.iter().enumerate() {
        let y = y0 + 12.0 + line_h * (1.0 + k as f32);
        fill(pixmap, left, y + 4.0, 14.0, 6.0, line.rgb);
        draw_text(pixmap, &line.label, left + 22.0, y, INK);
    }
    let points = || panel.lines.iter().flat_map(|l| l.points.iter().copied());
    let (Some((x_lo, x_hi)), Some((y_lo, y_hi))) =
        (range(points().map(|p| p.0)), range(points().map(|p| p.1)))
    else {
        draw_text(pixmap, "no data", left, (top + bottom) / 2.0, INK);
        return;
    };
    if bottom - top < 30.0 {
        return;
    }
    let y_step = nice_step(y_hi - y_lo, 4.0);
    let (y_lo, y_hi) = (
        (y_lo / y_step).floor() * y_step,
        (y_hi / y_step).ceil() * y_step,
    );
    let px_x = |x: f64| left + ((x - x_lo) / (x_hi - x_lo)) as f32 * (right - left);
    let px_y = |y: f64| bottom - ((y - y_lo) / (y_hi - y_lo)) as f32 * (bottom - top);
    let mut y = y_lo;
    while y <= y_hi + y_step * 1e-6 {
        let py = px_y(y);
        fill(pixmap, left, py, right - left, 1.0, GRID);
        let label = format_tick(y, y_step);
        draw_text(
            pixmap,
            &label,
            left - 8.0 - text_width(&label),
            py - 7.0,
            INK,
        );
        y += y_step;
    }
    let plot = PlotArea {
        left,
        right,
        top,
        bottom,
    };
    draw_axes(pixmap, &plot, (x_lo, x_hi), 90.0, &panel.x_label);
    for line in &panel.lines {
        let finite: Vec<(f32, f32)> = line
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| (px_x(x), px_y(y)))
            .collect();
        let mut paint = Paint::default();
        paint.set_color_rgba8(line.rgb[0], line.rgb[1], line.rgb[2], 255);
        paint.anti_alias = true;
        if finite.len() >= 2 {
            let mut path = PathBuilder::new();
            path.move_to(finite[0].0, finite[0].1);
            for &(x, y) in &finite[1..] {
                path.line_to(x, y);
            }
            if let Some(path) = path.finish() {
                let stroke = Stroke {
                    width: 2.0,
                    line_cap: LineCap::Round,
                    line_join: LineJoin::Round,
                    ..Stroke::default()
                };
                pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            }
        }
        if finite.len() <= 60 {
            for &(x, y) in &finite {
                fill(pixmap, x - 2.5, y - 2.5, 5.0, 5.0, line.rgb);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_stack_and_lines_are_drawn_in_their_colours() {
        let panels = vec![
            Panel {
                title: "loss".into(),
                x_label: "step".into(),
                lines: vec![Line {
                    label: "loss".into(),
                    rgb: [0, 0, 255],
                    points: (0..20)
                        .map(|i| (f64::from(i), 1.0 / f64::from(i + 1)))
                        .collect(),
                }],
            },
            Panel {
                title: "empty".into(),
                x_label: "step".into(),
                lines: vec![Line {
                    label: "nothing".into(),
                    rgb: [255, 0, 0],
                    points: vec![(f64::NAN, 1.0)],
                }],
            },
        ];
        let pixmap = render_panels(&panels, 640, 240).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (640, 480));
        let blue = pixmap
            .pixels()
            .iter()
            .filter(|p| p.blue() == 255 && p.red() == 0)
            .count();
        assert!(blue > 300, "{blue} blue pixels");
        let red_in_plot = pixmap.pixels()[640 * 300..]
            .iter()
            .filter(|p| p.red() == 255 && p.green() == 0)
            .count();
        // Only the legend square of the empty panel.
        assert!(red_in_plot <= 14 * 6, "{red_in_plot}");
        assert!(render_panels(&[], 640, 240).is_err());
        assert!(render_panels(&panels, 100, 240).is_err());
    }
}
