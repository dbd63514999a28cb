//! `bench viz`: milliseconds per bird's-eye-view picture (`ztrs-viz`) of a conformance scene, in three
//! framings and with up to 2048 vocabulary trajectories drawn over it; each picture is drawn once to
//! warm up, then `repeats` times (the best counts).

use crate::{Error, Result, best_of};
use std::fmt;
use std::path::PathBuf;
use ztrs_epdms::simulation::compose_plan;
use ztrs_scene::Scene;
use ztrs_viz::{BevOptions, Overlay, ScoredTrajectory, render_bev};
use ztrs_vocab::Vocabulary;

/// Trajectories drawn over the scene in the overlay picture (at most).
pub const TRAJECTORIES: usize = 2048;

/// What to measure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The conformance case whose scene is drawn.
    pub case: PathBuf,
    /// The vocabulary whose first [`TRAJECTORIES`] entries are drawn over it.
    pub vocab: PathBuf,
    /// Timed repetitions (the best counts).
    pub repeats: usize,
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The scene id.
    pub scene_id: String,
    /// Map polygons of the scene.
    pub polygons: usize,
    /// Agents of the scene.
    pub agents: usize,
    /// Trajectories in the overlay.
    pub trajectories: usize,
    /// Per picture ([`pictures`]): its name and the best time, seconds.
    pub pictures: Vec<(&'static str, f64)>,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "scene: {}  polygons: {}  agents: {}  trajectories: {}",
            self.scene_id, self.polygons, self.agents, self.trajectories
        )?;
        for (name, best) in &self.pictures {
            writeln!(f, "{name}: {:.1} ms per picture", best * 1e3)?;
        }
        Ok(())
    }
}

/// The first [`TRAJECTORIES`] entries of `vocab` from the ego of `scene`, in global poses, scored by
/// their index (red to green).
///
/// # Errors
/// [`Error::Input`] when an entry cannot be read.
pub fn overlay(scene: &Scene, vocab: &Vocabulary) -> Result<Overlay> {
    let ego = scene.ego.current.pose;
    let n = vocab.len().min(TRAJECTORIES);
    let trajectories = (0..n)
        .map(|i| {
            let local = vocab
                .poses(i)
                .ok_or_else(|| Error::input("vocabulary entry", format!("{i} out of range")))?;
            Ok(ScoredTrajectory {
                poses: compose_plan(&ego, &local, 0.1)[1..].to_vec(),
                score: i as f32 / n.max(1) as f32,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Overlay {
        trajectories,
        shapes: Vec::new(),
    })
}

/// The pictures timed: name, framing, and whether the overlay is drawn.
pub fn pictures() -> [(&'static str, BevOptions, bool); 4] {
    [
        (
            "ego view 1000x1000 at 0.1 m/px",
            BevOptions::ego_view(1000, 1000, 0.1),
            false,
        ),
        (
            "ego view 1000x1000 at 0.5 m/px",
            BevOptions::ego_view(1000, 1000, 0.5),
            false,
        ),
        ("fit 1200x1200", BevOptions::fit(1200, 1200), false),
        (
            "ego view + trajectories",
            BevOptions::ego_view(1000, 1000, 0.1),
            true,
        ),
    ]
}

/// Times every picture of [`pictures`].
///
/// # Errors
/// The case or vocabulary cannot be read; [`Error::Viz`] when a picture cannot be drawn.
pub fn run(options: &Options) -> Result<Report> {
    let vocab = Vocabulary::load_npy(&options.vocab)?;
    let scene = ztrs_conformance::read_case_scene(&options.case)?;
    let overlay = overlay(&scene, &vocab)?;
    let mut timed = Vec::new();
    for (name, framing, drawn) in pictures() {
        let over = drawn.then_some(&overlay);
        let _ = render_bev(&scene, &framing, over)?; // warm-up
        let (best, ()) = best_of(options.repeats, || {
            let _ = render_bev(&scene, &framing, over)?;
            Ok(())
        })?;
        timed.push((name, best));
    }
    Ok(Report {
        scene_id: scene.id.clone(),
        polygons: scene.map.polygons.len(),
        agents: scene.agents.len(),
        trajectories: overlay.trajectories.len(),
        pictures: timed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::repository;

    #[test]
    fn the_overlay_has_the_first_entries_in_global_poses() {
        let scene =
            ztrs_conformance::read_case_scene(&repository().join(crate::FULL_VOCABULARY_CASE))
                .unwrap();
        let vocab = Vocabulary::load_npy(&repository().join(crate::VOCABULARY)).unwrap();
        let overlay = overlay(&scene, &vocab).unwrap();
        assert_eq!(overlay.trajectories.len(), TRAJECTORIES);
        assert!(overlay.trajectories.iter().all(|t| t.poses.len() == 40));
        assert_eq!(overlay.trajectories[0].score, 0.0);
        let last = overlay.trajectories[TRAJECTORIES - 1].score;
        assert!(last > 0.99 && last < 1.0, "{last}");
    }

    #[test]
    fn every_picture_is_timed_and_printed() {
        let report = run(&Options {
            case: repository().join("data-fixtures/conformance/epdms/v_curve_1050.json.gz"),
            vocab: repository().join(crate::VOCABULARY),
            repeats: 1,
        })
        .unwrap();
        let text = report.to_string();
        assert_eq!(text.lines().count(), 1 + pictures().len(), "{text}");
        assert!(text.contains("ego view + trajectories: "), "{text}");
        assert_eq!(report.trajectories, TRAJECTORIES);
    }
}
