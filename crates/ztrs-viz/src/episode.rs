//! Pictures of a driven episode (a closed loop): at every key frame (a new plan) the scene the planner
//! saw with the ego's path so far and the plan it just made drawn over it; a strip of these panels side
//! by side over a band of words, and the frames of an animation. The caller drives the episode and
//! hands each key frame in ([`EpisodeFilm::key_frame`]); the words come as plain text and numbers
//! ([`EpisodeCaption`]), so that this crate knows nothing of how episodes are driven or scored.

use crate::animation::save_gif;
use crate::error::{Error, Result};
use crate::legend::Annotation;
use crate::{BevOptions, Overlay, ScoredTrajectory, render_bev, save_png, score_rgb, side_by_side};
use std::path::{Path, PathBuf};
use tiny_skia::Pixmap;
use ztrs_scene::{Pose, Scene};

/// The score colour of the path driven so far (yellow).
const PATH_SCORE: f32 = 0.5;
/// The score colour of the plan just made (green).
const PLAN_SCORE: f32 = 1.0;
/// The height of the strip's band of words, pixels.
const BAND_PX: u32 = 64;

/// The words under a strip: who drove which episode and how it ended.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeCaption {
    /// Who drove (e.g. `pdm-closed (idm traffic)`).
    pub who: String,
    /// The episode's id.
    pub episode: String,
    /// How it ended, in words.
    pub ended: String,
    /// Its HD-Score.
    pub hd_score: f64,
    /// Its route completion.
    pub route_completion: f64,
}

/// The panels and animation frames of one episode, collected key frame by key frame: every key frame
/// whose index is a multiple of the panel step (the key frames nearest to one second apart) becomes a
/// panel, at most [`EpisodeFilm::MAX_PANELS`]; with an animation, every key frame becomes a frame, at
/// most [`EpisodeFilm::MAX_FRAMES`]. Each is a [`EpisodeFilm::PANEL_PX`]-pixel square view centred on
/// the ego at [`EpisodeFilm::METRES_PER_PX`].
#[derive(Debug)]
pub struct EpisodeFilm {
    key_frame_s: f64,
    panel_every: usize,
    animate: bool,
    seen: usize,
    panels: Vec<Pixmap>,
    frames: Vec<Pixmap>,
    failure: Option<(usize, String)>,
}

impl EpisodeFilm {
    /// The most panels a strip has.
    pub const MAX_PANELS: usize = 16;
    /// The most frames an animation has.
    pub const MAX_FRAMES: usize = 60;
    /// The side of a panel, pixels.
    pub const PANEL_PX: u32 = 360;
    /// The scale of a panel, metres per pixel.
    pub const METRES_PER_PX: f64 = 0.15;

    /// An empty film of key frames `key_frame_s` seconds apart (the re-planning interval); with
    /// `animate`, also an animation's frames.
    ///
    /// # Errors
    /// [`Error::InvalidOptions`] for an interval that is not a finite number of seconds from 0.01 s
    /// to 655 s (a GIF frame's delay is whole hundredths in 16 bits).
    pub fn new(key_frame_s: f64, animate: bool) -> Result<Self> {
        if !(key_frame_s.is_finite() && (0.01..=655.0).contains(&key_frame_s)) {
            return Err(Error::InvalidOptions(format!(
                "key frames {key_frame_s} s apart: expected 0.01 s to 655 s"
            )));
        }
        Ok(EpisodeFilm {
            key_frame_s,
            panel_every: ((1.0 / key_frame_s).round() as usize).max(1),
            animate,
            seen: 0,
            panels: Vec::new(),
            frames: Vec::new(),
            failure: None,
        })
    }

    /// One key frame: `scene` as the planner saw it, `plan` (global rear-axle poses) and the ego's
    /// `path` so far. A drawing failure is kept (and later key frames are not drawn):
    /// [`EpisodeFilm::strip`] reports it.
    pub fn key_frame(&mut self, scene: &Scene, plan: &[Pose], path: &[Pose]) {
        let wanted_panel =
            self.seen.is_multiple_of(self.panel_every) && self.panels.len() < Self::MAX_PANELS;
        let wanted_frame = self.animate && self.frames.len() < Self::MAX_FRAMES;
        let index = self.seen;
        self.seen += 1;
        if !(wanted_panel || wanted_frame) || self.failure.is_some() {
            return;
        }
        let overlay = Overlay {
            trajectories: vec![
                ScoredTrajectory {
                    poses: path.to_vec(),
                    score: PATH_SCORE,
                },
                ScoredTrajectory {
                    poses: plan.to_vec(),
                    score: PLAN_SCORE,
                },
            ],
            shapes: Vec::new(),
        };
        let options = BevOptions::ego_view(Self::PANEL_PX, Self::PANEL_PX, Self::METRES_PER_PX);
        match render_bev(scene, &options, Some(&overlay)) {
            Ok(p) => match (wanted_panel, wanted_frame) {
                (true, true) => {
                    self.frames.push(p.clone());
                    self.panels.push(p);
                }
                (true, false) => self.panels.push(p),
                _ => self.frames.push(p),
            },
            Err(e) => self.failure = Some((index, e.to_string())),
        }
    }

    /// The panels so far.
    pub fn panels(&self) -> &[Pixmap] {
        &self.panels
    }

    /// The animation's frames so far (none without an animation).
    pub fn frames(&self) -> &[Pixmap] {
        &self.frames
    }

    /// Seconds between two panels.
    pub fn panel_spacing_s(&self) -> f64 {
        self.panel_every as f64 * self.key_frame_s
    }

    /// The strip: the panels left to right over a band of words (who drove which episode, how it
    /// ended, its HD-Score and route completion, and the colours of the path and the plan).
    ///
    /// # Errors
    /// [`Error::KeyFrame`] for the first key frame that could not be drawn; [`Error::NothingToDraw`]
    /// when no key frame came.
    pub fn strip(&self, caption: &EpisodeCaption) -> Result<Pixmap> {
        if let Some((key_frame, reason)) = &self.failure {
            return Err(Error::KeyFrame {
                episode: caption.episode.clone(),
                key_frame: *key_frame,
                reason: reason.clone(),
            });
        }
        if self.panels.is_empty() {
            return Err(Error::NothingToDraw {
                what: format!("episode {} (no key frame)", caption.episode),
            });
        }
        let spacing = self.panel_spacing_s();
        let every = if spacing == 1.0 {
            "one panel per second".to_string()
        } else {
            format!("one panel every {spacing} s")
        };
        let words = Annotation {
            lines: vec![
                format!(
                    "{} driving {} in a closed loop: {every}, left to right",
                    caption.who, caption.episode
                ),
                format!(
                    "ended: {}; HD-Score {:.3}, route completion {:.3}",
                    caption.ended, caption.hd_score, caption.route_completion
                ),
            ],
            keys: vec![
                (score_rgb(PATH_SCORE), "the path driven so far".into()),
                (score_rgb(PLAN_SCORE), "the plan at that moment".into()),
            ],
        };
        let refs: Vec<&Pixmap> = self.panels.iter().collect();
        side_by_side(&refs, BAND_PX, &words)
    }

    /// Writes the strip to `png` and, with an animation, its frames beside it (`.gif`, one frame per
    /// key frame in real time, looping).
    ///
    /// # Errors
    /// As [`EpisodeFilm::strip`], [`save_png`] and [`save_gif`].
    pub fn save(&self, caption: &EpisodeCaption, png: &Path) -> Result<SavedFilm> {
        let strip = self.strip(caption)?;
        save_png(&strip, png)?;
        let gif = if self.animate {
            let path = png.with_extension("gif");
            let delay_cs = (self.key_frame_s * 100.0).round() as u16;
            save_gif(&self.frames, delay_cs, &path)?;
            Some((path, self.frames.len()))
        } else {
            None
        };
        Ok(SavedFilm {
            png: png.to_path_buf(),
            panels: self.panels.len(),
            panel_spacing_s: self.panel_spacing_s(),
            gif,
            frame_s: self.key_frame_s,
            ended: caption.ended.clone(),
            hd_score: caption.hd_score,
        })
    }
}

/// What [`EpisodeFilm::save`] wrote; its `Display` says it (the GIF's line first, then the strip's).
#[derive(Clone, Debug, PartialEq)]
pub struct SavedFilm {
    /// The strip.
    pub png: PathBuf,
    /// Its panels.
    pub panels: usize,
    /// Seconds between two panels.
    pub panel_spacing_s: f64,
    /// The animation and its frame count, if one was made.
    pub gif: Option<(PathBuf, usize)>,
    /// Seconds per animation frame.
    pub frame_s: f64,
    /// How the episode ended, as the caption said it.
    pub ended: String,
    /// Its HD-Score.
    pub hd_score: f64,
}

impl std::fmt::Display for SavedFilm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some((path, frames)) = &self.gif {
            writeln!(
                f,
                "wrote {} ({frames} frames, {} s each)",
                path.display(),
                self.frame_s
            )?;
        }
        write!(
            f,
            "wrote {} ({} panels, {} s apart; yellow: the path so far, green: the plan; {}, \
             HD-Score {:.3})",
            self.png.display(),
            self.panels,
            self.panel_spacing_s,
            self.ended,
            self.hd_score
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ztrs_scene::synthetic;

    fn ahead(scene: &Scene, metres: f64) -> Vec<Pose> {
        let ego = scene.ego.current.pose;
        (1..=40)
            .map(|k| {
                let [x, y] = ego.offset(metres * f64::from(k) / 40.0, 0.0);
                Pose::new(x, y, ego.heading)
            })
            .collect()
    }

    fn caption() -> EpisodeCaption {
        EpisodeCaption {
            who: "pdm-closed (idm traffic)".into(),
            episode: "road/t50".into(),
            ended: "Completed".into(),
            hd_score: 0.875,
            route_completion: 1.0,
        }
    }

    #[test]
    fn every_other_key_frame_is_a_panel_and_every_one_a_frame() {
        let scene = synthetic::road_scene();
        let plan = ahead(&scene, 20.0);
        let path = vec![scene.ego.current.pose];
        let mut film = EpisodeFilm::new(0.5, true).unwrap();
        for _ in 0..5 {
            film.key_frame(&scene, &plan, &path);
        }
        assert_eq!((film.panels().len(), film.frames().len()), (3, 5));
        assert_eq!(film.panel_spacing_s(), 1.0);
        let strip = film.strip(&caption()).unwrap();
        assert_eq!(
            (strip.width(), strip.height()),
            (3 * EpisodeFilm::PANEL_PX, EpisodeFilm::PANEL_PX + BAND_PX)
        );
        // The panel and the first frame are the same picture.
        assert_eq!(film.panels()[0], film.frames()[0]);

        let mut still = EpisodeFilm::new(0.5, false).unwrap();
        for _ in 0..(2 * EpisodeFilm::MAX_PANELS + 4) {
            still.key_frame(&scene, &plan, &path);
        }
        assert_eq!(still.panels().len(), EpisodeFilm::MAX_PANELS);
        assert!(still.frames().is_empty());
    }

    #[test]
    fn a_drawing_failure_or_no_key_frame_is_an_error() {
        let scene = synthetic::road_scene();
        let mut film = EpisodeFilm::new(0.5, false).unwrap();
        assert!(matches!(
            film.strip(&caption()),
            Err(Error::NothingToDraw { .. })
        ));
        let broken = vec![Pose::new(f64::NAN, 0.0, 0.0); 40];
        film.key_frame(&scene, &broken, &[]);
        film.key_frame(&scene, &ahead(&scene, 20.0), &[]);
        let e = film.strip(&caption()).unwrap_err();
        assert!(
            matches!(&e, Error::KeyFrame { key_frame: 0, reason, .. } if reason.contains("non-finite")),
            "{e}"
        );
        assert_eq!(
            film.panels().len(),
            0,
            "no key frame is drawn after a failure"
        );
        assert!(EpisodeFilm::new(0.0, false).is_err());
        assert!(EpisodeFilm::new(f64::NAN, false).is_err());
    }

    #[test]
    fn the_saved_film_says_what_it_wrote() {
        let saved = SavedFilm {
            png: "d/pdm-closed-road_t50.png".into(),
            panels: 15,
            panel_spacing_s: 1.0,
            gif: Some(("d/pdm-closed-road_t50.gif".into(), 30)),
            frame_s: 0.5,
            ended: "Completed".into(),
            hd_score: 0.875,
        };
        assert_eq!(
            saved.to_string(),
            "wrote d/pdm-closed-road_t50.gif (30 frames, 0.5 s each)\n\
             wrote d/pdm-closed-road_t50.png (15 panels, 1 s apart; yellow: the path so far, \
             green: the plan; Completed, HD-Score 0.875)"
        );
    }
}
