//! Trajectory vocabularies: N trajectories of 40 poses (x, y, heading) at t = 0.1 … 4.0 s in the frame of
//! the ego rear axle at t = 0, stored as float32 — the action space of the planner — and how to build
//! them.
//!
//! - [`Vocabulary`] loads and saves NumPy `.npy` files (`<f4`, C order, shape (N, 40, 3)), so the
//!   reference `navsim_8192.npy` loads and round-trips byte for byte, and carries a content hash of its
//!   values.
//! - [`corpus`] extracts the clustering corpus from a scene dataset: every recorded vehicle's 4 s future
//!   in its own rear-axle frame (agents and egos, deduplicated over overlapping scenes), and the
//!   deterministic held-out split by source file.
//! - [`kmeans`] is exact, deterministic, parallel k-means (k-means++ seeding, Lloyd with Yinyang
//!   bounds, empty clusters re-seeded) over the flattened 120-D vectors.
//! - [`quality`] measures a vocabulary on a corpus (min-ADE, final displacement, near-stationary share).
//! - [`build`] and [`quality::run`] are the commands over a dataset file (`cargo xtask build-vocab`,
//!   `cargo xtask vocab-quality`): settings, the thread pool, the files written (`.npy` through
//!   [`Vocabulary::save_npy`], the JSON summaries through `ztrs_scene::files::write_json`), progress
//!   through `ztrs_scene::Progress`, and typed summaries (`Serialize + Deserialize`) whose `Display` is
//!   what the commands print.
//!
//! What this crate does not do: read source formats (it reads `ztrs-scene` datasets), score
//! trajectories or train anything. It knows nothing of the metric or the model.

pub mod build;
pub mod corpus;
pub mod kmeans;
pub mod quality;
/// The seeded generator, `ztrs_scene::rng` (re-exported: k-means draws its seeds from it).
pub mod rng {
    pub use ztrs_scene::rng::SplitMix64;
}
#[cfg(test)]
mod tests_support;

pub use corpus::{Corpus, CorpusStats, WindowKey};
pub use kmeans::{KMeansConfig, KMeansResult, Points};

use std::path::{Path, PathBuf};

/// Poses per trajectory.
pub const POSES: usize = 40;

/// One trajectory: 40 poses of (x, y, heading).
pub type Trajectory = [[f32; 3]; POSES];

/// What can go wrong reading or writing a vocabulary.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a `.npy` array of the expected type and shape.
    #[error("{path}: {field}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The header field or part of the file.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A value is NaN or infinite.
    #[error("{path}: trajectory {index}, pose {pose}: non-finite value")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Trajectory index.
        index: usize,
        /// Pose index.
        pose: usize,
    },
    /// A vocabulary needs at least one trajectory.
    #[error("a vocabulary needs at least one trajectory")]
    Empty,
    /// A parameter or an in-memory array is not acceptable.
    #[error("{field}: {reason}")]
    InvalidInput {
        /// The parameter or array.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A dataset could not be read, or a summary or settings document could not be read or written
    /// (the file and field are in the message).
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// The worker threads of a build could not be started.
    #[error("cannot start the worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A dataset has no window to measure a vocabulary on (no held-out file, or no complete vehicle
    /// window).
    #[error("{dataset}: no window to measure on")]
    NoWindow {
        /// The dataset.
        dataset: PathBuf,
    },
    /// A point to cluster has a NaN or infinite value.
    #[error("data: point {row}, value {column}: non-finite value")]
    NonFiniteInput {
        /// Point index.
        row: usize,
        /// Index of the value within the point.
        column: usize,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// A set of trajectories with a content hash.
#[derive(Clone, Debug, PartialEq)]
pub struct Vocabulary {
    trajectories: Vec<Trajectory>,
    hash: String,
}

impl Vocabulary {
    /// A vocabulary from trajectories.
    ///
    /// # Errors
    /// [`Error::Empty`], or [`Error::NonFinite`] (with path `<memory>`).
    pub fn new(trajectories: Vec<Trajectory>) -> Result<Self> {
        if trajectories.is_empty() {
            return Err(Error::Empty);
        }
        for (index, trajectory) in trajectories.iter().enumerate() {
            if let Some(pose) = trajectory
                .iter()
                .position(|p| p.iter().any(|v| !v.is_finite()))
            {
                return Err(Error::NonFinite {
                    path: "<memory>".into(),
                    index,
                    pose,
                });
            }
        }
        let hash = blake3::hash(&values_bytes(&trajectories))
            .to_hex()
            .to_string();
        Ok(Vocabulary { trajectories, hash })
    }

    /// Number of trajectories.
    pub fn len(&self) -> usize {
        self.trajectories.len()
    }

    /// Always `false`: a vocabulary has at least one trajectory.
    pub fn is_empty(&self) -> bool {
        self.trajectories.is_empty()
    }

    /// The trajectories.
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }

    /// Trajectory `i` as f64 poses.
    pub fn poses(&self, i: usize) -> Option<[ztrs_scene::Pose; POSES]> {
        let t = self.trajectories.get(i)?;
        Some(std::array::from_fn(|k| {
            ztrs_scene::Pose::new(f64::from(t[k][0]), f64::from(t[k][1]), f64::from(t[k][2]))
        }))
    }

    /// blake3 of the little-endian f32 values, as hex.
    pub fn content_hash(&self) -> &str {
        &self.hash
    }

    /// Reads a `.npy` file of shape (N, 40, 3), `<f4`, C order.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Format`] naming the header field, [`Error::NonFinite`].
    pub fn load_npy(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_npy_bytes(&bytes, path)
    }

    /// Parses the bytes of a `.npy` file; `path` is used in messages.
    ///
    /// # Errors
    /// As [`Vocabulary::load_npy`].
    pub fn from_npy_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let format = |field: &str, reason: String| Error::Format {
            path: path.to_path_buf(),
            field: field.into(),
            reason,
        };
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(format("magic", "not a .npy file".into()));
        }
        let (header_len, start) = match bytes[6] {
            1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => return Err(format("version", format!("unsupported .npy version {v}"))),
        };
        let header = bytes
            .get(start..start + header_len)
            .and_then(|h| std::str::from_utf8(h).ok())
            .ok_or_else(|| format("header", "truncated or not text".into()))?;
        let field = |name: &str| -> Option<&str> {
            let at = header.find(&format!("'{name}':"))? + name.len() + 3;
            Some(header[at..].trim_start())
        };
        let descr = field("descr").ok_or_else(|| format("descr", "missing".into()))?;
        if !descr.starts_with("'<f4'") {
            return Err(format(
                "descr",
                format!(
                    "expected '<f4', found {}",
                    descr.split(',').next().unwrap_or("")
                ),
            ));
        }
        if !field("fortran_order").is_some_and(|v| v.starts_with("False")) {
            return Err(format("fortran_order", "expected False".into()));
        }
        let shape = field("shape").ok_or_else(|| format("shape", "missing".into()))?;
        let inner = shape
            .strip_prefix('(')
            .and_then(|s| s.split(')').next())
            .unwrap_or("");
        let dims: Vec<usize> = inner
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .filter_map(|s| s.parse().ok())
            .collect();
        if dims.len() != 3 || dims[1] != POSES || dims[2] != 3 {
            return Err(format(
                "shape",
                format!("expected (N, 40, 3), found ({inner})"),
            ));
        }
        let data = &bytes[start + header_len..];
        let n = dims[0];
        if data.len() != n * POSES * 3 * 4 {
            return Err(format(
                "data",
                format!(
                    "{} bytes for {n} trajectories, expected {}",
                    data.len(),
                    n * POSES * 12
                ),
            ));
        }
        let mut trajectories = Vec::with_capacity(n);
        for (index, chunk) in data.chunks_exact(POSES * 12).enumerate() {
            let mut t = [[0f32; 3]; POSES];
            for (k, pose) in t.iter_mut().enumerate() {
                for (c, v) in pose.iter_mut().enumerate() {
                    let at = (k * 3 + c) * 4;
                    *v = f32::from_le_bytes([
                        chunk[at],
                        chunk[at + 1],
                        chunk[at + 2],
                        chunk[at + 3],
                    ]);
                    if !v.is_finite() {
                        return Err(Error::NonFinite {
                            path: path.to_path_buf(),
                            index,
                            pose: k,
                        });
                    }
                }
            }
            trajectories.push(t);
        }
        Vocabulary::new(trajectories).map_err(|e| match e {
            Error::Empty => format("shape", "N is 0".into()),
            other => other,
        })
    }

    /// The `.npy` bytes (version 1.0 header as NumPy writes it, `<f4`, C order).
    pub fn to_npy_bytes(&self) -> Vec<u8> {
        let mut header = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {POSES}, 3), }}",
            self.trajectories.len()
        );
        // NumPy pads the header with spaces so that the data starts at a multiple of 64, then '\n'.
        let unpadded = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + self.trajectories.len() * POSES * 12);
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(&values_bytes(&self.trajectories));
        out
    }

    /// A vocabulary from row-major `N × 120` values (k-means centres).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if the length is not a positive multiple of 120, [`Error::NonFinite`].
    pub fn from_flat(values: &[f32]) -> Result<Self> {
        if values.is_empty() || !values.len().is_multiple_of(POSES * 3) {
            return Err(Error::InvalidInput {
                field: "values".into(),
                reason: format!("{} values is not a positive multiple of 120", values.len()),
            });
        }
        Vocabulary::new(
            values
                .chunks_exact(POSES * 3)
                .map(|row| std::array::from_fn(|k| [row[3 * k], row[3 * k + 1], row[3 * k + 2]]))
                .collect(),
        )
    }

    /// The trajectories as one row-major `N × 120` array.
    pub fn flattened(&self) -> Vec<f32> {
        self.trajectories
            .iter()
            .flatten()
            .flatten()
            .copied()
            .collect()
    }

    /// Writes the `.npy` file atomically.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path.
    pub fn save_npy(&self, path: &Path) -> Result<()> {
        ztrs_scene::write_atomically(path, &self.to_npy_bytes()).map_err(|e| match e {
            ztrs_scene::Error::Io { path, source } => Error::Io { path, source },
            other => Error::Io {
                path: path.to_path_buf(),
                source: std::io::Error::other(other.to_string()),
            },
        })
    }
}

fn values_bytes(trajectories: &[Trajectory]) -> Vec<u8> {
    trajectories
        .iter()
        .flatten()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests_support::reference;

    #[test]
    fn the_reference_vocabulary_round_trips_byte_for_byte() {
        let bytes = std::fs::read(reference()).unwrap();
        let vocab = Vocabulary::from_npy_bytes(&bytes, &reference()).unwrap();
        assert_eq!(vocab.len(), 8192);
        assert_eq!(vocab.to_npy_bytes(), bytes);
        // Entry 0 starts near the rear axle and moves forward.
        let first = vocab.poses(0).unwrap();
        assert!(first[39].x > first[0].x);
        assert_eq!(vocab.content_hash().len(), 64);
    }

    #[test]
    fn bad_files_are_refused_with_the_field() {
        let bytes = std::fs::read(reference()).unwrap();
        let path = Path::new("v.npy");
        let err = Vocabulary::from_npy_bytes(&bytes[..bytes.len() - 4], path).unwrap_err();
        assert!(
            matches!(err, Error::Format { ref field, .. } if field == "data"),
            "{err}"
        );
        let mut patched = bytes.clone();
        let at = bytes
            .windows(13)
            .position(|w| w == b"(8192, 40, 3)")
            .unwrap();
        patched[at..at + 13].copy_from_slice(b"(8192, 41, 3)");
        let err = Vocabulary::from_npy_bytes(&patched, path).unwrap_err();
        assert!(
            matches!(err, Error::Format { ref field, .. } if field == "shape"),
            "{err}"
        );
        let mut nan = bytes.clone();
        let at = 128 + 12 * 5 + 4; // trajectory 0, pose 5, y
        nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let err = Vocabulary::from_npy_bytes(&nan, path).unwrap_err();
        assert!(
            matches!(
                err,
                Error::NonFinite {
                    index: 0,
                    pose: 5,
                    ..
                }
            ),
            "{err}"
        );
        assert!(matches!(
            Vocabulary::from_npy_bytes(b"hello", path),
            Err(Error::Format { .. })
        ));
        assert!(matches!(Vocabulary::new(vec![]), Err(Error::Empty)));
    }

    #[test]
    fn flat_centres_round_trip_through_npy() {
        let values: Vec<f32> = (0..3 * 120).map(|i| i as f32 * 0.25 - 7.0).collect();
        let vocab = Vocabulary::from_flat(&values).unwrap();
        assert_eq!(vocab.len(), 3);
        assert_eq!(vocab.flattened(), values);
        let bytes = vocab.to_npy_bytes();
        let back = Vocabulary::from_npy_bytes(&bytes, Path::new("v.npy")).unwrap();
        assert_eq!(back, vocab);
        assert_eq!(back.to_npy_bytes(), bytes);
        assert!(matches!(
            Vocabulary::from_flat(&values[..100]),
            Err(Error::InvalidInput { .. })
        ));
        let mut nan = values.clone();
        nan[121] = f32::NAN;
        assert!(matches!(
            Vocabulary::from_flat(&nan),
            Err(Error::NonFinite {
                index: 1,
                pose: 0,
                ..
            })
        ));
    }
}
