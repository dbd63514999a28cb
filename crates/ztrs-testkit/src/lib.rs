//! Test support: where the repository and its fixtures are, for the workspace's tests (the one copy of
//! what each crate's tests used to compute from its own `CARGO_MANIFEST_DIR`).
//!
//! It depends on no workspace crate, so that any crate can take it as a dev-dependency without a
//! cycle, and it is only ever a dev-dependency (tests/tests/tidy.rs checks both; ztrs-bench, which
//! reads its criterion inputs from this checkout, is the one crate that links it). What it does not
//! do: read or import a fixture (a test that needs a dataset imports it with the crate under test,
//! from a path given here), or look anything up at run time: the paths are those of the checkout this
//! crate was compiled in.

use std::path::{Path, PathBuf};

/// The repository root: the folder of the workspace's `Cargo.toml`, two levels above this crate
/// (`crates/ztrs-testkit`), without `..` components.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| panic!("{} has no grandparent", env!("CARGO_MANIFEST_DIR")))
}

/// `data-fixtures/`, the checked-in inputs of the tests.
pub fn fixtures() -> PathBuf {
    repo_root().join("data-fixtures")
}

/// The fixture at `rel` below `data-fixtures/` (e.g. `"vocab/navsim_8192.npy"`); whether it exists is
/// the caller's test.
pub fn fixture(rel: impl AsRef<Path>) -> PathBuf {
    fixtures().join(rel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_holds_the_workspace_and_the_fixtures() {
        let root = repo_root();
        assert!(root.is_absolute(), "{}", root.display());
        assert!(
            root.components()
                .all(|c| c != std::path::Component::ParentDir),
            "{}",
            root.display()
        );
        let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap_or_default();
        assert!(manifest.contains("[workspace]"), "{}", root.display());
        assert!(root.join("crates/ztrs-testkit/Cargo.toml").is_file());
        assert!(fixtures().join("conformance").is_dir());
        assert_eq!(
            fixture("vocab/navsim_8192.npy"),
            root.join("data-fixtures/vocab/navsim_8192.npy")
        );
        assert!(fixture("vocab/navsim_8192.npy").is_file());
    }
}
