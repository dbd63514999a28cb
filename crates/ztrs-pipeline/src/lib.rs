//! The main job, `cargo xtask pipeline`: from the embedded recordings to one report a newcomer can
//! read. Ten stages (import → reference plans → vocabulary and its quality → reward table → training,
//! EPO and IL on the tiny config → open-loop evaluation → long-tail scenes in two stages → closed-loop
//! episodes → pictures → the report), each a list of ordinary `cargo xtask` command lines
//! ([`stages`]) that the caller runs (an [`Executor`]: xtask parses and runs each in its process), so
//! that the report shows exactly what ran and each stage can be rerun by hand. The planners evaluated
//! are PDM-Closed, constant velocity, the recorded human, the two checkpoints trained here and the two
//! shipped models (and in open loop the vocabulary's oracle and random entry, the bounds of any scorer
//! over it). [`prose`] reads the reports the stages wrote, through their own types, into the
//! paragraphs of `<out>/report.md`. A failing stage names itself ([`Error::Stage`]), the report says
//! which stages ran, and `<out>/summary.json` ([`PipelineSummary`]) has the stages (commands, seconds,
//! status) and the headline figures either way.
//!
//! [`fixture_commands`] are the command lines that build a training config's fixture inputs; the
//! first stages run the same lines, so that `train --config tiny.toml` and the main job build them
//! alike.
//!
//! What it does not do: run a command itself (it knows none of their code), or score, train or draw.

mod error;
pub mod prose;
pub mod stages;

pub use error::{CommandError, Error, Result};
pub use prose::Headline;
pub use stages::{
    Executor, FIXTURE_COMMONROAD, FIXTURE_CONFORMANCE, FIXTURE_VOCAB_K, IMPORT_CONFIG,
    PipelineOptions, PipelineReport, PipelineSummary, STAGES, StageRecord, Status,
    fixture_commands, run,
};
