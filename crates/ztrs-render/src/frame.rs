//! [`SensorFrame`]: what a renderer returns (u8, channels × rows × columns), and pictures of it for people.

use crate::config::{BevChannel, BevConfig, CameraConfig};
use crate::error::{Error, Result};
use std::path::Path;

/// The configuration a frame was made with.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameConfig {
    /// A camera frame: channels are R, G, B.
    Camera(CameraConfig),
    /// A BEV raster: channels as [`BevConfig::channels`].
    Bev(BevConfig),
}

/// One rendered sensor frame: `channels × height × width` bytes, channel-major (CHW), row 0 at the top.
/// A model turns it into a tensor with one copy (`data` as a `(channels, height, width)` u8 tensor, then
/// to f32 / 255); [`SensorFrame::to_f32`] does that on the CPU.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorFrame {
    /// Channels.
    pub channels: u32,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `channels × height × width` values.
    pub data: Vec<u8>,
    /// What made it.
    pub config: FrameConfig,
}

/// An 8-bit RGB picture, rows top to bottom, pixels interleaved (HWC).
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `height × width × 3` values.
    pub data: Vec<u8>,
}

/// The colour a BEV channel is shown in by [`SensorFrame::to_rgb`] (`None`: not shown, the lane-direction
/// channels).
pub fn bev_display_colour(channel: BevChannel) -> Option<[u8; 3]> {
    match channel {
        BevChannel::Drivable => Some([70, 70, 78]),
        BevChannel::Route => Some([40, 90, 160]),
        BevChannel::Centerlines => Some([200, 200, 200]),
        BevChannel::RedLights => Some([230, 40, 40]),
        BevChannel::AgentsMinus10 => Some([40, 70, 110]),
        BevChannel::AgentsMinus05 => Some([70, 120, 190]),
        BevChannel::Agents => Some([110, 180, 255]),
        BevChannel::Ego => Some([255, 60, 220]),
        BevChannel::LaneDirectionCos | BevChannel::LaneDirectionSin => None,
    }
}

impl SensorFrame {
    /// A frame of zeros.
    pub fn zeros(channels: u32, height: u32, width: u32, config: FrameConfig) -> Self {
        let len = channels as usize * height as usize * width as usize;
        SensorFrame {
            channels,
            height,
            width,
            data: vec![0; len],
            config,
        }
    }

    /// `(channels, height, width)`.
    pub fn shape(&self) -> [usize; 3] {
        [
            self.channels as usize,
            self.height as usize,
            self.width as usize,
        ]
    }

    /// Channel `c` as `height × width` bytes.
    ///
    /// # Panics
    /// When `c >= channels` (a programming error, not data).
    pub fn plane(&self, c: usize) -> &[u8] {
        let n = self.height as usize * self.width as usize;
        &self.data[c * n..(c + 1) * n]
    }

    /// Channel `c`, mutable.
    ///
    /// # Panics
    /// When `c >= channels`.
    pub fn plane_mut(&mut self, c: usize) -> &mut [u8] {
        let n = self.height as usize * self.width as usize;
        &mut self.data[c * n..(c + 1) * n]
    }

    /// The value at channel `c`, row `row`, column `col`, if inside.
    pub fn get(&self, c: usize, row: usize, col: usize) -> Option<u8> {
        let [ch, h, w] = self.shape();
        (c < ch && row < h && col < w).then(|| self.data[(c * h + row) * w + col])
    }

    /// The values as f32 in [0, 1], same layout.
    pub fn to_f32(&self) -> Vec<f32> {
        self.data.iter().map(|&v| f32::from(v) / 255.0).collect()
    }

    /// A picture for people: the camera's RGB as is; a BEV raster composited back to front (drivable,
    /// route, centre lines, red lights, agents 1.0 s / 0.5 s before t0 and at t0, ego), on black.
    pub fn to_rgb(&self) -> RgbImage {
        let [_, h, w] = self.shape();
        let n = h * w;
        let mut data = vec![0u8; n * 3];
        match &self.config {
            FrameConfig::Camera(_) => {
                for i in 0..n {
                    for k in 0..3.min(self.channels as usize) {
                        data[i * 3 + k] = self.data[k * n + i];
                    }
                }
            }
            FrameConfig::Bev(config) => {
                let order = [
                    BevChannel::Drivable,
                    BevChannel::Route,
                    BevChannel::Centerlines,
                    BevChannel::RedLights,
                    BevChannel::AgentsMinus10,
                    BevChannel::AgentsMinus05,
                    BevChannel::Agents,
                    BevChannel::Ego,
                ];
                for channel in order {
                    let (Some(c), Some(colour)) = (
                        config.channels.iter().position(|&x| x == channel),
                        bev_display_colour(channel),
                    ) else {
                        continue;
                    };
                    if c >= self.channels as usize {
                        continue;
                    }
                    for (i, &v) in self.plane(c).iter().enumerate() {
                        if v > 0 {
                            let a = u16::from(v);
                            for k in 0..3 {
                                let old = u16::from(data[i * 3 + k]);
                                let new = u16::from(colour[k]);
                                data[i * 3 + k] = ((old * (255 - a) + new * a) / 255) as u8;
                            }
                        }
                    }
                }
            }
        }
        RgbImage {
            width: self.width,
            height: self.height,
            data,
        }
    }
}

impl RgbImage {
    /// Every pixel repeated `scale × scale` times (nearest neighbour; `scale` 0 is taken as 1).
    pub fn upscaled(&self, scale: u32) -> RgbImage {
        let s = scale.max(1) as usize;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut data = Vec::with_capacity(w * h * s * s * 3);
        for row in 0..h {
            let mut line = Vec::with_capacity(w * s * 3);
            for col in 0..w {
                let p = &self.data[(row * w + col) * 3..(row * w + col) * 3 + 3];
                for _ in 0..s {
                    line.extend_from_slice(p);
                }
            }
            for _ in 0..s {
                data.extend_from_slice(&line);
            }
        }
        RgbImage {
            width: (w * s) as u32,
            height: (h * s) as u32,
            data,
        }
    }

    /// `self` and `other` next to each other (top-aligned, `gap` dark pixels between, black below the
    /// shorter one).
    pub fn beside(&self, other: &RgbImage, gap: u32) -> RgbImage {
        let width = self.width + gap + other.width;
        let height = self.height.max(other.height);
        let mut data = vec![0u8; width as usize * height as usize * 3];
        for (image, x0) in [(self, 0), (other, self.width + gap)] {
            for row in 0..image.height as usize {
                let src = &image.data
                    [row * image.width as usize * 3..(row + 1) * image.width as usize * 3];
                let start = (row * width as usize + x0 as usize) * 3;
                data[start..start + src.len()].copy_from_slice(src);
            }
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    /// Writes a PNG (to a temporary file beside `path`, then renamed).
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Png`] naming the path.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let png_error = |e: png::EncodingError| Error::Png {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, self.width, self.height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(png_error)?;
            writer.write_image_data(&self.data).map_err(png_error)?;
        }
        ztrs_scene::write_atomically(path, &bytes).map_err(|e| Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })
    }
}
