//! Windows per second of the fitters on one core, on real motion: a PCA-32 trajectory of
//! Bandai-Namco clips (`benches/data/bandai_pca32.npy`, made by `ref_fit.py --dump`), cut
//! into 64 windows of 30 frames that share their boundary frame.
//!
//! `cargo bench -p motionenc-core --bench fit`; criterion's `elem/s` is windows/s.
//!
//! The timed loop runs inside the one-thread pool, as a long encode keeps its worker busy.
//! Entering the pool once per iteration lets the worker fall asleep between iterations, and on
//! the shared VMs here every fit then ran slower, timed inside the pool (so not the hand-over
//! itself: the core came back cold). The figures are in `docs/results.md`.

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::curve::Encoding;
use motionenc_core::fit::{fit_piecewise, Ends};

fn trajectory() -> (Vec<f64>, Vec<f64>, usize) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/data/bandai_pca32.npy");
    let z: ndarray::Array2<f32> = ndarray_npy::read_npy(path).expect("bundled trajectory");
    let dims = z.ncols();
    let times = (0..z.nrows()).map(|i| i as f64 / 30.0).collect();
    (times, z.iter().map(|&v| f64::from(v)).collect(), dims)
}

fn bench(c: &mut Criterion) {
    let (times, z, dims) = trajectory();
    // The windows of 30 frames, as any fit (the cheapest here) cuts them.
    let windows = fit_piecewise(Encoding::Lerp, &times, &z, dims, 30, Ends::Pinned)
        .expect("fit")
        .window_count();
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("fit_30_frames_32_dims");
    group.throughput(Throughput::Elements(windows as u64));
    group.sample_size(10);
    for (name, encoding) in [
        ("sine-3", Encoding::DEFAULT_SINE),
        (
            "sine-6",
            Encoding::Sine {
                curves: 3,
                local_curves: 3,
            },
        ),
        ("bezier-4", Encoding::DEFAULT_BEZIER),
        ("lerp", Encoding::Lerp),
    ] {
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                one_core.install(|| {
                    let start = Instant::now();
                    for _ in 0..iters {
                        black_box(
                            fit_piecewise(encoding, &times, &z, dims, 30, Ends::Pinned)
                                .expect("fit"),
                        );
                    }
                    start.elapsed()
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
