//! Pictures put together: panels side by side, and a band of words under them.

use crate::error::{Error, Result};
use crate::legend::{Annotation, Corner, annotate};
use tiny_skia::{Color, Pixmap, PixmapPaint, Transform};

/// `panels` left to right on one picture as tall as the tallest (black below the shorter ones), with
/// `band_px` rows under them holding `words` on a dark panel (no band when `band_px` is 0).
///
/// # Errors
/// [`Error::InvalidOptions`] for no panel or a picture too large to allocate.
pub fn side_by_side(panels: &[&Pixmap], band_px: u32, words: &Annotation) -> Result<Pixmap> {
    if panels.is_empty() {
        return Err(Error::InvalidOptions("no panel to put side by side".into()));
    }
    let width: u32 = panels.iter().map(|p| p.width()).sum();
    let height = panels.iter().map(|p| p.height()).max().unwrap_or(0) + band_px;
    let mut out = Pixmap::new(width, height).ok_or_else(|| {
        Error::InvalidOptions(format!("cannot allocate a {width} x {height} picture"))
    })?;
    out.fill(Color::from_rgba8(0x16, 0x16, 0x18, 0xff));
    let mut x = 0i32;
    for panel in panels {
        out.draw_pixmap(
            x,
            0,
            panel.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
        x += panel.width() as i32;
    }
    if band_px > 0 {
        let mut band = Pixmap::new(width, band_px).ok_or_else(|| {
            Error::InvalidOptions(format!("cannot allocate a {width} x {band_px} band"))
        })?;
        band.fill(Color::from_rgba8(0x16, 0x16, 0x18, 0xff));
        annotate(&mut band, words, Corner::TopLeft);
        out.draw_pixmap(
            0,
            (height - band_px) as i32,
            band.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_sit_side_by_side_over_the_band() {
        let mut a = Pixmap::new(30, 20).unwrap();
        a.fill(Color::from_rgba8(255, 0, 0, 255));
        let mut b = Pixmap::new(40, 10).unwrap();
        b.fill(Color::from_rgba8(0, 0, 255, 255));
        let words = Annotation {
            lines: vec!["hello".into()],
            keys: Vec::new(),
        };
        let out = side_by_side(&[&a, &b], 50, &words).unwrap();
        assert_eq!((out.width(), out.height()), (70, 70));
        let at = |x: u32, y: u32| {
            let p = out.pixel(x, y).unwrap();
            [p.red(), p.green(), p.blue()]
        };
        assert_eq!(at(5, 5), [255, 0, 0]);
        assert_eq!(at(35, 5), [0, 0, 255]);
        assert_eq!(at(35, 15), [0x16, 0x16, 0x18], "below the shorter panel");
        assert!(side_by_side(&[], 0, &words).is_err());
    }
}
