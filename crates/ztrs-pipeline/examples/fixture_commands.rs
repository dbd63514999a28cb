//! The command lines the main job runs to build a training config's inputs from the embedded data:
//! `tiny.toml`'s data section pointed at an empty folder gives the import, the PDM-Closed plans, the
//! k-means vocabulary and the reward table, in that order, as `cargo xtask` argument vectors (the
//! pipeline's first stages and `train --config tiny.toml` run these same lines). Once the dataset
//! exists, only the lines for what is still missing remain. The example checks both and prints them.
//!
//! Run it with `cargo run -p ztrs-pipeline --example fixture_commands`.

use std::path::{Path, PathBuf};
use ztrs_epo::TrainConfig;

/// The first ancestor of this crate's folder that holds `data-fixtures/`.
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let config =
        TrainConfig::from_toml_file(&repository_root()?.join("xtask/configs/train/tiny.toml"))?;
    let folder = std::env::temp_dir().join(format!("ztrs-fixture-commands-{}", std::process::id()));
    std::fs::create_dir_all(&folder)?;
    let mut data = config.data.clone();
    data.dataset = folder.join("dataset.ztrs");
    data.vocabulary = folder.join("vocab.npy");
    data.rewards = folder.join("rewards.rwd");

    let lines = ztrs_pipeline::fixture_commands(&data);
    let commands: Vec<&str> = lines.iter().map(|l| l[0].as_str()).collect();
    assert_eq!(
        commands,
        [
            "import",
            "plan-reference",
            "build-vocab",
            "precompute-rewards"
        ]
    );
    for line in &lines {
        println!("cargo xtask {}", line.join(" "));
    }

    // With the dataset there, the vocabulary and the table are what is left to build.
    std::fs::write(&data.dataset, b"")?;
    let left: Vec<String> = ztrs_pipeline::fixture_commands(&data)
        .into_iter()
        .map(|l| l[0].clone())
        .collect();
    assert_eq!(left, ["build-vocab", "precompute-rewards"]);
    std::fs::remove_dir_all(&folder)?;
    Ok(())
}
