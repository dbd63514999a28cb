//! The workspace's written rules, checked: the layering of ARCHITECTURE.md, a `//!` doc at the top of
//! every Rust file, every crate in the codemap, and CI running the README's test command.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use ztrs_tests::repo_root;

/// Which workspace crates each library crate may depend on (ARCHITECTURE.md, "Invariants").
const ALLOWED: &[(&str, &[&str])] = &[
    ("ztrs-scene", &[]),
    ("ztrs-import", &["ztrs-scene"]),
    ("ztrs-conformance", &["ztrs-scene"]),
    ("ztrs-viz", &["ztrs-scene"]),
    ("ztrs-vocab", &["ztrs-scene"]),
    ("ztrs-epdms", &["ztrs-scene"]),
    ("ztrs-planner", &["ztrs-scene", "ztrs-epdms"]),
    ("ztrs-rewards", &["ztrs-scene", "ztrs-vocab", "ztrs-epdms"]),
    ("ztrs-eval", &["ztrs-scene", "ztrs-epdms", "ztrs-planner"]),
    (
        "ztrs-bench",
        &[
            "ztrs-scene",
            "ztrs-import",
            "ztrs-conformance",
            "ztrs-vocab",
            "ztrs-epdms",
            "ztrs-planner",
            "ztrs-rewards",
        ],
    ),
];

/// External crates a library crate must never depend on.
const FORBIDDEN: &[(&str, &[&str])] = &[
    (
        "ztrs-scene",
        &[
            "candle-core",
            "candle-nn",
            "parry2d",
            "tiny-skia",
            "roxmltree",
            "anyhow",
        ],
    ),
    (
        "ztrs-import",
        &["candle-core", "candle-nn", "parry2d", "tiny-skia", "anyhow"],
    ),
    (
        "ztrs-conformance",
        &["candle-core", "candle-nn", "parry2d", "anyhow"],
    ),
    (
        "ztrs-viz",
        &["candle-core", "candle-nn", "parry2d", "roxmltree", "anyhow"],
    ),
    (
        "ztrs-planner",
        &[
            "candle-core",
            "candle-nn",
            "parry2d",
            "tiny-skia",
            "roxmltree",
            "anyhow",
        ],
    ),
    (
        "ztrs-rewards",
        &[
            "candle-core",
            "candle-nn",
            "parry2d",
            "tiny-skia",
            "roxmltree",
            "anyhow",
        ],
    ),
];

fn crate_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(repo_root().join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    dirs.sort();
    dirs
}

fn dependencies(manifest: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let value: toml::Table = toml::from_str(&text).unwrap();
    ["dependencies", "build-dependencies"]
        .iter()
        .filter_map(|section| value.get(*section).and_then(|d| d.as_table()))
        .flat_map(|table| table.keys().cloned())
        .collect()
}

#[test]
fn library_crates_respect_the_layering() {
    for dir in crate_dirs() {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let deps = dependencies(&dir.join("Cargo.toml"));
        let allowed = ALLOWED
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("crate {name} has no layering rule in tests/tests/tidy.rs"))
            .1;
        for dep in deps.iter().filter(|d| d.starts_with("ztrs-")) {
            assert!(
                allowed.contains(&dep.as_str()),
                "{name} must not depend on {dep}"
            );
        }
        if let Some((_, forbidden)) = FORBIDDEN.iter().find(|(n, _)| *n == name) {
            for dep in *forbidden {
                assert!(!deps.contains(*dep), "{name} must not depend on {dep}");
            }
        }
    }
}

#[test]
fn every_crate_is_in_the_codemap() {
    let architecture = std::fs::read_to_string(repo_root().join("ARCHITECTURE.md")).unwrap();
    for dir in crate_dirs() {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            architecture.contains(&format!("`{name}`")),
            "ARCHITECTURE.md does not describe {name}"
        );
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_rust_file_starts_with_a_doc_comment() {
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        rust_files(&repo_root().join(dir), &mut files);
    }
    assert!(files.len() > 10);
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.starts_with("//!"),
            "{} does not start with a //! doc",
            file.display()
        );
    }
}

#[test]
fn ci_runs_the_readme_test_command() {
    let readme = std::fs::read_to_string(repo_root().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(repo_root().join(".ci/run")).unwrap();
    let command = readme
        .lines()
        .find(|l| {
            l.trim_start().starts_with("cargo test") || l.trim_start().starts_with("cargo nextest")
        })
        .expect("README.md shows the test command")
        .trim();
    assert!(
        ci.lines().any(|l| l.trim() == command),
        ".ci/run must run `{command}`"
    );
}
