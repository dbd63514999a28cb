//! The network (../shared/specs/ztrs-model.md 1, 7) in candle, CPU first.
//!
//! - **Backbone**: a stride-2 3 × 3 stem, then stages of residual blocks (3 × 3 conv, ReLU, 3 × 3 conv, a
//!   1 × 1 projection on the shortcut where the shape changes, ReLU); each stage after the first halves
//!   the resolution. Average-pooled to the token grid, projected by a 1 × 1 conv to `d_model`, flattened
//!   row-major into image tokens, plus a learned positional embedding.
//! - **Trajectory tokens**: the 280 features of [`crate::tokenizer`] → Linear → ReLU → Linear → `d`, then
//!   `encoder_layers` post-norm self-attention layers over the whole vocabulary (q / k / v / out without
//!   bias, FFN with ReLU, LayerNorm eps 1e-5), computed once per batch at batch 1 and broadcast.
//! - **Scene encoder** (the `scene` input instead of the backbone, [`crate::scene_tokens`]): each token
//!   row → Linear → ReLU → Linear → d, the ego status → Linear → d as a token in front, then
//!   `scene.encoder_layers` post-norm self-attention layers, the padding masked here and in the
//!   decoder's cross-attention.
//! - **Decoder**: `decoder_layers` post-norm layers as PyTorch's `TransformerDecoderLayer`
//!   (self-attention over the queries when `decoder_self_attention`, cross-attention to the image or
//!   scene tokens, FFN), no final norm; the ego status (command one-hot, vx, vy, ax, ay; raw or scaled
//!   by `[model.status]`) through Linear(8 → d) is added to every output token, or, with
//!   `status.enters = "before-decoder"`, to every query before the first layer.
//! - **Heads**: the policy head (d → h → h → 1) and the 8 scoring heads (d → h → 1 each, in the order of
//!   [`SCORE_HEADS`]), the latter fused into one d → 8h matmul and one (8h → 8) matmul with a
//!   block-diagonal weight.
//!
//! It runs on [`crate::ops`]: fused kernels with hand-written backward passes (the CNN channels last as
//! patches × gemm), never candle-nn's LayerNorm or fast softmax, which pass no gradient
//! (../shared/specs/rust-stack.md 2.2).

use crate::config::ModelConfig;
use crate::error::{Error, Result};
use crate::ops;
use crate::params::ParamStore;
use crate::tokenizer::{FEATURES, vocabulary_features};
use candle_core::{D, Device, Tensor, Var};
use candle_nn::{Conv2d, Linear};
use std::collections::BTreeMap;
use ztrs_vocab::Vocabulary;

/// The scoring heads, in output order (the reference's).
pub const SCORE_HEADS: [&str; 8] = ["nc", "dac", "ttc", "ep", "ddc", "lk", "tlc", "hc"];

/// Width of the ego status vector: driving command one-hot (4), vx, vy, ax, ay.
pub const STATUS_DIM: usize = 8;

const LN_EPS: f64 = 1e-5;

fn layer_norm(x: &Tensor, (w, b): &(Tensor, Tensor)) -> Result<Tensor> {
    Ok(ops::layer_norm(x, w, b, LN_EPS)?)
}

fn linear(x: &Tensor, l: &Linear) -> Result<Tensor> {
    Ok(ops::linear(x, l.weight(), l.bias())?)
}

/// `relu(linear(x))`; every ReLU layer here has a bias.
fn linear_relu(x: &Tensor, l: &Linear) -> Result<Tensor> {
    match l.bias() {
        Some(b) => Ok(ops::linear_relu(x, l.weight(), b)?),
        None => Ok(linear(x, l)?.relu()?),
    }
}

#[derive(Debug)]
struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
}

impl Attention {
    fn new(p: &mut ParamStore, name: &str, d: usize, heads: usize, bias: bool) -> Result<Self> {
        Ok(Attention {
            q: p.linear(&format!("{name}.q"), d, d, bias)?,
            k: p.linear(&format!("{name}.k"), d, d, bias)?,
            v: p.linear(&format!("{name}.v"), d, d, bias)?,
            o: p.linear(&format!("{name}.o"), d, d, bias)?,
            heads,
        })
    }

    /// Multi-head attention from `x` (B, Lq, d) to `memory` (B, Lk, d); with `valid`, sample b attends
    /// to its first `valid[b]` memory tokens only.
    fn forward(&self, x: &Tensor, memory: &Tensor, valid: Option<&[usize]>) -> Result<Tensor> {
        let q = linear(x, &self.q)?;
        let k = linear(memory, &self.k)?;
        let v = linear(memory, &self.v)?;
        let attended = match valid {
            Some(valid) => ops::attention_masked(&q, &k, &v, self.heads, valid)?,
            None => ops::attention(&q, &k, &v, self.heads)?,
        };
        linear(&attended, &self.o)
    }
}

#[derive(Debug)]
struct FeedForward {
    up: Linear,
    down: Linear,
}

impl FeedForward {
    fn new(p: &mut ParamStore, name: &str, d: usize, hidden: usize) -> Result<Self> {
        Ok(FeedForward {
            up: p.linear(&format!("{name}.up"), d, hidden, true)?,
            down: p.linear(&format!("{name}.down"), hidden, d, true)?,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        linear(&linear_relu(x, &self.up)?, &self.down)
    }
}

#[derive(Debug)]
struct EncoderLayer {
    attention: Attention,
    ln1: (Tensor, Tensor),
    ffn: FeedForward,
    ln3: (Tensor, Tensor),
}

impl EncoderLayer {
    fn new(p: &mut ParamStore, name: &str, c: &ModelConfig) -> Result<Self> {
        let d = c.d_model;
        Ok(EncoderLayer {
            attention: Attention::new(p, &format!("{name}.attention"), d, c.heads, false)?,
            ln1: p.layer_norm(&format!("{name}.ln1"), d)?,
            ffn: FeedForward::new(p, &format!("{name}.ffn"), d, c.ffn_dim)?,
            ln3: p.layer_norm(&format!("{name}.ln3"), d)?,
        })
    }

    fn forward(&self, x: &Tensor, valid: Option<&[usize]>) -> Result<Tensor> {
        let x = layer_norm(&(x + self.attention.forward(x, x, valid)?)?, &self.ln1)?;
        layer_norm(&(&x + self.ffn.forward(&x)?)?, &self.ln3)
    }
}

#[derive(Debug)]
struct DecoderLayer {
    self_attention: Option<(Attention, (Tensor, Tensor))>,
    cross: Attention,
    ln2: (Tensor, Tensor),
    ffn: FeedForward,
    ln3: (Tensor, Tensor),
}

impl DecoderLayer {
    fn forward(&self, x: &Tensor, memory: &Tensor, valid: Option<&[usize]>) -> Result<Tensor> {
        let mut x = x.clone();
        if let Some((attention, ln1)) = &self.self_attention {
            x = layer_norm(&(&x + attention.forward(&x, &x, None)?)?, ln1)?;
        }
        let x = layer_norm(&(&x + self.cross.forward(&x, memory, valid)?)?, &self.ln2)?;
        layer_norm(&(&x + self.ffn.forward(&x)?)?, &self.ln3)
    }
}

/// A convolution's weights and geometry; run channels last ([`ops::conv2d_nhwc`]).
#[derive(Debug)]
struct Conv {
    weight: Tensor,
    bias: Tensor,
    stride: usize,
    padding: usize,
}

impl Conv {
    fn new(c: Conv2d) -> Result<Self> {
        let bias = c.bias().cloned().ok_or_else(|| Error::Config {
            path: "model".into(),
            field: "backbone".into(),
            reason: "a convolution without a bias".into(),
        })?;
        Ok(Conv {
            weight: c.weight().clone(),
            bias,
            stride: c.config().stride,
            padding: c.config().padding,
        })
    }

    fn forward(&self, x: &Tensor, relu: bool) -> Result<Tensor> {
        Ok(ops::conv2d_nhwc(
            x,
            &self.weight,
            &self.bias,
            self.stride,
            self.padding,
            relu,
        )?)
    }
}

#[derive(Debug)]
struct Block {
    c1: Conv,
    c2: Conv,
    shortcut: Option<Conv>,
}

impl Block {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let s = match &self.shortcut {
            Some(c) => c.forward(x, false)?,
            None => x.clone(),
        };
        let c2 = &self.c2;
        Ok(ops::conv2d_nhwc_residual(
            &self.c1.forward(x, true)?,
            &c2.weight,
            &c2.bias,
            c2.stride,
            c2.padding,
            &s,
        )?)
    }
}

#[derive(Debug)]
struct Backbone {
    stem: Conv,
    blocks: Vec<Block>,
    pool: (usize, usize),
    tokens: (usize, usize),
    project: Conv,
    position: Tensor,
}

impl Backbone {
    /// (B, C, H, W) → (B, rows·cols, d) image tokens; the CNN runs channels last.
    fn forward(&self, image: &Tensor) -> Result<Tensor> {
        let mut x = self
            .stem
            .forward(&image.permute((0, 2, 3, 1))?.contiguous()?, true)?;
        for block in &self.blocks {
            x = block.forward(&x)?;
        }
        // Average pooling over whole (ph × pw) cells: (B, H, W, C) → (B, rows, cols, C).
        let (b, _, _, c) = x.dims4()?;
        let ((ph, pw), (rows, cols)) = (self.pool, self.tokens);
        let pooled = x
            .narrow(1, 0, rows * ph)?
            .narrow(2, 0, cols * pw)?
            .reshape((b, rows, ph, cols, pw, c))?
            .sum(4)?
            .sum(2)?;
        let pooled = (pooled * (1.0 / (ph * pw) as f64))?;
        let tokens = self
            .project
            .forward(&pooled, false)?
            .reshape((b, rows * cols, ()))?;
        Ok(tokens.broadcast_add(&self.position)?)
    }
}

/// The `scene` input's encoder ([`crate::scene_tokens`]): each token row's features → Linear → ReLU →
/// Linear → d, the ego status → Linear → d as one more token in front, then post-norm self-attention
/// layers over them with the padding masked.
#[derive(Debug)]
struct SceneEncoder {
    embed: (Linear, Linear),
    ego: Linear,
    layers: Vec<EncoderLayer>,
    tokens: usize,
    features: usize,
}

impl SceneEncoder {
    fn new(p: &mut ParamStore, c: &ModelConfig, scene: &crate::SceneInputConfig) -> Result<Self> {
        let d = c.d_model;
        let layout = crate::scene_tokens::SceneLayout::new(scene);
        let embed = (
            p.linear("scene.embed.0", layout.features(), d, true)?,
            p.linear("scene.embed.1", d, d, true)?,
        );
        let ego = p.linear("scene.ego", STATUS_DIM, d, true)?;
        let layers = (0..scene.encoder_layers)
            .map(|i| EncoderLayer::new(p, &format!("scene.encoder{i}"), c))
            .collect::<Result<_>>()?;
        Ok(SceneEncoder {
            embed,
            ego,
            layers,
            tokens: layout.tokens(),
            features: layout.features(),
        })
    }

    /// (B, 1, K + M, features + 1) rows and (B, 8) statuses → memory (B, 1 + K + M, d) and each
    /// sample's count of real tokens (the ego's and the rows flagged 1, which must come first).
    fn forward(&self, rows: &Tensor, status: &Tensor) -> Result<(Tensor, Vec<usize>)> {
        let b = rows.dim(0)?;
        let rows = rows.reshape((b, self.tokens, self.features + 1))?;
        let flags: Vec<Vec<f32>> = rows.narrow(2, self.features, 1)?.squeeze(2)?.to_vec2()?;
        let mut valid = Vec::with_capacity(b);
        for (i, f) in flags.iter().enumerate() {
            let real = f.iter().take_while(|&&v| v == 1.0).count();
            if f[real..].iter().any(|&v| v != 0.0) {
                return Err(Error::Input {
                    what: "scene tokens".into(),
                    reason: format!(
                        "sample {i}: the last column must be 1 for the real tokens, which come first,                          and 0 for the padding after them"
                    ),
                });
            }
            valid.push(1 + real);
        }
        let features = rows.narrow(2, 0, self.features)?;
        let (up, down) = &self.embed;
        let tokens = linear(&linear_relu(&features, up)?, down)?;
        let ego = linear(status, &self.ego)?.unsqueeze(1)?;
        let mut x = Tensor::cat(&[&ego, &tokens], 1)?;
        for layer in &self.layers {
            x = layer.forward(&x, Some(&valid))?;
        }
        Ok((x, valid))
    }
}

/// The policy logits and the scoring-head logits of a batch.
#[derive(Debug)]
pub struct Outputs {
    /// (B, N): one logit per vocabulary entry; π = softmax over N.
    pub policy: Tensor,
    /// (B, N, 8): the scoring heads' logits in [`SCORE_HEADS`] order.
    pub scores: Tensor,
}

/// Whether a model's weights are trained (candle `Var`s, gradients tracked) or constant (inference: no
/// autograd graph, the vocabulary tokens computed once).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// Trainable.
    Trainable,
    /// Constant.
    Constant,
}

/// One of the best candidates of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanCandidate {
    /// The vocabulary row.
    pub index: usize,
    /// Its fused selection score ([`crate::select`]).
    pub score: f64,
    /// π(a | s): its policy probability.
    pub policy_probability: f64,
    /// σ of each scoring head's logit, in [`SCORE_HEADS`] order.
    pub probabilities: [f64; 8],
}

/// What the model chooses for one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The chosen vocabulary row (the best fused score).
    pub index: usize,
    /// Its 40 poses (x, y, heading) in the rear-axle frame at t0.
    pub trajectory: [[f32; 3]; 40],
    /// The `k` best candidates, best first (the chosen one first).
    pub top: Vec<PlanCandidate>,
}

/// The ZTRS scorer.
#[derive(Debug)]
pub struct Model {
    config: ModelConfig,
    device: Device,
    vocabulary: Vocabulary,
    vars: BTreeMap<String, Var>,
    tensors: BTreeMap<String, Tensor>,
    tokens: std::sync::OnceLock<Tensor>,
    features: Tensor,
    backbone: Option<Backbone>,
    scene: Option<SceneEncoder>,
    tokenizer: (Linear, Linear),
    encoder: Vec<EncoderLayer>,
    decoder: Vec<DecoderLayer>,
    status: Linear,
    policy: (Linear, Linear, Linear),
    score_hidden: Linear,
    score_out: (Tensor, Tensor),
    /// (8, 8h): 1 where column k belongs to head row j (k / h = j).
    score_mask: Tensor,
}

impl Model {
    /// A model of `config` scoring `vocabulary` (whose length must be `config.vocab_size`), with weights
    /// drawn from `seed`.
    ///
    /// # Errors
    /// [`Error::Config`] for an invalid config or a vocabulary of another size; candle errors.
    pub fn new(
        config: &ModelConfig,
        vocabulary: &Vocabulary,
        seed: u64,
        device: &Device,
    ) -> Result<Self> {
        Self::build(config, vocabulary, ParamStore::new(seed, device), device)
    }

    /// A model of `config` with the tensors of `loaded` (checkpoint order does not matter; every tensor
    /// must be there, of the shape the config gives, and none more).
    pub(crate) fn from_tensors(
        config: &ModelConfig,
        vocabulary: &Vocabulary,
        loaded: BTreeMap<String, Tensor>,
        weights: Weights,
        device: &Device,
    ) -> Result<Self> {
        let store = ParamStore::from_loaded(loaded, weights == Weights::Trainable, device);
        Self::build(config, vocabulary, store, device)
    }

    fn build(
        config: &ModelConfig,
        vocabulary: &Vocabulary,
        mut p: ParamStore,
        device: &Device,
    ) -> Result<Self> {
        config.validate(std::path::Path::new("model config"))?;
        if vocabulary.len() != config.vocab_size {
            return Err(Error::Config {
                path: "model config".into(),
                field: "model.vocab_size".into(),
                reason: format!(
                    "{} but the vocabulary has {} entries",
                    config.vocab_size,
                    vocabulary.len()
                ),
            });
        }
        let c = config;
        let d = c.d_model;
        // Backbone or scene encoder (the weights drawn in the order of earlier checkpoints).
        let (backbone, scene) = match (&c.backbone, &c.scene) {
            (Some(b), _) => (Some(Self::backbone(&mut p, c, b)?), None),
            (None, Some(scene)) => (None, Some(SceneEncoder::new(&mut p, c, scene)?)),
            (None, None) => {
                return Err(Error::Config {
                    path: "model config".into(),
                    field: "model.backbone".into(),
                    reason: "neither a backbone nor a scene input".into(),
                });
            }
        };
        // Trajectory tokens.
        let tokenizer = (
            p.linear("tokenizer.up", FEATURES, c.tokenizer_hidden, true)?,
            p.linear("tokenizer.down", c.tokenizer_hidden, d, true)?,
        );
        let mut encoder = Vec::new();
        for i in 0..c.encoder_layers {
            let name = format!("encoder{i}");
            encoder.push(EncoderLayer::new(&mut p, &name, c)?);
        }
        let mut decoder = Vec::new();
        for i in 0..c.decoder_layers {
            let name = format!("decoder{i}");
            let self_attention = if c.decoder_self_attention {
                Some((
                    Attention::new(&mut p, &format!("{name}.self_attention"), d, c.heads, true)?,
                    p.layer_norm(&format!("{name}.ln1"), d)?,
                ))
            } else {
                None
            };
            decoder.push(DecoderLayer {
                self_attention,
                cross: Attention::new(
                    &mut p,
                    &format!("{name}.cross_attention"),
                    d,
                    c.heads,
                    true,
                )?,
                ln2: p.layer_norm(&format!("{name}.ln2"), d)?,
                ffn: FeedForward::new(&mut p, &format!("{name}.ffn"), d, c.ffn_dim)?,
                ln3: p.layer_norm(&format!("{name}.ln3"), d)?,
            });
        }
        let status = p.linear("status", STATUS_DIM, d, true)?;
        let h = c.head_hidden;
        let policy = (
            p.linear("policy.0", d, h, true)?,
            p.linear("policy.1", h, h, true)?,
            p.linear("policy.2", h, 1, true)?,
        );
        let score_hidden = p.linear("scores.hidden", d, SCORE_HEADS.len() * h, true)?;
        let bound = 1.0 / (h as f64).sqrt();
        let score_out = (
            p.uniform("scores.out.weight", &[SCORE_HEADS.len(), h], bound)?,
            p.uniform("scores.out.bias", &[SCORE_HEADS.len()], bound)?,
        );
        let features = Tensor::from_vec(
            vocabulary_features(vocabulary),
            (vocabulary.len(), FEATURES),
            device,
        )?;
        let heads = SCORE_HEADS.len();
        let mask: Vec<f32> = (0..heads * heads * h)
            .map(|i| f32::from(u8::from((i % (heads * h)) / h == i / (heads * h))))
            .collect();
        let score_mask = Tensor::from_vec(mask, (heads, heads * h), device)?;
        let (vars, tensors) = p.finish()?;
        Ok(Model {
            config: c.clone(),
            device: device.clone(),
            vocabulary: vocabulary.clone(),
            vars,
            tensors,
            tokens: std::sync::OnceLock::new(),
            features,
            backbone,
            scene,
            tokenizer,
            encoder,
            decoder,
            status,
            policy,
            score_hidden,
            score_out,
            score_mask,
        })
    }

    /// The CNN's weights (drawn first, as in every checkpoint before the scene input).
    fn backbone(
        p: &mut ParamStore,
        c: &ModelConfig,
        b: &crate::BackboneConfig,
    ) -> Result<Backbone> {
        let d = c.d_model;
        let stem = Conv::new(p.conv(
            "backbone.stem",
            c.input.channels.unwrap_or(0),
            b.stem_channels,
            3,
            2,
            1,
        )?)?;
        let mut blocks = Vec::new();
        let mut channels = b.stem_channels;
        for (s, (&out, &n)) in b.stage_channels.iter().zip(&b.blocks_per_stage).enumerate() {
            for k in 0..n {
                let stride = if s > 0 && k == 0 { 2 } else { 1 };
                let name = format!("backbone.stage{s}.block{k}");
                let shortcut = if stride != 1 || channels != out {
                    Some(Conv::new(p.conv(
                        &format!("{name}.shortcut"),
                        channels,
                        out,
                        1,
                        stride,
                        0,
                    )?)?)
                } else {
                    None
                };
                blocks.push(Block {
                    c1: Conv::new(p.conv(
                        &format!("{name}.conv1"),
                        channels,
                        out,
                        3,
                        stride,
                        1,
                    )?)?,
                    c2: Conv::new(p.conv(&format!("{name}.conv2"), out, out, 3, 1, 1)?)?,
                    shortcut,
                });
                channels = out;
            }
        }
        let stride = b.stride();
        let pool = (
            c.input.height.unwrap_or(0).div_ceil(stride) / b.token_rows,
            c.input.width.unwrap_or(0).div_ceil(stride) / b.token_cols,
        );
        let project = Conv::new(p.conv("backbone.project", channels, d, 1, 1, 0)?)?;
        let position = p.embedding("backbone.position", c.image_tokens(), d)?;
        Ok(Backbone {
            stem,
            blocks,
            pool,
            tokens: (b.token_rows, b.token_cols),
            project,
            position,
        })
    }

    /// A copy of this model with constant weights (the current values, detached): what a trainer runs its
    /// no-gradient passes and its validation on. Its outputs equal this model's, bit for bit.
    ///
    /// # Errors
    /// candle errors.
    pub fn to_constant(&self) -> Result<Model> {
        self.with_vocabulary(&self.vocabulary)
    }

    /// A constant-weight copy that scores `vocabulary` instead (`vocab_size` set to its length): the
    /// weights do not depend on N, so a model trained on one vocabulary can infer on another, as the
    /// reference trains on 16384 entries and infers on 8192 (../shared/specs/ztrs-model.md 3).
    ///
    /// # Errors
    /// candle errors.
    pub fn with_vocabulary(&self, vocabulary: &Vocabulary) -> Result<Model> {
        let loaded = self
            .tensors
            .iter()
            .map(|(name, t)| Ok((name.clone(), t.detach().copy()?)))
            .collect::<Result<BTreeMap<_, _>>>()?;
        let mut config = self.config.clone();
        config.vocab_size = vocabulary.len();
        Model::from_tensors(&config, vocabulary, loaded, Weights::Constant, &self.device)
    }

    /// The configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// The device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Every trainable tensor, by name (empty for constant weights).
    pub fn vars(&self) -> &BTreeMap<String, Var> {
        &self.vars
    }

    /// Every weight, by name (trainable or constant).
    pub fn tensors(&self) -> &BTreeMap<String, Tensor> {
        &self.tensors
    }

    /// The vocabulary it scores.
    pub fn vocabulary(&self) -> &Vocabulary {
        &self.vocabulary
    }

    /// Whether the weights are trainable.
    pub fn weights(&self) -> Weights {
        if self.vars.is_empty() {
            Weights::Constant
        } else {
            Weights::Trainable
        }
    }

    /// The vocabulary's tokens (1, N, d): they depend on the weights only, so compute them once per
    /// batch (or once at inference) and pass them to [`Model::forward_with_tokens`].
    ///
    /// # Errors
    /// candle errors.
    pub fn vocabulary_tokens(&self) -> Result<Tensor> {
        let (up, down) = &self.tokenizer;
        let mut x = linear(&linear_relu(&self.features, up)?, down)?.unsqueeze(0)?;
        for layer in &self.encoder {
            x = layer.forward(&x, None)?;
        }
        Ok(x)
    }

    /// The logits for a batch: `image` (B, C, H, W) in [0, 1], `status` (B, 8).
    ///
    /// # Errors
    /// [`Error::Input`] for tensors of the wrong shape; candle errors.
    /// With constant weights the vocabulary tokens are computed once and kept.
    pub fn forward(&self, image: &Tensor, status: &Tensor) -> Result<Outputs> {
        if self.weights() == Weights::Constant {
            if self.tokens.get().is_none() {
                let _ = self.tokens.set(self.vocabulary_tokens()?);
            }
            if let Some(tokens) = self.tokens.get() {
                return self.forward_with_tokens(tokens, image, status);
            }
        }
        self.forward_with_tokens(&self.vocabulary_tokens()?, image, status)
    }

    /// The plan for one sample (`image` (1, C, H, W), `status` (1, 8)): the reference's selection over
    /// the vocabulary ([`crate::select`]) and its `k` best candidates.
    ///
    /// # Errors
    /// [`Error::Input`] for a batch other than 1 or non-finite logits; as [`Model::forward`].
    pub fn plan(&self, image: &Tensor, status: &Tensor, k: usize) -> Result<Plan> {
        if image.dims().first() != Some(&1) {
            return Err(Error::Input {
                what: "image".into(),
                reason: format!("{:?}: plan takes a batch of 1", image.dims()),
            });
        }
        let out = self.forward(image, status)?;
        let (policy, scores) = sample_logits(&out, 0)?;
        let best = crate::select::select(&head_logits(&policy, &scores), k)?;
        let max = policy.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let z: f64 = policy.iter().map(|&v| f64::from(v - max).exp()).sum();
        let sigmoid = |x: f32| 1.0 / (1.0 + (-f64::from(x)).exp());
        let top: Vec<PlanCandidate> = best
            .iter()
            .map(|c| PlanCandidate {
                index: c.index,
                score: c.score,
                policy_probability: f64::from(policy[c.index] - max).exp() / z,
                probabilities: std::array::from_fn(|h| sigmoid(scores[h][c.index])),
            })
            .collect();
        let index = top.first().map_or(0, |c| c.index);
        let trajectory = self.vocabulary.trajectories()[index];
        Ok(Plan {
            index,
            trajectory,
            top,
        })
    }

    /// The reference's choice (the best fused score, [`crate::select`]) for every sample of a batch's
    /// outputs: what the trainer takes as a_{t−1} from its no-gradient pass on the previous frames.
    ///
    /// # Errors
    /// [`Error::Input`] for non-finite logits; candle errors.
    pub fn choose(outputs: &Outputs) -> Result<Vec<usize>> {
        Self::choose_by(outputs, Selection::Fused)
    }

    /// Every sample's choice under `selection` ([`Selection::Fused`] is [`Model::choose`]).
    ///
    /// # Errors
    /// [`Error::Input`] for non-finite logits; candle errors.
    pub fn choose_by(outputs: &Outputs, selection: Selection) -> Result<Vec<usize>> {
        let b = outputs.policy.dim(0)?;
        (0..b)
            .map(|i| {
                let (policy, scores) = sample_logits(outputs, i)?;
                match selection {
                    Selection::Fused => {
                        let best = crate::select::select(&head_logits(&policy, &scores), 1)?;
                        Ok(best.first().map_or(0, |c| c.index))
                    }
                    Selection::Policy => {
                        if let Some(bad) = policy.iter().position(|v| !v.is_finite()) {
                            return Err(Error::Input {
                                what: "policy logits".into(),
                                reason: format!("entry {bad} of sample {i} is {}", policy[bad]),
                            });
                        }
                        // The largest logit, the first on a tie.
                        Ok(policy
                            .iter()
                            .enumerate()
                            .fold((0, f32::NEG_INFINITY), |(bi, bv), (k, &v)| {
                                if v > bv { (k, v) } else { (bi, bv) }
                            })
                            .0)
                    }
                }
            })
            .collect()
    }

    /// [`Model::forward`] with the vocabulary tokens of [`Model::vocabulary_tokens`].
    ///
    /// # Errors
    /// As [`Model::forward`].
    pub fn forward_with_tokens(
        &self,
        tokens: &Tensor,
        image: &Tensor,
        status: &Tensor,
    ) -> Result<Outputs> {
        let c = &self.config;
        let (b, ch, hh, ww) = image.dims4()?;
        let [ci, hi, wi] = c.input_shape();
        if (ch, hh, ww) != (ci, hi, wi) {
            return Err(Error::Input {
                what: "image".into(),
                reason: format!("({b}, {ch}, {hh}, {ww}); the config takes (B, {ci}, {hi}, {wi})"),
            });
        }
        if status.dims() != [b, STATUS_DIM] {
            return Err(Error::Input {
                what: "status".into(),
                reason: format!("{:?}; expected ({b}, {STATUS_DIM})", status.dims()),
            });
        }
        let n = c.vocab_size;
        let d = c.d_model;
        let (memory, valid) = match (&self.backbone, &self.scene) {
            (Some(backbone), _) => (backbone.forward(image)?, None),
            (None, Some(scene)) => {
                let (memory, valid) = scene.forward(image, status)?;
                (memory, Some(valid))
            }
            (None, None) => {
                return Err(Error::Input {
                    what: "image".into(),
                    reason: "the model has neither a backbone nor a scene encoder".into(),
                });
            }
        };
        let before = c
            .status
            .as_ref()
            .is_some_and(|s| s.enters == crate::StatusEntry::BeforeDecoder);
        let status_token = linear(status, &self.status)?.unsqueeze(1)?;
        let mut x = tokens.broadcast_as((b, n, d))?.contiguous()?;
        if before {
            x = x.broadcast_add(&status_token)?;
        }
        for layer in &self.decoder {
            x = layer.forward(&x, &memory, valid.as_deref())?;
        }
        let x = if before {
            x
        } else {
            x.broadcast_add(&status_token)?
        };
        let (p0, p1, p2) = &self.policy;
        let policy = linear(&linear_relu(&linear_relu(&x, p0)?, p1)?, p2)?.squeeze(D::Minus1)?;
        // The 8 heads' second layers as one matmul with a block-diagonal (8, 8h) weight: row j holds
        // head j's weights in its own h columns.
        let hidden = linear_relu(&x, &self.score_hidden)?;
        let (w, bias) = &self.score_out;
        let block_diagonal = self
            .score_mask
            .broadcast_mul(&w.flatten_all()?.unsqueeze(0)?)?;
        let scores = ops::linear(&hidden, &block_diagonal, Some(bias))?;
        Ok(Outputs { policy, scores })
    }
}

/// Sample `b`'s policy logits (N) and its 8 heads' logits as rows of N ([`SCORE_HEADS`] order).
fn sample_logits(outputs: &Outputs, b: usize) -> Result<(Vec<f32>, Vec<Vec<f32>>)> {
    let policy: Vec<f32> = outputs.policy.get(b)?.to_vec1()?;
    let scores: Vec<Vec<f32>> = outputs.scores.get(b)?.t()?.contiguous()?.to_vec2()?;
    Ok((policy, scores))
}

/// How a plan is picked from a forward pass's logits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Selection {
    /// The reference's fusion of the policy and the scoring heads ([`crate::select`]).
    #[default]
    Fused,
    /// The policy head alone (its largest logit): what the policy-learning method taught, without the
    /// scoring heads every method trains alike.
    Policy,
}

/// The selection's view of one sample's logits.
fn head_logits<'a>(policy: &'a [f32], scores: &'a [Vec<f32>]) -> crate::select::HeadLogits<'a> {
    let head = |name: &str| -> &'a [f32] {
        let i = SCORE_HEADS.iter().position(|h| *h == name).unwrap_or(0);
        &scores[i]
    };
    crate::select::HeadLogits {
        policy,
        nc: head("nc"),
        dac: head("dac"),
        ddc: head("ddc"),
        tlc: head("tlc"),
        ttc: head("ttc"),
        ep: head("ep"),
        lk: head("lk"),
    }
}

#[cfg(test)]
#[path = "net_tests.rs"]
mod tests;
