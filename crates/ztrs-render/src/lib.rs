//! The sensors the ztrs model sees, rendered from a [`ztrs_scene::Scene`] at t0: a front camera
//! ([`camera`]) and a bird's-eye-view raster ([`bev`]).
//!
//! The recorded data (CommonRoad SinD, NGSIM, SUMO) has no camera logs, so the sensor is drawn from the
//! scene itself; after the ego moves in a closed loop the same code draws it again from the new state.
//! - [`SensorConfig`] (TOML, `xtask/configs/sensor.toml`; the paper's stitched three-camera 512 × 2048
//!   layout is `xtask/configs/sensor-paper.toml`) says sizes, the camera rig and the BEV channels.
//! - A renderer returns a [`SensorFrame`]: u8, channels × rows × columns, with the config it was made
//!   with; [`SensorFrame::to_rgb`] and [`RgbImage::save_png`] make pictures of it for people.
//! - **No future leaks into a sensor.** Renderers read the map, the route, the ego at t0 (and its
//!   history), the agents' boxes at frame 0, the lights' states at frame 0, and agent boxes before t0
//!   that the caller passes as [`PastAgents`]; never frames 1..=40, the recorded future or the reference
//!   plan.
//! - Deterministic: the same scene and config give the same bytes, on any thread.
//!
//! What this crate does not do: score, plan, learn (no candle, no parry2d), read files other than its
//! TOML settings, or draw the debug pictures of `ztrs-viz`.

pub mod bev;
pub mod camera;
mod config;
mod error;
mod frame;
mod raster;

pub use bev::render_bev;
pub use camera::{CameraRenderer, render_camera};
pub use config::{BevChannel, BevConfig, CameraConfig, CameraView, MAX_SIDE_PX, SensorConfig};
pub use error::{Error, Result};
pub use frame::{FrameConfig, RgbImage, SensorFrame, bev_display_colour};
pub use ztrs_scene::{PastAgents, PastBox};

#[cfg(test)]
mod tests;
