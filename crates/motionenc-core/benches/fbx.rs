//! Reading a clip from FBX against reading the same clip from BVH, file to clip, in frames
//! per second of CPU time: the bundled walk (Blender's FBX of the bundled BVH) and, with
//! `../shared`, Blender's FBX of a Bandai walk beside its source BVH. The file is read in
//! each iteration (from the page cache), as `motionenc` reads it: `fbx` as `motionenc` does
//! (Blender's keys read by the reader's own pass), `fbx_by_ufbx` with ufbx alone reading every
//! key (the reference that pass must match), side by side.
//!
//! `cargo bench -p motionenc-core --bench fbx`

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::formats::{bvh, fbx};

#[path = "common/cpu_time.rs"]
mod cpu_time;
use cpu_time::CpuTime;

/// (name, BVH, FBX of it) pairs.
fn pairs() -> Vec<(&'static str, PathBuf, PathBuf)> {
    let bundled = motionenc_testdata::workspace_root().join("examples/data");
    let mut out = vec![(
        "m21_walk",
        bundled.join("m21-walk.bvh"),
        bundled.join("m21-walk.fbx"),
    )];
    if let (Some(shared), Some(bandai)) = (
        motionenc_testdata::shared_dir(),
        motionenc_testdata::bandai_dir(),
    ) {
        out.push((
            "bandai_walk_normal_004",
            bandai.join("dataset-2_walk_normal_004.bvh"),
            shared.join("data/dcc/bandai-dataset-2_walk_normal_004.fbx"),
        ));
    }
    out
}

fn read(c: &mut Criterion<CpuTime>) {
    let mut group = c.benchmark_group("read_clip");
    for (name, bvh_path, fbx_path) in pairs() {
        let frames = bvh::read(&bvh_path).expect("BVH reads").frames();
        group.throughput(Throughput::Elements(frames as u64));
        group.bench_function(format!("{name}/bvh"), |b| {
            b.iter(|| bvh::read(&bvh_path).expect("BVH reads"))
        });
        group.bench_function(format!("{name}/fbx"), |b| {
            b.iter(|| {
                let file = fbx::FbxFile::open(&fbx_path).expect("FBX loads");
                file.clip(None).expect("FBX reads")
            })
        });
        group.bench_function(format!("{name}/fbx_by_ufbx"), |b| {
            b.iter(|| {
                let file = fbx::FbxFile::open_by_ufbx(&fbx_path).expect("FBX loads");
                file.clip(None).expect("FBX reads")
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = read
}
criterion_main!(benches);
