//! The picture of `cargo xtask show-scene`: one scene of a dataset (or its previous frame), found by
//! id, drawn with [`render_bev`] and written as PNG ([`save_scene_png`]); [`Shown`] is the line the
//! command prints.

use crate::{BevOptions, Error, Result, render_bev, save_png};
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_scene::{Dataset, DrivingCommand, Scene};

/// Which scene to draw, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct ShowOptions {
    /// The scene id.
    pub id: String,
    /// Draw the scene's previous frame (t0 − 0.5 s) instead.
    pub previous: bool,
    /// Size, scale and framing.
    pub bev: BevOptions,
}

impl ShowOptions {
    /// A square picture of `size_px`, centred on the ego at `metres_per_px`, or fitting the whole map
    /// (north up) when `fit`.
    #[must_use]
    pub fn square(id: &str, previous: bool, size_px: u32, metres_per_px: f64, fit: bool) -> Self {
        let bev = if fit {
            BevOptions::fit(size_px, size_px)
        } else {
            BevOptions::ego_view(size_px, size_px, metres_per_px)
        };
        ShowOptions {
            id: id.to_string(),
            previous,
            bev,
        }
    }
}

/// What was drawn; `Display` gives the line `show-scene` prints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shown {
    /// The PNG written.
    pub out: PathBuf,
    /// The scene's id (the previous frame's, for one).
    pub id: String,
    /// Agents in the scene.
    pub agents: usize,
    /// Lanes of its map.
    pub lanes: usize,
    /// Traffic lights.
    pub lights: usize,
    /// The ego's driving command.
    pub command: DrivingCommand,
}

impl fmt::Display for Shown {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {} ({}: {} agents, {} lanes, {} lights, command {:?})",
            self.out.display(),
            self.id,
            self.agents,
            self.lanes,
            self.lights,
            self.command
        )
    }
}

/// Draws scene `options.id` of `dataset` (read from `dataset_path`, which errors name) into the PNG
/// `out`.
///
/// # Errors
/// [`Error::NoScene`] for an id the dataset lacks, [`Error::NoPreviousFrame`] when the previous frame
/// is asked for and missing; as [`save_scene_png`].
pub fn show_scene(
    dataset: &Dataset,
    dataset_path: &Path,
    options: &ShowOptions,
    out: &Path,
) -> Result<Shown> {
    let id = &options.id;
    let index = dataset.position(id).ok_or_else(|| Error::NoScene {
        path: dataset_path.to_path_buf(),
        id: id.clone(),
        count: dataset.len(),
    })?;
    let scene = if options.previous {
        dataset
            .previous(index)
            .ok_or_else(|| Error::NoPreviousFrame { id: id.clone() })?
    } else {
        &dataset.entries()[index].scene
    };
    save_scene_png(scene, &options.bev, out)?;
    Ok(Shown {
        out: out.to_path_buf(),
        id: scene.id.clone(),
        agents: scene.agents.len(),
        lanes: scene.map.lanes.len(),
        lights: scene.traffic_lights.len(),
        command: scene.ego.command,
    })
}

/// Renders `scene` with `options` and writes the picture to `out` as PNG.
///
/// # Errors
/// [`Error::InScene`] naming the scene around a drawing error; [`Error::PngEncode`] or [`Error::Io`]
/// from [`save_png`].
pub fn save_scene_png(scene: &Scene, options: &BevOptions, out: &Path) -> Result<()> {
    let pixmap = render_bev(scene, options, None).map_err(|e| Error::InScene {
        id: scene.id.clone(),
        source: Box::new(e),
    })?;
    save_png(&pixmap, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use ztrs_scene::synthetic::{road_key, road_recording};

    fn dataset() -> Dataset {
        let mut d = Dataset::new();
        d.push_recording(Arc::new(road_recording()), vec![road_key(50)])
            .expect("dataset");
        d
    }

    #[test]
    fn a_scene_and_its_previous_frame_are_drawn_and_named() {
        let d = dataset();
        let dir = std::env::temp_dir().join(format!("ztrs-viz-show-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch");
        let id = d.entries()[0].scene.id.clone();
        for previous in [false, true] {
            let out = dir.join(format!("scene-{previous}.png"));
            let options = ShowOptions::square(&id, previous, 200, 0.2, false);
            let shown = show_scene(&d, Path::new("d.ztrs"), &options, &out).expect("drawn");
            let scene = if previous {
                d.previous(0).expect("previous frame")
            } else {
                &d.entries()[0].scene
            };
            assert_eq!(shown.id, scene.id);
            assert_eq!(shown.agents, scene.agents.len());
            let bytes = std::fs::read(&out).expect("png");
            assert!(bytes.starts_with(b"\x89PNG"));
            assert!(shown.to_string().starts_with(&format!(
                "wrote {} ({}: ",
                out.display(),
                scene.id
            )));
        }
        let fit = ShowOptions::square(&id, false, 120, 0.1, true);
        assert_eq!(fit.bev, BevOptions::fit(120, 120));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn an_unknown_id_names_the_dataset_and_the_count() {
        let options = ShowOptions::square("nope", false, 100, 0.1, false);
        let error = show_scene(
            &dataset(),
            Path::new("d.ztrs"),
            &options,
            Path::new("x.png"),
        )
        .expect_err("no such scene");
        assert_eq!(
            error.to_string(),
            "d.ztrs: no scene `nope` (use --list to see the 1 ids)"
        );
    }
}
