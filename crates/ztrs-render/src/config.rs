//! Sensor settings, read from TOML (`xtask/configs/sensor.toml`, `sensor-paper.toml`) and validated in
//! one call (`ztrs_scene::files::read_config`).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Both sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// The camera.
    pub camera: CameraConfig,
    /// The BEV raster.
    pub bev: BevConfig,
}

/// One pinhole view of the camera image; views are stitched left to right.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraView {
    /// Yaw of the optical axis from the ego heading, degrees, positive to the left.
    pub yaw_deg: f64,
    /// Horizontal field of view, degrees, in (0, 170).
    pub hfov_deg: f64,
    /// Width of this view in the stitched image, pixels.
    pub width_px: u32,
}

/// The camera: a rig of pinhole views at one mount point (NAVSIM's cam_f0 for one front view; the
/// paper's stitched left / front / right layout is three views).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image height, pixels (every view).
    pub height_px: u32,
    /// The views, left to right; the image width is the sum of their widths.
    pub views: Vec<CameraView>,
    /// Mount point ahead of the rear axle, metres.
    pub mount_x_m: f64,
    /// Mount point to the left of the rear axle, metres.
    pub mount_y_m: f64,
    /// Mount height above the ground, metres.
    pub mount_height_m: f64,
    /// Downward pitch of every view, degrees, in [-30, 60].
    pub pitch_deg: f64,
    /// Nothing further than this (m) from the camera is drawn (ground and boxes); beyond is haze.
    pub max_range_m: f64,
    /// Whether a model's camera input stacks, after the RGB of t0, the RGB of the scene 0.5 s before
    /// (the ego at its history pose then, the agents at their boxes then from the recording:
    /// [`ztrs_scene::scene_before`]): 6 channels instead of 3. Absent: false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub previous_frame: bool,
}

impl CameraConfig {
    /// The stitched image width, pixels.
    pub fn width_px(&self) -> u32 {
        self.views.iter().map(|v| v.width_px).sum()
    }
}

/// A channel of the BEV raster (values 0..=255; module doc of [`crate::bev`] for each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BevChannel {
    /// Drivable area (roadblocks, intersections, car parks): 255 inside.
    Drivable,
    /// Lane and lane-connector centre lines: 255 on the line.
    Centerlines,
    /// The route's lanes: 255 inside.
    Route,
    /// Agent boxes at t0: 255 inside.
    Agents,
    /// Agent boxes 0.5 s before t0 (from [`crate::PastAgents`]; empty without them).
    AgentsMinus05,
    /// Agent boxes 1.0 s before t0 (from [`crate::PastAgents`]; empty without them).
    AgentsMinus10,
    /// The ego box at t0.
    Ego,
    /// Lane connectors whose light is red at t0 (none when the scene's lights are not scorable).
    RedLights,
    /// Driving direction of the lane under the cell relative to the ego heading: 128 + 127·cos.
    LaneDirectionCos,
    /// Driving direction of the lane under the cell relative to the ego heading: 128 + 127·sin.
    LaneDirectionSin,
}

impl BevChannel {
    /// The name in configuration files (`drivable`, `agents-minus05`, ...).
    pub fn name(self) -> &'static str {
        match self {
            BevChannel::Drivable => "drivable",
            BevChannel::Centerlines => "centerlines",
            BevChannel::Route => "route",
            BevChannel::Agents => "agents",
            BevChannel::AgentsMinus05 => "agents-minus05",
            BevChannel::AgentsMinus10 => "agents-minus10",
            BevChannel::Ego => "ego",
            BevChannel::RedLights => "red-lights",
            BevChannel::LaneDirectionCos => "lane-direction-cos",
            BevChannel::LaneDirectionSin => "lane-direction-sin",
        }
    }

    /// How long before t0 the agent boxes of a past-agent channel are (`None` for a channel of t0):
    /// those channels need [`crate::PastAgents`], which only a recording around the scene provides.
    pub fn past_seconds(self) -> Option<f64> {
        match self {
            BevChannel::AgentsMinus05 => Some(0.5),
            BevChannel::AgentsMinus10 => Some(1.0),
            _ => None,
        }
    }
}

/// The BEV raster: ego-centred, ego heading up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BevConfig {
    /// Rows.
    pub height_px: u32,
    /// Columns.
    pub width_px: u32,
    /// Metres per cell, both axes.
    pub metres_per_px: f64,
    /// Metres ahead of the ego's rear axle that the top row reaches (the rest of the height is behind).
    pub ahead_m: f64,
    /// The channels, in output order.
    pub channels: Vec<BevChannel>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorFile {
    sensor: SensorConfig,
}

impl ztrs_scene::files::Config for SensorFile {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        self.sensor.validate(path)
    }
}

/// The largest side of a frame, pixels.
pub const MAX_SIDE_PX: u32 = 8192;

impl SensorConfig {
    /// Reads `[sensor]` (with `[sensor.camera]`, `[[sensor.camera.views]]`, `[sensor.bev]`) from a TOML file
    /// and validates it.
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be read or is not one `[sensor]` table of known keys (key,
    /// line and column); [`Error::Config`] naming the field of a bad value.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::read_config::<SensorFile>(path)?.sensor)
    }

    /// Parses and validates TOML text (a checkpoint's sensor settings); `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::File`] when the text is not one `[sensor]` table of known keys; [`Error::Config`]
    /// naming the field of a bad value.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::parse_config::<SensorFile>(text, path)?.sensor)
    }

    /// The configuration as TOML (what [`SensorConfig::from_toml_str`] reads back).
    ///
    /// # Errors
    /// [`Error::Config`] if it cannot be written (not expected).
    pub fn to_toml_string(&self) -> Result<String> {
        #[derive(Serialize)]
        struct Out<'a> {
            sensor: &'a SensorConfig,
        }
        toml::to_string(&Out { sensor: self }).map_err(|e| Error::Config {
            path: "sensor config".into(),
            field: "sensor".into(),
            reason: e.to_string(),
        })
    }

    /// Checks every value; `path` names the file in errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.camera.validate(path)?;
        self.bev.validate(path)
    }

    /// The CPU-training default: a 64 x 256 front camera (one 100° view) and a 64 x 64 BEV at 0.75 m per
    /// cell reaching 32 m ahead, every channel.
    pub fn cpu_default() -> Self {
        SensorConfig {
            camera: CameraConfig {
                height_px: 64,
                views: vec![CameraView {
                    yaw_deg: 0.0,
                    hfov_deg: 100.0,
                    width_px: 256,
                }],
                mount_x_m: 1.6,
                mount_y_m: 0.0,
                mount_height_m: 1.5,
                pitch_deg: 5.0,
                max_range_m: 80.0,
                previous_frame: false,
            },
            bev: BevConfig {
                height_px: 64,
                width_px: 64,
                metres_per_px: 0.75,
                ahead_m: 32.0,
                channels: vec![
                    BevChannel::Drivable,
                    BevChannel::Centerlines,
                    BevChannel::Route,
                    BevChannel::Agents,
                    BevChannel::AgentsMinus05,
                    BevChannel::AgentsMinus10,
                    BevChannel::Ego,
                    BevChannel::RedLights,
                    BevChannel::LaneDirectionCos,
                    BevChannel::LaneDirectionSin,
                ],
            },
        }
    }
}

fn fail(path: &Path, field: &str, reason: &str) -> Error {
    Error::Config {
        path: path.to_path_buf(),
        field: field.into(),
        reason: reason.into(),
    }
}

fn side(path: &Path, field: &str, v: u32) -> Result<()> {
    if v == 0 || v > MAX_SIDE_PX {
        return Err(fail(path, field, "expected 1 to 8192 pixels"));
    }
    Ok(())
}

impl CameraConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        side(path, "camera.height_px", self.height_px)?;
        if self.views.is_empty() {
            return Err(fail(path, "camera.views", "expected at least one view"));
        }
        for (i, view) in self.views.iter().enumerate() {
            side(path, &format!("camera.views[{i}].width_px"), view.width_px)?;
            if !(view.hfov_deg > 0.0 && view.hfov_deg < 170.0) {
                return Err(fail(
                    path,
                    &format!("camera.views[{i}].hfov_deg"),
                    "expected degrees in (0, 170)",
                ));
            }
            if !(view.yaw_deg.is_finite() && view.yaw_deg.abs() <= 180.0) {
                return Err(fail(
                    path,
                    &format!("camera.views[{i}].yaw_deg"),
                    "expected degrees in [-180, 180]",
                ));
            }
        }
        side(path, "camera.width_px (sum of the views)", self.width_px())?;
        if !(self.pitch_deg >= -30.0 && self.pitch_deg <= 60.0) {
            return Err(fail(
                path,
                "camera.pitch_deg",
                "expected degrees in [-30, 60]",
            ));
        }
        if !(self.mount_height_m > 0.05 && self.mount_height_m <= 20.0) {
            return Err(fail(
                path,
                "camera.mount_height_m",
                "expected metres in (0.05, 20]",
            ));
        }
        for (field, v) in [
            ("camera.mount_x_m", self.mount_x_m),
            ("camera.mount_y_m", self.mount_y_m),
        ] {
            if !(v.is_finite() && v.abs() <= 20.0) {
                return Err(fail(path, field, "expected metres in [-20, 20]"));
            }
        }
        if !(self.max_range_m > 1.0 && self.max_range_m <= 1000.0) {
            return Err(fail(
                path,
                "camera.max_range_m",
                "expected metres in (1, 1000]",
            ));
        }
        Ok(())
    }
}

impl BevConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        side(path, "bev.height_px", self.height_px)?;
        side(path, "bev.width_px", self.width_px)?;
        if !(self.metres_per_px > 0.01 && self.metres_per_px <= 10.0) {
            return Err(fail(
                path,
                "bev.metres_per_px",
                "expected metres in (0.01, 10]",
            ));
        }
        let height_m = f64::from(self.height_px) * self.metres_per_px;
        if !(self.ahead_m >= 0.0 && self.ahead_m <= height_m) {
            return Err(fail(
                path,
                "bev.ahead_m",
                "expected metres in [0, height_px x metres_per_px]",
            ));
        }
        if self.channels.is_empty() {
            return Err(fail(path, "bev.channels", "expected at least one channel"));
        }
        for (i, c) in self.channels.iter().enumerate() {
            if self.channels[..i].contains(c) {
                return Err(fail(
                    path,
                    &format!("bev.channels[{i}]"),
                    "a channel appears twice",
                ));
            }
        }
        Ok(())
    }
}
