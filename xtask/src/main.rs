//! The ztrs driver: `cargo xtask <command>`.
fn main() {}
