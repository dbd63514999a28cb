//! Importers from real-data formats into [`ztrs_scene`] scenes.
//!
//! - [`commonroad`]: CommonRoad XML (2018b and 2020a, plain or gzipped): lanelets become lane, lane
//!   connector, roadblock and intersection polygons with their graph; every recorded car that is present
//!   long enough becomes an ego at deterministic t0 values ([`commonroad::CommonRoadConfig`]); agents are
//!   resampled to 10 Hz; traffic-light cycles become per-frame states of the lane connectors.
//! - [`stop_positions`]: evidence for stop lines, not part of the import: where recorded vehicles stop at
//!   red relative to the connector starts, and whether a scene's ego starts over a red connector.
//! - [`stop_lines`]: the rule that turns that evidence into a per-approach shift of the connector starts,
//!   and the checked-in table of those shifts that the CommonRoad importer applies.
//!
//! Bad input gives an [`Error`] naming the file, the line, the element and the field, or a counted
//! [`Skip`] with its reason; never a panic and never a silently wrong scene.
//!
//! What this crate does not do: read the EPDMS conformance cases (that is `ztrs-conformance`, which also
//! gives their scenes); score, plan or draw; write dataset files (that is `ztrs_scene::Dataset`);
//! walk directories or show progress (that is the `xtask` driver).

pub mod commonroad;
mod error;
mod report;
pub mod stop_lines;
pub mod stop_positions;

pub use error::{Error, Result};
pub use report::{ImportReport, Skip};

use std::io::Read;
use std::path::Path;

/// Reads a text file, gunzipping it first when its name ends in `.gz` or it starts with the gzip magic.
///
/// # Errors
/// [`Error::Io`] or [`Error::Encoding`] naming the path.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::with_capacity(bytes.len() * 8);
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(|e| Error::Encoding {
                path: path.to_path_buf(),
                reason: format!("gzip: {e}"),
            })?;
        out
    } else {
        bytes
    };
    String::from_utf8(bytes).map_err(|e| Error::Encoding {
        path: path.to_path_buf(),
        reason: format!("not UTF-8: {e}"),
    })
}
