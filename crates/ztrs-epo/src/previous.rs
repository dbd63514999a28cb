//! a_{t−1}'s comfort series: the trajectory the network chose on the frame 0.5 s earlier, tracked from
//! that frame's ego state exactly as the reward table tracks every vocabulary entry (LQR + kinematic
//! bicycle of `ztrs-epdms`, the ZTRS comfort features on all 41 simulated states), so that EC compares
//! like with like.

use crate::error::{Error, Result};
use ztrs_epdms::comfort::ComfortSeries;
use ztrs_scene::{Pose, Scene};

/// The comfort series of `local` (poses at 0.1 s steps in `previous`'s rear-axle frame at its t0, as a
/// vocabulary entry) driven in the scene `previous`.
///
/// # Errors
/// [`Error::Input`] for an empty plan or a non-finite pose.
pub fn chosen_series(previous: &Scene, local: &[Pose]) -> Result<ComfortSeries> {
    // `entry_comfort` refuses an empty plan or a non-finite pose, naming the scene.
    ztrs_rewards::compute::entry_comfort(previous, local).map_err(|e| Error::Input {
        what: "a_(t-1)".into(),
        reason: e.to_string(),
    })
}
