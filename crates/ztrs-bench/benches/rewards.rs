//! Reading a training batch from a reward table: 32 scenes × 16384 entries × the nine columns, as
//! zero-copy views and decoded into an f32 buffer. The table is synthetic (random-looking but valid
//! scores) and written once to the temporary folder; nothing here scores trajectories.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use ztrs_rewards::format::{
    BlockLayout, COMFORT_SAMPLES, EntryScores, FORMAT_NAME, Header, RowRecord, SceneRecord,
    SceneScores, encode_block,
};
use ztrs_rewards::{ComfortEncoding, METRICS, RewardTable, Verify, write_table};

const SCENES: usize = 32;
const ENTRIES: usize = 16384;

fn synthetic_table() -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("ztrs-bench-rewards-{}.rwd", std::process::id()));
    let header = Header {
        format: FORMAT_NAME.into(),
        metrics: Header::expected_metrics(),
        comfort: Header::comfort_info(ComfortEncoding::FixedI32),
        vocabulary_hash: "synthetic".into(),
        vocabulary_len: ENTRIES,
        dataset_hash: "synthetic".into(),
        metric_config: "synthetic".into(),
        metric_config_hash: "synthetic".into(),
        scene_ids: (0..SCENES).map(|i| format!("scene-{i}")).collect(),
        shard: None,
    };
    let layout = BlockLayout::new(ENTRIES, ComfortEncoding::FixedI32);
    let row = |k: usize| {
        let h = (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        let d = |b: u64| ((h >> b) % 3) as f64 * 0.5;
        EntryScores {
            values: [
                d(0),
                d(2).min(1.0).floor(),
                d(4),
                1.0,
                (h % 1000) as f64 / 1000.0,
                d(6).floor(),
                1.0,
                1.0,
                (h % 997) as f64 / 997.0,
            ],
        }
    };
    let blocks = (0..SCENES).map(|_| {
        let scores = SceneScores {
            record: SceneRecord {
                reference: RowRecord {
                    scores: row(0),
                    progress_raw: 10.0,
                    multiplier: 1.0,
                },
                human: None,
            },
            entries: (0..ENTRIES).map(row).collect(),
            comfort: (0..ENTRIES)
                .map(|k| [[(k % 7) as f64 * 0.1; COMFORT_SAMPLES]; 4])
                .collect(),
        };
        encode_block(&scores, &layout, "synthetic").unwrap_or_else(|e| panic!("{e}"))
    });
    let _ = write_table(&path, &header, blocks).unwrap_or_else(|e| panic!("{e}"));
    path
}

fn batch_read(c: &mut Criterion) {
    let path = synthetic_table();
    let table = RewardTable::open(&path, Verify::Full).unwrap_or_else(|e| panic!("{e}"));
    let blocks: Vec<usize> = (0..SCENES).collect();
    let mut group = c.benchmark_group("reward_table");
    group.bench_function("views_32x16384", |b| {
        b.iter(|| {
            let mut n = 0;
            for &i in &blocks {
                let scene = table.scene(i).unwrap_or_else(|e| panic!("{e}"));
                for m in METRICS {
                    n += match scene.column(m) {
                        ztrs_rewards::Column::Discrete(c) => c.len(),
                        ztrs_rewards::Column::Continuous(c) => c.len(),
                    };
                }
            }
            black_box(n)
        })
    });
    let mut out = vec![0f32; SCENES * METRICS.len() * ENTRIES];
    group.bench_function("decode_f32_32x16384x9", |b| {
        b.iter(|| {
            table
                .decode_batch(&blocks, &mut out)
                .unwrap_or_else(|e| panic!("{e}"));
            black_box(out[out.len() - 1])
        })
    });
    group.finish();
    drop(table);
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, batch_read);
criterion_main!(benches);
