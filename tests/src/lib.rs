//! Helpers for the end-to-end tests: where the fixtures are.

use std::path::PathBuf;

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `data-fixtures/` in the repository.
pub fn fixtures() -> PathBuf {
    repo_root().join("data-fixtures")
}
