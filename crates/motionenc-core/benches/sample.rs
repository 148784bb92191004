//! What an engine pays per frame: one pose (every joint's local rotation and translation) at
//! a uniformly random time, warm cache, through `Sampler::sample_into`, to compare with ACL
//! 2.1's figures in `../shared/anchors/README.md`. Error-bounded tracks (at 1 cm) of every
//! clip; for the Bandai walk also the paper's fixed-shape windows, in joint space and in the
//! pose VAE's latent space (through its decoder).
//!
//! The clips: a 285-frame Bandai walk like ACL's (22 joints, 30 fps; from `../shared`, the
//! bundled Bandai clip without it), the bundled CMU 131_01 (31 joints, 120 fps) and, when
//! `../shared` is there, a 55-joint Mixamo rig (`bvhtoolbox-tests/test_freebvh.bvh`: more
//! joints than ACL's 43-joint CMU clip, which we do not have).
//!
//! `cargo bench -p motionenc-core --bench sample`

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::encode::{encode, EncodeSpec, WindowsSpec};
use motionenc_core::formats::bvh;
use motionenc_core::model::PoseModel;
use motionenc_core::{Clip, LocalPose, Sampler};

/// The clips to sample, by name: `(name, path)`.
fn clips() -> Vec<(&'static str, PathBuf)> {
    let bundled = |name: &str| {
        motionenc_testdata::bundled_bvhs()
            .into_iter()
            .find(|p| p.to_string_lossy().contains(name))
            .expect("a bundled clip")
    };
    let walk = motionenc_testdata::bandai_dir()
        .map(|dir| dir.join("dataset-2_walk_normal_004.bvh"))
        .filter(|path| path.is_file())
        .unwrap_or_else(|| bundled("bandai"));
    let mut clips = vec![("bandai walk", walk), ("cmu 131_01", bundled("cmu"))];
    if let Some(shared) = motionenc_testdata::shared_dir() {
        let rig = shared.join("data/fixtures/bvhtoolbox-tests/test_freebvh.bvh");
        if rig.is_file() {
            clips.push(("mixamo rig", rig));
        }
    }
    clips
}

/// Samples `sampler` at random times in a criterion loop.
fn bench_sampler(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    sampler: &Sampler,
) {
    let mut pose = LocalPose::new(sampler.skeleton().len());
    let times: Vec<f64> = (0..4096)
        .map(|_| fastrand::f64() * sampler.duration())
        .collect();
    group.bench_function(name, |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) & 4095;
            sampler.sample_into(times[i], &mut pose);
            std::hint::black_box(&pose);
        });
    });
}

fn bench(c: &mut Criterion) {
    for (name, path) in clips() {
        let clip: Clip = bvh::read(&path).expect("a readable clip");
        let joints = clip.skeleton().len();
        let mut group = c.benchmark_group(format!("sample_into {name} ({joints} joints)"));
        group.throughput(Throughput::Elements(1));
        group.sample_size(100);
        let tracks = encode(&clip, &EncodeSpec::default()).expect("encodes");
        let sampler = Sampler::from_bytes(&tracks.bytes).expect("opens");
        bench_sampler(&mut group, "tracks at 1 cm", &sampler);
        if name == "bandai walk" {
            let spec = EncodeSpec::windows(WindowsSpec::default());
            let windows = encode(&clip, &spec).expect("encodes");
            let sampler = Sampler::from_bytes(&windows.bytes).expect("opens");
            bench_sampler(&mut group, "joint windows, bezier-4", &sampler);
            let model = PoseModel::embedded().expect("the embedded model");
            let spec = EncodeSpec::windows(WindowsSpec {
                model: Some(model),
                ..WindowsSpec::default()
            });
            let latent = encode(&clip, &spec).expect("encodes");
            assert!(latent.report.fallback.is_none(), "stored as latent windows");
            let sampler = Sampler::from_bytes(&latent.bytes).expect("opens");
            bench_sampler(
                &mut group,
                "latent windows, bezier-4 (VAE decoder)",
                &sampler,
            );
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
