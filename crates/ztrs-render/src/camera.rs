//! The front camera (to be written).

use crate::config::CameraConfig;
use crate::error::Result;
use crate::frame::SensorFrame;
use ztrs_scene::Scene;

/// What the camera draws in which colour, for legends: (name, RGB).
pub const PALETTE: &[(&str, [u8; 3])] = &[];

/// A camera with its per-configuration tables.
#[derive(Debug)]
pub struct CameraRenderer {
    config: CameraConfig,
}

impl CameraRenderer {
    /// Prepares a camera.
    ///
    /// # Errors
    /// [`crate::Error::Config`] for an invalid configuration.
    pub fn new(config: &CameraConfig) -> Result<Self> {
        config.validate(std::path::Path::new("sensor config"))?;
        Ok(CameraRenderer {
            config: config.clone(),
        })
    }

    /// Renders `scene` at t0.
    ///
    /// # Errors
    /// [`crate::Error::Scene`] for a scene that cannot be drawn.
    pub fn render(&self, scene: &Scene) -> Result<SensorFrame> {
        let _ = scene;
        Ok(SensorFrame::zeros(
            3,
            self.config.height_px,
            self.config.width_px(),
            crate::frame::FrameConfig::Camera(self.config.clone()),
        ))
    }
}

/// [`CameraRenderer::new`] then [`CameraRenderer::render`].
///
/// # Errors
/// As those.
pub fn render_camera(scene: &Scene, config: &CameraConfig) -> Result<SensorFrame> {
    CameraRenderer::new(config)?.render(scene)
}
