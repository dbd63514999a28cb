//! Checkpoints: one safetensors file with every weight (f32), the vocabulary as tensor `vocabulary`
//! (N × 40 × 3), and in its metadata the format (`ztrs.format` = `ztrs-checkpoint-v1`), the model config as
//! TOML (`ztrs.config`) and the vocabulary's content hash (`ztrs.vocabulary_hash`, checked on load).
//! Written to a temporary file beside the target, then renamed; the same contents give the same bytes.

use crate::config::ModelConfig;
use crate::error::{Error, Result};
use crate::net::{Model, Weights};
use candle_core::{DType, Device, Tensor};
use safetensors::{Dtype, SafeTensors};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use ztrs_vocab::Vocabulary;

/// The format tag of a checkpoint.
pub const FORMAT: &str = "ztrs-checkpoint-v1";
const VOCABULARY: &str = "vocabulary";

fn fail(path: &Path, reason: impl Into<String>) -> Error {
    Error::Checkpoint {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// The little-endian bytes of an f32 tensor.
fn f32_bytes(t: &Tensor) -> Result<Vec<u8>> {
    let values: Vec<f32> = t.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
    Ok(values.iter().flat_map(|v| v.to_le_bytes()).collect())
}

/// Writes named tensors (as f32) and string metadata as one safetensors file, to a temporary file
/// beside `path` and then renamed: the file format of checkpoints, and of any state saved beside them
/// (a trainer's optimiser moments). The bytes are a function of the contents alone: tensors and
/// metadata keys are written in name order (see `encode_safetensors`).
///
/// # Errors
/// [`Error::Checkpoint`] (two tensors of one name, a tensor named `__metadata__`) or [`Error::Io`],
/// naming the path.
pub fn write_safetensors(
    path: &Path,
    tensors: &[(String, Tensor)],
    metadata: HashMap<String, String>,
) -> Result<()> {
    let bytes = encode_safetensors(tensors, &metadata).map_err(|reason| fail(path, reason))?;
    ztrs_scene::write_atomically(path, &bytes).map_err(|e| match e {
        ztrs_scene::Error::Io { path, source } => Error::Io { path, source },
        other => fail(path, other.to_string()),
    })
}

/// The safetensors encoding of f32 tensors and string metadata, with one byte sequence for one
/// content: the header is a JSON object whose keys (`__metadata__`, then the tensor names) and
/// metadata keys are in byte order, padded with spaces to a multiple of 8 bytes, and the tensor data
/// follows in the same order. (`safetensors::serialize` takes the metadata as a `HashMap` and writes
/// it in that map's per-process order, so the same weights saved twice gave files that differed.)
fn encode_safetensors(
    tensors: &[(String, Tensor)],
    metadata: &HashMap<String, String>,
) -> std::result::Result<Vec<u8>, String> {
    const METADATA: &str = "__metadata__";
    let mut sorted: BTreeMap<&str, &Tensor> = BTreeMap::new();
    for (name, t) in tensors {
        if name == METADATA {
            return Err(format!("a tensor may not be named {METADATA}"));
        }
        if sorted.insert(name, t).is_some() {
            return Err(format!("two tensors named {name}"));
        }
    }
    let mut header: BTreeMap<String, serde_json::Value> = BTreeMap::new();
    if !metadata.is_empty() {
        let ordered: BTreeMap<&String, &String> = metadata.iter().collect();
        let _ = header.insert(METADATA.into(), serde_json::json!(ordered));
    }
    let mut data = Vec::new();
    for (name, t) in &sorted {
        let bytes = f32_bytes(t).map_err(|e| format!("tensor {name}: {e}"))?;
        let begin = data.len();
        data.extend_from_slice(&bytes);
        let info = serde_json::json!({
            "dtype": "F32",
            "shape": t.dims(),
            "data_offsets": [begin, data.len()],
        });
        let _ = header.insert((*name).to_string(), info);
    }
    let mut json = serde_json::to_string(&header).map_err(|e| format!("cannot encode: {e}"))?;
    while json.len() % 8 != 0 {
        json.push(' ');
    }
    let mut out = Vec::with_capacity(8 + json.len() + data.len());
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(&data);
    Ok(out)
}

/// Every tensor (each must be f32) and the metadata of a safetensors file.
///
/// # Errors
/// [`Error::Io`]; [`Error::Checkpoint`] for a truncated or foreign file or a tensor of another type.
pub fn read_safetensors(
    path: &Path,
    device: &Device,
) -> Result<(BTreeMap<String, Tensor>, HashMap<String, String>)> {
    let (bytes, metadata) = bytes_and_metadata(path)?;
    let file = SafeTensors::deserialize(&bytes)
        .map_err(|e| fail(path, format!("not a safetensors file (truncated?): {e}")))?;
    let mut tensors = BTreeMap::new();
    for (name, view) in file.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(fail(
                path,
                format!("tensor {name}: {:?}, expected F32", view.dtype()),
            ));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let _ = tensors.insert(name, Tensor::from_vec(values, view.shape(), device)?);
    }
    Ok((tensors, metadata))
}

/// A safetensors file's bytes and its string metadata (empty when it has none).
fn bytes_and_metadata(path: &Path) -> Result<(Vec<u8>, HashMap<String, String>)> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (_, header) = SafeTensors::read_metadata(&bytes)
        .map_err(|e| fail(path, format!("not a safetensors file (truncated?): {e}")))?;
    let metadata = header.metadata().clone().unwrap_or_default();
    Ok((bytes, metadata))
}

impl Model {
    /// Writes the checkpoint (module doc of `checkpoint`).
    ///
    /// # Errors
    /// [`Error::Checkpoint`] or [`Error::Io`] naming the path.
    pub fn save(&self, path: &Path) -> Result<()> {
        self.save_with(path, &[])
    }

    /// [`Model::save`] with `extra` metadata entries besides the checkpoint's own (a trainer records
    /// what produced the weights, e.g. the sensor settings as `ztrs.sensor`); the `ztrs.format`,
    /// `ztrs.config` and `ztrs.vocabulary_hash` keys cannot be overridden.
    ///
    /// # Errors
    /// As [`Model::save`].
    pub fn save_with(&self, path: &Path, extra: &[(String, String)]) -> Result<()> {
        let vocabulary = self.vocabulary();
        let mut tensors: Vec<(String, Tensor)> = self
            .tensors()
            .iter()
            .map(|(name, t)| (name.clone(), t.clone()))
            .collect();
        tensors.push((
            VOCABULARY.into(),
            Tensor::from_vec(
                vocabulary.flattened(),
                (vocabulary.len(), 40, 3),
                &Device::Cpu,
            )?,
        ));
        let mut metadata: HashMap<String, String> = extra.iter().cloned().collect();
        metadata.extend([
            ("ztrs.format".to_string(), FORMAT.to_string()),
            ("ztrs.config".to_string(), self.config().to_toml_string()?),
            (
                "ztrs.vocabulary_hash".to_string(),
                vocabulary.content_hash().to_string(),
            ),
        ]);
        write_safetensors(path, &tensors, metadata)
    }

    /// Reads a checkpoint with the config it carries.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Checkpoint`] (truncated or foreign file, missing metadata, a vocabulary
    /// whose hash does not match, a tensor missing or of the wrong shape).
    pub fn load(path: &Path, weights: Weights, device: &Device) -> Result<Model> {
        let (config, vocabulary, tensors) = read(path, device)?;
        Model::from_tensors(&config, &vocabulary, tensors, weights, device)
            .map_err(|e| with_path(e, path))
    }

    /// Reads a checkpoint's weights into a model of `config` (which may differ from the one the file
    /// carries): a tensor of another shape is an error naming it and both shapes.
    ///
    /// # Errors
    /// As [`Model::load`].
    pub fn load_with_config(
        path: &Path,
        config: &ModelConfig,
        weights: Weights,
        device: &Device,
    ) -> Result<Model> {
        let (_, vocabulary, tensors) = read(path, device)?;
        Model::from_tensors(config, &vocabulary, tensors, weights, device)
            .map_err(|e| with_path(e, path))
    }
}

/// The metadata of a checkpoint file (its own keys and any a trainer added), without loading the weights.
///
/// # Errors
/// [`Error::Io`]; [`Error::Checkpoint`] for a file that is not a safetensors file.
pub fn checkpoint_metadata(path: &Path) -> Result<HashMap<String, String>> {
    Ok(bytes_and_metadata(path)?.1)
}

fn with_path(e: Error, path: &Path) -> Error {
    match e {
        Error::Checkpoint { reason, .. } => fail(path, reason),
        other => other,
    }
}

type Contents = (ModelConfig, Vocabulary, BTreeMap<String, Tensor>);

fn read(path: &Path, device: &Device) -> Result<Contents> {
    let (mut tensors, meta) = read_safetensors(path, device)?;
    if meta.is_empty() {
        return Err(fail(path, "no metadata: not a ztrs checkpoint"));
    }
    let get = |key: &str| {
        meta.get(key)
            .ok_or_else(|| fail(path, format!("metadata {key} is missing")))
    };
    if get("ztrs.format")? != FORMAT {
        return Err(fail(
            path,
            format!("format {:?}, expected {FORMAT}", get("ztrs.format")?),
        ));
    }
    let config = ModelConfig::from_toml_str(get("ztrs.config")?, path)?;
    let vocab = tensors
        .remove(VOCABULARY)
        .ok_or_else(|| fail(path, "tensor vocabulary is missing"))?;
    let flat: Vec<f32> = vocab.flatten_all()?.to_vec1()?;
    let vocabulary =
        Vocabulary::from_flat(&flat).map_err(|e| fail(path, format!("tensor vocabulary: {e}")))?;
    let hash = get("ztrs.vocabulary_hash")?;
    if vocabulary.content_hash() != hash {
        return Err(fail(
            path,
            format!(
                "the vocabulary's hash is {}, the metadata says {hash}",
                vocabulary.content_hash()
            ),
        ));
    }
    Ok((config, vocabulary, tensors))
}
