//! Import every fixture, store, reload, draw.

use expect_test::expect;
use std::path::PathBuf;
use ztrs_import::commonroad::{self, CommonRoadConfig};
use ztrs_scene::{Dataset, DatasetEntry};
use ztrs_testkit::{fixtures, repo_root};

fn config() -> CommonRoadConfig {
    CommonRoadConfig::from_toml_file(&repo_root().join("xtask/configs/import.toml")).unwrap()
}

fn commonroad_fixtures() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for group in ["sind", "ngsim", "sumo"] {
        let dir = fixtures().join("commonroad").join(group);
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        files.extend(entries);
    }
    files
}

pub(crate) fn import_all() -> Dataset {
    import_all_with_report().0
}

/// `file` relative to the repository root, so that scenes (their `source.file`) do not depend on where
/// the repository is checked out.
fn relative(file: &str) -> String {
    let root = format!("{}/", repo_root().display());
    file.strip_prefix(&root).unwrap_or(file).to_string()
}

fn import_all_with_report() -> (Dataset, ztrs_import::ImportReport) {
    let mut dataset = Dataset::new();
    let mut total = ztrs_import::ImportReport::default();
    for file in commonroad_fixtures() {
        let import = commonroad::import_file(&file, &config()).unwrap();
        total.merge(import.report.clone());
        let mut recording = ztrs_scene::Recording::clone(import.recording());
        recording.source.file = relative(&recording.source.file);
        dataset
            .push_recording(std::sync::Arc::new(recording), import.cut.keys().to_vec())
            .unwrap();
    }
    let cases = ztrs_conformance::scenes_in_dir(&fixtures().join("conformance/epdms")).unwrap();
    assert!(!cases.scenes.is_empty(), "the conformance scenes are found");
    for mut scene in cases.scenes {
        scene.source.file = relative(&scene.source.file);
        dataset
            .push(DatasetEntry {
                scene,
                previous: None,
            })
            .unwrap();
    }
    (dataset, total)
}

/// The counts of the fixture import, a snapshot: a change in the import rules shows up here first.
/// Update it deliberately (`UPDATE_EXPECT=1 cargo test -p ztrs-tests --test e2e fixture_counts`), with
/// the reason in the commit; the diff of this file is the review.
#[test]
fn fixture_counts_are_pinned() {
    let (dataset, report) = import_all_with_report();
    let skipped: Vec<String> = report
        .skipped
        .iter()
        .map(|(reason, n)| format!("{reason} {n}"))
        .collect();
    let by_group: Vec<String> = ["sind", "ngsim", "sumo", "conformance"]
        .iter()
        .map(|g| {
            let n = dataset.scenes().filter(|s| s.source.group == *g).count();
            format!("{g} {n}")
        })
        .collect();
    let counts = format!(
        "files {}, scenes {}, egos {}\nskipped: {}\nscenes by group: {}\n",
        report.files,
        report.scenes,
        report.egos,
        skipped.join(", "),
        by_group.join(", ")
    );
    expect![[r#"
        files 5, scenes 65, egos 45
        skipped: ego-off-lanes 3, ego-too-short 29, parked-off-lane 1
        scenes by group: sind 17, ngsim 36, sumo 12, conformance 148
    "#]]
    .assert_eq(&counts);
}

/// Every fixture scene and previous frame, pinned bit for bit as a snapshot (update it as
/// [`fixture_counts_are_pinned`] says): a change to any scene shows up here.
/// History of the value: taken before scenes were cut from recordings (issue 9, with the same
/// repository-relative file names) and unchanged by that; changed on purpose when a connector listed
/// under two turns took the turn of its centre line (issue 10: SinD connector 29 became a right turn).
#[test]
fn fixture_scenes_are_pinned() {
    let dataset = import_all();
    let digest = dataset.scenes_digest().unwrap();
    expect!["3beceea6d0e5637f45cfa3dc0adfc66dc2df0bdc04631ceb1bdd5b651c2c922d"].assert_eq(&digest);
}

#[test]
fn fixtures_import_store_reload_and_draw() {
    let dataset = import_all();
    assert!(dataset.len() > 50, "{} scenes", dataset.len());
    let groups: std::collections::BTreeSet<&str> =
        dataset.scenes().map(|s| s.source.group.as_str()).collect();
    assert_eq!(
        groups.into_iter().collect::<Vec<_>>(),
        ["conformance", "ngsim", "sind", "sumo"]
    );
    let conformance = dataset
        .scenes()
        .filter(|s| s.source.group == "conformance")
        .count();
    let n_maps = commonroad_fixtures().len() + conformance;
    assert_eq!(
        dataset.n_maps(),
        n_maps,
        "one map per source file, shared by its scenes"
    );

    let dir = std::env::temp_dir().join(format!("ztrs-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fixtures.ztrs");
    dataset.save(&path).unwrap();
    let loaded = Dataset::load(&path).unwrap();
    assert_eq!(loaded, dataset);
    assert_eq!(loaded.n_maps(), n_maps);

    // Deterministic: a second import gives the same bytes.
    assert_eq!(
        import_all().content_hash().unwrap(),
        dataset.content_hash().unwrap()
    );

    let scene = loaded.scenes().find(|s| s.source.group == "sind").unwrap();
    let pixmap =
        ztrs_viz::render_bev(scene, &ztrs_viz::BevOptions::ego_view(400, 400, 0.2), None).unwrap();
    let png = dir.join("scene.png");
    ztrs_viz::save_png(&pixmap, &png).unwrap();
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A dataset of a thousand scenes saves and reloads whole. (How long loading takes is measured by
/// `cargo xtask bench load`, not asserted here: wall-clock limits are flaky on a loaded machine.)
#[test]
fn a_thousand_scenes_save_and_reload() {
    let base = import_all();
    let mut big = Dataset::new();
    let mut copy = 0;
    while big.len() < 1000 {
        for entry in base.entries() {
            let mut entry = entry.clone();
            entry.scene.id = format!("{}#{copy}", entry.scene.id);
            big.push(entry).unwrap();
        }
        copy += 1;
    }
    let dir = std::env::temp_dir().join(format!("ztrs-e2e-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.ztrs");
    big.save(&path).unwrap();
    let loaded = Dataset::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(loaded.len(), big.len());
    assert_eq!(loaded, big);
}
