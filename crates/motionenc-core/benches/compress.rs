//! Speed of the error-bounded encoder and of sampling its files, beside the fixed-shape
//! codec: encoding at 1 cm in frames per second, and one pose at a uniformly random time
//! (`Sampler::sample_into`, warm cache), to compare with ACL 2.1's figures in
//! `../shared/anchors/README.md`. The clips: a 285-frame Bandai walk like ACL's (22 joints,
//! 30 fps; from `../shared`, the bundled Bandai clip without it) and the bundled CMU 131_01
//! (31 joints, 120 fps).
//!
//! `cargo bench -p motionenc-core --bench compress`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::codec::{self, EncodeOptions};
use motionenc_core::compress::{self, Bound};
use motionenc_core::formats::bvh;
use motionenc_core::sample::{LocalPose, Sampler};

fn bundled(name: &str) -> motionenc_core::Clip {
    let walk = motionenc_testdata::bandai_dir()
        .map(|dir| dir.join("dataset-2_walk_normal_004.bvh"))
        .filter(|path| name == "bandai" && path.is_file());
    let path = walk.unwrap_or_else(|| {
        motionenc_testdata::bundled_bvhs()
            .into_iter()
            .find(|p| p.to_string_lossy().contains(name))
            .expect("a bundled clip")
    });
    bvh::read(&path).expect("a readable clip")
}

fn bench(c: &mut Criterion) {
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    for name in ["bandai", "cmu"] {
        let clip = bundled(name);
        let joints = clip.skeleton().len();
        let mut group = c.benchmark_group(format!("compress {name} ({joints} joints)"));
        group.throughput(Throughput::Elements(clip.frames() as u64));
        group.sample_size(20);
        group.bench_function("encode --max-error 1", |b| {
            b.iter(|| {
                single.install(|| compress::encode(&clip, &Bound::default()).expect("encodes"))
            });
        });
        group.bench_function("encode fixed bezier-4 (before)", |b| {
            b.iter(|| {
                single.install(|| codec::encode(&clip, &EncodeOptions::default()).expect("encodes"))
            });
        });
        let encoded = compress::encode(&clip, &Bound::default()).expect("encodes");
        let sampler = Sampler::new(&encoded.file);
        let mut pose = LocalPose::new(joints);
        let times: Vec<f64> = (0..4096)
            .map(|_| fastrand::f64() * sampler.duration())
            .collect();
        group.throughput(Throughput::Elements(1));
        group.sample_size(100);
        group.bench_function("sample_into, one pose at a random time", |b| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) & 4095;
                sampler.sample_into(times[i], &mut pose);
                std::hint::black_box(&pose);
            });
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
