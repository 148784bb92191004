//! glTF export speed in frames per second of clip (document + buffer + .glb bytes), on the
//! bundled CMU 131 clip (994 frames at 120 fps, 31 joints) and Bandai clip (22 joints with
//! position channels on every joint), without and with the stick mesh.
//!
//! `cargo bench -p motionenc-core --bench gltf`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::{Export, ExportOptions, MeshKind};

fn export(c: &mut Criterion) {
    let dir = motionenc_testdata::workspace_root().join("examples/data");
    let mut group = c.benchmark_group("gltf_export");
    for name in [
        "cmu-131_01.bvh",
        "bandai-raise-up-both-hands_active_033.bvh",
    ] {
        let clip = bvh::read(dir.join(name)).expect("bundled clip reads");
        group.throughput(Throughput::Elements(clip.frames() as u64));
        for mesh in [MeshKind::None, MeshKind::Sticks] {
            let options = ExportOptions {
                mesh,
                ..ExportOptions::default()
            };
            group.bench_function(format!("{name}/{mesh:?}"), |b| {
                b.iter(|| {
                    Export::new(&clip, &options)
                        .and_then(|e| e.to_glb())
                        .expect("export")
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, export);
criterion_main!(benches);
