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
