//! `bench render`: camera and BEV sensor frames (`ztrs-render`) per second on one thread over the
//! scenes of a dataset or of CommonRoad files imported on the fly (at most `max_scenes`, spread
//! evenly over them, [`thin`]). Every scene is
//! rendered once per pass, by source group and sensor; each (group, sensor) is rendered one warm-up
//! pass, then `repeats` passes, the best counting. The BEV gets the agent boxes before t0 from the
//! scene's recording ([`PastAgents::of_entry`]).

use crate::{Error, Result, Scenes, best_of};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::PathBuf;
use ztrs_agent::sensor::Sensor;
use ztrs_render::{CameraRenderer, PastAgents, SensorConfig};
use ztrs_scene::{Dataset, EntryOrigin, Progress, SceneKey};

/// What to measure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The scenes rendered.
    pub scenes: Scenes,
    /// Sensor settings (TOML with a `[sensor]` table).
    pub sensor_config: PathBuf,
    /// Render at most this many scenes (spread evenly over the dataset).
    pub max_scenes: usize,
    /// Timed passes (the best counts).
    pub repeats: usize,
}

/// One source group's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupRow {
    /// The source group (`sind`, `ngsim`, ...).
    pub group: String,
    /// Its scenes.
    pub scenes: usize,
    /// The best pass of the camera over them, seconds.
    pub camera_s: f64,
    /// The best pass of the BEV over them, seconds.
    pub bev_s: f64,
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Scenes rendered.
    pub scenes: usize,
    /// The settings used.
    pub config: SensorConfig,
    /// Where they were read from.
    pub config_path: PathBuf,
    /// Per source group, in name order.
    pub groups: Vec<GroupRow>,
}

impl Report {
    /// Frames per second on one core over every scene: camera, then BEV.
    pub fn frames_per_s(&self) -> [f64; 2] {
        let camera: f64 = self.groups.iter().map(|g| g.camera_s).sum();
        let bev: f64 = self.groups.iter().map(|g| g.bev_s).sum();
        [self.scenes as f64 / camera, self.scenes as f64 / bev]
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let config = &self.config;
        writeln!(
            f,
            "scenes: {}  camera: {} x {} ({} views)  bev: {} channels x {} x {}  config: {}",
            self.scenes,
            config.camera.height_px,
            config.camera.width_px(),
            config.camera.views.len(),
            config.bev.channels.len(),
            config.bev.height_px,
            config.bev.width_px,
            self.config_path.display()
        )?;
        for row in &self.groups {
            writeln!(
                f,
                "  {:<12} {:>6} scenes: camera {:.1} us, bev {:.1} us per frame",
                row.group,
                row.scenes,
                row.camera_s * 1e6 / row.scenes as f64,
                row.bev_s * 1e6 / row.scenes as f64
            )?;
        }
        for (sensor, per_s) in ["camera", "bev"].into_iter().zip(self.frames_per_s()) {
            writeln!(
                f,
                "{sensor}_frames_per_s_per_core: {per_s:.0}  ({:.1} us per frame)",
                1e6 / per_s
            )?;
        }
        Ok(())
    }
}

/// `n` scenes spread evenly over `dataset`, with their recordings (so that past agents stay
/// available); the whole dataset when it has no more than `n`.
///
/// # Errors
/// [`Error::Scene`] when the thinned dataset refuses an entry (it never should: ids stay unique).
pub fn thin(dataset: &Dataset, n: usize) -> Result<Dataset> {
    if dataset.len() <= n {
        return Ok(dataset.clone());
    }
    let step = dataset.len() as f64 / n as f64;
    let keep: BTreeSet<usize> = (0..n).map(|k| (k as f64 * step) as usize).collect();
    let mut out = Dataset::new();
    let mut by_recording: BTreeMap<usize, Vec<SceneKey>> = BTreeMap::new();
    for &i in &keep {
        match dataset.origin(i) {
            Some(EntryOrigin::Recording {
                recording,
                key,
                edit: None,
            }) => {
                by_recording
                    .entry(*recording)
                    .or_default()
                    .push(key.clone());
            }
            _ => out.push(dataset.entries()[i].clone())?,
        }
    }
    for (r, keys) in by_recording {
        out.push_recording(dataset.recordings()[r].clone(), keys)?;
    }
    Ok(out)
}

/// Times both sensors over the scenes (thinned to [`Options::max_scenes`]); `progress` sees their
/// import.
///
/// # Errors
/// As [`Scenes::load`]; [`Error::Render`] when the sensor config cannot be read, [`Error::Agent`]
/// when a frame cannot be drawn, [`Error::Input`] for a dataset without scenes.
pub fn run(options: &Options, progress: &dyn Progress) -> Result<Report> {
    let dataset = options.scenes.load(progress)?;
    let dataset = &if dataset.len() > options.max_scenes {
        thin(&dataset, options.max_scenes)?
    } else {
        dataset
    };
    let config = SensorConfig::from_toml_file(&options.sensor_config)?;
    if dataset.is_empty() {
        return Err(Error::input("bench render", "the dataset has no scenes"));
    }
    let camera = CameraRenderer::new(&config.camera)?;
    let past: Vec<Vec<PastAgents>> = (0..dataset.len())
        .map(|i| PastAgents::of_entry(dataset, i))
        .collect();
    let mut groups: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, entry) in dataset.entries().iter().enumerate() {
        groups
            .entry(entry.scene.source.group.as_str())
            .or_default()
            .push(i);
    }
    let mut rows = Vec::new();
    for (group, indices) in &groups {
        let mut per_sensor = [0.0f64; 2];
        for (k, sensor) in [Sensor::Camera, Sensor::Bev].into_iter().enumerate() {
            let pass = || -> Result<()> {
                for &i in indices {
                    let scene = &dataset.entries()[i].scene;
                    let frame =
                        ztrs_agent::sensor::render(sensor, scene, &past[i], &config, &camera)?;
                    std::hint::black_box(&frame.data);
                }
                Ok(())
            };
            pass()?; // warm-up
            per_sensor[k] = best_of(options.repeats, pass)?.0;
        }
        rows.push(GroupRow {
            group: (*group).to_string(),
            scenes: indices.len(),
            camera_s: per_sensor[0],
            bev_s: per_sensor[1],
        });
    }
    Ok(Report {
        scenes: dataset.len(),
        config,
        config_path: options.sensor_config.clone(),
        groups: rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{fixtures, repository};

    fn fixture_dataset() -> Dataset {
        let import = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(
            &repository().join("xtask/configs/import.toml"),
        )
        .unwrap();
        let file = ztrs_import::commonroad::import_file(
            &fixtures().join("commonroad/ngsim/USA_US101-16_1_T-1.xml.gz"),
            &import,
        )
        .unwrap();
        let mut dataset = Dataset::new();
        dataset.push_cut(file.cut).unwrap();
        dataset
    }

    #[test]
    fn thinning_keeps_evenly_spread_scenes_with_their_past() {
        let dataset = fixture_dataset();
        let n = 5;
        assert!(dataset.len() > 2 * n, "{} scenes", dataset.len());
        let thinned = thin(&dataset, n).unwrap();
        assert_eq!(thinned.len(), n);
        let step = dataset.len() as f64 / n as f64;
        for (k, entry) in thinned.entries().iter().enumerate() {
            let i = (k as f64 * step) as usize;
            assert_eq!(entry.scene.id, dataset.entries()[i].scene.id);
            assert_eq!(
                PastAgents::of_entry(&thinned, k),
                PastAgents::of_entry(&dataset, i),
                "{}",
                entry.scene.id
            );
        }
        assert!(
            PastAgents::of_entry(&thinned, 1)
                .iter()
                .any(|p| !p.boxes.is_empty()),
            "no past boxes at all"
        );
        assert_eq!(thin(&dataset, dataset.len()).unwrap().len(), dataset.len());
    }

    #[test]
    fn both_sensors_are_timed_per_group() {
        let options = Options {
            scenes: Scenes::CommonRoad {
                inputs: vec![fixtures().join("commonroad/ngsim/USA_US101-16_1_T-1.xml.gz")],
                config: repository().join(crate::IMPORT_CONFIG),
            },
            sensor_config: repository().join("xtask/configs/sensor.toml"),
            max_scenes: 3,
            repeats: 1,
        };
        let report = run(&options, &ztrs_scene::Silent).unwrap();
        assert_eq!(report.scenes, 3);
        assert_eq!(report.groups.len(), 1);
        let text = report.to_string();
        assert_eq!(text.lines().count(), 4, "{text}");
        assert!(text.contains("camera_frames_per_s_per_core: "), "{text}");
        let dir = std::env::temp_dir().join(format!("ztrs-bench-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let empty = dir.join("empty.ztrs");
        Dataset::new().save(&empty).unwrap();
        let options = Options {
            scenes: Scenes::Dataset(empty),
            ..options
        };
        let error = run(&options, &ztrs_scene::Silent).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(error.contains("the dataset has no scenes"), "{error}");
    }
}
