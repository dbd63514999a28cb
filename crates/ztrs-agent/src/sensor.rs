//! The sensor a model takes, as the frame source of training and evaluation: [`SensorFrames`] (the
//! camera of a sensor config at the model's input size, the BEV raster, or the scene tokens of
//! `ztrs_model::scene_tokens`) implements `ztrs_epo::Frames`, and records its settings in every
//! checkpoint it trains ([`SENSOR_METADATA`]) so that an evaluation draws the same frames. Given the
//! dataset ([`SensorFrames::with_past_of`]), it reads each frame's past (the agents 0.5 s and 1.0 s
//! before t0) from the recording the frame was cut from.

use crate::{Error, Result};
use std::path::Path;
use ztrs_render::{CameraRenderer, PastAgents, SensorConfig, SensorFrame, render_bev};
use ztrs_scene::{Dataset, Scene};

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
    /// The scene tokens (drawn over the BEV).
    Scene,
}

impl Sensor {
    /// The command-line names.
    pub const NAMES: [&'static str; 3] = ["camera", "bev", "scene"];

    /// The sensor of a command-line name (`camera`, `bev`, `scene`).
    #[must_use]
    pub fn by_name(name: &str) -> Option<Sensor> {
        match name {
            "camera" => Some(Sensor::Camera),
            "bev" => Some(Sensor::Bev),
            "scene" => Some(Sensor::Scene),
            _ => None,
        }
    }

    /// Its command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Camera => "camera",
            Sensor::Bev => "bev",
            Sensor::Scene => "scene",
        }
    }
}

/// Renders one picture sensor of a scene (`past`: the agent boxes before t0 the BEV's motion channels
/// use).
///
/// # Errors
/// The renderer's errors; [`Error::Sensor`] for [`Sensor::Scene`]: the scene tokens are no picture
/// frame (`crate::pictures::scene_tokens_picture` draws them).
pub fn render(
    sensor: Sensor,
    scene: &Scene,
    past: &[PastAgents],
    config: &SensorConfig,
    camera: &CameraRenderer,
) -> Result<SensorFrame> {
    Ok(match sensor {
        Sensor::Bev => render_bev(scene, past, &config.bev)?,
        Sensor::Scene => {
            return Err(Error::Sensor {
                origin: "scene".into(),
                reason: "the scene tokens are no picture frame;                          crate::pictures::scene_tokens_picture draws them"
                    .into(),
            });
        }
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
        Source::Bev(_) | Source::Scene(_) => Err(Error::Sensor {
            origin: path.display().to_string(),
            reason: "the model does not take the camera".into(),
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
    let [c, height_in, width_in] = config.input_shape();
    if (sensor.camera.height_px as usize, width) != (height_in, width_in) {
        sensor.camera.height_px = height_in as u32;
        for view in &mut sensor.camera.views {
            view.width_px = (view.width_px as usize * width_in / width) as u32;
        }
    }
    let renders = (
        if sensor.camera.previous_frame { 6 } else { 3 },
        sensor.camera.height_px as usize,
        sensor.camera.width_px() as usize,
    );
    let takes = (c, height_in, width_in);
    if renders != takes {
        return Err(Error::Sensor {
            origin: origin.to_string(),
            reason: format!(
                "the model takes {} x {} x {}, the camera resized renders {} x {} x {}",
                takes.0, takes.1, takes.2, renders.0, renders.1, renders.2
            ),
        });
    }
    Ok(sensor)
}

/// The sensor a model takes (its `input.kind`: the camera at the model's input size, the BEV raster,
/// or the scene tokens) as the trainer's and the learned planner's frame source; the trainer records the
/// sensor settings in every checkpoint ([`SENSOR_METADATA`]). The scene tokens' agent histories come
/// from the recording around each frame when the dataset is given ([`SensorFrames::with_past_of`]);
/// without it (a standalone scene, a closed-loop step) they are marked unseen. The BEV's past-agent
/// channels (`agents-minus05`, `agents-minus10`) come from the same past, and are empty without it.
pub struct SensorFrames<'d> {
    source: Source,
    shape: [usize; 3],
    settings: String,
    past: Option<PastSource<'d>>,
}

enum Source {
    Camera(CameraRenderer),
    Bev(ztrs_render::BevConfig),
    Scene(ztrs_model::SceneInputConfig),
}

/// Where each frame of a dataset was cut: its entry, and whether it is the entry's previous frame.
struct PastSource<'d> {
    dataset: &'d Dataset,
    frames: std::collections::HashMap<(String, u64), (usize, bool)>,
}

impl PastSource<'_> {
    fn of(&self, scene: &Scene) -> Vec<PastAgents> {
        match self.frames.get(&ztrs_epo::frames::frame_key(scene)) {
            Some(&(index, false)) => PastAgents::of_entry(self.dataset, index),
            Some(&(index, true)) => PastAgents::of_previous(self.dataset, index),
            None => Vec::new(),
        }
    }
}

impl<'d> SensorFrames<'d> {
    /// The same frames, each frame of `dataset` (its samples and their previous frames) with its past
    /// read from the recording it was cut from.
    #[must_use]
    pub fn with_past_of(self, dataset: &'d Dataset) -> SensorFrames<'d> {
        let mut frames = std::collections::HashMap::new();
        for (i, entry) in dataset.entries().iter().enumerate() {
            frames.insert(ztrs_epo::frames::frame_key(&entry.scene), (i, false));
            if let Some(previous) = &entry.previous {
                frames
                    .entry(ztrs_epo::frames::frame_key(previous))
                    .or_insert((i, true));
            }
        }
        SensorFrames {
            past: Some(PastSource { dataset, frames }),
            ..self
        }
    }

    /// The past of `scene` this source reads (empty without a dataset or for a frame not in it).
    #[must_use]
    pub fn past(&self, scene: &Scene) -> Vec<PastAgents> {
        self.past.as_ref().map_or_else(Vec::new, |p| p.of(scene))
    }
}

impl SensorFrames<'static> {
    fn new(sensor: SensorConfig, origin: &str, config: &ztrs_model::ModelConfig) -> Result<Self> {
        let shape = config.input_shape();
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
                    past: None,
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
                Ok(SensorFrames {
                    source: Source::Bev(bev.clone()),
                    shape,
                    settings: sensor.to_toml_string()?,
                    past: None,
                })
            }
            ztrs_model::InputKind::Scene => {
                let scene = config.scene.clone().ok_or_else(|| {
                    refuse(
                        "a scene input without [model.scene] (the config did not validate)".into(),
                    )
                })?;
                Ok(SensorFrames {
                    source: Source::Scene(scene),
                    shape,
                    settings: sensor.to_toml_string()?,
                    past: None,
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

impl ztrs_epo::Frames for SensorFrames<'_> {
    fn shape(&self) -> [usize; 3] {
        self.shape
    }

    fn render(
        &self,
        scene: &Scene,
        out: &mut Vec<f32>,
    ) -> std::result::Result<(), ztrs_epo::frames::FrameError> {
        let frame = match &self.source {
            Source::Camera(renderer) if renderer.config().previous_frame => {
                // t0's RGB, then 0.5 s before's (t0's again when the ego has no history then).
                let now = renderer.render(scene)?;
                let before = match ztrs_scene::scene_before(scene, &self.past(scene), 0.5) {
                    Some(earlier) => renderer.render(&earlier)?,
                    None => now.clone(),
                };
                out.extend(now.to_f32());
                out.extend(before.to_f32());
                return Ok(());
            }
            Source::Camera(renderer) => renderer.render(scene),
            Source::Bev(config) => {
                // The recording is read only when a channel draws the past.
                let past = if config.channels.iter().any(|c| c.past_seconds().is_some()) {
                    self.past(scene)
                } else {
                    Vec::new()
                };
                render_bev(scene, &past, config)
            }
            Source::Scene(config) => {
                ztrs_model::scene_tokens::write_scene_tokens(scene, &self.past(scene), config, out);
                return Ok(());
            }
        }?;
        out.extend(frame.to_f32());
        Ok(())
    }

    fn metadata(&self) -> Vec<(String, String)> {
        vec![(SENSOR_METADATA.to_string(), self.settings.clone())]
    }
}
