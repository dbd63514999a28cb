//! Errors of the EPO crate.

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A method setting is out of range.
    #[error("method: {field}: {reason}")]
    Method {
        /// The field, e.g. `grpo.samples`.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// Inputs of the wrong shape or with non-finite values.
    #[error("{what}: {reason}")]
    Input {
        /// The input, e.g. `reward`.
        what: String,
        /// What was expected.
        reason: String,
    },
    /// A tensor operation failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// The reward table cannot be read.
    #[error(transparent)]
    Rewards(#[from] ztrs_rewards::Error),
    /// The model crate's loss pieces failed.
    #[error(transparent)]
    Model(#[from] ztrs_model::Error),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
