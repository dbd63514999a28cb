//! What the unit tests share: a scratch folder, the reference vocabulary and a small dataset made in
//! code whose vehicles drive at different speeds, in several source files.

use std::path::PathBuf;
use std::sync::Arc;
use ztrs_scene::Dataset;
use ztrs_scene::synthetic::{recorded_car, road_key, road_recording};

/// An empty folder of its own for test `name`.
pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ztrs-vocab-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// `data-fixtures/vocab/navsim_8192.npy`.
pub(crate) fn reference() -> PathBuf {
    ztrs_testkit::fixture("vocab/navsim_8192.npy")
}

/// Six recordings of the synthetic road (source files `road-0` … `road-5`), the three cars of each at
/// their own speeds, cut at four times each.
pub(crate) fn varied_dataset() -> Dataset {
    let mut dataset = Dataset::new();
    for i in 0..6 {
        let mut recording = road_recording();
        let v = f64::from(i);
        recording.name = format!("road-{i}");
        recording.source.file = format!("road-{i}");
        recording.objects = vec![
            recorded_car("ego", 50.0, 0.0, 4.0 + v, 200),
            recorded_car("lead", 90.0, 0.0, 2.0 + 1.5 * v, 200),
            recorded_car("beside", 40.0, -3.5, 8.0 - v, 200),
        ];
        let keys = [30, 60, 90, 120]
            .into_iter()
            .map(|t0| {
                let mut key = road_key(t0);
                key.scene.id = format!("road-{i}/t{t0}");
                if let Some(previous) = &mut key.previous {
                    previous.id = format!("road-{i}/t{t0}/prev");
                }
                key
            })
            .collect();
        dataset
            .push_recording(Arc::new(recording), keys)
            .expect("synthetic recording");
    }
    dataset
}

/// A [`ztrs_scene::Progress`] that records each task's name, length and steps advanced.
#[derive(Default)]
pub(crate) struct Recorder(pub(crate) Arc<std::sync::Mutex<Vec<(String, u64, u64)>>>);

struct RecordedTask(Arc<std::sync::Mutex<Vec<(String, u64, u64)>>>, usize);

impl ztrs_scene::Progress for Recorder {
    fn task(&self, what: &str, len: u64) -> Box<dyn ztrs_scene::Task> {
        let mut tasks = self.0.lock().expect("recorder");
        tasks.push((what.to_string(), len, 0));
        Box::new(RecordedTask(Arc::clone(&self.0), tasks.len() - 1))
    }
}

impl ztrs_scene::Task for RecordedTask {
    fn advance(&self, n: u64) {
        self.0.lock().expect("recorder")[self.1].2 += n;
    }
    fn message(&self, _text: &str) {}
    fn finish(&self) {}
}
