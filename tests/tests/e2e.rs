//! End-to-end tests over data-fixtures/: the pipeline as it exists (import -> dataset file -> picture,
//! PDM-Closed reference plans and their scores),
//! and the workspace's written rules (layering, forbidden crates, no IO, crate docs, README/CI agreement).

#![expect(
    clippy::unwrap_used,
    reason = "a broken fixture should fail the test loudly"
)]

mod examples;
mod pipeline;
mod planner;
mod tidy;
