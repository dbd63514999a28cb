//! The typed error of the metric.

/// What the metric refuses.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A planned pose is NaN or infinite.
    #[error("trajectory {trajectory}, pose {pose}: non-finite value")]
    NonFinitePlan {
        /// Index of the trajectory in the batch.
        trajectory: usize,
        /// Index of the pose in the plan.
        pose: usize,
    },
    /// A plan has no pose.
    #[error("trajectory {trajectory}: empty plan")]
    EmptyPlan {
        /// Index of the trajectory in the batch.
        trajectory: usize,
    },
    /// A score came out NaN or outside [0, 1] (a scene whose numbers overflow the geometry): refused
    /// rather than passed on.
    #[error(
        "scene {scene_id}: trajectory {trajectory}: {field} = {value} is not a score in [0, 1]"
    )]
    NonFiniteScore {
        /// The scene.
        scene_id: String,
        /// Index of the trajectory in the batch (`usize::MAX` for the reference).
        trajectory: usize,
        /// The sub-score.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A conformance case's proposal names a vocabulary entry the caller's vocabulary does not have.
    #[error("proposal {label}: no such entry in the vocabulary")]
    UnknownProposal {
        /// The proposal's label (`vocab#<index>`).
        label: String,
    },
    /// The scene cannot be scored.
    #[error("scene {scene_id}: {field}: {reason}")]
    InvalidScene {
        /// The scene.
        scene_id: String,
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
