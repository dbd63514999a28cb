//! The reward-table file format (version 1): the fixed prefix, the JSON header, the block checksum
//! table, the per-scene block layout and the encodings of every column. docs/reward-table.md is the
//! prose version of this module.
//!
//! ```text
//! prefix (72 bytes, little-endian):
//!   magic "ZTRSRWD1" | format version u32 | reserved u32 (0) | header length u64 | blocks u64 |
//!   data offset u64 | blake3(prefix[0..40] ‖ header ‖ checksum table) 32 bytes
//! header: JSON (field order fixed, no whitespace): metrics and encodings, comfort layout, vocabulary
//!   hash and length, dataset hash, metric config and its hash, every scene id, the shard (if any)
//! checksum table (at prefix + header, padded to 64): blake3 of every block, 32 bytes each
//! blocks (from the data offset, a multiple of 4096): one per scene, in scene order, each `block_len`
//!   bytes (a multiple of 64); inside, every array starts at a multiple of 64 (see [`BlockLayout`]).
//! ```
//!
//! What this module does not do: score (that is [`crate::compute`]), touch files (that is
//! [`crate::table`] and [`mod@crate::precompute`]).

use crate::error::{Error, Result};
use half::f16;
use serde::{Deserialize, Serialize};
use std::path::Path;
use ztrs_epdms::SubScore;
use ztrs_epdms::comfort::EC_SAMPLES;

/// The first 8 bytes of every reward table.
pub const MAGIC: [u8; 8] = *b"ZTRSRWD1";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The `format` field of the JSON header.
pub const FORMAT_NAME: &str = "ztrs-reward-table";
/// Length of the fixed prefix.
pub const PREFIX_LEN: usize = 72;
/// Every array of a block, and every block, starts at a multiple of this.
pub const ALIGN: usize = 64;
/// The first block starts at a multiple of this (a page).
pub const DATA_ALIGN: usize = 4096;
/// Bytes of one block checksum (blake3).
pub const CHECKSUM_LEN: usize = 32;
/// Comfort samples stored per entry: the current frame's steps 0 … 35, all that EC reads of it.
pub const COMFORT_SAMPLES: usize = EC_SAMPLES;
/// The four EC features, in storage order (the fields of `ztrs_epdms::comfort::ComfortSeries`).
pub const COMFORT_FEATURES: [&str; 4] = ["acceleration", "jerk", "yaw_rate", "yaw_accel"];
/// Bytes of the per-scene record (reference and human rows).
pub const RECORD_LEN: usize = 64;
/// Bytes of one row inside the record.
const ROW_LEN: usize = 24;
/// Fixed-point scale of [`ComfortEncoding::FixedI32`]: units of 1e−7 (the features are rounded to 8
/// decimals; a 1e−8 unit would be lossless but caps |x| at 21.47, which yaw accelerations exceed).
pub const COMFORT_FIXED_SCALE: f64 = 1e7;
/// Largest absolute error of [`ComfortEncoding::FixedI32`]: half a unit.
pub const COMFORT_FIXED_MAX_ERROR: f64 = 0.5 / COMFORT_FIXED_SCALE;

/// A column of the table, in storage order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// No at-fault collision {0, 0.5, 1}.
    Nc,
    /// Drivable area compliance {0, 1}.
    Dac,
    /// Driving direction compliance {0, 0.5, 1}.
    Ddc,
    /// Traffic light compliance {0, 1}.
    Tlc,
    /// Ego progress, reward mode, [0, 1].
    Ep,
    /// Time to collision within bound {0, 1}.
    Ttc,
    /// Lane keeping {0, 1}.
    Lk,
    /// History comfort {0, 1}.
    Hc,
    /// The reward: `pdm_score` (EC excluded) after the human filter, [0, 1].
    Reward,
}

/// Every column, in storage order.
pub const METRICS: [Metric; 9] = [
    Metric::Nc,
    Metric::Dac,
    Metric::Ddc,
    Metric::Tlc,
    Metric::Ep,
    Metric::Ttc,
    Metric::Lk,
    Metric::Hc,
    Metric::Reward,
];

/// The discrete columns (stored as u8 codes), in storage order.
pub const DISCRETE: [Metric; 7] = [
    Metric::Nc,
    Metric::Dac,
    Metric::Ddc,
    Metric::Tlc,
    Metric::Ttc,
    Metric::Lk,
    Metric::Hc,
];

/// Maximum absolute error of the f32 columns for values in [0, 1]: half an ulp of 1 (2⁻²⁴ · ½).
pub const F32_MAX_ERROR: f64 = 5.960_464_477_539_063e-8 / 2.0;

impl Metric {
    /// The EPDMS sub-metric this column holds, `None` for the reward.
    pub fn sub_score(self) -> Option<SubScore> {
        Some(match self {
            Metric::Nc => SubScore::Nc,
            Metric::Dac => SubScore::Dac,
            Metric::Ddc => SubScore::Ddc,
            Metric::Tlc => SubScore::Tlc,
            Metric::Ep => SubScore::Ep,
            Metric::Ttc => SubScore::Ttc,
            Metric::Lk => SubScore::Lk,
            Metric::Hc => SubScore::Hc,
            Metric::Reward => return None,
        })
    }

    /// The NAVSIM column name ([`SubScore::navsim_name`], `pdm_score` for the reward).
    pub fn name(self) -> &'static str {
        self.sub_score().map_or("pdm_score", SubScore::navsim_name)
    }

    /// The position among [`DISCRETE`], `None` for EP and the reward.
    pub fn discrete_index(self) -> Option<usize> {
        DISCRETE.iter().position(|&m| m == self)
    }

    fn column_info(self) -> ColumnInfo {
        let (encoding, max_abs_error) = match self.discrete_index() {
            Some(_) => ("u8 code = 2·value (0, 1, 2)", 0.0),
            None => ("f32", F32_MAX_ERROR),
        };
        ColumnInfo {
            name: self.name().into(),
            encoding: encoding.into(),
            max_abs_error,
        }
    }
}

/// How the comfort series are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComfortEncoding {
    /// i32 in units of 1e−7: absolute error ≤ 5e−8, range ±214.7; 4 bytes.
    FixedI32,
    /// IEEE half precision: relative error ≤ 2⁻¹¹; 2 bytes.
    F16,
    /// A 4-bit predictive code with a stored error bound, 25 bytes per feature (100 per entry); EC
    /// verdicts stay exact through [`crate::compact::verdict`] and a recompute of the undecided entries.
    Compact,
}

impl ComfortEncoding {
    /// Bytes of one feature of one entry (its 36 samples, or their code).
    pub fn feature_bytes(self) -> usize {
        match self {
            ComfortEncoding::FixedI32 => 4 * COMFORT_SAMPLES,
            ComfortEncoding::F16 => 2 * COMFORT_SAMPLES,
            ComfortEncoding::Compact => crate::compact::FEATURE_BYTES,
        }
    }

    /// The name used in configuration files and the header.
    pub fn name(self) -> &'static str {
        match self {
            ComfortEncoding::FixedI32 => "fixed_i32",
            ComfortEncoding::F16 => "f16",
            ComfortEncoding::Compact => "compact",
        }
    }

    /// Parses [`ComfortEncoding::name`].
    ///
    /// # Errors
    /// [`Error::Argument`] for another name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "fixed_i32" => Ok(ComfortEncoding::FixedI32),
            "f16" => Ok(ComfortEncoding::F16),
            "compact" => Ok(ComfortEncoding::Compact),
            other => Err(Error::Argument {
                field: "comfort_encoding".into(),
                reason: format!("`{other}`: expected `fixed_i32`, `f16` or `compact`"),
            }),
        }
    }
}

/// One column as the header describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnInfo {
    /// NAVSIM's name.
    pub name: String,
    /// How it is stored.
    pub encoding: String,
    /// The largest absolute error the encoding introduces.
    pub max_abs_error: f64,
}

/// The comfort part of the header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComfortInfo {
    /// The features, in storage order ([`COMFORT_FEATURES`]).
    pub features: Vec<String>,
    /// The first stored step of the 41-step series.
    pub first_sample: usize,
    /// Stored steps per entry.
    pub samples: usize,
    /// The encoding.
    pub encoding: ComfortEncoding,
    /// Value of one stored unit (`fixed_i32`: 1e−7; `f16`: 0, floating point).
    pub unit: f64,
}

/// Which part of the scenes a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardInfo {
    /// 0-based shard index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
    /// The first scene (index into `scene_ids`) of this shard.
    pub first_scene: usize,
    /// Scenes in this shard.
    pub scenes: usize,
}

/// The JSON header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// [`FORMAT_NAME`].
    pub format: String,
    /// The columns ([`METRICS`] order).
    pub metrics: Vec<ColumnInfo>,
    /// The comfort series.
    pub comfort: ComfortInfo,
    /// `Vocabulary::content_hash` of the vocabulary.
    pub vocabulary_hash: String,
    /// Entries per scene.
    pub vocabulary_len: usize,
    /// `Dataset::content_hash` of the dataset.
    pub dataset_hash: String,
    /// What the scores mean ([`crate::compute::metric_config`]).
    pub metric_config: String,
    /// blake3 of `metric_config`.
    pub metric_config_hash: String,
    /// Every scene id of the dataset, in order (a shard holds a range of them).
    pub scene_ids: Vec<String>,
    /// `None` for a whole table.
    pub shard: Option<ShardInfo>,
}

impl Header {
    /// The columns this format version stores.
    pub fn expected_metrics() -> Vec<ColumnInfo> {
        METRICS.iter().map(|m| m.column_info()).collect()
    }

    /// The comfort description for `encoding`.
    pub fn comfort_info(encoding: ComfortEncoding) -> ComfortInfo {
        ComfortInfo {
            features: COMFORT_FEATURES.iter().map(|f| (*f).to_string()).collect(),
            first_sample: 0,
            samples: COMFORT_SAMPLES,
            encoding,
            unit: match encoding {
                ComfortEncoding::FixedI32 => 1.0 / COMFORT_FIXED_SCALE,
                ComfortEncoding::F16 | ComfortEncoding::Compact => 0.0,
            },
        }
    }

    /// The range of scene indices whose blocks the file holds.
    pub fn block_range(&self) -> std::ops::Range<usize> {
        match self.shard {
            Some(s) => s.first_scene..s.first_scene + s.scenes,
            None => 0..self.scene_ids.len(),
        }
    }

    /// Checks the fields this build must understand; `path` is for messages.
    ///
    /// # Errors
    /// [`Error::Format`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let fail = |field: &str, reason: String| Error::Format {
            path: path.to_path_buf(),
            field: field.into(),
            reason,
        };
        if self.format != FORMAT_NAME {
            return Err(fail(
                "format",
                format!("`{}`, expected `{FORMAT_NAME}`", self.format),
            ));
        }
        if self.metrics != Header::expected_metrics() {
            return Err(fail(
                "metrics",
                "the column list or encodings differ from this build's".into(),
            ));
        }
        if self.comfort != Header::comfort_info(self.comfort.encoding) {
            return Err(fail(
                "comfort",
                "the comfort layout differs from this build's".into(),
            ));
        }
        if self.vocabulary_len == 0 {
            return Err(fail("vocabulary_len", "0".into()));
        }
        let range = self.block_range();
        if range.end > self.scene_ids.len() {
            return Err(fail(
                "shard",
                format!(
                    "scenes {range:?} outside the {} scene ids",
                    self.scene_ids.len()
                ),
            ));
        }
        if let Some(s) = self.shard
            && (s.count == 0 || s.index >= s.count)
        {
            return Err(fail("shard", format!("index {} of {}", s.index, s.count)));
        }
        Ok(())
    }

    /// The header's JSON bytes (deterministic: fixed field order, no whitespace).
    ///
    /// # Errors
    /// [`Error::Format`] if serialisation fails (it does not for valid headers).
    pub fn to_bytes(&self, path: &Path) -> Result<Vec<u8>> {
        serde_json::to_vec(self).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            field: "header".into(),
            reason: e.to_string(),
        })
    }
}

/// `x` rounded up to a multiple of `to`.
pub const fn align_up(x: usize, to: usize) -> usize {
    x.div_ceil(to) * to
}

/// Byte offsets of the arrays inside one scene block.
///
/// | offset | content |
/// |---|---|
/// | 0 | record: reference (PDM-Closed) row and recorded-future row, [`RECORD_LEN`] bytes |
/// | `codes[i]` | discrete column [`DISCRETE`]`[i]`: N × u8 |
/// | `ep`, `reward` | N × f32 |
/// | `comfort[f]` | feature f: N × [`COMFORT_SAMPLES`] samples, entry-major |
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlockLayout {
    /// Entries (vocabulary length).
    pub n: usize,
    /// The comfort encoding.
    pub comfort_encoding: ComfortEncoding,
    /// Offsets of the discrete columns.
    pub codes: [usize; 7],
    /// Offset of EP.
    pub ep: usize,
    /// Offset of the reward.
    pub reward: usize,
    /// Offsets of the four comfort features.
    pub comfort: [usize; 4],
    /// Bytes of the block (a multiple of [`ALIGN`]).
    pub len: usize,
}

impl BlockLayout {
    /// The layout for `n` entries.
    pub fn new(n: usize, comfort_encoding: ComfortEncoding) -> Self {
        let mut at = RECORD_LEN;
        let mut take = |bytes: usize| {
            let offset = at;
            at = align_up(at + bytes, ALIGN);
            offset
        };
        let codes = std::array::from_fn(|_| take(n));
        let ep = take(4 * n);
        let reward = take(4 * n);
        let comfort_bytes = n * comfort_encoding.feature_bytes();
        let comfort = std::array::from_fn(|_| take(comfort_bytes));
        BlockLayout {
            n,
            comfort_encoding,
            codes,
            ep,
            reward,
            comfort,
            len: at,
        }
    }

    /// Bytes of one comfort feature array.
    pub fn comfort_bytes(&self) -> usize {
        self.n * self.comfort_encoding.feature_bytes()
    }
}

/// Where the parts of a file lie, from the header length and the number of blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileLayout {
    /// Offset of the checksum table.
    pub table: usize,
    /// Offset of the first block.
    pub data: usize,
    /// Bytes per block.
    pub block_len: usize,
    /// Blocks in the file.
    pub blocks: usize,
    /// Total file length.
    pub len: usize,
}

impl FileLayout {
    /// The layout of a file whose header has `header_len` bytes.
    pub fn new(header_len: usize, blocks: usize, block_len: usize) -> Self {
        let table = align_up(PREFIX_LEN + header_len, ALIGN);
        let data = align_up(table + blocks * CHECKSUM_LEN, DATA_ALIGN);
        FileLayout {
            table,
            data,
            block_len,
            blocks,
            len: data + blocks * block_len,
        }
    }

    /// Offset of block `i`.
    pub fn block(&self, i: usize) -> usize {
        self.data + i * self.block_len
    }
}

/// The prefix + header + checksum table of a file (everything before the first block, padded).
pub fn encode_head(header_json: &[u8], layout: &FileLayout, checksums: &[[u8; 32]]) -> Vec<u8> {
    let mut head = vec![0u8; layout.data];
    head[..8].copy_from_slice(&MAGIC);
    head[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    head[16..24].copy_from_slice(&(header_json.len() as u64).to_le_bytes());
    head[24..32].copy_from_slice(&(layout.blocks as u64).to_le_bytes());
    head[32..40].copy_from_slice(&(layout.data as u64).to_le_bytes());
    head[PREFIX_LEN..PREFIX_LEN + header_json.len()].copy_from_slice(header_json);
    for (i, c) in checksums.iter().enumerate() {
        let at = layout.table + i * CHECKSUM_LEN;
        head[at..at + CHECKSUM_LEN].copy_from_slice(c);
    }
    let digest = head_digest(&head[..40], header_json, checksums);
    head[40..PREFIX_LEN].copy_from_slice(&digest);
    head
}

/// blake3 of the prefix fields, the header and the checksum table.
pub fn head_digest(prefix: &[u8], header_json: &[u8], checksums: &[[u8; 32]]) -> [u8; 32] {
    let mut hasher = blake3::Hasher::new();
    let _ = hasher.update(prefix);
    let _ = hasher.update(header_json);
    for c in checksums {
        let _ = hasher.update(c);
    }
    *hasher.finalize().as_bytes()
}

/// The scores of one vocabulary entry (values as the metric gives them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EntryScores {
    /// Values in [`METRICS`] order.
    pub values: [f64; 9],
}

impl EntryScores {
    /// The value of `metric`.
    pub fn get(&self, metric: Metric) -> f64 {
        self.values[metric as usize]
    }
}

/// A per-scene row (PDM-Closed reference or recorded future) with its raw progress and multiplier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowRecord {
    /// The scores (EP and reward as f32-rounded values after decoding).
    pub scores: EntryScores,
    /// Raw progress, metres.
    pub progress_raw: f64,
    /// NC·DAC·DDC·TLC.
    pub multiplier: f64,
}

/// The per-scene record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneRecord {
    /// The PDM-Closed reference plan scored as proposal 0 (EP against itself; no human filter).
    pub reference: RowRecord,
    /// The ego's recorded future scored as a proposal (reward mode, history, EP against the reference;
    /// no human filter), if the scene has one.
    pub human: Option<RowRecord>,
}

/// Everything one block stores, before encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneScores {
    /// The record.
    pub record: SceneRecord,
    /// One per vocabulary entry.
    pub entries: Vec<EntryScores>,
    /// One per vocabulary entry: the four features (in [`COMFORT_FEATURES`] order), steps 0 … 35.
    pub comfort: Vec<[[f64; COMFORT_SAMPLES]; 4]>,
}

/// The u8 code of a discrete value.
fn discrete_code(value: f64) -> Option<u8> {
    if value == 0.0 {
        Some(0)
    } else if value == 0.5 {
        Some(1)
    } else if value == 1.0 {
        Some(2)
    } else {
        None
    }
}

/// The value of a u8 code (codes above 2 are never written; they decode to NaN).
pub fn decode_code(code: u8) -> f64 {
    match code {
        0 => 0.0,
        1 => 0.5,
        2 => 1.0,
        _ => f64::NAN,
    }
}

/// Encodes one comfort sample as fixed point; `None` outside the i32 range or for NaN.
pub fn encode_fixed(x: f64) -> Option<i32> {
    let k = (x * COMFORT_FIXED_SCALE).round();
    if k.is_finite() && k >= f64::from(i32::MIN) && k <= f64::from(i32::MAX) {
        Some(k as i32)
    } else {
        None
    }
}

/// Decodes a fixed-point comfort sample (within [`COMFORT_FIXED_MAX_ERROR`] of the encoded value).
pub fn decode_fixed(k: i32) -> f64 {
    f64::from(k) / COMFORT_FIXED_SCALE
}

fn encode_row(row: &RowRecord, present: bool, out: &mut [u8], scene_id: &str) -> Result<()> {
    for (i, m) in DISCRETE.iter().enumerate() {
        out[i] = if present {
            code_or_error(row.scores.get(*m), scene_id, m.name())?
        } else {
            0
        };
    }
    out[7] = u8::from(present);
    for (k, v) in [
        row.scores.get(Metric::Ep),
        row.scores.get(Metric::Reward),
        row.progress_raw,
        row.multiplier,
    ]
    .iter()
    .enumerate()
    {
        if present && !v.is_finite() {
            return Err(Error::Scene {
                scene_id: scene_id.into(),
                field: ["ep", "pdm_score", "progress_raw", "multiplier"][k].into(),
                reason: format!("{v} in a record row is not finite"),
            });
        }
        let v = if present { *v as f32 } else { 0.0 };
        out[8 + 4 * k..12 + 4 * k].copy_from_slice(&v.to_le_bytes());
    }
    Ok(())
}

fn decode_row(bytes: &[u8]) -> (RowRecord, bool) {
    let f = |k: usize| {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[8 + 4 * k..12 + 4 * k]);
        f64::from(f32::from_le_bytes(b))
    };
    let mut values = [0.0; 9];
    for (i, m) in DISCRETE.iter().enumerate() {
        values[*m as usize] = decode_code(bytes[i]);
    }
    values[Metric::Ep as usize] = f(0);
    values[Metric::Reward as usize] = f(1);
    (
        RowRecord {
            scores: EntryScores { values },
            progress_raw: f(2),
            multiplier: f(3),
        },
        bytes[7] == 1,
    )
}

/// Decodes the record at the start of a block.
pub fn decode_record(block: &[u8]) -> SceneRecord {
    let (reference, _) = decode_row(&block[..ROW_LEN]);
    let (human, present) = decode_row(&block[ROW_LEN..2 * ROW_LEN]);
    SceneRecord {
        reference,
        human: present.then_some(human),
    }
}

fn code_or_error(value: f64, scene_id: &str, field: &str) -> Result<u8> {
    discrete_code(value).ok_or_else(|| Error::Scene {
        scene_id: scene_id.into(),
        field: field.into(),
        reason: format!("{value} is not 0, 0.5 or 1"),
    })
}

/// Writes one feature of one entry into `out` (`encoding.feature_bytes()` long); the failing step and
/// sample when one cannot be stored (the step is `None` for the compact code, which refuses a series).
fn encode_feature(
    encoding: ComfortEncoding,
    series: &[f64; COMFORT_SAMPLES],
    out: &mut [u8],
) -> std::result::Result<(), (Option<usize>, f64)> {
    match encoding {
        ComfortEncoding::Compact => {
            let code = crate::compact::encode_feature(series).ok_or_else(|| {
                let t = series.iter().position(|x| !x.is_finite());
                (t, t.map_or(f64::NAN, |t| series[t]))
            })?;
            out.copy_from_slice(&code);
        }
        ComfortEncoding::FixedI32 => {
            for (t, (&x, o)) in series.iter().zip(out.chunks_exact_mut(4)).enumerate() {
                o.copy_from_slice(&encode_fixed(x).ok_or((Some(t), x))?.to_le_bytes());
            }
        }
        ComfortEncoding::F16 => {
            for (t, (&x, o)) in series.iter().zip(out.chunks_exact_mut(2)).enumerate() {
                let v = f16::from_f64(x);
                if !v.is_finite() {
                    return Err((Some(t), x));
                }
                o.copy_from_slice(&v.to_bits().to_le_bytes());
            }
        }
    }
    Ok(())
}

/// Encodes one scene's scores into a block of `layout.len` bytes.
///
/// # Errors
/// [`Error::Scene`] if the entry count differs from the layout, a discrete value is not 0, 0.5 or 1, or a
/// comfort sample cannot be encoded (NaN, or outside the encoding's range).
pub fn encode_block(scores: &SceneScores, layout: &BlockLayout, scene_id: &str) -> Result<Vec<u8>> {
    let fail = |field: String, reason: String| Error::Scene {
        scene_id: scene_id.into(),
        field,
        reason,
    };
    if scores.entries.len() != layout.n || scores.comfort.len() != layout.n {
        return Err(fail(
            "entries".into(),
            format!(
                "{} scores and {} comfort series for a vocabulary of {}",
                scores.entries.len(),
                scores.comfort.len(),
                layout.n
            ),
        ));
    }
    let mut block = vec![0u8; layout.len];
    encode_row(
        &scores.record.reference,
        true,
        &mut block[..ROW_LEN],
        scene_id,
    )?;
    let no_human = RowRecord {
        scores: EntryScores { values: [0.0; 9] },
        progress_raw: 0.0,
        multiplier: 0.0,
    };
    encode_row(
        scores.record.human.as_ref().unwrap_or(&no_human),
        scores.record.human.is_some(),
        &mut block[ROW_LEN..2 * ROW_LEN],
        scene_id,
    )?;
    for (i, m) in DISCRETE.iter().enumerate() {
        let at = layout.codes[i];
        for (k, e) in scores.entries.iter().enumerate() {
            block[at + k] = code_or_error(e.get(*m), scene_id, &format!("{}[{k}]", m.name()))?;
        }
    }
    for (metric, at) in [(Metric::Ep, layout.ep), (Metric::Reward, layout.reward)] {
        for (k, e) in scores.entries.iter().enumerate() {
            let x = e.get(metric);
            if !(0.0..=1.0).contains(&x) {
                // NaN included: a score the metric could not compute is refused, not stored.
                return Err(fail(
                    format!("{}[{k}]", metric.name()),
                    format!("{x} is not a score in [0, 1]"),
                ));
            }
            let v = x as f32;
            block[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    let width = layout.comfort_encoding.feature_bytes();
    for (f, name) in COMFORT_FEATURES.iter().enumerate() {
        for (k, series) in scores.comfort.iter().enumerate() {
            let at = layout.comfort[f] + k * width;
            encode_feature(
                layout.comfort_encoding,
                &series[f],
                &mut block[at..at + width],
            )
            .map_err(|(t, x)| {
                let field = match t {
                    Some(t) => format!("comfort.{name}[{k}][{t}]"),
                    None => format!("comfort.{name}[{k}]"),
                };
                fail(
                    field,
                    format!(
                        "{x} cannot be stored as {} (choose another comfort encoding)",
                        layout.comfort_encoding.name()
                    ),
                )
            })?;
        }
    }
    Ok(block)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A score the metric could not compute (NaN, or outside [0, 1]) is refused, naming the field,
    /// instead of being stored.
    #[test]
    fn non_finite_scores_are_refused() {
        let ones = EntryScores { values: [1.0; 9] };
        let row = RowRecord {
            scores: ones,
            progress_raw: 3.0,
            multiplier: 1.0,
        };
        let good = SceneScores {
            record: SceneRecord {
                reference: row,
                human: None,
            },
            entries: vec![ones; 2],
            comfort: vec![[[0.0; COMFORT_SAMPLES]; 4]; 2],
        };
        let layout = BlockLayout::new(2, ComfortEncoding::FixedI32);
        assert!(encode_block(&good, &layout, "s").is_ok());
        let mut nan_ep = good.clone();
        nan_ep.entries[1].values[Metric::Ep as usize] = f64::NAN;
        let err = encode_block(&nan_ep, &layout, "s").unwrap_err().to_string();
        assert!(
            err.contains("ego_progress[1]") || err.contains("[1]"),
            "{err}"
        );
        let mut big = good.clone();
        big.entries[0].values[Metric::Reward as usize] = 1.5;
        assert!(encode_block(&big, &layout, "s").is_err());
        let mut bad_row = good;
        bad_row.record.reference.progress_raw = f64::INFINITY;
        let err = encode_block(&bad_row, &layout, "s")
            .unwrap_err()
            .to_string();
        assert!(err.contains("progress_raw"), "{err}");
    }

    #[test]
    fn layouts_are_aligned() {
        for n in [1, 63, 64, 8192] {
            for enc in [
                ComfortEncoding::FixedI32,
                ComfortEncoding::F16,
                ComfortEncoding::Compact,
            ] {
                let l = BlockLayout::new(n, enc);
                for at in l.codes.iter().chain(&[l.ep, l.reward]).chain(&l.comfort) {
                    assert_eq!(at % ALIGN, 0);
                }
                assert_eq!(l.len % ALIGN, 0);
                assert!(l.comfort[3] + l.comfort_bytes() <= l.len);
            }
        }
        let f = FileLayout::new(1000, 3, 128);
        assert_eq!(f.data % DATA_ALIGN, 0);
        assert_eq!(f.len, f.data + 384);
    }

    #[test]
    fn fixed_point_error_is_half_a_unit() {
        for x in [
            0.0,
            1e-8,
            -3.123_456_78,
            21.474_836_47,
            -22.138_549_55,
            0.1,
            214.0,
        ] {
            let r = ztrs_epdms::comfort::round8(x);
            let k = encode_fixed(r).unwrap();
            assert!(
                (decode_fixed(k) - r).abs() <= COMFORT_FIXED_MAX_ERROR + 1e-14,
                "{x}"
            );
        }
        assert_eq!(
            decode_fixed(encode_fixed(0.123_456_7).unwrap()),
            0.123_456_7
        );
        assert_eq!(encode_fixed(214.8), None);
        assert_eq!(encode_fixed(f64::NAN), None);
    }
}
