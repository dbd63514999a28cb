//! Imports the CommonRoad recordings under data-fixtures/commonroad with the settings of
//! xtask/configs/import.toml (its stop-line table included) and prints, per data group, how many files,
//! scenes and egos the import gave and which items it skipped, and why.
//!
//! Run it with `cargo run -p ztrs-import --example import_fixtures`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use ztrs_import::commonroad::{CommonRoadConfig, import_file};
use ztrs_import::{ImportReport, commonroad_files};

/// The first folder at or above this crate that holds `data-fixtures` (the repository root).
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = repository_root()?;
    let config = CommonRoadConfig::from_toml_file(&root.join("xtask/configs/import.toml"))?;
    // The CommonRoad files (`*.xml`, `*.xml.gz`) under the folder, walked recursively in sorted order.
    let files = commonroad_files(&[root.join("data-fixtures/commonroad")])?;

    // One report per data group (the importer recognises the group from the file).
    let mut groups: BTreeMap<String, ImportReport> = BTreeMap::new();
    for path in &files {
        let file = import_file(path, &config)?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let first = file.entries().first().map(|e| e.scene.id.as_str());
        println!(
            "{name}: group {}, CommonRoad {}, read at {:.1} s per step, {} scene(s), first {}",
            file.group,
            file.format_version,
            file.dt_s,
            file.entries().len(),
            first.unwrap_or("-")
        );
        groups.entry(file.group).or_default().merge(file.report);
    }

    println!();
    for (group, report) in &groups {
        let skipped: usize = report.skipped.values().sum();
        let reasons: Vec<String> = report
            .skipped
            .iter()
            .map(|(reason, n)| format!("{reason} {n}"))
            .collect();
        println!(
            "{group:>5}: {} file(s), {} scenes, {} egos, {} stop line(s) moved, {skipped} skipped ({})",
            report.files,
            report.scenes,
            report.egos,
            report.stop_lines_moved,
            if reasons.is_empty() {
                "none".to_string()
            } else {
                reasons.join(", ")
            }
        );
        if let Some(skip) = report.skips.first() {
            println!(
                "       e.g. {} ({}): {}",
                skip.element, skip.reason, skip.detail
            );
        }
    }
    Ok(())
}
