//! The [`Planner`] trait and the planners that exist today: PDM-Closed, the recorded human and
//! constant velocity, with [`planner_by_name`] for the command line.

use crate::error::{Error, Result};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Pose, Scene};

/// Poses in a plan: 0.1 … 4.0 s.
pub const PLAN_POSES: usize = 40;

/// The names [`planner_by_name`] knows, in the order reports list them.
pub const PLANNER_NAMES: [&str; 3] = ["pdm-closed", "human", "constant-velocity"];

/// A planner under evaluation: one scene in, one trajectory out.
///
/// The trajectory is [`PLAN_POSES`] poses at 0.1 … 4.0 s in the ego's rear-axle frame at t0 (x forward,
/// y left, heading relative), what `ztrs_epdms::score::Scorer::score_batch` takes; shorter plans are
/// held at their last pose by the scorer. `Ok(None)` means the planner has nothing for this scene (the
/// protocol counts it as a skip); `Err` stops the evaluation.
///
/// `reference` is the scene's PDM-Closed reference plan (global rear-axle poses at 0.1 s from t0, as
/// `Scene::reference_plan` stores them) when the caller already has it: the protocol always passes the
/// plan it normalises EP with, so that PDM-Closed is not planned twice. Other planners ignore it.
///
/// The trait is object-safe and `Send + Sync` so that the protocol can run one planner on many scenes
/// in parallel behind `&dyn Planner`.
pub trait Planner: Send + Sync {
    /// The name used in reports (`pdm-closed`, `human`, ...).
    fn name(&self) -> &str;

    /// The planner's trajectory for `scene` (see the trait documentation).
    ///
    /// # Errors
    /// Whatever stops the planner on this scene, naming the scene.
    fn plan(&self, scene: &Scene, reference: Option<&[Pose]>) -> Result<Option<Vec<Pose>>>;
}

/// PDM-Closed as a planner: the first 4 s of the reference plan (the one given, else the scene's own),
/// else a plan made now with [`ztrs_planner::plan`]. A stored plan shorter than 41 poses gives `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct PdmClosed {
    /// Settings for scenes that have no plan yet.
    pub config: PdmClosedConfig,
}

impl PdmClosed {
    /// PDM-Closed with these settings.
    pub fn new(config: PdmClosedConfig) -> Self {
        PdmClosed { config }
    }
}

/// The 40 local poses (0.1 … 4.0 s) of a global plan that starts at t0, or `None` when it is shorter
/// than 41 poses.
pub fn local_plan(scene: &Scene, global: &[Pose]) -> Option<Vec<Pose>> {
    let ego = scene.ego.current.pose;
    global
        .get(1..=PLAN_POSES)
        .map(|plan| plan.iter().map(|p| ego.to_local_pose(p)).collect())
}

impl Planner for PdmClosed {
    fn name(&self) -> &str {
        "pdm-closed"
    }

    fn plan(&self, scene: &Scene, reference: Option<&[Pose]>) -> Result<Option<Vec<Pose>>> {
        if let Some(global) = reference.or(scene.reference_plan.as_deref()) {
            return Ok(local_plan(scene, global));
        }
        let plan = ztrs_planner::plan(scene, &self.config).map_err(|source| Error::Planning {
            scene_id: scene.id.clone(),
            field: "plan",
            source: Box::new(source),
        })?;
        Ok(local_plan(scene, &plan.poses))
    }
}

/// The recorded human: the scene's recorded future (`None` without one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Human;

impl Planner for Human {
    fn name(&self) -> &str {
        "human"
    }

    fn plan(&self, scene: &Scene, _reference: Option<&[Pose]>) -> Result<Option<Vec<Pose>>> {
        Ok(scene.ego.recorded_future_local())
    }
}

/// Constant velocity: straight ahead at the ego's forward speed at t0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConstantVelocity;

impl Planner for ConstantVelocity {
    fn name(&self) -> &str {
        "constant-velocity"
    }

    fn plan(&self, scene: &Scene, _reference: Option<&[Pose]>) -> Result<Option<Vec<Pose>>> {
        let v = scene.ego.current.vx;
        Ok(Some(
            (1..=PLAN_POSES)
                .map(|k| Pose::new(v * 0.1 * k as f64, 0.0, 0.0))
                .collect(),
        ))
    }
}

/// The planner with this command-line name (one of [`PLANNER_NAMES`]); `config` is PDM-Closed's.
///
/// # Errors
/// [`Error::UnknownPlanner`] for any other name.
pub fn planner_by_name(name: &str, config: &PdmClosedConfig) -> Result<Box<dyn Planner>> {
    Ok(match name {
        "pdm-closed" => Box::new(PdmClosed::new(config.clone())),
        "human" => Box::new(Human),
        "constant-velocity" => Box::new(ConstantVelocity),
        other => {
            return Err(Error::UnknownPlanner {
                name: other.to_string(),
            });
        }
    })
}
