//! glTF speed in frames per second of clip.
//! - `gltf_read`: reading Blender's export of the bundled walk (`m21-walk.glb`: 162 frames,
//!   21 joints, translation, rotation and scale keys on every joint) into a clip, beside
//!   parsing the BVH it was made from, and gltfpack's `-cc` output of it (meshopt-compressed,
//!   quantized), made here when `tests/js` has gltfpack installed;
//! - `gltf_export`: document + buffer + .glb bytes, on the bundled CMU 131 clip (994 frames at
//!   120 fps, 31 joints) and Bandai clip (22 joints with position channels on every joint),
//!   without and with the stick mesh.
//!
//! `cargo bench -p motionenc-core --bench gltf`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::{Export, ExportOptions, GltfFile, MeshKind};

fn read(c: &mut Criterion) {
    let dir = motionenc_testdata::workspace_root().join("examples/data");
    let mut group = c.benchmark_group("gltf_read");
    let bvh_text = std::fs::read(dir.join("m21-walk.bvh")).expect("bundled clip");
    let glb = std::fs::read(dir.join("m21-walk.glb")).expect("bundled export");
    let frames = bvh::parse(&bvh_text, None)
        .expect("bundled clip reads")
        .frames();
    group.throughput(Throughput::Elements(frames as u64));
    group.bench_function("m21-walk.bvh", |b| {
        b.iter(|| bvh::parse(&bvh_text, None).expect("reads"));
    });
    group.bench_function("m21-walk.glb", |b| {
        b.iter(|| {
            GltfFile::from_slice(&glb, None)
                .and_then(|f| f.clip(None))
                .expect("reads")
        });
    });
    let gltfpack =
        motionenc_testdata::workspace_root().join("tests/js/node_modules/gltfpack/cli.js");
    let packed = std::env::temp_dir().join("motionenc-bench-m21-walk-cc.glb");
    let made = gltfpack.is_file()
        && std::process::Command::new("node")
            .arg(&gltfpack)
            .arg("-i")
            .arg(dir.join("m21-walk.glb"))
            .arg("-o")
            .arg(&packed)
            .arg("-cc")
            .output()
            .is_ok_and(|o| o.status.success());
    if made {
        let packed = std::fs::read(&packed).expect("gltfpack wrote it");
        let frames = GltfFile::from_slice(&packed, None)
            .and_then(|f| f.clip(None))
            .expect("reads")
            .clip
            .frames();
        group.throughput(Throughput::Elements(frames as u64));
        group.bench_function("m21-walk gltfpack -cc", |b| {
            b.iter(|| {
                GltfFile::from_slice(&packed, None)
                    .and_then(|f| f.clip(None))
                    .expect("reads")
            });
        });
    } else {
        eprintln!("gltf_read: no gltfpack in tests/js (npm ci there), its output is not timed");
    }
    group.finish();
}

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

criterion_group!(benches, read, export);
criterion_main!(benches);
