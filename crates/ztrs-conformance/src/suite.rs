//! Finding and reading case files: a suite folder's cases in a fixed order, one case of either format, a
//! scene case's scene, and every scene of a folder.

use crate::case::{EC_CASE_FORMAT, EcCase, SCENE_CASE_FORMAT, SceneCase};
use crate::error::invalid;
use crate::json::{parse, probe_format};
use crate::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use ztrs_scene::Scene;

/// A case of either format.
#[derive(Clone, Debug, PartialEq)]
pub enum Case {
    /// `epdms-case-v1`.
    Scene(Box<SceneCase>),
    /// `epdms-ec-case-v1`.
    Ec(Box<EcCase>),
}

impl Case {
    /// The `case_id`.
    pub fn id(&self) -> &str {
        match self {
            Case::Scene(c) => &c.case_id,
            Case::Ec(c) => &c.case_id,
        }
    }

    /// The `format` string.
    pub fn format(&self) -> &'static str {
        match self {
            Case::Scene(_) => SCENE_CASE_FORMAT,
            Case::Ec(_) => EC_CASE_FORMAT,
        }
    }
}

/// `true` for the file names of cases (`*.json`, `*.json.gz`).
pub fn is_case_file_name(name: &str) -> bool {
    name.ends_with(".json") || name.ends_with(".json.gz")
}

/// The case files under `inputs`: files as given, folders walked recursively (entries sorted by path at
/// each level), keeping `*.json` and `*.json.gz` (`ztrs_scene::files::collect_files`).
///
/// # Errors
/// [`Error::File`] for an input that does not exist or a folder that cannot be listed.
pub fn list_cases(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    ztrs_scene::files::collect_files(inputs, &is_case_file_name).map_err(Error::File)
}

/// The text of a case file, plain or gzipped (`ztrs_scene::files::read_text`).
fn read_text(path: &Path) -> Result<String> {
    ztrs_scene::files::read_text(path).map_err(Error::File)
}

/// The `format` error for a file that is not of the `expected` format.
fn format_error(path: &Path, found: Option<&str>, expected: &str) -> Error {
    let reason = match found {
        Some(EC_CASE_FORMAT) if expected == SCENE_CASE_FORMAT => format!(
            "found {EC_CASE_FORMAT:?} (an extended-comfort case, which holds no scene), expected \
             {SCENE_CASE_FORMAT:?}"
        ),
        Some(other) => format!("found {other:?}, expected {expected:?}"),
        None => format!("missing, expected {expected:?}"),
    };
    invalid(path, "case file", "format", reason)
}

fn scene_case_from_text(text: &str, path: &Path) -> Result<SceneCase> {
    let case: SceneCase = parse(text, path)?;
    case.validate(path)?;
    Ok(case)
}

fn ec_case_from_text(text: &str, path: &Path) -> Result<EcCase> {
    let case: EcCase = parse(text, path)?;
    case.validate(path)?;
    Ok(case)
}

/// Reads one case file (`.json` or `.json.gz`) of either format, by its `format` key.
///
/// # Errors
/// [`Error::File`] if the file cannot be read (or is not UTF-8 text); [`Error::Json`] (line, column and JSON
/// path) if it is not JSON, lacks a key, has an unknown key or a value of the wrong type or fixed length;
/// [`Error::Invalid`] for an unknown or missing `format` or a count the contract fixes
/// ([`SceneCase::validate`], [`EcCase::validate`]).
pub fn read_case(path: &Path) -> Result<Case> {
    let text = read_text(path)?;
    match probe_format(&text, path)?.as_deref() {
        Some(SCENE_CASE_FORMAT) => Ok(Case::Scene(Box::new(scene_case_from_text(&text, path)?))),
        Some(EC_CASE_FORMAT) => Ok(Case::Ec(Box::new(ec_case_from_text(&text, path)?))),
        other => Err(invalid(
            path,
            "case file",
            "format",
            match other {
                Some(found) => {
                    format!("found {found:?}, expected {SCENE_CASE_FORMAT:?} or {EC_CASE_FORMAT:?}")
                }
                None => format!("missing, expected {SCENE_CASE_FORMAT:?} or {EC_CASE_FORMAT:?}"),
            },
        )),
    }
}

/// Reads one scene case.
///
/// # Errors
/// As [`read_case`]; an [`Error::Invalid`] on `format` for any other format.
pub fn read_scene_case(path: &Path) -> Result<SceneCase> {
    let text = read_text(path)?;
    let format = probe_format(&text, path)?;
    if format.as_deref() != Some(SCENE_CASE_FORMAT) {
        return Err(format_error(path, format.as_deref(), SCENE_CASE_FORMAT));
    }
    scene_case_from_text(&text, path)
}

/// Reads one extended-comfort case.
///
/// # Errors
/// As [`read_case`]; an [`Error::Invalid`] on `format` for any other format.
pub fn read_ec_case(path: &Path) -> Result<EcCase> {
    let text = read_text(path)?;
    let format = probe_format(&text, path)?;
    if format.as_deref() != Some(EC_CASE_FORMAT) {
        return Err(format_error(path, format.as_deref(), EC_CASE_FORMAT));
    }
    ec_case_from_text(&text, path)
}

/// Reads one scene case file into its validated scene ([`SceneCase::to_scene`]).
///
/// # Errors
/// As [`read_scene_case`] (an extended-comfort case is refused on `format`, saying it holds no scene);
/// then as [`SceneCase::to_scene`].
pub fn read_case_scene(path: &Path) -> Result<Scene> {
    read_scene_case(path)?.to_scene(path)
}

/// A file [`scenes_in_dir`] passed over: not a scene case.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedFile {
    /// The file.
    pub path: PathBuf,
    /// Why (the format found).
    pub detail: String,
}

/// The scenes of a folder's scene cases and the files that are not scene cases.
#[derive(Clone, Debug, Default)]
pub struct DirScenes {
    /// Files read (scene cases and skipped files).
    pub files: usize,
    /// One scene per scene case, in file-name order.
    pub scenes: Vec<Scene>,
    /// Files whose `format` is not [`SCENE_CASE_FORMAT`] (or that have none), such as EC cases.
    pub skipped: Vec<SkippedFile>,
}

/// Reads every `*.json` and `*.json.gz` file of `dir` (not recursive), in file-name order, into scenes.
///
/// # Errors
/// [`Error::File`] if the folder cannot be listed; any error of [`read_case_scene`] for a scene case; an
/// [`Error::Invalid`] if two files have the same `case_id`.
pub fn scenes_in_dir(dir: &Path) -> Result<DirScenes> {
    let io = |source| {
        Error::File(ztrs_scene::Error::Io {
            path: dir.to_path_buf(),
            source,
        })
    };
    let mut files: Vec<(std::ffi::OsString, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        if !is_case_file_name(&name.to_string_lossy()) {
            continue;
        }
        let path = entry.path();
        if path.is_file() {
            files.push((name, path));
        }
    }
    files.sort();

    let mut out = DirScenes::default();
    let mut seen: HashMap<String, PathBuf> = HashMap::new();
    for (_, path) in files {
        let text = read_text(&path)?;
        out.files += 1;
        let format = probe_format(&text, &path)?;
        if format.as_deref() != Some(SCENE_CASE_FORMAT) {
            let detail = match &format {
                Some(found) => format!("format {found:?}, not {SCENE_CASE_FORMAT:?}"),
                None => format!("no `format` key, not {SCENE_CASE_FORMAT:?}"),
            };
            out.skipped.push(SkippedFile { path, detail });
            continue;
        }
        let scene = scene_case_from_text(&text, &path)?.to_scene(&path)?;
        if let Some(other) = seen.get(&scene.id) {
            return Err(invalid(
                &path,
                format!("case {}", scene.id),
                "case_id",
                format!("also the case id of {}", other.display()),
            ));
        }
        let _ = seen.insert(scene.id.clone(), path);
        out.scenes.push(scene);
    }
    Ok(out)
}
