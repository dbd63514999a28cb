//! Pictures of what a planner sees and thinks: [`PlanPictures`] (`cargo xtask show-plan`, and
//! `eval-planner model --pictures`): the bird's-eye view with the model's best candidates coloured by
//! its fused score (red lowest of those drawn → green highest; the chosen one drawn last and thicker),
//! PDM-Closed's plan (orange) and the recorded human future (white); with a reward table, the same
//! candidates by their true reward beside it; under both, the scene and the chosen entry's predicted
//! sub-scores next to the table's. [`sensor_picture`] (`cargo xtask show-sensor`): a rendered sensor
//! frame upscaled, with a band of words under it (what it is, the scene, a key to its colours).

use crate::sensor::{Sensor, SensorFrames};
use crate::{Error, Result};
use std::path::Path;
use ztrs_model::{Model, SCORE_HEADS};
use ztrs_render::{RgbImage, SensorConfig, SensorFrame, bev_display_colour};
use ztrs_rewards::{Metric, RewardTable};
use ztrs_scene::{Pose, Scene};
use ztrs_viz::{Annotation, BevOptions, Overlay, ScoredTrajectory, render_bev, save_png};

/// What the plan pictures are drawn with.
pub struct PlanPictures<'a> {
    /// The model (constant weights).
    pub model: &'a Model,
    /// The frames it takes.
    pub frames: &'a SensorFrames<'a>,
    /// A reward table of the model's vocabulary: the right panel shows the true rewards.
    pub table: Option<&'a RewardTable>,
    /// Candidates drawn.
    pub top: usize,
    /// Side of each panel, pixels.
    pub size: u32,
}

/// Refuses a table of another vocabulary than the checkpoint's.
///
/// # Errors
/// [`Error::TableVocabulary`] naming both hashes.
pub fn check_table(table: &RewardTable, model: &Model, checkpoint: &Path) -> Result<()> {
    let found = &table.header().vocabulary_hash;
    let expected = model.vocabulary().content_hash();
    if found != expected {
        return Err(Error::TableVocabulary {
            table: table.path().to_path_buf(),
            found: found.to_string(),
            checkpoint: checkpoint.to_path_buf(),
            expected: expected.to_string(),
        });
    }
    Ok(())
}

/// Local poses (rear-axle frame at t0) in the world.
fn to_global(ego: &Pose, local: &[Pose]) -> Vec<Pose> {
    local
        .iter()
        .map(|l| {
            let p = ego.offset(l.x, l.y);
            Pose::new(p[0], p[1], ego.heading + l.heading)
        })
        .collect()
}

impl PlanPictures<'_> {
    /// Draws the picture of `scene` to `out`, with `extra` as a last line of words.
    ///
    /// # Errors
    /// The sensor's, the model's and the table's errors; [`Error::NoScene`] when the table has no row
    /// for the scene.
    pub fn draw(&self, scene: &Scene, out: &Path, extra: Option<String>) -> Result<()> {
        let (image, status) = ztrs_epo::frames::input_tensors(
            self.frames,
            &[scene],
            self.model.config().status.as_ref(),
            self.model.device(),
        )?;
        let plan = self.model.plan(&image, &status, self.top.max(1))?;
        let vocabulary = self.model.vocabulary();
        let ego = scene.ego.current.pose;
        let poses = |k: usize| {
            to_global(
                &ego,
                &vocabulary.poses(k).map(|p| p.to_vec()).unwrap_or_default(),
            )
        };
        let (lo, hi) = plan
            .top
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.score), hi.max(c.score))
            });
        let spread = (hi - lo).max(1e-12);
        let options = BevOptions::ego_view(self.size, self.size, 0.125);
        // The bird's-eye view with the candidates, each coloured by `score(candidate)` in 0..=1.
        let panel = |score: &dyn Fn(&ztrs_model::PlanCandidate) -> f64| {
            let overlay = Overlay {
                trajectories: plan
                    .top
                    .iter()
                    .map(|c| ScoredTrajectory {
                        poses: poses(c.index),
                        score: score(c) as f32,
                    })
                    .collect(),
                shapes: Vec::new(),
            };
            render_bev(scene, &options, Some(&overlay))
        };
        let left = panel(&|c| (c.score - lo) / spread)?;
        let chosen = &plan.top[0];
        let heads: Vec<String> = SCORE_HEADS
            .iter()
            .zip(chosen.probabilities)
            .map(|(h, p)| format!("{} {p:.2}", h.to_uppercase()))
            .collect();
        let mut lines = vec![
            format!(
                "{}  t0 {:.1} s  {}  command {:?}  ego {:.1} m/s",
                scene.id,
                scene.source.t0_s,
                scene.source.group,
                scene.ego.command,
                scene.ego.current.vx.hypot(scene.ego.current.vy)
            ),
            format!(
                "LEFT: THE MODEL'S FUSED SCORE OF ITS {} BEST ENTRIES (RED {lo:.2} .. GREEN {hi:.2}); CHOSEN ENTRY {} (POLICY {:.3})",
                plan.top.len(),
                chosen.index,
                chosen.policy_probability
            ),
            format!("PREDICTED: {}", heads.join("  ")),
        ];
        let mut panels = vec![left];
        if let Some(table) = self.table {
            let block = table.position(&scene.id).ok_or_else(|| Error::NoScene {
                path: table.path().to_path_buf(),
                what: format!("no row for scene {}", scene.id),
            })?;
            let rewards = table.scene(block)?;
            let reward = |k: usize| rewards.value(Metric::Reward, k).unwrap_or(f64::NAN);
            panels.push(panel(&|c| reward(c.index).clamp(0.0, 1.0))?);
            let true_heads: Vec<String> = SCORE_HEADS
                .iter()
                .map(|h| {
                    let value = ztrs_epo::head_metric(h)
                        .and_then(|m| rewards.value(m, chosen.index))
                        .unwrap_or(f64::NAN);
                    format!("{} {value:.2}", h.to_uppercase())
                })
                .collect();
            let best = (0..vocabulary.len())
                .max_by(|&a, &b| reward(a).total_cmp(&reward(b)).then(b.cmp(&a)))
                .unwrap_or(0);
            lines.push(format!(
                "TRUE (TABLE): {}  REWARD {:.3} (BEST ENTRY {best}: {:.3})",
                true_heads.join("  "),
                reward(chosen.index),
                reward(best)
            ));
            lines.push(
                "RIGHT: THE SAME CANDIDATES COLOURED BY THEIR TABLE REWARD (RED 0 .. GREEN 1)"
                    .into(),
            );
        }
        lines.extend(extra);
        let words = Annotation {
            lines,
            keys: Vec::new(),
        };
        let refs: Vec<&ztrs_viz::Pixmap> = panels.iter().collect();
        let picture = ztrs_viz::side_by_side(&refs, 130, &words)?;
        save_png(&picture, out)?;
        Ok(())
    }
}

/// A drawn picture as RGB bytes (premultiplied alpha undone).
#[must_use]
pub fn pixmap_to_rgb(pixmap: &ztrs_viz::Pixmap) -> RgbImage {
    RgbImage {
        width: pixmap.width(),
        height: pixmap.height(),
        data: ztrs_viz::rgb_from_pixmap(pixmap),
    }
}

/// `top` over `bottom` (left-aligned, black where the narrower one ends).
/// `picture` over a strip of `words`, so that the words hide nothing of it.
fn with_words(picture: &RgbImage, words: &Annotation) -> Result<RgbImage> {
    let rows = (words.lines.len() + words.keys.len()) as u32;
    let strip_h = rows * 12 + 14;
    let mut strip = ztrs_viz::pixmap_from_rgb(
        picture.width,
        strip_h,
        &vec![0u8; picture.width as usize * strip_h as usize * 3],
    )?;
    ztrs_viz::annotate(&mut strip, words, ztrs_viz::Corner::TopLeft);
    Ok(stack(picture, &pixmap_to_rgb(&strip)))
}

fn stack(top: &RgbImage, bottom: &RgbImage) -> RgbImage {
    let width = top.width.max(bottom.width);
    let mut data = vec![0u8; width as usize * (top.height + bottom.height) as usize * 3];
    for (image, y0) in [(top, 0), (bottom, top.height)] {
        let row_bytes = image.width as usize * 3;
        for row in 0..image.height as usize {
            let start = ((y0 as usize + row) * width as usize) * 3;
            data[start..start + row_bytes]
                .copy_from_slice(&image.data[row * row_bytes..(row + 1) * row_bytes]);
        }
    }
    RgbImage {
        width,
        height: top.height + bottom.height,
        data,
    }
}

/// The words on a sensor picture: what it is, the scene, and a key to its colours.
fn annotation(
    sensor: Sensor,
    config_path: &Path,
    scene: &Scene,
    frame: &SensorFrame,
    config: &SensorConfig,
) -> Annotation {
    let mut lines = vec![
        format!(
            "{} {} x {} x {} ({})",
            sensor.name(),
            frame.channels,
            frame.height,
            frame.width,
            config_path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ),
        scene.id.clone(),
        format!("t0 = {:.1} s  {}", scene.source.t0_s, scene.source.group),
    ];
    let keys = if sensor == Sensor::Bev {
        let hidden: Vec<&str> = config
            .bev
            .channels
            .iter()
            .filter(|c| bev_display_colour(**c).is_none())
            .map(|c| c.name())
            .collect();
        if !hidden.is_empty() {
            lines.push(format!("not drawn: {}", hidden.join(", ")));
        }
        config
            .bev
            .channels
            .iter()
            .filter_map(|c| Some((bev_display_colour(*c)?, c.name().to_string())))
            .collect()
    } else {
        ztrs_render::camera::PALETTE
            .iter()
            .map(|(name, rgb)| (*rgb, (*name).to_string()))
            .collect()
    };
    Annotation { lines, keys }
}

/// The picture `show-sensor` writes: the frame upscaled by `scale` (0: to about 1024 px wide), a band
/// of words under it, and with `side_by_side` the scene's bird's-eye view (with its legend) beside it.
/// Returns the picture and the scale used.
///
/// # Errors
/// The drawing errors of ztrs-viz.
pub fn sensor_picture(
    sensor: Sensor,
    config_path: &Path,
    scene: &Scene,
    frame: &SensorFrame,
    config: &SensorConfig,
    scale: u32,
    side_by_side: bool,
) -> Result<(RgbImage, u32)> {
    let scale = if scale == 0 {
        (1024 / frame.width.max(1)).clamp(1, 16)
    } else {
        scale
    };
    let words = annotation(sensor, config_path, scene, frame, config);
    let mut picture = with_words(&frame.to_rgb().upscaled(scale), &words)?;
    if side_by_side {
        let side = picture.height.max(512);
        let bev = render_bev(scene, &BevOptions::ego_view(side, side, 0.1), None)?;
        picture = picture.beside(&pixmap_to_rgb(&bev), 8);
    }
    Ok((picture, scale))
}

/// What `show-plan` is asked (with the `cli` feature, its flags).
#[derive(Clone, Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct ShowPlanOptions {
    /// The checkpoint (`cargo xtask train`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub checkpoint: std::path::PathBuf,
    /// The dataset.
    #[cfg_attr(feature = "cli", arg(long))]
    pub dataset: std::path::PathBuf,
    /// The scene id (`cargo xtask show-scene --list` lists them).
    #[cfg_attr(feature = "cli", arg(long))]
    pub id: String,
    /// The PNG to write.
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: std::path::PathBuf,
    /// A reward table of the checkpoint's vocabulary: the right panel shows the true rewards.
    #[cfg_attr(feature = "cli", arg(long))]
    pub table: Option<std::path::PathBuf>,
    /// Camera settings (default: those the checkpoint records, else xtask/configs/sensor.toml), the
    /// views rescaled to the checkpoint's input.
    #[cfg_attr(feature = "cli", arg(long))]
    pub sensor: Option<std::path::PathBuf>,
    /// Candidates drawn.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 64))]
    pub top: usize,
    /// Side of each panel, pixels.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 800))]
    pub size: u32,
}

/// `show-plan`: the [`PlanPictures`] picture of one scene, written to `options.out`.
///
/// # Errors
/// [`Error::NoScene`] for an id the dataset lacks; the checkpoint's, table's and drawing errors.
pub fn show_plan(options: &ShowPlanOptions) -> Result<()> {
    let dataset = ztrs_scene::Dataset::load(&options.dataset)?;
    let scene = dataset.get(&options.id).ok_or_else(|| Error::NoScene {
        path: options.dataset.clone(),
        what: format!(
            "no scene {} (cargo xtask show-scene --dataset {} --list)",
            options.id,
            options.dataset.display()
        ),
    })?;
    let model = crate::planners::load_model(&options.checkpoint, None)?;
    let frames = SensorFrames::for_checkpoint(
        options.sensor.as_deref(),
        &options.checkpoint,
        model.config(),
    )?
    .with_past_of(&dataset);
    let table = options
        .table
        .as_ref()
        .map(|p| RewardTable::open(p, ztrs_rewards::Verify::Header))
        .transpose()?;
    if let Some(table) = &table {
        check_table(table, &model, &options.checkpoint)?;
    }
    let pictures = PlanPictures {
        model: &model,
        frames: &frames,
        table: table.as_ref(),
        top: options.top,
        size: options.size,
    };
    pictures.draw(scene, &options.out, None)
}

/// What `show-sensor` is asked (with the `cli` feature, its flags).
#[derive(Clone, Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct ShowSensorOptions {
    /// The dataset file.
    #[cfg_attr(feature = "cli", arg(long))]
    pub dataset: std::path::PathBuf,
    /// The scene id (`cargo xtask show-scene --dataset D --list` prints them).
    #[cfg_attr(feature = "cli", arg(long))]
    pub id: String,
    /// The PNG to write.
    #[cfg_attr(feature = "cli", arg(long, default_value = "sensor.png"))]
    pub out: std::path::PathBuf,
    /// Which sensor.
    #[cfg_attr(feature = "cli", arg(long, default_value = "camera", value_parser = crate::cli::named(&Sensor::NAMES, Sensor::by_name)))]
    pub sensor: Sensor,
    /// Sensor settings (TOML with a `[sensor]` table).
    #[cfg_attr(feature = "cli", arg(long, default_value = crate::sensor::DEFAULT_SENSOR_CONFIG))]
    pub config: std::path::PathBuf,
    /// Pixels per sensor pixel (0: so that the picture is about 1024 px wide).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 0))]
    pub scale: u32,
    /// Put a bird's-eye-view picture of the same scene (ztrs-viz, with its legend) beside it.
    #[cfg_attr(feature = "cli", arg(long))]
    pub side_by_side: bool,
    /// `--sensor scene`: the model config whose `[model.scene]` decides the tokens.
    #[cfg_attr(feature = "cli", arg(long, default_value = SCENE_MODEL_CONFIG))]
    pub model: std::path::PathBuf,
}

/// The model config `show-sensor --sensor scene` draws the tokens of by default.
pub const SCENE_MODEL_CONFIG: &str = "xtask/configs/model/cpu-scene.toml";

/// The colour each scene token is drawn in, with its legend label.
fn token_style(token: &ztrs_model::scene_tokens::Token) -> ([u8; 3], &'static str) {
    use ztrs_model::scene_tokens::TokenKind;
    match token.kind {
        TokenKind::Agent => ([90, 220, 255], "agent token (box, velocity)"),
        TokenKind::Static => ([230, 190, 120], "static object token"),
        TokenKind::StopLine => ([255, 255, 255], "stop line token"),
        TokenKind::Centreline | TokenKind::Boundary => match token.light {
            Some(ztrs_scene::LightState::Red) => ([255, 50, 50], "chunk under a red light"),
            Some(ztrs_scene::LightState::Green) => ([60, 230, 90], "chunk under a green light"),
            Some(ztrs_scene::LightState::Yellow | ztrs_scene::LightState::RedYellow) => {
                ([255, 200, 40], "chunk under a yellow light")
            }
            Some(ztrs_scene::LightState::Unknown) => {
                ([160, 160, 160], "chunk under an unknown light")
            }
            None if token.on_route => ([80, 140, 255], "on-route chunk"),
            None if token.kind == TokenKind::Centreline => ([250, 120, 250], "centre-line chunk"),
            None => ([170, 120, 255], "boundary chunk"),
        },
    }
}

/// `show-sensor --sensor scene`: the bird's-eye view with the tokens the model of `model_path` sees
/// drawn over it (boxes and velocity arrows of the agent tokens, the points of every map chunk), the
/// past positions of the agents as dots, and a legend of every colour drawn.
///
/// # Errors
/// The model config's and the drawing's errors; [`Error::Sensor`] for a config without `[model.scene]`.
pub fn scene_tokens_picture(
    model_path: &Path,
    scene: &Scene,
    past: &[ztrs_render::PastAgents],
    side: u32,
) -> Result<(RgbImage, usize)> {
    let model = ztrs_model::ModelConfig::from_toml_file(model_path)?;
    let config = model.scene.as_ref().ok_or_else(|| Error::Sensor {
        origin: model_path.display().to_string(),
        reason: "a model config with a scene input ([model.scene]) is needed to draw its tokens"
            .into(),
    })?;
    let tokens = ztrs_model::scene_tokens::scene_tokens(scene, past, config);
    let ego = scene.ego.current.pose;
    let world = |p: &ztrs_scene::Point| ego.offset(p[0], p[1]);
    let mut shapes = Vec::new();
    let mut keys: Vec<([u8; 3], String)> = Vec::new();
    for token in &tokens {
        let (rgb, label) = token_style(token);
        if !keys.iter().any(|(_, l)| l == label) {
            keys.push((rgb, label.to_string()));
        }
        let is_box = matches!(
            token.kind,
            ztrs_model::scene_tokens::TokenKind::Agent
                | ztrs_model::scene_tokens::TokenKind::Static
        );
        shapes.push(ztrs_viz::OverlayShape {
            points: token.points.iter().map(world).collect(),
            closed: is_box,
            rgb,
            width_px: if is_box { 2.0 } else { 1.5 },
            dots: !is_box,
        });
        if is_box {
            // The velocity over one second, from the box centre.
            let corners: [ztrs_scene::Point; 4] =
                std::array::from_fn(|k| token.points.get(k).copied().unwrap_or_default());
            let centre = ztrs_scene::box_centre(&corners);
            let v = [
                f64::from(token.values[4]) * config.speed_scale_mps,
                f64::from(token.values[5]) * config.speed_scale_mps,
            ];
            shapes.push(ztrs_viz::OverlayShape {
                points: vec![world(&centre), world(&[centre[0] + v[0], centre[1] + v[1]])],
                closed: false,
                rgb: [255, 255, 0],
                width_px: 1.5,
                dots: false,
            });
        }
    }
    keys.push(([255, 255, 0], "agent velocity (1 s)".into()));
    let agents = tokens
        .iter()
        .filter(|t| {
            matches!(
                t.kind,
                ztrs_model::scene_tokens::TokenKind::Agent
                    | ztrs_model::scene_tokens::TokenKind::Static
            )
        })
        .count();
    let overlay = Overlay {
        trajectories: Vec::new(),
        shapes,
    };
    let metres_per_px = 2.0 * config.agent_range_m.max(config.map_range_m) / f64::from(side);
    let bev = render_bev(
        scene,
        &BevOptions::ego_view(side, side, metres_per_px),
        Some(&overlay),
    )?;
    let words = Annotation {
        lines: vec![
            format!(
                "scene tokens ({}): {agents}/{} agents, {}/{} map chunks, + the ego",
                model_path
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                config.agents,
                tokens.len() - agents,
                config.map_chunks
            ),
            scene.id.clone(),
            format!("t0 = {:.1} s  {}", scene.source.t0_s, scene.source.group),
        ],
        keys,
    };
    Ok((with_words(&pixmap_to_rgb(&bev), &words)?, tokens.len()))
}

/// What `show-sensor` drew; its `Display` is the line the command prints.
#[derive(Clone, Debug)]
pub struct ShownSensor {
    /// The options it ran with.
    pub options: ShowSensorOptions,
    /// The frame's (channels, height, width).
    pub shape: [u32; 3],
    /// The scale used.
    pub scale: u32,
}

impl std::fmt::Display for ShownSensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = &self.options;
        if o.sensor == Sensor::Scene {
            return write!(
                f,
                "scene tokens of {} ({} real tokens, drawn {} px wide) of {} -> {}",
                o.model.display(),
                self.shape[1],
                self.shape[2],
                o.id,
                o.out.display()
            );
        }
        write!(
            f,
            "{} {} ({} x {} x {}, scale {}) of {} -> {}",
            o.sensor.name(),
            o.config.display(),
            self.shape[0],
            self.shape[1],
            self.shape[2],
            self.scale,
            o.id,
            o.out.display()
        )
    }
}

/// `show-sensor`: one sensor of one scene, drawn by [`sensor_picture`] and written as PNG.
///
/// # Errors
/// [`Error::NoScene`] for an id the dataset lacks; the config's, the renderer's and the PNG's errors.
pub fn show_sensor(options: &ShowSensorOptions) -> Result<ShownSensor> {
    let config = SensorConfig::from_toml_file(&options.config)?;
    let dataset = ztrs_scene::Dataset::load(&options.dataset)?;
    let index = dataset
        .position(&options.id)
        .ok_or_else(|| Error::NoScene {
            path: options.dataset.clone(),
            what: format!(
                "no scene {:?} (`cargo xtask show-scene --dataset {} --list` lists them)",
                options.id,
                options.dataset.display()
            ),
        })?;
    let scene = &dataset.entries()[index].scene;
    let past = ztrs_render::PastAgents::of_entry(&dataset, index);
    if options.sensor == Sensor::Scene {
        let side = if options.scale == 0 {
            1024
        } else {
            128 * options.scale
        };
        let (picture, tokens) = scene_tokens_picture(&options.model, scene, &past, side)?;
        picture.save_png(&options.out)?;
        return Ok(ShownSensor {
            options: options.clone(),
            shape: [1, tokens as u32, picture.width],
            scale: side / 128,
        });
    }
    let camera = ztrs_render::CameraRenderer::new(&config.camera)?;
    let frame = crate::sensor::render(options.sensor, scene, &past, &config, &camera)?;
    let (picture, scale) = sensor_picture(
        options.sensor,
        &options.config,
        scene,
        &frame,
        &config,
        options.scale,
        options.side_by_side,
    )?;
    picture.save_png(&options.out)?;
    Ok(ShownSensor {
        options: options.clone(),
        shape: [frame.channels, frame.height, frame.width],
        scale,
    })
}
