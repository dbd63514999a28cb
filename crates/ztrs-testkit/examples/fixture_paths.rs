//! Where a test finds the repository and its fixtures: prints the repository root and each folder of
//! `data-fixtures/` with how many files it holds, and checks that the vocabulary fixture is there.
//!
//! Run it with `cargo run -p ztrs-testkit --example fixture_paths`.

use std::path::Path;
use ztrs_testkit::{fixture, fixtures, repo_root};

/// The files below `dir`, counted recursively.
fn count_files(dir: &Path) -> std::io::Result<usize> {
    let mut n = 0;
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        n += if path.is_dir() {
            count_files(&path)?
        } else {
            1
        };
    }
    Ok(n)
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = repo_root();
    println!("repository root: {}", root.display());
    assert!(
        root.join("Cargo.toml").is_file(),
        "the root holds the workspace manifest"
    );

    let mut folders: Vec<_> = std::fs::read_dir(fixtures())?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    folders.retain(|p| p.is_dir());
    folders.sort();
    for folder in &folders {
        let name = folder.strip_prefix(&root)?.display().to_string();
        println!("{name}: {} files", count_files(folder)?);
    }
    assert!(!folders.is_empty(), "data-fixtures/ has folders");

    let vocab = fixture("vocab/navsim_8192.npy");
    assert!(vocab.is_file(), "{} is checked in", vocab.display());
    println!(
        "the vocabulary fixture: {}",
        vocab.strip_prefix(&root)?.display()
    );
    Ok(())
}
