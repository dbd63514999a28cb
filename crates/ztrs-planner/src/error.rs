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
    /// A plan could not be stored in the dataset.
    #[error("{0}")]
    Dataset(ztrs_scene::Error),
}

impl Error {
    /// Why a scene could not be planned, without the scene's id, so that failures group by reason
    /// ([`crate::plan_dataset`] counts them so).
    #[must_use]
    pub fn reason(&self) -> String {
        match self {
            Error::InvalidScene { field, reason, .. } => format!("{field}: {reason}"),
            Error::NoRoute { .. } => {
                "no route: no route lane with a centre line and no route.centerline".to_string()
            }
            Error::RouteTooLong {
                length_m, max_m, ..
            } => format!(
                "the route centre line is {length_m:.3e} m long, more than the {max_m} m a \
                 scene's route can be (absurd map coordinates?)"
            ),
            Error::Scoring { source, .. } => format!("scoring the proposals: {source}"),
            Error::InvalidConfig { .. } | Error::Dataset(_) => self.to_string(),
        }
    }
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::Error;

    /// A scene's error is its id and then its reason: `reason` is the text after the id.
    #[test]
    fn the_reason_is_the_message_without_the_scene() {
        let errors = [
            Error::InvalidScene {
                scene_id: "a/b".into(),
                field: "ego.state".into(),
                reason: "not finite".into(),
            },
            Error::NoRoute {
                scene_id: "a/b".into(),
            },
            Error::RouteTooLong {
                scene_id: "a/b".into(),
                length_m: 1.5e6,
                max_m: 100_000.0,
            },
        ];
        for e in errors {
            assert_eq!(format!("scene a/b: {}", e.reason()), e.to_string());
        }
    }
}
