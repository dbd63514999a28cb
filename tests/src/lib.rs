//! The package of the end-to-end tests (`tests/tests/e2e.rs`); this library holds nothing (a package
//! needs a library or a binary besides its tests). The paths the tests use come from `ztrs-testkit`.
