//! What `cargo xtask show-scene --list` and `--digest` print about a [`Dataset`]: its scene ids, one a
//! line, and its sizes with the scenes digest ([`DatasetDigest`]).

use crate::{Dataset, Result};
use std::fmt;

/// A dataset's sizes and [`Dataset::scenes_digest`]: equal digests, equal scenes, whatever the file
/// format. `Display` gives the line `show-scene --digest` prints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DatasetDigest {
    /// Samples (entries).
    pub samples: usize,
    /// Recordings stored.
    pub recordings: usize,
    /// [`Dataset::scenes_digest`].
    pub scenes_digest: String,
}

impl fmt::Display for DatasetDigest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples, {} recordings, scenes digest {}",
            self.samples, self.recordings, self.scenes_digest
        )
    }
}

impl Dataset {
    /// Writes every scene id, one a line, in dataset order. A reader that stops early (`| head`) ends
    /// the listing: a broken pipe is not an error.
    ///
    /// # Errors
    /// Any other error of `out`.
    pub fn write_ids(&self, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        for scene in self.scenes() {
            if let Err(e) = writeln!(out, "{}", scene.id) {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    return Ok(());
                }
                return Err(e);
            }
        }
        Ok(())
    }

    /// The dataset's sizes and scenes digest.
    ///
    /// # Errors
    /// As [`Dataset::scenes_digest`].
    pub fn digest(&self) -> Result<DatasetDigest> {
        Ok(DatasetDigest {
            samples: self.len(),
            recordings: self.recordings().len(),
            scenes_digest: self.scenes_digest()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{road_key, road_recording};
    use std::sync::Arc;

    fn dataset() -> Dataset {
        let mut d = Dataset::new();
        d.push_recording(Arc::new(road_recording()), vec![road_key(50), road_key(60)])
            .expect("dataset");
        d
    }

    #[test]
    fn ids_are_listed_one_a_line_in_order() {
        let d = dataset();
        let mut out = Vec::new();
        d.write_ids(&mut out).expect("listing");
        let expected: String = d.scenes().map(|s| format!("{}\n", s.id)).collect();
        assert_eq!(String::from_utf8(out).expect("utf-8"), expected);
        assert_eq!(expected.lines().count(), 2);
    }

    #[test]
    fn a_closed_reader_ends_the_listing_quietly() {
        struct Closed;
        impl std::io::Write for Closed {
            fn write(&mut self, _buf: &[u8]) -> std::io::Result<usize> {
                Err(std::io::ErrorKind::BrokenPipe.into())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        dataset()
            .write_ids(&mut Closed)
            .expect("a broken pipe is no error");
    }

    #[test]
    fn the_digest_line_names_sizes_and_digest() {
        let d = dataset();
        let digest = d.digest().expect("digest");
        assert_eq!((digest.samples, digest.recordings), (2, 1));
        assert_eq!(
            digest.to_string(),
            format!(
                "2 samples, 1 recordings, scenes digest {}",
                d.scenes_digest().expect("digest")
            )
        );
    }
}
