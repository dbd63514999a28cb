//! The BEV raster (to be written).

use crate::config::BevConfig;
use crate::error::Result;
use crate::frame::SensorFrame;
use crate::past::PastAgents;
use ztrs_scene::Scene;

/// Renders the BEV raster of `scene` at t0, with agent boxes before t0 from `past`.
///
/// # Errors
/// [`crate::Error::Scene`] for a scene that cannot be drawn (e.g. a NaN ego pose).
pub fn render_bev(scene: &Scene, past: &[PastAgents], config: &BevConfig) -> Result<SensorFrame> {
    let _ = (scene, past);
    Ok(SensorFrame::zeros(
        config.channels.len() as u32,
        config.height_px,
        config.width_px,
        crate::frame::FrameConfig::Bev(config.clone()),
    ))
}
