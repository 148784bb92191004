//! What the headless tests share: an app without window or GPU, characters spawned as
//! entities (from a clip's skeleton, or from a glTF file's nodes as Bevy's glTF loader spawns
//! them), and clips encoded from bundled or Bandai BVH files.

#![allow(dead_code, reason = "each test binary uses part of it")]

use std::path::{Path, PathBuf};
use std::time::Duration;

use bevy_animation::{AnimatedBy, AnimationPlayer, AnimationTargetId};
use bevy_app::App;
use bevy_asset::{AssetPlugin, Assets, Handle};
use bevy_ecs::prelude::*;
use bevy_internal::time::TimeUpdateStrategy;
use bevy_internal::MinimalPlugins;
use bevy_math::{Quat, Vec3, Vec4};
use bevy_transform::components::Transform;
use bevy_transform::TransformPlugin;
use motionenc_bevy::{McurveClip, McurveNodes, McurvePlugin};
use motionenc_core::encode::{self, EncodeSpec};
use motionenc_core::formats::bvh;
use motionenc_core::{Clip, Skeleton};

/// A headless app whose clock advances `step` seconds every update.
pub fn app(step: f64) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        TransformPlugin,
        McurvePlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        step,
    )));
    app
}

/// `examples/data/NAME`.
pub fn bundled(name: &str) -> PathBuf {
    motionenc_testdata::workspace_root()
        .join("examples/data")
        .join(name)
}

/// The clip of a BVH file encoded at the default bound, as its file's bytes.
pub fn encode(clip: &Clip) -> Vec<u8> {
    encode::encode(clip, &EncodeSpec::default())
        .expect("encode")
        .bytes
}

/// A `.mcurve` clip added to the app's assets.
pub fn add_clip(app: &mut App, bytes: &[u8], name: &str) -> Handle<McurveClip> {
    let clip = McurveClip::from_bytes(bytes, name).expect("open clip");
    app.world_mut()
        .resource_mut::<Assets<McurveClip>>()
        .add(clip)
}

/// The first ten seconds of the longest Bandai dataset-2 walk (30 fps, 22 joints), or `None`
/// without `../shared`.
pub fn ten_seconds() -> Option<Clip> {
    let dir = motionenc_testdata::skip_unless(motionenc_testdata::bandai_dir(), "Bandai set")?;
    let clip = bvh::read(dir.join("dataset-2_walk_elderly_004.bvh")).expect("read Bandai walk");
    assert!(clip.timeline().duration() > 10.0);
    Some(clip.slice(0..301))
}

/// The clip's frames in reverse order: another motion on the same skeleton.
pub fn reversed(clip: &Clip) -> Clip {
    let frames = clip.frames();
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for f in (0..frames).rev() {
        rotations.extend_from_slice(clip.rotations(f));
        translations.extend_from_slice(clip.translations(f));
    }
    Clip::new(
        clip.skeleton().clone(),
        clip.timeline().clone(),
        rotations,
        translations,
    )
    .expect("reversed clip")
}

/// A character of the skeleton's joints: an unnamed root entity and a named entity per joint
/// at its rest offset (times `scale`) with the identity rotation, as `motionenc export`
/// writes them. Returns the root and each joint's entity.
pub fn spawn_skeleton(
    app: &mut App,
    skeleton: &Skeleton,
    skip: &[&str],
) -> (Entity, Vec<Option<Entity>>) {
    let world = app.world_mut();
    let root = world.spawn(Transform::default()).id();
    let mut entities: Vec<Option<Entity>> = Vec::with_capacity(skeleton.len());
    for joint in skeleton.joints() {
        if skip.contains(&joint.name.as_str()) {
            entities.push(None);
            continue;
        }
        let parent = joint
            .parent
            .map_or(Some(root), |p| entities[p])
            .unwrap_or(root);
        let e = world
            .spawn((
                Name::new(joint.name.clone()),
                Transform::from_translation(Vec3::from_array(joint.offset.as_vec3().to_array())),
                ChildOf(parent),
            ))
            .id();
        entities.push(Some(e));
    }
    (root, entities)
}

/// The default scene of a glTF file spawned as Bevy's glTF loader spawns it: a root entity,
/// one entity per node with its `Name` (`GltfNode{index}` without one) and rest `Transform`,
/// and, when the file has animations, an `AnimationPlayer` on each top node with every node
/// below it targeted by the path of names from it. Returns the root.
pub fn spawn_gltf(app: &mut App, path: &Path) -> Entity {
    let document = open_glb(path).document;
    let mut animated = vec![false; document.nodes().len()];
    for animation in document.animations() {
        for channel in animation.channels() {
            animated[channel.target().node().index()] = true;
        }
    }
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .expect("a scene");
    let world = app.world_mut();
    let root = world.spawn(Transform::default()).id();
    for node in scene.nodes() {
        // Bevy's loader puts a player on each top node with an animated node below it.
        let animation_root = subtree_has(&node, &animated);
        spawn_node(
            world,
            &node,
            root,
            animation_root.then_some((Entity::PLACEHOLDER, &[][..])),
        );
    }
    root
}

/// A `.glb` file: its document, and its binary chunk (the one buffer of the files read here).
pub fn open_glb(path: &Path) -> gltf::Gltf {
    let bytes = std::fs::read(path).expect("read glb");
    gltf::Gltf::from_slice(&bytes).expect("parse glb")
}

fn subtree_has(node: &gltf::Node, animated: &[bool]) -> bool {
    animated[node.index()] || node.children().any(|c| subtree_has(&c, animated))
}

fn spawn_node(
    world: &mut World,
    node: &gltf::Node,
    parent: Entity,
    animation: Option<(Entity, &[Name])>,
) {
    let (t, r, s) = node.transform().decomposed();
    let name = Name::new(
        node.name()
            .map_or_else(|| format!("GltfNode{}", node.index()), str::to_owned),
    );
    let transform = Transform {
        translation: Vec3::from_array(t),
        rotation: Quat::from_array(r),
        scale: Vec3::from_array(s),
    };
    let entity = world.spawn((name.clone(), transform, ChildOf(parent))).id();
    let below = animation.map(|(player, path)| {
        let player = if player == Entity::PLACEHOLDER {
            world.entity_mut(entity).insert(AnimationPlayer::default());
            entity
        } else {
            player
        };
        let mut path = path.to_vec();
        path.push(name);
        world.entity_mut(entity).insert((
            AnimationTargetId::from_names(path.iter()),
            AnimatedBy(player),
        ));
        (player, path)
    });
    for child in node.children() {
        spawn_node(
            world,
            &child,
            entity,
            below.as_ref().map(|(p, path)| (*p, path.as_slice())),
        );
    }
}

/// Updates the app until the rig on `root` is bound (a few frames), then once more so that
/// the graph is ready; returns its nodes.
pub fn bind(app: &mut App, root: Entity) -> McurveNodes {
    for _ in 0..10 {
        app.update();
        if let Some(nodes) = app.world().get::<McurveNodes>(root) {
            let nodes = nodes.clone();
            app.update();
            return nodes;
        }
    }
    panic!("the rig was not bound in 10 frames");
}

/// The seek time of `node` on the player.
pub fn seek_time(
    app: &App,
    player: Entity,
    node: bevy_animation::graph::AnimationNodeIndex,
) -> f32 {
    app.world()
        .get::<AnimationPlayer>(player)
        .and_then(|p| p.animation(node))
        .expect("the clip is playing")
        .seek_time()
}

/// Largest component difference of two quaternions, taken on the same hemisphere.
pub fn quat_diff(a: Quat, b: Quat) -> f32 {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    (Vec4::from(a) - Vec4::from(b)).abs().max_element()
}

/// Largest component difference of two vectors.
pub fn vec_diff(a: Vec3, b: Vec3) -> f32 {
    (a - b).abs().max_element()
}

/// A core quaternion as Bevy's.
pub fn quat(q: glam::Quat) -> Quat {
    Quat::from_array(q.to_array())
}

/// A core vector as Bevy's.
pub fn vec3(v: glam::Vec3) -> Vec3 {
    Vec3::from_array(v.to_array())
}
