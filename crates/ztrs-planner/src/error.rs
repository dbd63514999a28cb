//! The typed error of the planner.

/// What the planner refuses.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("PDM-Closed config: {field}: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The scene cannot be planned in (a non-finite ego state, for example).
    #[error("scene {scene_id}: {field}: {reason}")]
    InvalidScene {
        /// The scene.
        scene_id: String,
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The scene has neither usable route lanes nor a route centre line.
    #[error("scene {scene_id}: no route: no route lane with a centre line and no route.centerline")]
    NoRoute {
        /// The scene.
        scene_id: String,
    },
    /// The metric refused the scoring scene or a proposal.
    #[error("scene {scene_id}: scoring the proposals: {source}")]
    Scoring {
        /// The scene.
        scene_id: String,
        /// The metric's error.
        source: ztrs_epdms::Error,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
