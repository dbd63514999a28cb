//! Animated GIFs: pictures of one size as the frames of a looping animation.

use crate::error::{Error, Result};
use std::path::Path;
use tiny_skia::Pixmap;

/// The NeuQuant speed of the colour quantiser (1 best, 30 fastest); 10 is the `gif` crate's balance.
const QUANTISER_SPEED: i32 = 10;

/// The GIF bytes of `frames`, `delay_cs` hundredths of a second each, looping forever.
fn encode(frames: &[Pixmap], delay_cs: u16, path: &Path) -> Result<Vec<u8>> {
    let fail = |detail: String| Error::GifEncode {
        path: path.to_path_buf(),
        detail,
    };
    let Some(first) = frames.first() else {
        return Err(Error::NothingToDraw {
            what: format!("{}: an animation without frames", path.display()),
        });
    };
    let side = |px: u32, what: &str| {
        u16::try_from(px).map_err(|_| fail(format!("{px} px {what}: GIF frames are at most 65535")))
    };
    let (w, h) = (side(first.width(), "wide")?, side(first.height(), "high")?);
    if let Some((i, f)) = frames
        .iter()
        .enumerate()
        .find(|(_, f)| (f.width(), f.height()) != (first.width(), first.height()))
    {
        return Err(fail(format!(
            "frame {i} is {} x {} px, frame 0 {w} x {h}",
            f.width(),
            f.height()
        )));
    }
    let mut bytes = Vec::new();
    {
        let mut encoder =
            gif::Encoder::new(&mut bytes, w, h, &[]).map_err(|e| fail(e.to_string()))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| fail(e.to_string()))?;
        for f in frames {
            let mut frame =
                gif::Frame::from_rgb_speed(w, h, &crate::rgb_from_pixmap(f), QUANTISER_SPEED);
            frame.delay = delay_cs;
            encoder
                .write_frame(&frame)
                .map_err(|e| fail(e.to_string()))?;
        }
    }
    Ok(bytes)
}

/// Writes `frames` (all of one size) to `path` as an animated GIF, `delay_cs` hundredths of a second
/// each, looping forever; atomically, as [`crate::save_png`] writes.
///
/// # Errors
/// [`Error::NothingToDraw`] for no frame; [`Error::GifEncode`] for frames of different sizes, a side
/// over 65535 px or an encoder failure; [`Error::Io`]; each naming the path.
pub fn save_gif(frames: &[Pixmap], delay_cs: u16, path: &Path) -> Result<()> {
    let bytes = encode(frames, delay_cs, path)?;
    crate::write_file(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiny_skia::Color;

    fn solid(w: u32, h: u32, rgb: [u8; 3]) -> Pixmap {
        let mut p = Pixmap::new(w, h).unwrap();
        p.fill(Color::from_rgba8(rgb[0], rgb[1], rgb[2], 255));
        p
    }

    #[test]
    fn frames_come_back_in_order_with_their_delay() {
        let dir = std::env::temp_dir().join(format!("ztrs-viz-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.gif");
        let frames = [
            solid(20, 10, [255, 0, 0]),
            solid(20, 10, [0, 0, 255]),
            solid(20, 10, [0, 255, 0]),
        ];
        save_gif(&frames, 50, &path).unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options
            .read_info(std::fs::File::open(&path).unwrap())
            .unwrap();
        assert_eq!((decoder.width(), decoder.height()), (20, 10));
        assert_eq!(decoder.repeat(), gif::Repeat::Infinite);
        let mut seen = Vec::new();
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.delay, 50);
            let px = &frame.buffer[..3];
            seen.push([px[0] > 200, px[1] > 200, px[2] > 200]);
        }
        assert_eq!(
            seen,
            [
                [true, false, false],
                [false, false, true],
                [false, true, false]
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn no_frame_or_frames_of_two_sizes_are_refused() {
        let path = Path::new("unwritten.gif");
        assert!(matches!(
            save_gif(&[], 50, path),
            Err(Error::NothingToDraw { .. })
        ));
        let two = [solid(20, 10, [0, 0, 0]), solid(10, 10, [0, 0, 0])];
        let e = save_gif(&two, 50, path).unwrap_err();
        assert!(
            matches!(&e, Error::GifEncode { detail, .. } if detail.contains("frame 1 is 10 x 10")),
            "{e}"
        );
        assert!(!path.exists());
    }
}
