//! Speed of the error-bounded encoder beside the fixed-shape codec: encoding at 1 cm in
//! frames per second, to compare with ACL 2.1's figures in `../shared/anchors/README.md`
//! (sampling its files: the `sample` bench). The clips: a 285-frame Bandai walk like ACL's (22 joints,
//! 30 fps; from `../shared`, the bundled Bandai clip without it) and the bundled CMU 131_01
//! (31 joints, 120 fps), at ACL's threshold in file units as `tools/acl_benchmark.py` encodes it.
//!
//! `cargo bench -p motionenc-core --bench compress`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::encode::{encode, Bound, EncodeSpec, WindowsSpec};
use motionenc_core::formats::bvh;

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
        // ACL's threshold is in file units: CMU is encoded as ACL measured it (`--unit-cm 1`).
        let spec = EncodeSpec {
            bound: Bound {
                cm_per_unit: (name == "cmu").then_some(1.0),
                ..Bound::default()
            },
            ..EncodeSpec::default()
        };
        group.bench_function("encode --max-error 1", |b| {
            b.iter(|| single.install(|| encode(&clip, &spec).expect("encodes")));
        });
        group.bench_function("encode fixed bezier-4 (before)", |b| {
            b.iter(|| {
                single.install(|| {
                    let spec = EncodeSpec::windows(WindowsSpec::default());
                    encode(&clip, &spec).expect("encodes")
                })
            });
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
