//! Histograms as PNG: stacked bars of one or more series over fixed-width bins, with axes, tick labels,
//! a title, vertical marker lines and a legend, all text in a built-in 5 × 7 pixel font (upper case;
//! lower-case letters are drawn as capitals, characters the font lacks as blanks).
//!
//! Values below the first bin or above the last are counted in the edge bins (the title should say so
//! when it matters); non-finite values are left out. Bins are `[x_min + k·bin_width, x_min +
//! (k+1)·bin_width)`.

use crate::error::{Error, Result};
use crate::font::fill;
use tiny_skia::{Color, Pixmap};

/// One series: its values are counted into the bins and stacked on the series before it.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// Opaque RGB colour.
    pub rgb: [u8; 3],
    /// The values.
    pub values: Vec<f64>,
}

/// A histogram to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    /// Drawn above the plot.
    pub title: String,
    /// Under the x axis.
    pub x_label: String,
    /// Above the y axis.
    pub y_label: String,
    /// Left edge of the first bin.
    pub x_min: f64,
    /// Right edge of the last bin (rounded up to a whole bin).
    pub x_max: f64,
    /// Bin width (> 0).
    pub bin_width: f64,
    /// Stacked series, bottom first.
    pub series: Vec<Series>,
    /// Vertical lines at these x values, with a label at the top.
    pub markers: Vec<(f64, String)>,
}

impl Histogram {
    /// The number of bins.
    pub fn bin_count(&self) -> usize {
        (((self.x_max - self.x_min) / self.bin_width) - 1e-9)
            .ceil()
            .max(1.0) as usize
    }

    /// Per series, the count in every bin (module doc: edge bins take the values outside).
    pub fn counts(&self) -> Vec<Vec<u64>> {
        let n = self.bin_count();
        self.series
            .iter()
            .map(|series| {
                let mut bins = vec![0u64; n];
                for &v in &series.values {
                    if !v.is_finite() {
                        continue;
                    }
                    let k = ((v - self.x_min) / self.bin_width).floor();
                    let k = if k < 0.0 { 0 } else { (k as usize).min(n - 1) };
                    bins[k] += 1;
                }
                bins
            })
            .collect()
    }
}

/// Pixels per font pixel in histograms.
const SCALE: f32 = 2.0;

fn text_width(text: &str) -> f32 {
    crate::font::text_width_at(text, SCALE)
}

fn draw_text(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, rgb: [u8; 3]) {
    crate::font::draw_text_at(pixmap, text, x, y, rgb, SCALE);
}

/// A "nice" tick step (1, 2 or 5 × 10^k) for about `target` ticks over `span`.
pub(crate) fn nice_step(span: f64, target: f64) -> f64 {
    let raw = (span / target).max(1e-12);
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    let nice = if fraction <= 1.0 {
        1.0
    } else if fraction <= 2.0 {
        2.0
    } else if fraction <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

pub(crate) fn format_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let text = format!("{v:.decimals$}");
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        text
    }
}

pub(crate) const INK: [u8; 3] = [0x20, 0x20, 0x20];
pub(crate) const GRID: [u8; 3] = [0xe4, 0xe4, 0xe4];
const MARKER: [u8; 3] = [0xd0, 0x20, 0x20];

/// Where a plot is drawn, in pixels.
pub(crate) struct PlotArea {
    pub(crate) left: f32,
    pub(crate) right: f32,
    pub(crate) top: f32,
    pub(crate) bottom: f32,
}

/// The x and y axis lines, the x ticks of `x_range` (about one per `px_per_tick` pixels) with their
/// labels, and `x_label` centred under them.
pub(crate) fn draw_axes(
    pixmap: &mut Pixmap,
    plot: &PlotArea,
    x_range: (f64, f64),
    px_per_tick: f32,
    x_label: &str,
) {
    let PlotArea {
        left,
        right,
        top,
        bottom,
    } = *plot;
    let (x_lo, x_hi) = x_range;
    let line = 7.0 * SCALE + 8.0;
    fill(pixmap, left, bottom, right - left, 1.5, INK);
    fill(pixmap, left - 1.5, top, 1.5, bottom - top, INK);
    let px_x = |x: f64| left + ((x - x_lo) / (x_hi - x_lo)) as f32 * (right - left);
    let x_step = nice_step(x_hi - x_lo, ((right - left) / px_per_tick).max(2.0) as f64);
    let mut x = (x_lo / x_step).ceil() * x_step;
    while x <= x_hi + x_step * 1e-6 {
        let px = px_x(x);
        fill(pixmap, px - 0.5, bottom, 1.0, 6.0, INK);
        let label = format_tick(x, x_step);
        draw_text(
            pixmap,
            &label,
            px - text_width(&label) / 2.0,
            bottom + 10.0,
            INK,
        );
        x += x_step;
    }
    let label_x = left + (right - left - text_width(x_label)) / 2.0;
    draw_text(pixmap, x_label, label_x, bottom + 10.0 + line, INK);
}

/// Draws a histogram on a white `width_px` × `height_px` picture.
///
/// # Errors
/// [`Error::InvalidOptions`] when the size is too small (under 320 × 200) or too large, the range or bin
/// width is not finite and positive, or there are more than 10,000 bins.
pub fn render_histogram(histogram: &Histogram, width_px: u32, height_px: u32) -> Result<Pixmap> {
    let h = histogram;
    let range_ok = h.x_min.is_finite() && h.x_max.is_finite() && h.x_max > h.x_min;
    let bins_ok = h.bin_width.is_finite()
        && h.bin_width > 0.0
        && (h.x_max - h.x_min) / h.bin_width <= 10_000.0;
    if !(range_ok && bins_ok) {
        return Err(Error::InvalidOptions(format!(
            "histogram range [{}, {}] with bin width {}",
            h.x_min, h.x_max, h.bin_width
        )));
    }
    if !(320..=8192).contains(&width_px) || !(200..=8192).contains(&height_px) {
        return Err(Error::InvalidOptions(format!(
            "histogram size {width_px} x {height_px} (320..=8192 x 200..=8192)"
        )));
    }
    let mut pixmap = Pixmap::new(width_px, height_px)
        .ok_or_else(|| Error::InvalidOptions("cannot allocate the picture".into()))?;
    pixmap.fill(Color::WHITE);
    let (w, hgt) = (width_px as f32, height_px as f32);
    let line = 7.0 * SCALE + 8.0;
    // Plot area.
    let left = 80.0;
    let right = w - 20.0;
    let top = 20.0 + 2.0 * line + line * h.series.len() as f32;
    let bottom = hgt - 20.0 - 2.0 * line;
    if right - left < 100.0 || bottom - top < 60.0 {
        return Err(Error::InvalidOptions(format!(
            "histogram size {width_px} x {height_px} leaves no room for the plot"
        )));
    }

    let counts = h.counts();
    let bins = h.bin_count();
    let x_max = h.x_min + bins as f64 * h.bin_width;
    let stacked: Vec<u64> = (0..bins)
        .map(|k| counts.iter().map(|c| c[k]).sum())
        .collect();
    let peak = stacked.iter().copied().max().unwrap_or(0).max(1) as f64;
    let y_step = nice_step(peak, 5.0).max(1.0);
    let y_top = (peak / y_step).ceil() * y_step;
    let px_x = |x: f64| left + ((x - h.x_min) / (x_max - h.x_min)) as f32 * (right - left);
    let px_y = |y: f64| bottom - (y / y_top) as f32 * (bottom - top);

    // Title, y label, legend.
    draw_text(&mut pixmap, &h.title, left, 12.0, INK);
    draw_text(&mut pixmap, &h.y_label, 12.0, 12.0 + line, INK);
    for (i, series) in h.series.iter().enumerate() {
        let y = 12.0 + line * (2.0 + i as f32);
        fill(&mut pixmap, left, y, 14.0, 14.0, series.rgb);
        let total = series.values.iter().filter(|v| v.is_finite()).count();
        draw_text(
            &mut pixmap,
            &format!("{} (N = {total})", series.label),
            left + 22.0,
            y,
            INK,
        );
    }

    // Grid and y ticks.
    let mut y = 0.0;
    while y <= y_top + 1e-9 {
        let py = px_y(y);
        fill(&mut pixmap, left, py, right - left, 1.0, GRID);
        let label = format_tick(y, y_step);
        draw_text(
            &mut pixmap,
            &label,
            left - 8.0 - text_width(&label),
            py - 7.0,
            INK,
        );
        y += y_step;
    }

    // Bars.
    for k in 0..bins {
        let x0 = px_x(h.x_min + k as f64 * h.bin_width);
        let x1 = px_x(h.x_min + (k + 1) as f64 * h.bin_width);
        let mut base = 0u64;
        for (series, c) in h.series.iter().zip(&counts) {
            if c[k] == 0 {
                continue;
            }
            let y0 = px_y(base as f64);
            let y1 = px_y((base + c[k]) as f64);
            fill(
                &mut pixmap,
                x0 + 0.5,
                y1,
                (x1 - x0 - 1.0).max(1.0),
                y0 - y1,
                series.rgb,
            );
            base += c[k];
        }
    }

    // Axes and x ticks.
    let plot = PlotArea {
        left,
        right,
        top,
        bottom,
    };
    draw_axes(&mut pixmap, &plot, (h.x_min, x_max), 70.0, &h.x_label);

    // Markers.
    for (x, label) in &h.markers {
        if !x.is_finite() || *x < h.x_min || *x > x_max {
            continue;
        }
        let px = px_x(*x);
        let mut yy = top;
        while yy < bottom {
            fill(&mut pixmap, px - 1.0, yy, 2.0, 6.0, MARKER);
            yy += 10.0;
        }
        draw_text(&mut pixmap, label, px + 5.0, top, MARKER);
    }
    Ok(pixmap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Histogram {
        Histogram {
            title: "stops".into(),
            x_label: "position (m)".into(),
            y_label: "count".into(),
            x_min: -2.0,
            x_max: 2.0,
            bin_width: 0.5,
            series: vec![
                Series {
                    label: "a".into(),
                    rgb: [0, 0, 255],
                    values: vec![-5.0, -1.9, -0.1, 0.0, 0.2, 1.99, 7.0, f64::NAN],
                },
                Series {
                    label: "b".into(),
                    rgb: [255, 0, 0],
                    values: vec![0.3],
                },
            ],
            markers: vec![(0.0, "connector start".into())],
        }
    }

    #[test]
    fn values_fall_into_their_bins_and_outliers_into_the_edge_bins() {
        let h = example();
        assert_eq!(h.bin_count(), 8);
        assert_eq!(
            h.counts(),
            vec![vec![2, 0, 0, 1, 2, 0, 0, 2], vec![0, 0, 0, 0, 1, 0, 0, 0]]
        );
    }

    #[test]
    fn the_picture_has_its_size_bars_in_series_colours_and_text() {
        let pixmap = render_histogram(&example(), 640, 400).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (640, 400));
        let count = |rgb: [u8; 3]| {
            pixmap
                .pixels()
                .iter()
                .filter(|p| [p.red(), p.green(), p.blue()] == rgb && p.alpha() == 255)
                .count()
        };
        // The blue bars (and the legend square) and the stacked red bar.
        assert!(count([0, 0, 255]) > 1000);
        assert!(count([255, 0, 0]) > 200);
        assert!(count(INK) > 500, "axes and text");
        assert!(count(MARKER) > 50, "the marker line");
    }

    #[test]
    fn bad_ranges_and_sizes_are_errors() {
        let mut h = example();
        h.bin_width = 0.0;
        assert!(render_histogram(&h, 640, 400).is_err());
        let mut h = example();
        h.x_max = f64::NAN;
        assert!(render_histogram(&h, 640, 400).is_err());
        assert!(render_histogram(&example(), 100, 400).is_err());
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(nice_step(10.0, 5.0), 2.0);
        assert_eq!(nice_step(7.0, 5.0), 2.0);
        assert_eq!(nice_step(0.9, 4.0), 0.5);
        assert_eq!(format_tick(-0.0, 1.0), "0");
        assert_eq!(format_tick(1.5, 0.5), "1.5");
    }
}
