//! The file helpers every layer shares: gzip-aware text reading, the sorted walk of input folders,
//! path suffixing, and JSON / TOML documents read into and written from typed values (atomically, see
//! [`write_atomically`](crate::write_atomically)). One copy of each, so that every command finds its
//! inputs, names its temporary files and reports a bad document the same way.

use crate::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The bytes of a file, gunzipped first when they start with the gzip magic (`.xml.gz`, `.json.gz`).
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Encoding`] when its gzip stream is broken.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !bytes.starts_with(&[0x1f, 0x8b]) {
        return Ok(bytes);
    }
    let mut out = Vec::with_capacity(bytes.len() * 8);
    flate2::read::MultiGzDecoder::new(&bytes[..])
        .read_to_end(&mut out)
        .map_err(|e| Error::Encoding {
            path: path.to_path_buf(),
            reason: format!("gzip: {e}"),
        })?;
    Ok(out)
}

/// The text of a file, gunzipped first when it starts with the gzip magic.
///
/// # Errors
/// As [`read_bytes`], and [`Error::Encoding`] when the text is not UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    String::from_utf8(read_bytes(path)?).map_err(|e| Error::Encoding {
        path: path.to_path_buf(),
        reason: format!("not UTF-8: {e}"),
    })
}

/// Files under `inputs` whose name satisfies `keep`: files as given (kept whatever their name),
/// folders walked recursively in sorted order.
///
/// # Errors
/// [`Error::Io`] naming an input that does not exist or a folder that cannot be listed.
pub fn collect_files(inputs: &[PathBuf], keep: &dyn Fn(&str) -> bool) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            walk(input, keep, &mut out)?;
        } else if input.is_file() {
            out.push(input.clone());
        } else {
            return Err(Error::Io {
                path: input.clone(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder"),
            });
        }
    }
    Ok(out)
}

fn walk(dir: &Path, keep: &dyn Fn(&str) -> bool, out: &mut Vec<PathBuf>) -> Result<()> {
    let io = |source| Error::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<_>>()
        .map_err(io)?;
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, keep, out)?;
        } else if path.file_name().and_then(|n| n.to_str()).is_some_and(keep) {
            out.push(path);
        }
    }
    Ok(())
}

/// `path` with `suffix` appended to its file name (`out.rwd` → `out.rwd.partial`).
#[must_use]
pub fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path
        .file_name()
        .map(std::ffi::OsStr::to_os_string)
        .unwrap_or_default();
    name.push(suffix);
    path.with_file_name(name)
}

/// Writes `value` as pretty JSON with a final newline, atomically.
///
/// # Errors
/// [`Error::Document`] when the value cannot be serialised, [`Error::Io`] when it cannot be written.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::Document {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    bytes.push(b'\n');
    crate::write_atomically(path, &bytes)
}

/// Reads a JSON document (plain or gzipped) into a `T`; a missing field is an error, as is a value of
/// the wrong type.
///
/// # Errors
/// [`Error::Io`] / [`Error::Encoding`] as [`read_text`]; [`Error::Document`] with serde's message
/// (field, line and column).
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::Document {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Reads a TOML document into a `T` (a config type with `deny_unknown_fields`, so that a misspelt key
/// is refused).
///
/// # Errors
/// [`Error::Io`] / [`Error::Encoding`] as [`read_text`]; [`Error::Document`] with the TOML parser's
/// message (key, line and column).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_text(path)?;
    toml::from_str(&text).map_err(|e| Error::Document {
        path: path.to_path_buf(),
        reason: e.to_string().trim_end().to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_suffix_appends_to_the_file_name() {
        assert_eq!(
            with_suffix(Path::new("a/out.rwd"), ".partial"),
            PathBuf::from("a/out.rwd.partial")
        );
    }

    #[test]
    fn a_missing_field_is_an_error_naming_the_file() {
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Two {
            a: u32,
            b: u32,
        }
        let dir = std::env::temp_dir().join(format!("ztrs-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("one.json");
        write_json(&path, &serde_json::json!({ "a": 1 })).expect("write");
        let error = read_json::<Two>(&path).expect_err("b is missing");
        let text = error.to_string();
        assert!(text.contains("one.json") && text.contains("missing field `b`"), "{text}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_missing_input_is_named() {
        let error = collect_files(&[PathBuf::from("/no/such/input")], &|_| true)
            .expect_err("no such input");
        assert!(error.to_string().contains("/no/such/input"), "{error}");
    }
}
