//! The dataset: ordered scenes with stable ids, each with the same ego's sample 0.5 s earlier, and its
//! one-file binary form.
//!
//! File layout (all integers little-endian):
//! `magic (8 bytes) | format version u32 | reserved u32 | payload length u64 | blake3(payload) 32 bytes |
//! payload`. The payload is bincode 2 (standard configuration) of the maps, each stored once, and the
//! entries, whose scenes name their map by index.

use crate::error::{Error, Result};
use crate::scene::{Map, Scene};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// The first 8 bytes of every dataset file.
pub const DATASET_MAGIC: [u8; 8] = *b"ZTRSDSET";
/// The format version this build writes and reads.
pub const DATASET_FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 32;

/// One sample and the same ego's sample 0.5 s earlier.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetEntry {
    /// The sample at t0.
    pub scene: Scene,
    /// The same ego at t0 − 0.5 s (same map, same source), if it exists.
    pub previous: Option<Scene>,
}

/// An ordered collection of scenes with unique ids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    entries: Vec<DatasetEntry>,
    index: HashMap<String, usize>,
}

#[derive(Serialize, Deserialize)]
struct StoredScene {
    map_index: u32,
    scene: Scene,
}

#[derive(Serialize, Deserialize)]
struct StoredEntry {
    scene: StoredScene,
    previous: Option<StoredScene>,
}

#[derive(Serialize, Deserialize)]
struct Payload {
    maps: Vec<Map>,
    entries: Vec<StoredEntry>,
}

impl Dataset {
    /// An empty dataset.
    pub fn new() -> Self {
        Dataset::default()
    }

    /// Appends an entry.
    ///
    /// # Errors
    /// [`Error::DuplicateId`] if the id is taken; [`Error::InvalidScene`] if a scene breaks the model's
    /// invariants.
    pub fn push(&mut self, entry: DatasetEntry) -> Result<()> {
        entry.scene.validate()?;
        if let Some(previous) = &entry.previous {
            previous.validate()?;
        }
        if self.index.contains_key(&entry.scene.id) {
            return Err(Error::DuplicateId(entry.scene.id.clone()));
        }
        let _ = self
            .index
            .insert(entry.scene.id.clone(), self.entries.len());
        self.entries.push(entry);
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// `true` when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The entries, in order.
    pub fn entries(&self) -> &[DatasetEntry] {
        &self.entries
    }

    /// The scenes, in order.
    pub fn scenes(&self) -> impl ExactSizeIterator<Item = &Scene> {
        self.entries.iter().map(|entry| &entry.scene)
    }

    /// The index of the scene with this id.
    pub fn position(&self, id: &str) -> Option<usize> {
        self.index.get(id).copied()
    }

    /// The scene with this id.
    pub fn get(&self, id: &str) -> Option<&Scene> {
        self.position(id).map(|i| &self.entries[i].scene)
    }

    /// The same ego's sample 0.5 s before scene `index`.
    pub fn previous(&self, index: usize) -> Option<&Scene> {
        self.entries.get(index)?.previous.as_ref()
    }

    /// Mutable access to the entries (ids must not be changed; use [`Dataset::push`] to add).
    pub fn entries_mut(&mut self) -> &mut [DatasetEntry] {
        &mut self.entries
    }

    /// Number of distinct maps (by identity) the scenes refer to.
    pub fn n_maps(&self) -> usize {
        let mut seen: Vec<*const Map> = Vec::new();
        for entry in &self.entries {
            let ptr = Arc::as_ptr(&entry.scene.map);
            if !seen.contains(&ptr) {
                seen.push(ptr);
            }
        }
        seen.len()
    }

    fn encode_payload(&self) -> std::result::Result<Vec<u8>, String> {
        let mut maps: Vec<Arc<Map>> = Vec::new();
        let mut map_index = |map: &Arc<Map>| -> u32 {
            if let Some(i) = maps.iter().position(|m| Arc::ptr_eq(m, map)) {
                return i as u32;
            }
            maps.push(Arc::clone(map));
            (maps.len() - 1) as u32
        };
        let mut entries = Vec::with_capacity(self.entries.len());
        for entry in &self.entries {
            let scene = StoredScene {
                map_index: map_index(&entry.scene.map),
                scene: entry.scene.clone(),
            };
            let previous = entry.previous.as_ref().map(|p| StoredScene {
                map_index: map_index(&p.map),
                scene: p.clone(),
            });
            entries.push(StoredEntry { scene, previous });
        }
        let payload = Payload {
            maps: maps.iter().map(|m| Map::clone(m)).collect(),
            entries,
        };
        bincode::serde::encode_to_vec(&payload, bincode::config::standard())
            .map_err(|e| e.to_string())
    }

    /// A content hash of the dataset (blake3 of the payload that [`Dataset::save`] writes, as hex).
    ///
    /// # Errors
    /// [`Error::Codec`] if encoding fails.
    pub fn content_hash(&self) -> Result<String> {
        let payload = self.encode_payload().map_err(|detail| Error::Codec {
            path: "<memory>".into(),
            detail,
        })?;
        Ok(blake3::hash(&payload).to_hex().to_string())
    }

    /// Writes the dataset to `path` atomically (a temporary file beside it, then a rename).
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Codec`], naming the path.
    pub fn save(&self, path: &Path) -> Result<()> {
        let payload = self.encode_payload().map_err(|detail| Error::Codec {
            path: path.to_path_buf(),
            detail,
        })?;
        let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
        bytes.extend_from_slice(&DATASET_MAGIC);
        bytes.extend_from_slice(&DATASET_FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&0u32.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(blake3::hash(&payload).as_bytes());
        bytes.extend_from_slice(&payload);
        write_atomically(path, &bytes)
    }

    /// Reads a dataset written by [`Dataset::save`].
    ///
    /// # Errors
    /// [`Error::BadMagic`], [`Error::Version`], [`Error::Corrupt`] (truncated file or checksum mismatch),
    /// [`Error::Codec`], [`Error::Io`], all naming the path.
    pub fn load(path: &Path) -> Result<Dataset> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Dataset::from_bytes(&bytes, path)
    }

    /// Decodes the bytes of a dataset file; `path` is only used in error messages.
    ///
    /// # Errors
    /// As [`Dataset::load`].
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Dataset> {
        let path_buf = path.to_path_buf();
        if bytes.len() < 8 || bytes[..8] != DATASET_MAGIC {
            return Err(Error::BadMagic { path: path_buf });
        }
        if bytes.len() < HEADER_LEN {
            return Err(Error::Corrupt {
                path: path_buf,
                detail: "header is truncated".into(),
            });
        }
        let u32_at = |at: usize| {
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let version = u32_at(8);
        if version != DATASET_FORMAT_VERSION {
            return Err(Error::Version {
                path: path_buf,
                found: version,
                expected: DATASET_FORMAT_VERSION,
            });
        }
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&bytes[16..24]);
        let payload_len = u64::from_le_bytes(len_bytes);
        let payload = &bytes[HEADER_LEN..];
        if payload.len() as u64 != payload_len {
            return Err(Error::Corrupt {
                path: path_buf,
                detail: format!(
                    "payload is {} bytes, header says {payload_len}",
                    payload.len()
                ),
            });
        }
        if blake3::hash(payload).as_bytes()[..] != bytes[24..56] {
            return Err(Error::Corrupt {
                path: path_buf,
                detail: "checksum mismatch".into(),
            });
        }
        let (stored, _): (Payload, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard()).map_err(
                |e| Error::Codec {
                    path: path_buf.clone(),
                    detail: e.to_string(),
                },
            )?;
        let maps: Vec<Arc<Map>> = stored.maps.into_iter().map(Arc::new).collect();
        let relink = |stored: StoredScene| -> Result<Scene> {
            let map = maps
                .get(stored.map_index as usize)
                .ok_or_else(|| Error::Corrupt {
                    path: path_buf.clone(),
                    detail: format!(
                        "scene {} names map {} of {}",
                        stored.scene.id,
                        stored.map_index,
                        maps.len()
                    ),
                })?;
            let mut scene = stored.scene;
            scene.map = Arc::clone(map);
            Ok(scene)
        };
        let mut dataset = Dataset::new();
        for entry in stored.entries {
            let scene = relink(entry.scene)?;
            let previous = entry.previous.map(relink).transpose()?;
            dataset.push(DatasetEntry { scene, previous })?;
        }
        Ok(dataset)
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so that a reader
/// never sees a half-written file.
///
/// # Errors
/// [`Error::Io`] naming the path.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}
