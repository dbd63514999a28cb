//! The model configuration (`xtask/configs/model/{paper,cpu,tiny,cpu-scene,tiny-scene}.toml`), read and
//! validated in one call (`ztrs_scene::files::read_config`).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the backbone looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputKind {
    /// The rendered camera (`ztrs-render`, 3 channels).
    Camera,
    /// The BEV raster (`ztrs-render`, its configured channels).
    Bev,
    /// The scene itself as tokens (agents with their motion, map polyline chunks, lights:
    /// [`crate::scene_tokens`], sized by [`ModelConfig::scene`]); no backbone.
    Scene,
}

/// The sensor tensor the model takes. For the camera and the BEV: `channels × height × width`, values in
/// [0, 1], all three required. For the scene the shape follows from `[model.scene]`
/// ([`ModelConfig::input_shape`]) and none of the three may be given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// Camera, BEV or scene.
    pub kind: InputKind,
    /// Channels (images only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<usize>,
    /// Rows (images only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<usize>,
    /// Columns (images only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<usize>,
}

/// The `scene` input's tokens ([`crate::scene_tokens`] builds them): every choice that decides what the
/// model sees, so that a checkpoint (which carries its config) reproduces its input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneInputConfig {
    /// Agent tokens (K): the nearest road users and static objects within `agent_range_m`, by the
    /// distance of their box centre to the ego's rear axle; fewer are padding (masked).
    pub agents: usize,
    /// How far an agent may be and still be a token, m.
    pub agent_range_m: f64,
    /// Map tokens (M): the nearest polyline chunks (lane centre lines, lane boundaries when
    /// `boundaries`, stop lines) within `map_range_m` (nearest point of the chunk).
    pub map_chunks: usize,
    /// Points per chunk (P).
    pub chunk_points: usize,
    /// Arc length between consecutive points of a chunk, m (a chunk spans (P − 1) × this).
    pub chunk_spacing_m: f64,
    /// How far a chunk may be and still be a token, m.
    pub map_range_m: f64,
    /// Whether lane boundaries are chunks too (else centre lines and stop lines only).
    pub boundaries: bool,
    /// Positions are divided by this, m.
    pub position_scale_m: f64,
    /// Velocities (and the past displacements per second) are divided by this, m/s.
    pub speed_scale_mps: f64,
    /// Box lengths and widths are divided by this, m.
    pub size_scale_m: f64,
    /// Post-norm self-attention layers over the tokens (padding masked).
    pub encoder_layers: usize,
}

/// Where the ego status enters the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StatusEntry {
    /// Added to every output token after the decoder (the reference's).
    AfterDecoder,
    /// Added to every query before the decoder (and, for the `scene` input, also one of the tokens the
    /// decoder attends to), so that cross-attention can depend on the ego's speed.
    BeforeDecoder,
}

/// How the ego status (command one-hot, vx, vy, ax, ay) is fed ([`crate::ego_status_with`]). A config
/// without `[model.status]` is the reference's: raw values, added after the decoder (every checkpoint
/// written before issue 32).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatusConfig {
    /// Where it enters.
    pub enters: StatusEntry,
    /// vx and vy are divided by this, m/s.
    pub speed_scale_mps: f64,
    /// ax and ay are divided by this, m/s².
    pub accel_scale_mps2: f64,
}

/// The image backbone: a ResNet-style CNN (a stride-2 stem, then stages of residual blocks, each stage
/// after the first halving the resolution), average-pooled to a `token_rows × token_cols` grid and
/// projected to `d_model`-wide image tokens with a learned positional embedding.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackboneConfig {
    /// Channels of the stem.
    pub stem_channels: usize,
    /// Channels of each stage.
    pub stage_channels: Vec<usize>,
    /// Residual blocks in each stage (same length as `stage_channels`).
    pub blocks_per_stage: Vec<usize>,
    /// Rows of the image-token grid.
    pub token_rows: usize,
    /// Columns of the image-token grid.
    pub token_cols: usize,
}

impl BackboneConfig {
    /// The total downsampling of the CNN: the stem's 2 times 2 per stage after the first.
    pub fn stride(&self) -> usize {
        2usize << self.stage_channels.len().saturating_sub(1)
    }
}

/// The whole scorer (../shared/specs/ztrs-model.md 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Vocabulary entries scored (N).
    pub vocab_size: usize,
    /// Token width (d).
    pub d_model: usize,
    /// Attention heads.
    pub heads: usize,
    /// Hidden width of the feed-forward blocks.
    pub ffn_dim: usize,
    /// Hidden width of the trajectory MLP (280 → hidden → d).
    pub tokenizer_hidden: usize,
    /// Self-attention encoder layers over the vocabulary tokens.
    pub encoder_layers: usize,
    /// Decoder layers (cross-attention to the image tokens, FFN).
    pub decoder_layers: usize,
    /// Whether each decoder layer also self-attends over the N queries (the paper's; O(N²)).
    pub decoder_self_attention: bool,
    /// Hidden width of the policy and scoring heads.
    pub head_hidden: usize,
    /// The sensor input.
    pub input: InputConfig,
    /// The CNN (images only; required for them, refused for the scene).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backbone: Option<BackboneConfig>,
    /// The scene tokens (the `scene` input only; required for it, refused for images).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<SceneInputConfig>,
    /// The ego status's scaling and entry; absent: the reference's (raw, after the decoder).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<StatusConfig>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    model: ModelConfig,
}

impl ztrs_scene::files::Config for ModelFile {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        self.model.validate(path)
    }
}

fn check_positive(path: &Path, prefix: &str, values: &[(&str, usize)]) -> Result<()> {
    for &(field, v) in values {
        if v == 0 || v > 1 << 20 {
            return Err(fail(
                path,
                &format!("{prefix}{field}"),
                "expected a whole number from 1 to 1048576",
            ));
        }
    }
    Ok(())
}

fn check_scale(path: &Path, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 && v <= 1e6 {
        Ok(())
    } else {
        Err(fail(
            path,
            field,
            "expected a number above 0 and at most 1e6",
        ))
    }
}

fn fail(path: &Path, field: &str, reason: &str) -> Error {
    Error::Config {
        path: path.to_path_buf(),
        field: format!("model.{field}"),
        reason: reason.into(),
    }
}

impl ModelConfig {
    /// Reads `[model]` from a TOML file and validates it.
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be read or is not one `[model]` table of known keys (key,
    /// line and column); [`Error::Config`] naming the field of a bad value.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::read_config::<ModelFile>(path)?.model)
    }

    /// Parses and validates TOML text (a checkpoint's `ztrs.config`); `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::File`] when the text is not one `[model]` table of known keys; [`Error::Config`]
    /// naming the field of a bad value.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::parse_config::<ModelFile>(text, path)?.model)
    }

    /// The configuration as TOML (what [`ModelConfig::from_toml_str`] reads back).
    ///
    /// # Errors
    /// [`Error::Config`] if it cannot be written (not expected).
    pub fn to_toml_string(&self) -> Result<String> {
        #[derive(Serialize)]
        struct Out<'a> {
            model: &'a ModelConfig,
        }
        toml::to_string(&Out { model: self }).map_err(|e| Error::Config {
            path: "model config".into(),
            field: "model".into(),
            reason: e.to_string(),
        })
    }

    /// Checks every value; `path` names the file in errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let positive = [
            ("vocab_size", self.vocab_size),
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("ffn_dim", self.ffn_dim),
            ("tokenizer_hidden", self.tokenizer_hidden),
            ("decoder_layers", self.decoder_layers),
            ("head_hidden", self.head_hidden),
        ];
        check_positive(path, "", &positive)?;
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(fail(path, "heads", "must divide d_model"));
        }
        if let Some(status) = &self.status {
            check_scale(path, "status.speed_scale_mps", status.speed_scale_mps)?;
            check_scale(path, "status.accel_scale_mps2", status.accel_scale_mps2)?;
        }
        match self.input.kind {
            InputKind::Scene => self.validate_scene(path),
            InputKind::Camera | InputKind::Bev => self.validate_image(path),
        }
    }

    fn validate_scene(&self, path: &Path) -> Result<()> {
        let i = &self.input;
        for (field, v) in [
            ("input.channels", i.channels),
            ("input.height", i.height),
            ("input.width", i.width),
        ] {
            if v.is_some() {
                return Err(fail(
                    path,
                    field,
                    "a scene input has no image size (its shape follows from [model.scene])",
                ));
            }
        }
        if self.backbone.is_some() {
            return Err(fail(path, "backbone", "a scene input has no CNN"));
        }
        let Some(s) = &self.scene else {
            return Err(fail(path, "scene", "a scene input needs [model.scene]"));
        };
        check_positive(
            path,
            "scene.",
            &[
                ("agents", s.agents),
                ("map_chunks", s.map_chunks),
                ("encoder_layers", s.encoder_layers),
            ],
        )?;
        if !(2..=64).contains(&s.chunk_points) {
            return Err(fail(
                path,
                "scene.chunk_points",
                "expected a whole number from 2 to 64",
            ));
        }
        for (field, v) in [
            ("scene.agent_range_m", s.agent_range_m),
            ("scene.chunk_spacing_m", s.chunk_spacing_m),
            ("scene.map_range_m", s.map_range_m),
            ("scene.position_scale_m", s.position_scale_m),
            ("scene.speed_scale_mps", s.speed_scale_mps),
            ("scene.size_scale_m", s.size_scale_m),
        ] {
            check_scale(path, field, v)?;
        }
        Ok(())
    }

    fn validate_image(&self, path: &Path) -> Result<()> {
        if self.scene.is_some() {
            return Err(fail(path, "scene", "only a scene input has [model.scene]"));
        }
        let i = &self.input;
        let mut size = [0usize; 3];
        for (k, (field, v)) in [
            ("input.channels", i.channels),
            ("input.height", i.height),
            ("input.width", i.width),
        ]
        .into_iter()
        .enumerate()
        {
            size[k] = v.ok_or_else(|| fail(path, field, "required for a camera or BEV input"))?;
        }
        let Some(b) = &self.backbone else {
            return Err(fail(
                path,
                "backbone",
                "a camera or BEV input needs [model.backbone]",
            ));
        };
        let [channels, height, width] = size;
        check_positive(
            path,
            "",
            &[
                ("input.channels", channels),
                ("input.height", height),
                ("input.width", width),
                ("backbone.stem_channels", b.stem_channels),
                ("backbone.token_rows", b.token_rows),
                ("backbone.token_cols", b.token_cols),
            ],
        )?;
        if self.input.kind == InputKind::Camera && channels != 3 && channels != 6 {
            return Err(fail(
                path,
                "input.channels",
                "a camera input has 3 channels (6 with the previous frame stacked)",
            ));
        }
        if b.stage_channels.is_empty() || b.stage_channels.contains(&0) {
            return Err(fail(
                path,
                "backbone.stage_channels",
                "expected at least one stage, each with channels",
            ));
        }
        if b.blocks_per_stage.len() != b.stage_channels.len() || b.blocks_per_stage.contains(&0) {
            return Err(fail(
                path,
                "backbone.blocks_per_stage",
                "expected one count of at least 1 per stage",
            ));
        }
        let stride = b.stride();
        let (rows, cols) = (height.div_ceil(stride), width.div_ceil(stride));
        if b.token_rows > rows
            || b.token_cols > cols
            || !rows.is_multiple_of(b.token_rows)
            || !cols.is_multiple_of(b.token_cols)
        {
            return Err(fail(
                path,
                "backbone.token_rows",
                &format!(
                    "the CNN's {rows} x {cols} output (stride {stride}) cannot be average-pooled to {} x {} tokens (whole multiples)",
                    b.token_rows, b.token_cols
                ),
            ));
        }
        Ok(())
    }

    /// The input tensor's shape per sample, `[channels, height, width]`: the image's, or for the scene
    /// `[1, tokens, SceneLayout::row_width]` ([`crate::scene_tokens::SceneLayout`]). Zeros for a config
    /// that does not validate.
    pub fn input_shape(&self) -> [usize; 3] {
        match (&self.input.kind, &self.scene) {
            (InputKind::Scene, Some(scene)) => {
                let layout = crate::scene_tokens::SceneLayout::new(scene);
                [1, layout.tokens(), layout.row_width()]
            }
            (InputKind::Scene, None) => [0; 3],
            _ => [
                self.input.channels.unwrap_or(0),
                self.input.height.unwrap_or(0),
                self.input.width.unwrap_or(0),
            ],
        }
    }

    /// Image tokens per sample (0 for the scene input).
    pub fn image_tokens(&self) -> usize {
        self.backbone
            .as_ref()
            .map_or(0, |b| b.token_rows * b.token_cols)
    }

    /// The number of weights of each part of the network ([`crate::net`]): `backbone` (convolutions),
    /// `image_tokens` (1 × 1 projection and positional embedding), `scene_encoder` (the scene tokens'
    /// embedding and self-attention layers), `tokenizer` (the 280 → h → d MLP),
    /// `encoder`, `decoder`, `status`, `scoring_heads`, `policy_head`.
    pub fn parameter_counts(&self) -> Vec<(&'static str, usize)> {
        let d = self.d_model;
        let linear = |i: usize, o: usize, bias: bool| i * o + if bias { o } else { 0 };
        let conv = |i: usize, o: usize, k: usize| i * o * k * k + o;
        let ffn = linear(d, self.ffn_dim, true) + linear(self.ffn_dim, d, true);
        let ln = 2 * d;
        let encoder_layer = 4 * linear(d, d, false) + ffn + 2 * ln;
        let (mut backbone, mut image_tokens) = (0, 0);
        if let Some(b) = &self.backbone {
            backbone = conv(self.input.channels.unwrap_or(0), b.stem_channels, 3);
            let mut channels = b.stem_channels;
            for (s, (&out, &n)) in b.stage_channels.iter().zip(&b.blocks_per_stage).enumerate() {
                for k in 0..n {
                    let stride = if s > 0 && k == 0 { 2 } else { 1 };
                    if stride != 1 || channels != out {
                        backbone += conv(channels, out, 1);
                    }
                    backbone += conv(channels, out, 3) + conv(out, out, 3);
                    channels = out;
                }
            }
            image_tokens = conv(channels, d, 1) + self.image_tokens() * d;
        }
        let scene_encoder = self.scene.as_ref().map_or(0, |s| {
            let features = crate::scene_tokens::SceneLayout::new(s).features();
            linear(features, d, true)
                + linear(d, d, true)
                + linear(crate::net::STATUS_DIM, d, true)
                + s.encoder_layers * encoder_layer
        });
        let tokenizer = linear(crate::tokenizer::FEATURES, self.tokenizer_hidden, true)
            + linear(self.tokenizer_hidden, d, true);
        let encoder = self.encoder_layers * encoder_layer;
        let self_attention = if self.decoder_self_attention {
            4 * linear(d, d, true) + ln
        } else {
            0
        };
        let decoder =
            self.decoder_layers * (self_attention + 4 * linear(d, d, true) + ffn + 2 * ln);
        let h = self.head_hidden;
        let heads = 8 * (linear(d, h, true) + linear(h, 1, true));
        let policy = linear(d, h, true) + linear(h, h, true) + linear(h, 1, true);
        vec![
            ("backbone", backbone),
            ("image_tokens", image_tokens),
            ("scene_encoder", scene_encoder),
            ("tokenizer", tokenizer),
            ("encoder", encoder),
            ("decoder", decoder),
            ("status", linear(8, d, true)),
            ("scoring_heads", heads),
            ("policy_head", policy),
        ]
    }
}
