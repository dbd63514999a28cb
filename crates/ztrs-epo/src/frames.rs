//! What the network sees of a scene, as the trainer asks for it: the [`Frames`] trait (a renderer
//! behind it, supplied by the caller, so that this crate does not depend on one), batches of frames and
//! ego statuses as tensors, and [`LearnedPlanner`], a model with constant weights as a
//! `ztrs_eval::Planner` (validation and evaluation score it like any other planner).

use crate::error::{Error, Result};
use candle_core::{Device, Tensor};
use ztrs_model::{Model, STATUS_DIM};
use ztrs_scene::{Pose, Scene};

/// What a [`Frames`] renderer reports when it cannot draw a scene: its own typed error, kept whole
/// (the caller adds the scene).
pub type FrameError = Box<dyn std::error::Error + Send + Sync>;

/// A source of sensor frames: `channels × height × width` values in [0, 1] for a scene at its t0.
pub trait Frames: Send + Sync {
    /// (channels, height, width).
    fn shape(&self) -> [usize; 3];

    /// Appends the frame of `scene` to `out` (`shape()` product values, channel-major).
    ///
    /// # Errors
    /// The renderer's error (the caller adds the scene).
    fn render(&self, scene: &Scene, out: &mut Vec<f32>) -> std::result::Result<(), FrameError>;

    /// Metadata the trainer writes into every checkpoint so that an evaluation can draw the same frames
    /// (the driver's camera: `ztrs.sensor`, its settings as TOML); none by default.
    fn metadata(&self) -> Vec<(String, String)> {
        Vec::new()
    }
}

/// The frames (B, C, H, W) and ego statuses (B, 8) of `scenes`, as host vectors; the statuses as a
/// model with `[model.status]` `status` takes them ([`ztrs_model::ego_status_with`]).
///
/// # Errors
/// [`Error::Frames`] naming the scene, also when a frame has the wrong number of values.
pub fn render_batch(
    frames: &dyn Frames,
    scenes: &[&Scene],
    status_config: Option<&ztrs_model::StatusConfig>,
) -> Result<(Vec<f32>, Vec<f32>)> {
    let [c, h, w] = frames.shape();
    let mut pixels = Vec::with_capacity(scenes.len() * c * h * w);
    let mut status = Vec::with_capacity(scenes.len() * STATUS_DIM);
    for scene in scenes {
        let before = pixels.len();
        frames
            .render(scene, &mut pixels)
            .map_err(|source| Error::Frames {
                scene: scene.id.clone(),
                source,
            })?;
        if pixels.len() - before != c * h * w {
            return Err(Error::FrameSize {
                scene: scene.id.clone(),
                values: pixels.len() - before,
                expected: format!("{c} x {h} x {w}"),
            });
        }
        status.extend(ztrs_model::ego_status_with(scene, status_config));
    }
    Ok((pixels, status))
}

/// Host vectors of [`render_batch`] as tensors.
///
/// # Errors
/// candle errors (sizes that do not fit `shape`).
pub fn to_tensors(
    shape: [usize; 3],
    pixels: Vec<f32>,
    status: Vec<f32>,
    device: &Device,
) -> Result<(Tensor, Tensor)> {
    let b = status.len() / STATUS_DIM;
    Ok((
        Tensor::from_vec(pixels, (b, shape[0], shape[1], shape[2]), device)?,
        Tensor::from_vec(status, (b, STATUS_DIM), device)?,
    ))
}

/// [`render_batch`] then [`to_tensors`]: the input tensors of `scenes` for a model whose
/// `[model.status]` is `status_config`, on `device`.
///
/// # Errors
/// As [`render_batch`] and [`to_tensors`].
pub fn input_tensors(
    frames: &dyn Frames,
    scenes: &[&Scene],
    status_config: Option<&ztrs_model::StatusConfig>,
    device: &Device,
) -> Result<(Tensor, Tensor)> {
    let (pixels, status) = render_batch(frames, scenes, status_config)?;
    to_tensors(frames.shape(), pixels, status, device)
}

/// Every frame the evaluation protocol plans for `entries`: each scene, then its previous frame if it
/// has one (what [`LearnedPlanner::precompute`] takes).
pub fn planned_frames<'a>(
    entries: impl IntoIterator<Item = &'a ztrs_scene::DatasetEntry>,
) -> Vec<&'a Scene> {
    entries
        .into_iter()
        .flat_map(|e| std::iter::once(&e.scene).chain(e.previous.as_ref()))
        .collect()
}

/// A model with constant weights and its frame source as a planner: the reference's fused selection
/// over the vocabulary (what `Model::plan` picks; or another [`ztrs_model::Selection`]), its 40 poses in
/// the rear-axle frame at t0.
pub struct LearnedPlanner<'a> {
    name: String,
    model: Model,
    frames: &'a dyn Frames,
    selection: ztrs_model::Selection,
    /// Choices made ahead in batches ([`LearnedPlanner::precompute`]), by frame.
    chosen: std::sync::RwLock<std::collections::HashMap<(String, u64), usize>>,
}

/// A frame's key: its id and t0 (a previous frame may share its id with a sample only when it is the
/// same cut).
pub fn frame_key(scene: &Scene) -> (String, u64) {
    (scene.id.clone(), scene.source.t0_s.to_bits())
}

impl<'a> LearnedPlanner<'a> {
    /// `model` (copied to constant weights when it is trainable) behind `name`.
    ///
    /// # Errors
    /// candle errors.
    pub fn new(name: &str, model: &Model, frames: &'a dyn Frames) -> Result<Self> {
        Ok(LearnedPlanner {
            name: name.to_string(),
            model: model.to_constant()?,
            frames,
            selection: ztrs_model::Selection::Fused,
            chosen: std::sync::RwLock::default(),
        })
    }

    /// Picks plans by `selection` instead of the reference's fused score (before any
    /// [`LearnedPlanner::precompute`]).
    #[must_use]
    pub fn with_selection(mut self, selection: ztrs_model::Selection) -> Self {
        self.selection = selection;
        self
    }

    /// Chooses for `scenes` ahead, `batch` frames per forward pass (rendered in parallel), so that
    /// [`Planner::plan`](ztrs_eval::Planner::plan) on them is a lookup; `on_batch` gets the number of
    /// frames done after each batch.
    ///
    /// # Errors
    /// As [`LearnedPlanner::choose`].
    pub fn precompute(
        &self,
        scenes: &[&Scene],
        batch: usize,
        on_batch: &dyn Fn(usize),
    ) -> Result<()> {
        use rayon::prelude::*;
        for chunk in scenes.chunks(batch.max(1)) {
            let rendered: Vec<(Vec<f32>, Vec<f32>)> = chunk
                .par_iter()
                .map(|scene| {
                    render_batch(self.frames, &[scene], self.model.config().status.as_ref())
                })
                .collect::<Result<_>>()?;
            let (pixels, status): (Vec<Vec<f32>>, Vec<Vec<f32>>) = rendered.into_iter().unzip();
            let (image, status) = to_tensors(
                self.frames.shape(),
                pixels.concat(),
                status.concat(),
                self.model.device(),
            )?;
            let chosen = Model::choose_by(&self.model.forward(&image, &status)?, self.selection)?;
            let mut map = self.chosen.write().map_err(|_| Error::Input {
                what: "planner".into(),
                reason: "a thread panicked while holding the choices".into(),
            })?;
            for (scene, k) in chunk.iter().zip(chosen) {
                map.insert(frame_key(scene), k);
            }
            drop(map);
            on_batch(chunk.len());
        }
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The model's chosen vocabulary row and its poses for `scene` (the choice made ahead when there is
    /// one, else the model's choice on this frame alone).
    ///
    /// # Errors
    /// [`Error::Frames`]; the model's errors.
    pub fn choose(&self, scene: &Scene) -> Result<(usize, Vec<Pose>)> {
        let ahead = self
            .chosen
            .read()
            .ok()
            .and_then(|m| m.get(&frame_key(scene)).copied());
        let index = match ahead {
            Some(k) => k,
            None => {
                let (image, status) = input_tensors(
                    self.frames,
                    &[scene],
                    self.model.config().status.as_ref(),
                    self.model.device(),
                )?;
                Model::choose_by(&self.model.forward(&image, &status)?, self.selection)?
                    .first()
                    .copied()
                    .unwrap_or(0)
            }
        };
        let poses = self
            .model
            .vocabulary()
            .poses(index)
            .map(|p| p.to_vec())
            .unwrap_or_default();
        Ok((index, poses))
    }
}

impl ztrs_eval::Planner for LearnedPlanner<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn plan(
        &self,
        scene: &Scene,
        _reference: Option<&[Pose]>,
    ) -> ztrs_eval::Result<Option<Vec<Pose>>> {
        self.choose(scene)
            .map(|(_, poses)| Some(poses))
            .map_err(|e| ztrs_eval::Error::Planner {
                scene_id: scene.id.clone(),
                planner: self.name.clone(),
                reason: e.to_string(),
            })
    }
}
