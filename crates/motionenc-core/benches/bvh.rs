//! BVH parsing speed in bytes of text per second (the target is in `docs/results.md`), on a
//! real Bandai-Namco clip (6 channels on every joint) and a fixture (CMU 131, 120 fps).
//!
//! `cargo bench -p motionenc-core --bench bvh`
//!
//! Times are the benchmark thread's CPU time, not wall time: the team's machines are shared
//! by several builds at once, and CPU time measures the parser rather than the queue for a
//! core (on an idle machine the two agree).

use std::path::PathBuf;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::formats::bvh;

/// CPU time of the calling thread, in nanoseconds.
struct CpuTime;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux defines.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Durations are formatted as criterion formats wall time (both are nanoseconds).
static WALL: WallTime = WallTime;

impl Measurement for CpuTime {
    type Intermediate = u64;
    type Value = Duration;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> Duration {
        Duration::from_nanos(thread_cpu_ns() - start)
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, value: &Duration) -> f64 {
        value.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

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
        let bytes = bvh::write(&clip).len();
        group.throughput(Throughput::Bytes(bytes as u64));
        group.bench_function(name, |b| b.iter(|| bvh::write(std::hint::black_box(&clip))));
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = parse, write
}
criterion_main!(benches);
