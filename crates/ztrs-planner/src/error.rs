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
    /// The route centre line is longer than any road a scene covers ([`crate::MAX_ROUTE_LENGTH_M`]):
    /// resampling it every metre would allocate without bound, so the scene is refused.
    #[error(
        "scene {scene_id}: the route centre line is {length_m:.3e} m long, more than the {max_m} m a \
         scene's route can be (absurd map coordinates?)"
    )]
    RouteTooLong {
        /// The scene.
        scene_id: String,
        /// Its length, m.
        length_m: f64,
        /// The limit, m.
        max_m: f64,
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
