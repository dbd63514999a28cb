//! The generator's settings (`xtask/configs/longtail.toml`), read with unknown keys refused and
//! checked in one call (`ztrs_scene::files::read_config`).
//!
//! ```toml
//! [scenes]
//! min_ego_speed_mps = 3.0   # base scenes with a slower ego are skipped (nothing ahead can be met)
//! max_hidden = 4            # recorded objects that may be removed because a hazard's track meets them
//! stride = 1                # every k-th base entry
//! max_scenes = 0            # stop after this many stage-1 scenes (0: no cap)
//!
//! [mix]                     # relative weights of the kinds; a kind left out has weight 0
//! stopped-vehicle = 1.0
//! debris = 1.0
//! pedestrian = 1.0
//! cut-in = 1.0
//! hard-brake = 1.0
//! oncoming-overtake = 1.0
//!
//! [stage2]                  # follow-up starts: every combination of the three lists
//! anchor = "reference"      # around the endpoint of PDM-Closed's plan ("human": the recorded ego's)
//! lateral_m = [-0.5, 0.0, 0.5]
//! heading_deg = [-4.0, 4.0]
//! speed_factor = [0.9, 1.1] # the anchor's speeds scaled (a stopped anchor stays stopped)
//! ```

use crate::error::{Error, Result};
use crate::hazard::Kind;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Which stage-1 endpoint the follow-up scenes start around.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Anchor {
    /// PDM-Closed's plan at 4 s: it sees the hazard, where the recorded human did not.
    Reference,
    /// The recorded ego at 4 s.
    Human,
}

/// Base-scene selection.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenes {
    /// Base scenes with a slower ego are skipped, m/s.
    pub min_ego_speed_mps: f64,
    /// Most recorded objects removed per scene because a hazard's track meets them.
    pub max_hidden: usize,
    /// Every k-th base entry is tried.
    pub stride: usize,
    /// Stop after this many stage-1 scenes (0: no cap).
    pub max_scenes: usize,
}

/// Follow-up starts.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage2 {
    /// Which endpoint they start around.
    pub anchor: Anchor,
    /// Left offsets, m.
    pub lateral_m: Vec<f64>,
    /// Heading changes, degrees.
    pub heading_deg: Vec<f64>,
    /// Speed factors (the anchor's speeds are multiplied by them).
    pub speed_factor: Vec<f64>,
}

impl Stage2 {
    /// Every (lateral m, heading rad, speed factor) combination, in list order.
    pub fn perturbations(&self) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for &l in &self.lateral_m {
            for &h in &self.heading_deg {
                for &v in &self.speed_factor {
                    out.push([l, h.to_radians(), v]);
                }
            }
        }
        out
    }
}

/// The generator's settings.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LongtailConfig {
    /// Base-scene selection.
    pub scenes: Scenes,
    /// Relative weight per kind.
    pub mix: BTreeMap<Kind, f64>,
    /// Follow-up starts.
    pub stage2: Stage2,
}

impl LongtailConfig {
    /// Parses and checks `text`; `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::Scene`] when the text is not TOML of known keys (key, line and column);
    /// [`Error::Config`] naming the field of a bad value.
    pub fn from_toml(text: &str, path: &Path) -> Result<LongtailConfig> {
        ztrs_scene::files::parse_config(text, path)
    }

    /// Reads and checks the file at `path`.
    ///
    /// # Errors
    /// [`Error::Scene`] when the file cannot be read or is not TOML of known keys; [`Error::Config`]
    /// naming the field of a bad value.
    pub fn load(path: &Path) -> Result<LongtailConfig> {
        ztrs_scene::files::read_config(path)
    }

    /// The kind with cumulative weight `u` in [0, 1) of the mix (kinds in name order).
    pub fn pick(&self, u: f64) -> Kind {
        let total: f64 = self.mix.values().sum();
        let mut acc = 0.0;
        let mut last = Kind::StoppedVehicle;
        for (kind, w) in &self.mix {
            if *w <= 0.0 {
                continue;
            }
            acc += w / total;
            last = *kind;
            if u < acc {
                return *kind;
            }
        }
        last
    }
}

impl ztrs_scene::files::Config for LongtailConfig {
    type Error = Error;

    fn validate(&self, path: &Path) -> Result<()> {
        let fail = |field: &str, reason: &str| {
            Err(Error::Config {
                path: path.to_path_buf(),
                field: field.into(),
                reason: reason.into(),
            })
        };
        if !(self.scenes.min_ego_speed_mps.is_finite() && self.scenes.min_ego_speed_mps >= 0.0) {
            return fail("scenes.min_ego_speed_mps", "expected a finite number >= 0");
        }
        if self.scenes.stride == 0 {
            return fail("scenes.stride", "expected an integer >= 1");
        }
        if self.mix.values().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return fail("mix", "weights must be finite and >= 0");
        }
        if self.mix.values().sum::<f64>() <= 0.0 {
            return fail("mix", "at least one kind needs a weight > 0");
        }
        let lists = [
            ("stage2.lateral_m", &self.stage2.lateral_m, 2.0),
            ("stage2.heading_deg", &self.stage2.heading_deg, 30.0),
        ];
        for (field, list, bound) in lists {
            if list.is_empty() {
                return fail(field, "expected at least one value");
            }
            if list.iter().any(|v| !(v.is_finite() && v.abs() <= bound)) {
                return fail(field, &format!("values must be finite and within ±{bound}"));
            }
        }
        if self.stage2.speed_factor.is_empty()
            || self
                .stage2
                .speed_factor
                .iter()
                .any(|v| !(v.is_finite() && (0.5..=1.5).contains(v)))
        {
            return fail(
                "stage2.speed_factor",
                "expected at least one factor, each within 0.5..=1.5",
            );
        }
        Ok(())
    }
}
