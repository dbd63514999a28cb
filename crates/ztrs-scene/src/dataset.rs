//! The dataset: ordered samples with stable ids, each with the same ego's sample 0.5 s earlier, and its
//! one-file binary form.
//!
//! Samples of recorded traffic are stored as what they are cut from: each [`Recording`] once, and per
//! sample its [`SceneKey`] (ego, t0, route) and reference plans; scenes are cut on load. Samples that are
//! scenes by nature (a conformance case is one snapshot, not a recording) are stored whole.
//!
//! File layout (all integers little-endian):
//! `magic (8 bytes) | format version u32 | reserved u32 | payload length u64 | blake3(payload) 32 bytes |
//! payload`. The payload is bincode 2 (standard configuration) of the maps, each stored once, the
//! recordings, which name their map by index, and the entries: a key into a recording with the reference
//! plans of its two frames, optionally with a [`RecordingEdit`] (version 3; a file without edits is
//! written as version 2, byte for byte what earlier builds wrote), or a whole scene (and previous frame)
//! naming its map by index.

use crate::error::{Error, Result};
use crate::geometry::Pose;
use crate::recording::{Recording, RecordingEdit, SceneKey};
use crate::scene::{Map, Scene};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// The first 8 bytes of every dataset file.
pub const DATASET_MAGIC: [u8; 8] = *b"ZTRSDSET";
/// The newest format version this build writes and reads (2: recordings and scene keys; 3: keys with
/// recording edits). A dataset without edits is written as version 2.
pub const DATASET_FORMAT_VERSION: u32 = 3;
const OLDEST_READ_VERSION: u32 = 2;
const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 32;

/// One sample and the same ego's sample 0.5 s earlier.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetEntry {
    /// The sample at t0.
    pub scene: Scene,
    /// The same ego at t0 − 0.5 s (same map, same source), if it exists.
    pub previous: Option<Scene>,
}

/// A recording with the samples its keys cut from it, each checked against the scene model and with
/// unique ids: what an importer hands to [`Dataset::push_cut`], so that every scene is cut once.
#[derive(Clone, Debug, PartialEq)]
pub struct CutRecording {
    recording: Arc<Recording>,
    keys: Vec<SceneKey>,
    entries: Vec<DatasetEntry>,
}

impl CutRecording {
    /// Cuts every key from `recording`, in order.
    ///
    /// # Errors
    /// [`Error::InvalidRecording`], [`Error::InvalidScene`] (a key that cannot be cut, or a scene that
    /// breaks the model's invariants), [`Error::DuplicateId`] (two keys with one id).
    pub fn new(recording: Arc<Recording>, keys: Vec<SceneKey>) -> Result<CutRecording> {
        recording.validate()?;
        let mut entries = Vec::with_capacity(keys.len());
        let mut ids = HashSet::with_capacity(keys.len());
        for key in &keys {
            let (scene, previous) = recording.cut_pair(key)?;
            if !ids.insert(scene.id.clone()) {
                return Err(Error::DuplicateId(scene.id));
            }
            entries.push(DatasetEntry { scene, previous });
        }
        Ok(CutRecording {
            recording,
            keys,
            entries,
        })
    }

    /// The recording.
    pub fn recording(&self) -> &Arc<Recording> {
        &self.recording
    }

    /// The keys, in order.
    pub fn keys(&self) -> &[SceneKey] {
        &self.keys
    }

    /// The samples cut by the keys, in the same order.
    pub fn entries(&self) -> &[DatasetEntry] {
        &self.entries
    }
}

/// Where an entry's scenes come from.
#[derive(Clone, Debug, PartialEq)]
pub enum EntryOrigin {
    /// Cut from `recordings()[recording]` by `key`.
    Recording {
        /// Index into [`Dataset::recordings`].
        recording: usize,
        /// The key the scenes were cut with.
        key: SceneKey,
        /// The edit the recording was cut with, if any.
        edit: Option<Arc<RecordingEdit>>,
    },
    /// Stored as a whole scene.
    Standalone,
}

/// Which frame of an entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// The sample at t0.
    Sample,
    /// The previous frame (t0 − 0.5 s).
    Previous,
}

/// An ordered collection of samples with unique ids, and the recordings they are cut from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    recordings: Vec<Arc<Recording>>,
    entries: Vec<DatasetEntry>,
    origins: Vec<EntryOrigin>,
    index: HashMap<String, usize>,
}

#[derive(Serialize, Deserialize)]
struct StoredScene {
    map_index: u32,
    scene: Scene,
}

#[derive(Serialize)]
struct StoredSceneRef<'a> {
    map_index: u32,
    scene: &'a Scene,
}

#[derive(Serialize, Deserialize)]
struct StoredRecording {
    map_index: u32,
    recording: Recording,
}

#[derive(Serialize)]
struct StoredRecordingRef<'a> {
    map_index: u32,
    recording: &'a Recording,
}

#[derive(Serialize, Deserialize)]
#[expect(
    clippy::large_enum_variant,
    reason = "decoded one entry at a time while a dataset is read; boxing would change nothing on disk"
)]
enum StoredEntry {
    Cut {
        recording: u32,
        key: SceneKey,
        plan: Option<Vec<Pose>>,
        previous_plan: Option<Vec<Pose>>,
    },
    Standalone {
        scene: StoredScene,
        previous: Option<StoredScene>,
    },
    Edited {
        recording: u32,
        key: SceneKey,
        edit: RecordingEdit,
        plan: Option<Vec<Pose>>,
        previous_plan: Option<Vec<Pose>>,
    },
}

#[derive(Serialize)]
enum StoredEntryRef<'a> {
    Cut {
        recording: u32,
        key: &'a SceneKey,
        plan: &'a Option<Vec<Pose>>,
        previous_plan: Option<&'a Vec<Pose>>,
    },
    Standalone {
        scene: StoredSceneRef<'a>,
        previous: Option<StoredSceneRef<'a>>,
    },
    Edited {
        recording: u32,
        key: &'a SceneKey,
        edit: &'a RecordingEdit,
        plan: &'a Option<Vec<Pose>>,
        previous_plan: Option<&'a Vec<Pose>>,
    },
}

#[derive(Deserialize)]
struct Payload {
    maps: Vec<Map>,
    recordings: Vec<StoredRecording>,
    entries: Vec<StoredEntry>,
}

#[derive(Serialize)]
struct PayloadRef<'a> {
    maps: Vec<&'a Map>,
    recordings: Vec<StoredRecordingRef<'a>>,
    entries: Vec<StoredEntryRef<'a>>,
}

impl Dataset {
    /// An empty dataset.
    pub fn new() -> Self {
        Dataset::default()
    }

    /// Appends an entry stored as whole scenes.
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
        self.insert(entry, EntryOrigin::Standalone);
        Ok(())
    }

    fn insert(&mut self, entry: DatasetEntry, origin: EntryOrigin) {
        let _ = self
            .index
            .insert(entry.scene.id.clone(), self.entries.len());
        self.entries.push(entry);
        self.origins.push(origin);
    }

    /// Adds a recording and the samples cut from it by `keys`, in order. Nothing is added if any key
    /// fails.
    ///
    /// # Errors
    /// [`Error::InvalidRecording`], [`Error::InvalidScene`] (a key that cannot be cut, or a scene that
    /// breaks the model's invariants), [`Error::DuplicateId`].
    pub fn push_recording(&mut self, recording: Arc<Recording>, keys: Vec<SceneKey>) -> Result<()> {
        self.push_cut(CutRecording::new(recording, keys)?)
    }

    /// Adds a recording with the samples already cut from it, in order. Nothing is added if an id is
    /// taken.
    ///
    /// # Errors
    /// [`Error::DuplicateId`].
    pub fn push_cut(&mut self, cut: CutRecording) -> Result<()> {
        if let Some(taken) = cut
            .entries
            .iter()
            .find(|e| self.index.contains_key(&e.scene.id))
        {
            return Err(Error::DuplicateId(taken.scene.id.clone()));
        }
        let r = self.recordings.len();
        self.recordings.push(cut.recording);
        for (entry, key) in cut.entries.into_iter().zip(cut.keys) {
            self.insert(
                entry,
                EntryOrigin::Recording {
                    recording: r,
                    key,
                    edit: None,
                },
            );
        }
        Ok(())
    }

    /// Adds a recording without samples (for [`Dataset::push_edited`]) and returns its index; a
    /// recording already in the dataset (the same `Arc`) is not added twice.
    ///
    /// # Errors
    /// [`Error::InvalidRecording`].
    pub fn add_recording(&mut self, recording: Arc<Recording>) -> Result<usize> {
        if let Some(i) = self
            .recordings
            .iter()
            .position(|r| Arc::ptr_eq(r, &recording))
        {
            return Ok(i);
        }
        recording.validate()?;
        self.recordings.push(recording);
        Ok(self.recordings.len() - 1)
    }

    /// Adds the sample cut by `key` from recording `recording` changed by `edit`
    /// ([`Recording::cut_pair_with`]).
    ///
    /// # Errors
    /// [`Error::InvalidScene`] (no such recording, a key that cannot be cut, a scene that breaks the
    /// model), [`Error::InvalidRecording`] (an edit that does not fit), [`Error::DuplicateId`].
    pub fn push_edited(
        &mut self,
        recording: usize,
        key: SceneKey,
        edit: RecordingEdit,
    ) -> Result<()> {
        let source = self
            .recordings
            .get(recording)
            .ok_or_else(|| Error::InvalidScene {
                scene_id: key.scene.id.clone(),
                field: "recording".into(),
                reason: format!("recording {recording} of {}", self.recordings.len()),
            })?;
        let (scene, previous) = source.cut_pair_with(&key, Some(&edit))?;
        if self.index.contains_key(&scene.id) {
            return Err(Error::DuplicateId(scene.id));
        }
        self.insert(
            DatasetEntry { scene, previous },
            EntryOrigin::Recording {
                recording,
                key,
                edit: Some(Arc::new(edit)),
            },
        );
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

    /// The recordings the cut entries come from, in the order they were added.
    pub fn recordings(&self) -> &[Arc<Recording>] {
        &self.recordings
    }

    /// Where entry `index` comes from.
    pub fn origin(&self, index: usize) -> Option<&EntryOrigin> {
        self.origins.get(index)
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

    /// Sets (or, with `None`, removes) the reference plan of one frame of entry `index`: the only part of
    /// a sample that is stored beside the recording rather than cut from it.
    ///
    /// # Errors
    /// [`Error::InvalidScene`] (field `reference_plan`) for an index or frame that does not exist or a
    /// non-finite pose.
    pub fn set_reference_plan(
        &mut self,
        index: usize,
        frame: Frame,
        plan: Option<Vec<Pose>>,
    ) -> Result<()> {
        let fail = |scene_id: String, reason: &str| Error::InvalidScene {
            scene_id,
            field: "reference_plan".into(),
            reason: reason.into(),
        };
        let entry = self
            .entries
            .get_mut(index)
            .ok_or_else(|| fail(format!("#{index}"), "no such entry"))?;
        let id = entry.scene.id.clone();
        let scene = match frame {
            Frame::Sample => &mut entry.scene,
            Frame::Previous => entry
                .previous
                .as_mut()
                .ok_or_else(|| fail(id.clone(), "the entry has no previous frame"))?,
        };
        check_plan(&id, plan.as_deref())?;
        scene.reference_plan = plan;
        Ok(())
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
        fn index_of<'a>(maps: &mut Vec<&'a Arc<Map>>, map: &'a Arc<Map>) -> u32 {
            match maps.iter().position(|m| Arc::ptr_eq(m, map)) {
                Some(i) => i as u32,
                None => {
                    maps.push(map);
                    (maps.len() - 1) as u32
                }
            }
        }
        let mut maps: Vec<&Arc<Map>> = Vec::new();
        let mut recordings = Vec::with_capacity(self.recordings.len());
        for recording in &self.recordings {
            recordings.push(StoredRecordingRef {
                map_index: index_of(&mut maps, &recording.map),
                recording,
            });
        }
        let mut entries = Vec::with_capacity(self.entries.len());
        for (entry, origin) in self.entries.iter().zip(&self.origins) {
            let previous_plan = entry
                .previous
                .as_ref()
                .and_then(|p| p.reference_plan.as_ref());
            entries.push(match origin {
                EntryOrigin::Recording {
                    recording,
                    key,
                    edit: None,
                } => StoredEntryRef::Cut {
                    recording: *recording as u32,
                    key,
                    plan: &entry.scene.reference_plan,
                    previous_plan,
                },
                EntryOrigin::Recording {
                    recording,
                    key,
                    edit: Some(edit),
                } => StoredEntryRef::Edited {
                    recording: *recording as u32,
                    key,
                    edit,
                    plan: &entry.scene.reference_plan,
                    previous_plan,
                },
                EntryOrigin::Standalone => StoredEntryRef::Standalone {
                    scene: StoredSceneRef {
                        map_index: index_of(&mut maps, &entry.scene.map),
                        scene: &entry.scene,
                    },
                    previous: entry.previous.as_ref().map(|p| StoredSceneRef {
                        map_index: index_of(&mut maps, &p.map),
                        scene: p,
                    }),
                },
            });
        }
        let payload = PayloadRef {
            maps: maps.iter().map(|m| m.as_ref()).collect(),
            recordings,
            entries,
        };
        bincode::serde::encode_to_vec(&payload, bincode::config::standard())
            .map_err(|e| e.to_string())
    }

    /// A digest of the samples themselves (blake3 over the bincode form of every scene, its previous frame
    /// and the map each names, in order), independent of how the file stores them: two datasets with the
    /// same digest give every consumer the same scenes, reference plans included.
    ///
    /// # Errors
    /// [`Error::Codec`] if encoding fails.
    pub fn scenes_digest(&self) -> Result<String> {
        let codec = |e: bincode::error::EncodeError| Error::Codec {
            path: "<memory>".into(),
            detail: e.to_string(),
        };
        let config = bincode::config::standard();
        let mut hasher = blake3::Hasher::new();
        for entry in &self.entries {
            for scene in std::iter::once(&entry.scene).chain(entry.previous.as_ref()) {
                let _ = hasher
                    .update(&bincode::serde::encode_to_vec(&*scene.map, config).map_err(codec)?);
                let _ =
                    hasher.update(&bincode::serde::encode_to_vec(scene, config).map_err(codec)?);
            }
            let _ = hasher.update(&[u8::from(entry.previous.is_some())]);
        }
        Ok(hasher.finalize().to_hex().to_string())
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

    /// The version [`Dataset::save`] writes: 3 when an entry has an edit, else 2.
    pub fn format_version(&self) -> u32 {
        let edited = self
            .origins
            .iter()
            .any(|o| matches!(o, EntryOrigin::Recording { edit: Some(_), .. }));
        if edited {
            DATASET_FORMAT_VERSION
        } else {
            OLDEST_READ_VERSION
        }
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
        bytes.extend_from_slice(&self.format_version().to_le_bytes());
        bytes.extend_from_slice(&0u32.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(blake3::hash(&payload).as_bytes());
        bytes.extend_from_slice(&payload);
        write_atomically(path, &bytes)
    }

    /// Reads a dataset written by [`Dataset::save`], cutting every sample from its recording.
    ///
    /// # Errors
    /// [`Error::BadMagic`], [`Error::Version`], [`Error::Corrupt`] (truncated file, checksum mismatch or an
    /// index out of range), [`Error::Codec`], [`Error::Io`], all naming the path; the errors of
    /// [`Dataset::push_recording`] and [`Dataset::push`] for content that breaks the model.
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
        if !(OLDEST_READ_VERSION..=DATASET_FORMAT_VERSION).contains(&version) {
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
        let corrupt = |detail: String| Error::Corrupt {
            path: path_buf.clone(),
            detail,
        };
        let maps: Vec<Arc<Map>> = stored.maps.into_iter().map(Arc::new).collect();
        let map_at = |i: u32, what: &str| {
            maps.get(i as usize)
                .map(Arc::clone)
                .ok_or_else(|| corrupt(format!("{what} names map {i} of {}", maps.len())))
        };
        let mut recordings = Vec::with_capacity(stored.recordings.len());
        for r in stored.recordings {
            let mut recording = r.recording;
            recording.map = map_at(r.map_index, &format!("recording {}", recording.name))?;
            recordings.push(Arc::new(recording));
        }
        for recording in &recordings {
            recording.validate()?;
        }
        // Cutting is a pure function of the recording and the key: the entries are cut in parallel and
        // then added in file order, so the result does not depend on the number of threads.
        let prepared: Vec<Result<(DatasetEntry, EntryOrigin)>> = stored
            .entries
            .into_par_iter()
            .map(|entry| match entry {
                StoredEntry::Cut {
                    recording,
                    key,
                    plan,
                    previous_plan,
                } => cut_entry(
                    &recordings,
                    recording,
                    key,
                    None,
                    plan,
                    previous_plan,
                    &corrupt,
                ),
                StoredEntry::Edited {
                    recording,
                    key,
                    edit,
                    plan,
                    previous_plan,
                } => cut_entry(
                    &recordings,
                    recording,
                    key,
                    Some(edit),
                    plan,
                    previous_plan,
                    &corrupt,
                ),
                StoredEntry::Standalone { scene, previous } => {
                    let relink = |stored: StoredScene| -> Result<Scene> {
                        let mut scene = stored.scene;
                        scene.map = map_at(stored.map_index, &format!("scene {}", scene.id))?;
                        scene.validate()?;
                        Ok(scene)
                    };
                    let scene = relink(scene)?;
                    let previous = previous.map(relink).transpose()?;
                    Ok((DatasetEntry { scene, previous }, EntryOrigin::Standalone))
                }
            })
            .collect();
        let mut dataset = Dataset {
            recordings,
            ..Dataset::default()
        };
        for item in prepared {
            let (entry, origin) = item?;
            if dataset.index.contains_key(&entry.scene.id) {
                return Err(Error::DuplicateId(entry.scene.id));
            }
            dataset.insert(entry, origin);
        }
        Ok(dataset)
    }
}

/// The entry cut by `key` (with `edit`) from recording `r`, with its stored reference plans.
fn cut_entry(
    recordings: &[Arc<Recording>],
    r: u32,
    key: SceneKey,
    edit: Option<RecordingEdit>,
    plan: Option<Vec<Pose>>,
    previous_plan: Option<Vec<Pose>>,
    corrupt: &(dyn Fn(String) -> Error + Sync),
) -> Result<(DatasetEntry, EntryOrigin)> {
    let r = r as usize;
    let recording = recordings.get(r).ok_or_else(|| {
        corrupt(format!(
            "entry {} names recording {r} of {}",
            key.scene.id,
            recordings.len()
        ))
    })?;
    let (mut scene, mut previous) = recording.cut_pair_with(&key, edit.as_ref())?;
    check_plan(&key.scene.id, plan.as_deref())?;
    check_plan(&key.scene.id, previous_plan.as_deref())?;
    scene.reference_plan = plan;
    match (previous.as_mut(), previous_plan) {
        (Some(p), plan) => p.reference_plan = plan,
        (None, None) => {}
        (None, Some(_)) => {
            return Err(corrupt(format!(
                "entry {} has a previous plan but no previous frame",
                key.scene.id
            )));
        }
    }
    Ok((
        DatasetEntry { scene, previous },
        EntryOrigin::Recording {
            recording: r,
            key,
            edit: edit.map(Arc::new),
        },
    ))
}

/// [`Error::InvalidScene`] (field `reference_plan`) when a pose of `plan` is not finite.
fn check_plan(scene_id: &str, plan: Option<&[Pose]>) -> Result<()> {
    if plan.is_some_and(|p| p.iter().any(|pose| !pose.is_finite())) {
        return Err(Error::InvalidScene {
            scene_id: scene_id.to_string(),
            field: "reference_plan".into(),
            reason: "non-finite pose".into(),
        });
    }
    Ok(())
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
