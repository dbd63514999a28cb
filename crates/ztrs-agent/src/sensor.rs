//! The sensor a model takes, as the frame source of training and evaluation: [`SensorFrames`] (the
//! camera of a sensor config at the model's input size, or the BEV raster) implements
//! `ztrs_epo::Frames`, and records its settings in every checkpoint it trains ([`SENSOR_METADATA`]) so
//! that an evaluation draws the same frames.

use crate::{Error, Result};
use std::path::Path;
use ztrs_render::{CameraRenderer, PastAgents, SensorConfig, SensorFrame, render_bev};
use ztrs_scene::Scene;

/// The default sensor settings (relative to the repository root).
pub const DEFAULT_SENSOR_CONFIG: &str = "xtask/configs/sensor.toml";

/// The metadata key of the sensor settings in a checkpoint.
pub const SENSOR_METADATA: &str = "ztrs.sensor";

/// Which sensor a picture or a bench draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// The camera rig.
    Camera,
    /// The ego-centred BEV raster.
    Bev,
}

impl Sensor {
    /// The command-line names.
    pub const NAMES: [&'static str; 2] = ["camera", "bev"];

    /// The sensor of a command-line name (`camera`, `bev`).
    #[must_use]
    pub fn by_name(name: &str) -> Option<Sensor> {
        match name {
            "camera" => Some(Sensor::Camera),
            "bev" => Some(Sensor::Bev),
            _ => None,
        }
    }

    /// Its command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Camera => "camera",
            Sensor::Bev => "bev",
        }
    }
}

/// Renders one sensor of a scene (`past`: the agent boxes before t0 the BEV's motion channels use).
///
/// # Errors
/// The renderer's errors.
pub fn render(
    sensor: Sensor,
    scene: &Scene,
    past: &[PastAgents],
    config: &SensorConfig,
    camera: &CameraRenderer,
) -> Result<SensorFrame> {
    Ok(match sensor {
        Sensor::Bev => render_bev(scene, past, &config.bev)?,
        Sensor::Camera => camera.render(scene)?,
    })
}

/// The camera of the sensor config at `path` drawing frames of the model's input size: a model of
/// another size (tiny.toml) sees the same views rendered at its height, each view's width scaled with it.
///
/// # Errors
/// [`Error::Sensor`] when the model takes the BEV; the config's errors.
pub fn camera_for_model(path: &Path, config: &ztrs_model::ModelConfig) -> Result<CameraRenderer> {
    match SensorFrames::for_model(path, config)?.source {
        Source::Camera(renderer) => Ok(renderer),
        Source::Bev(_) => Err(Error::Sensor {
            origin: path.display().to_string(),
            reason: "the model takes the BEV, not the camera".into(),
        }),
    }
}

/// `sensor` with its camera rescaled to the model's input (see [`camera_for_model`]).
fn rescaled(
    mut sensor: SensorConfig,
    origin: &str,
    config: &ztrs_model::ModelConfig,
) -> Result<SensorConfig> {
    let width = sensor.camera.width_px() as usize;
    if (sensor.camera.height_px as usize, width) != (config.input.height, config.input.width) {
        sensor.camera.height_px = config.input.height as u32;
        for view in &mut sensor.camera.views {
            view.width_px = (view.width_px as usize * config.input.width / width) as u32;
        }
    }
    let renders = (
        3,
        sensor.camera.height_px as usize,
        sensor.camera.width_px() as usize,
    );
    let takes = (
        config.input.channels,
        config.input.height,
        config.input.width,
    );
    if renders != takes {
        return Err(Error::Sensor {
            origin: origin.to_string(),
            reason: format!(
                "the model takes {} x {} x {}, the camera resized renders 3 x {} x {}",
                takes.0, takes.1, takes.2, renders.1, renders.2
            ),
        });
    }
    Ok(sensor)
}

/// The sensor a model takes (its `input.kind`: the camera at the model's input size, or the BEV
/// raster) as the trainer's and the learned planner's frame source; the trainer records the sensor
/// settings in every checkpoint ([`SENSOR_METADATA`]). Frames are of one instant: the BEV's past-agent
/// channels stay empty here (they need the recording around the scene), so a BEV config for training
/// leaves them out (xtask/configs/sensor-bev.toml).
pub struct SensorFrames {
    source: Source,
    shape: [usize; 3],
    settings: String,
}

enum Source {
    Camera(CameraRenderer),
    Bev(ztrs_render::BevConfig),
}

impl SensorFrames {
    fn new(sensor: SensorConfig, origin: &str, config: &ztrs_model::ModelConfig) -> Result<Self> {
        let shape = [
            config.input.channels,
            config.input.height,
            config.input.width,
        ];
        let refuse = |reason: String| Error::Sensor {
            origin: origin.to_string(),
            reason,
        };
        match config.input.kind {
            ztrs_model::InputKind::Camera => {
                let sensor = rescaled(sensor, origin, config)?;
                Ok(SensorFrames {
                    source: Source::Camera(CameraRenderer::new(&sensor.camera)?),
                    shape,
                    settings: sensor.to_toml_string()?,
                })
            }
            ztrs_model::InputKind::Bev => {
                let bev = &sensor.bev;
                let renders = [
                    bev.channels.len(),
                    bev.height_px as usize,
                    bev.width_px as usize,
                ];
                if renders != shape {
                    return Err(refuse(format!(
                        "the model takes a BEV of {} x {} x {}, the sensor config renders {} x {} x {}",
                        shape[0], shape[1], shape[2], renders[0], renders[1], renders[2]
                    )));
                }
                let past: Vec<&str> = bev
                    .channels
                    .iter()
                    .filter(|c| c.past_seconds().is_some())
                    .map(|c| c.name())
                    .collect();
                if !past.is_empty() {
                    return Err(refuse(format!(
                        "BEV channels {} need the recording around each scene, which training and \
                         evaluation frames do not carry; leave them out (xtask/configs/sensor-bev.toml)",
                        past.join(", ")
                    )));
                }
                Ok(SensorFrames {
                    source: Source::Bev(bev.clone()),
                    shape,
                    settings: sensor.to_toml_string()?,
                })
            }
        }
    }

    /// The sensor of the config file at `path`, as the model takes it.
    ///
    /// # Errors
    /// [`Error::Sensor`] when the config cannot give the model's input; the config's errors.
    pub fn for_model(path: &Path, config: &ztrs_model::ModelConfig) -> Result<Self> {
        Self::new(
            SensorConfig::from_toml_file(path)?,
            &path.display().to_string(),
            config,
        )
    }

    /// The sensor a checkpoint was trained with: `sensor` when given, else the settings the checkpoint
    /// records, else the default config.
    ///
    /// # Errors
    /// As [`SensorFrames::for_model`]; the checkpoint's metadata errors.
    pub fn for_checkpoint(
        sensor: Option<&Path>,
        checkpoint: &Path,
        config: &ztrs_model::ModelConfig,
    ) -> Result<Self> {
        if let Some(path) = sensor {
            return Self::for_model(path, config);
        }
        match ztrs_model::checkpoint_metadata(checkpoint)?.get(SENSOR_METADATA) {
            Some(text) => {
                let origin = format!("{} ({SENSOR_METADATA})", checkpoint.display());
                let sensor = SensorConfig::from_toml_str(text, Path::new(&origin))?;
                Self::new(sensor, &origin, config)
            }
            None => Self::for_model(Path::new(DEFAULT_SENSOR_CONFIG), config),
        }
    }
}

impl ztrs_epo::Frames for SensorFrames {
    fn shape(&self) -> [usize; 3] {
        self.shape
    }

    fn render(
        &self,
        scene: &Scene,
        out: &mut Vec<f32>,
    ) -> std::result::Result<(), ztrs_epo::frames::FrameError> {
        let frame = match &self.source {
            Source::Camera(renderer) => renderer.render(scene),
            Source::Bev(config) => render_bev(scene, &[], config),
        }?;
        out.extend(frame.to_f32());
        Ok(())
    }

    fn metadata(&self) -> Vec<(String, String)> {
        vec![(SENSOR_METADATA.to_string(), self.settings.clone())]
    }
}
