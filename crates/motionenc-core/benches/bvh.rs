//! BVH parsing speed in bytes of text per second (the target is in `docs/results.md`), on a
//! real Bandai-Namco clip (6 channels on every joint) and a fixture (CMU 131, 120 fps).
//!
//! `cargo bench -p motionenc-core --bench bvh`
//!
//! Times are the benchmark thread's CPU time, not wall time: the team's machines are shared
//! by several builds at once, and CPU time measures the parser rather than the queue for a
//! core (on an idle machine the two agree).

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::formats::bvh;

#[path = "common/cpu_time.rs"]
mod cpu_time;
use cpu_time::CpuTime;

fn files() -> Vec<(&'static str, PathBuf)> {
    let mut out = Vec::new();
    if let Some(dir) = motionenc_testdata::bandai_dir() {
        out.push((
            "bandai_walk_elderly_004",
            dir.join("dataset-2_walk_elderly_004.bvh"),
        ));
    }
    if let Some(shared) = motionenc_testdata::shared_dir() {
        let cmu = shared.join("data/fixtures/cmu131-bvh11/resources/131_02.bvh");
        out.push(("cmu_131_02", cmu));
    }
    if out.is_empty() {
        eprintln!("skipped: no ../shared beside the checkout; benchmarking the bundled clips");
        for path in motionenc_testdata::bundled_bvhs() {
            out.push(("bundled", path));
        }
    }
    out
}

fn parse(c: &mut Criterion<CpuTime>) {
    let mut group = c.benchmark_group("bvh_parse");
    for (name, path) in files() {
        let bytes = std::fs::read(&path).expect("benchmark file is readable");
        group.throughput(Throughput::Bytes(bytes.len() as u64));
        group.bench_function(name, |b| {
            b.iter(|| bvh::parse(std::hint::black_box(&bytes), None).expect("parses"))
        });
    }
    group.finish();
}

fn write(c: &mut Criterion<CpuTime>) {
    let mut group = c.benchmark_group("bvh_write");
    for (name, path) in files() {
        let clip = bvh::read(&path).expect("parses");
        let text = |clip: &_| {
            let mut out = Vec::new();
            bvh::write(clip, &mut out).expect("writes to memory");
            out
        };
        let bytes = text(&clip).len();
        group.throughput(Throughput::Bytes(bytes as u64));
        group.bench_function(name, |b| b.iter(|| text(std::hint::black_box(&clip))));
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = parse, write
}
criterion_main!(benches);
