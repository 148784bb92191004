//! Bevy's own path against ours, headless: the same clip as a Bevy `AnimationClip` of glTF
//! keyframes (built from the file's keys with the curve types Bevy's glTF loader uses:
//! `UnevenSampleAutoCurve` for LINEAR channels) and as a `.mcurve` file (within 1 cm of it),
//! on 1, 100 and 1000 characters at once (each at its own time in the clip), as Bevy's glTF
//! loader spawns them. Times one frame of the animation systems (`App::update` of an app with
//! nothing else to do), and counts the bytes each clip keeps in memory.
//!
//! `cargo bench -p motionenc-bevy --bench animate` runs criterion and then prints the README's
//! table (`-- --quick` for a short run).

#[path = "../tests/common/mod.rs"]
mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::Duration;

use bevy_animation::graph::{AnimationGraph, AnimationGraphHandle};
use bevy_animation::prelude::AnimatableCurve;
use bevy_animation::{
    animated_field, AnimationClip, AnimationPlayer, AnimationPlugin, AnimationTargetId,
};
use bevy_app::App;
use bevy_asset::{AssetPlugin, Assets};
use bevy_curve::UnevenSampleAutoCurve;
use bevy_ecs::prelude::*;
use bevy_internal::time::TimeUpdateStrategy;
use bevy_internal::MinimalPlugins;
use bevy_math::{Quat, Vec3};
use bevy_transform::components::{GlobalTransform, Transform};
use bevy_transform::TransformPlugin;
use criterion::{BenchmarkId, Criterion};
use motionenc_bevy::{McurveClip, McurveNodes, McurvePlugin, McurveRig};
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::{Export, ExportOptions};
use motionenc_core::Clip;

/// Counts the bytes allocated and not yet freed, to measure what a clip keeps.
struct Counting;

static LIVE: AtomicIsize = AtomicIsize::new(0);

// SAFETY: every call is forwarded to the system allocator unchanged; the counter only adds.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: the caller's layout, as the system allocator requires.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: `ptr` came from `alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(
            new_size as isize - layout.size() as isize,
            Ordering::Relaxed,
        );
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Bytes still allocated after `make` returns, with its result kept.
fn kept<T>(make: impl FnOnce() -> T) -> (T, isize) {
    let before = LIVE.load(Ordering::Relaxed);
    let value = make();
    (value, LIVE.load(Ordering::Relaxed) - before)
}

const COUNTS: [usize; 3] = [1, 100, 1000];
const STEP: f64 = 1.0 / 60.0;

/// The clip benchmarked: the first ten seconds of a Bandai walk (the bundled walk without
/// `../shared`), its glTF export and its `.mcurve` bytes.
struct Inputs {
    name: String,
    clip: Clip,
    glb: PathBuf,
    mcurve: Vec<u8>,
}

fn inputs(dir: &Path) -> Inputs {
    let (name, clip) = match common::ten_seconds() {
        Some(clip) => ("Bandai walk_elderly_004, 10 s".to_owned(), clip),
        None => (
            "m21-walk (bundled)".to_owned(),
            bvh::read(common::bundled("m21-walk.bvh")).expect("walk"),
        ),
    };
    let export = Export::new(&clip, &ExportOptions::default()).expect("export");
    let glb = dir.join("clip.glb");
    std::fs::write(&glb, export.to_glb().expect("glb")).expect("write glb");
    let mcurve = common::encode(&clip);
    Inputs {
        name,
        clip,
        glb,
        mcurve,
    }
}

/// The glTF's animation as Bevy's glTF loader builds it (LINEAR channels, which is what
/// `motionenc export` writes): one `UnevenSampleAutoCurve` per channel, on the target named
/// by the path from the animation root.
fn keyframe_clip(file: &gltf::Gltf) -> AnimationClip {
    let document = &file.document;
    let mut paths = std::collections::HashMap::new();
    fn walk(
        node: gltf::Node,
        path: &mut Vec<String>,
        out: &mut std::collections::HashMap<usize, Vec<String>>,
    ) {
        path.push(
            node.name()
                .map_or_else(|| format!("GltfNode{}", node.index()), str::to_owned),
        );
        out.insert(node.index(), path.clone());
        for child in node.children() {
            walk(child, path, out);
        }
        path.pop();
    }
    for scene in document.scenes() {
        for node in scene.nodes() {
            walk(node, &mut Vec::new(), &mut paths);
        }
    }
    let mut clip = AnimationClip::default();
    let animation = document.animations().next().expect("an animation");
    for channel in animation.channels() {
        let reader = channel.reader(|_| file.blob.as_deref());
        let times: Vec<f32> = reader.read_inputs().expect("key times").collect();
        let target = AnimationTargetId::from_iter(&paths[&channel.target().node().index()]);
        match reader.read_outputs().expect("key values") {
            gltf::animation::util::ReadOutputs::Translations(values) => {
                let curve =
                    UnevenSampleAutoCurve::new(times.into_iter().zip(values.map(Vec3::from)))
                        .expect("keys");
                clip.add_curve_to_target(
                    target,
                    AnimatableCurve::new(animated_field!(Transform::translation), curve),
                );
            }
            gltf::animation::util::ReadOutputs::Rotations(values) => {
                let curve = UnevenSampleAutoCurve::new(
                    times
                        .into_iter()
                        .zip(values.into_f32().map(Quat::from_array)),
                )
                .expect("keys");
                clip.add_curve_to_target(
                    target,
                    AnimatableCurve::new(animated_field!(Transform::rotation), curve),
                );
            }
            _ => {}
        }
    }
    clip
}

/// Which clip the characters play.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Route {
    Keyframes,
    Mcurve,
    McurveUncached,
}

/// An app with `count` characters of the glTF playing the clip, each started at its own time.
fn scene(inputs: &Inputs, path: Route, count: usize, propagate: bool) -> (App, Vec<Entity>) {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), AnimationPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            STEP,
        )));
    if propagate {
        app.add_plugins(TransformPlugin);
    }
    let duration = inputs.clip.timeline().duration() as f32;
    let start = |i: usize| (i as f32 * 0.618_034 * duration) % duration;
    let roots: Vec<Entity> = (0..count)
        .map(|_| common::spawn_gltf(&mut app, &inputs.glb))
        .collect();
    let players: Vec<Entity> = roots
        .iter()
        .map(|&r| {
            let children = app.world().get::<Children>(r).expect("scene nodes");
            children
                .iter()
                .find(|&c| app.world().get::<AnimationPlayer>(c).is_some())
                .expect("an animation root")
        })
        .collect();
    match path {
        Route::Keyframes => {
            let clip = keyframe_clip(&common::open_glb(&inputs.glb));
            let clip = app
                .world_mut()
                .resource_mut::<Assets<AnimationClip>>()
                .add(clip);
            let (graph, node) = AnimationGraph::from_clip(clip);
            let graph = app
                .world_mut()
                .resource_mut::<Assets<AnimationGraph>>()
                .add(graph);
            for (i, &p) in players.iter().enumerate() {
                let mut entity = app.world_mut().entity_mut(p);
                entity.insert(AnimationGraphHandle(graph.clone()));
                let mut player = entity.get_mut::<AnimationPlayer>().expect("player");
                player.play(node).repeat().seek_to(start(i));
            }
        }
        Route::Mcurve | Route::McurveUncached => {
            app.add_plugins(McurvePlugin);
            let mut clip = McurveClip::from_bytes(&inputs.mcurve, "clip").expect("open clip");
            if path == Route::McurveUncached {
                clip = clip.without_pose_cache();
            }
            let clip = app
                .world_mut()
                .resource_mut::<Assets<McurveClip>>()
                .add(clip);
            for &r in &roots {
                app.world_mut()
                    .entity_mut(r)
                    .insert(McurveRig::new([clip.clone()]).paused());
            }
            app.update();
            for (i, &r) in roots.iter().enumerate() {
                let nodes = app.world().get::<McurveNodes>(r).expect("bound").clone();
                let mut player = app
                    .world_mut()
                    .get_mut::<AnimationPlayer>(nodes.player)
                    .expect("player");
                player.play(nodes.nodes[0]).repeat().seek_to(start(i));
            }
        }
    }
    // Graphs are threaded on the frame after they are added.
    app.update();
    app.update();
    (app, roots)
}

/// Largest distance (metres) between a joint of the keyframe character and the same joint of
/// the `.mcurve` one, over a few seconds of playing.
fn largest_distance(inputs: &Inputs) -> f32 {
    let (mut keys, roots_k) = scene(inputs, Route::Keyframes, 1, true);
    let (mut ours, roots_o) = scene(inputs, Route::Mcurve, 1, true);
    let joints = |app: &mut App, root: Entity| -> Vec<Entity> {
        let mut out = Vec::new();
        let mut stack = vec![root];
        while let Some(e) = stack.pop() {
            if e != root {
                out.push(e);
            }
            if let Some(c) = app.world().get::<Children>(e) {
                stack.extend(c.iter());
            }
        }
        out
    };
    let (jk, jo) = (joints(&mut keys, roots_k[0]), joints(&mut ours, roots_o[0]));
    let mut largest = 0.0_f32;
    let duration = inputs.clip.timeline().duration() as f32;
    for k in 0..300 {
        // Both at the same time (the two apps bound their clips on different frames).
        let t = k as f32 / 300.0 * duration;
        for app in [&mut keys, &mut ours] {
            let mut players = app.world_mut().query::<&mut AnimationPlayer>();
            for mut player in players.iter_mut(app.world_mut()) {
                for (_, animation) in player.playing_animations_mut() {
                    animation.set_seek_time(t);
                }
            }
            app.update();
        }
        for (a, b) in jk.iter().zip(&jo) {
            let pa = keys
                .world()
                .get::<GlobalTransform>(*a)
                .expect("joint")
                .translation();
            let pb = ours
                .world()
                .get::<GlobalTransform>(*b)
                .expect("joint")
                .translation();
            largest = largest.max(pa.distance(pb));
        }
    }
    largest
}

/// Bytes each path keeps for the clip: the keyframe `AnimationClip`; the `.mcurve` sampler
/// and what binding it to a character adds (its `AnimationClip` of joint curves, the graph)
/// plus the pose each thread keeps.
fn memory(inputs: &Inputs) -> (isize, isize) {
    let file = common::open_glb(&inputs.glb);
    let (clip, keys) = kept(|| keyframe_clip(&file));
    drop(clip);
    let (clip, sampler) = kept(|| McurveClip::from_bytes(&inputs.mcurve, "clip").expect("clip"));
    // The binding: one character of the glTF, bound on one frame.
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), McurvePlugin));
    let root = common::spawn_gltf(&mut app, &inputs.glb);
    let handle = app
        .world_mut()
        .resource_mut::<Assets<McurveClip>>()
        .add(clip);
    app.update();
    app.world_mut()
        .entity_mut(root)
        .insert(McurveRig::new([handle]).paused());
    let ((), binding) = kept(|| app.update());
    let joints = inputs.clip.skeleton().len();
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let pose = threads * joints * (std::mem::size_of::<Quat>() + std::mem::size_of::<Vec3>());
    eprintln!("mcurve bytes: sampler {sampler}, binding {binding}, poses {pose}");
    (keys, sampler + binding + pose as isize)
}

/// The median time criterion measured for `id`, in microseconds.
fn median_us(group: &str, id: &str) -> Option<f64> {
    let path = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(
            || motionenc_testdata::workspace_root().join("target"),
            PathBuf::from,
        )
        .join("criterion")
        .join(group)
        .join(id)
        .join("new/estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(json["median"]["point_estimate"].as_f64()? / 1000.0)
}

fn main() {
    let dir = tempfile::tempdir().expect("temp dir");
    let inputs = inputs(dir.path());
    let distance = largest_distance(&inputs);
    assert!(
        distance <= 0.01,
        "the .mcurve clip is {distance} m from the keyframes"
    );
    let (keys_bytes, ours_bytes) = memory(&inputs);

    let mut c = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let paths = [
        ("bevy_gltf_keyframes", Route::Keyframes),
        ("mcurve", Route::Mcurve),
        ("mcurve_one_sample_per_joint", Route::McurveUncached),
    ];
    {
        let mut group = c.benchmark_group("frame");
        for count in COUNTS {
            for (name, path) in paths {
                let (mut app, _) = scene(&inputs, path, count, false);
                group.bench_with_input(BenchmarkId::new(name, count), &count, |b, _| {
                    b.iter(|| app.update());
                });
            }
        }
        group.finish();
    }
    c.final_summary();

    println!();
    println!(
        "{}: {} joints, {} frames; `.mcurve` {} bytes on disk, largest joint distance from the keyframes {:.2} cm",
        inputs.name,
        inputs.clip.skeleton().len(),
        inputs.clip.frames(),
        inputs.mcurve.len(),
        100.0 * distance
    );
    println!();
    println!("| characters | Bevy glTF keyframes µs/frame | `.mcurve` µs/frame | `.mcurve`, one pose sample per joint µs/frame |");
    println!("|---|---|---|---|");
    let cell = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.0}"));
    for count in COUNTS {
        let [k, m, u] = paths.map(|(name, _)| median_us("frame", &format!("{name}/{count}")));
        println!("| {count} | {} | {} | {} |", cell(k), cell(m), cell(u));
    }
    println!();
    println!("| clip in memory | bytes |");
    println!("|---|---|");
    println!("| Bevy glTF keyframes (`AnimationClip`) | {keys_bytes} |");
    println!("| `.mcurve` (sampler, bound curves, one pose per thread) | {ours_bytes} |");
    println!(
        "| ratio | {:.1} |",
        keys_bytes as f64 / ours_bytes.max(1) as f64
    );
}
