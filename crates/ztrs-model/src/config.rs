//! The model configuration (`xtask/configs/model/{paper,cpu,tiny}.toml`), read and validated in one
//! call (`ztrs_scene::files::read_config`).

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
}

/// The sensor tensor the backbone takes: `channels × height × width`, values in [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// Camera or BEV.
    pub kind: InputKind,
    /// Channels.
    pub channels: usize,
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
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
    /// The CNN.
    pub backbone: BackboneConfig,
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
            ("input.channels", self.input.channels),
            ("input.height", self.input.height),
            ("input.width", self.input.width),
            ("backbone.stem_channels", self.backbone.stem_channels),
            ("backbone.token_rows", self.backbone.token_rows),
            ("backbone.token_cols", self.backbone.token_cols),
        ];
        for (field, v) in positive {
            if v == 0 || v > 1 << 20 {
                return Err(fail(
                    path,
                    field,
                    "expected a whole number from 1 to 1048576",
                ));
            }
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(fail(path, "heads", "must divide d_model"));
        }
        if self.input.kind == InputKind::Camera && self.input.channels != 3 {
            return Err(fail(
                path,
                "input.channels",
                "a camera input has 3 channels",
            ));
        }
        let b = &self.backbone;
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
        let (rows, cols) = (
            self.input.height.div_ceil(stride),
            self.input.width.div_ceil(stride),
        );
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

    /// Image tokens per sample.
    pub fn image_tokens(&self) -> usize {
        self.backbone.token_rows * self.backbone.token_cols
    }

    /// The number of weights of each part of the network ([`crate::net`]): `backbone` (convolutions),
    /// `image_tokens` (1 × 1 projection and positional embedding), `tokenizer` (the 280 → h → d MLP),
    /// `encoder`, `decoder`, `status`, `scoring_heads`, `policy_head`.
    pub fn parameter_counts(&self) -> Vec<(&'static str, usize)> {
        let d = self.d_model;
        let linear = |i: usize, o: usize, bias: bool| i * o + if bias { o } else { 0 };
        let conv = |i: usize, o: usize, k: usize| i * o * k * k + o;
        let ffn = linear(d, self.ffn_dim, true) + linear(self.ffn_dim, d, true);
        let ln = 2 * d;
        let b = &self.backbone;
        let mut backbone = conv(self.input.channels, b.stem_channels, 3);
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
        let image_tokens = conv(channels, d, 1) + self.image_tokens() * d;
        let tokenizer = linear(crate::tokenizer::FEATURES, self.tokenizer_hidden, true)
            + linear(self.tokenizer_hidden, d, true);
        let encoder = self.encoder_layers * (4 * linear(d, d, false) + ffn + 2 * ln);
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
            ("tokenizer", tokenizer),
            ("encoder", encoder),
            ("decoder", decoder),
            ("status", linear(8, d, true)),
            ("scoring_heads", heads),
            ("policy_head", policy),
        ]
    }
}
