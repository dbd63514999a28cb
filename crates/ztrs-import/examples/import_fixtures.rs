//! Imports the CommonRoad recordings under data-fixtures/commonroad with the settings of
//! xtask/configs/import.toml (its stop-line table included) and prints, per data group, how many files,
//! scenes and egos the import gave and which items it skipped, and why. It checks those counts
//! against the ones the fixtures are known to give (`EXPECTED`): a change of the import rules or of
//! the fixtures that changes them fails here, to be reviewed.
//!
//! Run it with `cargo run -p ztrs-import --example import_fixtures`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use ztrs_import::commonroad::{CommonRoadConfig, import_file};
use ztrs_import::{ImportReport, commonroad_files};

/// Per data group: files, scenes, egos, stop lines moved (by the stop-line table that import.toml
/// names) and items skipped.
const EXPECTED: [(&str, [usize; 5]); 3] = [
    ("ngsim", [3, 36, 25, 0, 21]),
    ("sind", [1, 17, 8, 10, 8]),
    ("sumo", [1, 12, 12, 0, 4]),
];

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
    assert_eq!(files.len(), 5, "the CommonRoad fixtures");

    // One report per data group (the importer recognises the group from the file).
    let mut groups: BTreeMap<String, ImportReport> = BTreeMap::new();
    let mut scenes = 0;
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
        scenes += file.entries().len();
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

    // The counts printed, checked: every scene cut is counted once, and each group gives what the
    // fixtures are known to give.
    let counted: usize = groups.values().map(|r| r.scenes).sum();
    assert_eq!(
        counted, scenes,
        "the reports count the scenes the files gave"
    );
    let got: Vec<(&str, [usize; 5])> = groups
        .iter()
        .map(|(group, r)| {
            let skipped = r.skipped.values().sum();
            let counts = [r.files, r.scenes, r.egos, r.stop_lines_moved, skipped];
            (group.as_str(), counts)
        })
        .collect();
    assert_eq!(
        got, EXPECTED,
        "[files, scenes, egos, stop lines moved, skipped] per group"
    );
    Ok(())
}
