//! The EPDMS conformance suite (contract: `shared/conformance/README.md`, the suite itself in
//! `data-fixtures/conformance`): typed cases, expected outputs, tolerance rules, and the case's scene.
//!
//! - [`case`]: serde structs for scene cases (`epdms-case-v1`: inputs, proposals, expected per-proposal
//!   outputs, reference-plan outputs, simulated states, HC history states) and extended-comfort cases
//!   (`epdms-ec-case-v1`), unknown keys refused, numbers bit-exact; [`SceneCase::validate`] and
//!   [`EcCase::validate`] check the counts the contract fixes.
//! - [`suite`]: listing a suite's files (plain or gzipped, through `ztrs_scene::files`), reading a case
//!   of either format, a scene case's [`ztrs_scene::Scene`], every scene of a folder.
//! - `scene`: [`SceneCase::to_scene`], the case inputs as a validated scene.
//! - [`tolerance`]: README section 6.1 as [`Quantity::tolerance`] and [`Tolerance::matches`].
//! - [`outputs`]: what a metric computes for a case ([`SceneOutputs`], [`EcOutputs`]) and the
//!   [`Metric`] trait through which a suite run asks for them.
//! - [`check`]: our outputs compared with a case's expected ones under those tolerances
//!   ([`Comparison`]: per-quantity [`Tally`]s in a [`Summary`], the JSON of `cargo xtask conformance`,
//!   and [`Mismatch`] lines), and the suite run [`check::run`] (list, read, compute, compare, with
//!   progress) returning a [`Report`] whose `Display` is the command's table.
//!
//! Every failure is an [`Error`] naming the file and the field (a JSON path with line and column for shape
//! errors; the element and field for contract errors); user data never panics.
//!
//! What this crate does not do: simulate or score (that is `ztrs-epdms`, which depends on this crate and
//! implements [`Metric`] as `ztrs_epdms::conformance::CaseScorer`), resolve `vocab_index` proposals (the
//! caller passes the vocabulary's poses to [`Proposal::poses`]), name sub-metrics beyond the seven
//! discrete ones of [`ExpectedSubScores::get`] (that is `ztrs_epdms::SubScore`), or write anything (the
//! caller writes the [`Summary`]).

pub mod case;
pub mod check;
mod error;
mod json;
pub mod outputs;
mod scene;
pub mod suite;
pub mod tolerance;

pub use case::{
    EC_CASE_FORMAT, EcCase, EcValues, ExpectedProposal, ExpectedSubScores, Proposal,
    SCENE_CASE_FORMAT, SceneCase, StateRow,
};
pub use check::{Comparison, Mismatch, Report, Summary, Tally};
pub use error::{Error, Result};
pub use outputs::{
    EcOutputs, EcProposalOutputs, Metric, ProposalOutputs, ReferenceOutputs, SceneOutputs,
};
pub use scene::GROUP;
pub use suite::{
    Case, DirScenes, SkippedFile, list_cases, read_case, read_case_scene, read_ec_case,
    read_scene_case, scenes_in_dir,
};
pub use tolerance::{Quantity, Tolerance};
