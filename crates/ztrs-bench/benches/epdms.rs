//! Criterion benchmarks of the EPDMS scorer on the full-vocabulary conformance scene: simulation alone,
//! scene preparation, and the whole batch (composition, simulation, every sub-score) on one thread, in
//! the settings of `cargo xtask bench epdms` (`ztrs_bench::SCORE_CONFIG`).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use ztrs_epdms::State;
use ztrs_epdms::score::Scorer;
use ztrs_epdms::simulation::{compose_plan, simulate};
use ztrs_scene::Pose;

fn bench(c: &mut Criterion) {
    let (scene, plans) = ztrs_bench::full_vocabulary_case();
    let initial = State::from_ego(&scene.ego.current);
    let ego = initial.pose();
    let mut group = c.benchmark_group("epdms");
    group.sample_size(10);

    group.throughput(Throughput::Elements(256));
    group.bench_function("simulate_256", |b| {
        b.iter(|| {
            for plan in plans.iter().take(256) {
                black_box(simulate(&initial, &compose_plan(&ego, plan, 0.1)));
            }
        })
    });
    group.throughput(Throughput::Elements(1));
    group.bench_function("prepare_scene", |b| {
        b.iter(|| black_box(Scorer::new(&scene).map(|s| s.initial_state().x)))
    });

    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build();
    let config = ztrs_bench::SCORE_CONFIG;
    if let (Ok(pool), Ok(scorer)) = (pool, Scorer::new(&scene)) {
        for n in [1024usize, 8192] {
            let refs: Vec<&[Pose]> = plans.iter().take(n).map(Vec::as_slice).collect();
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(
                BenchmarkId::new("score_batch_1_thread", n),
                &refs,
                |b, refs| {
                    b.iter(|| {
                        pool.install(|| {
                            black_box(
                                scorer
                                    .score_batch_with_scene_reference(refs, &config)
                                    .map(|s| s.proposals.len()),
                            )
                        })
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
