//! Clips on glTF characters whose nodes have rest rotations of their own, spawned as Bevy's
//! glTF loader spawns them: Blender's export of the walk (bones along their local Y, under an
//! `Armature` node) and motionenc's own stick figure (identity rest, in metres). Every joint
//! must be where the clip's forward kinematics put it, turned as the clip turns it.

mod common;

use bevy_ecs::prelude::*;
use bevy_math::{DQuat, DVec3};
use bevy_transform::components::{GlobalTransform, Transform};
use common::*;
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::{Export, ExportOptions, MeshKind};
use motionenc_core::{LocalPose, Sampler};

/// Each joint's entity, by the clip's joint names (one character in the app).
fn joint_entities(app: &mut bevy_app::App, sampler: &Sampler) -> Vec<Entity> {
    let mut query = app.world_mut().query::<(Entity, &Name)>();
    let named: Vec<(Entity, String)> = query
        .iter(app.world())
        .map(|(e, n)| (e, n.as_str().to_owned()))
        .collect();
    sampler
        .skeleton()
        .joints()
        .iter()
        .map(|j| {
            named
                .iter()
                .find(|(_, n)| *n == j.name)
                .map(|(e, _)| *e)
                .unwrap_or_else(|| panic!("no node {}", j.name))
        })
        .collect()
}

/// Each entity's rest world rotation, before anything plays.
fn rest_frames(app: &mut bevy_app::App, entities: &[Entity]) -> Vec<DQuat> {
    entities
        .iter()
        .map(|&e| {
            let mut q = DQuat::IDENTITY;
            let mut up = Some(e);
            while let Some(i) = up {
                let world = app.world();
                q = world
                    .get::<Transform>(i)
                    .map_or(DQuat::IDENTITY, |t| t.rotation.as_dquat())
                    * q;
                up = world.get::<ChildOf>(i).map(ChildOf::parent);
            }
            q.normalize()
        })
        .collect()
}

/// Plays `clip` on the character below `root` for `frames` frames of `step`, and returns the
/// largest distance of a joint from the clip's forward kinematics (times `scale`, the
/// character's units per clip unit) and the largest angle (radians) between a joint's world
/// rotation and the clip's turned by the joint's rest frame.
fn play(
    bytes: &[u8],
    path: &std::path::Path,
    step: f64,
    frames: usize,
    scale: f64,
) -> (f64, f64, Entity, Entity) {
    let sampler = Sampler::from_bytes(bytes).expect("open clip");
    let mut app = app(step);
    let clip = add_clip(&mut app, bytes, "walk");
    let root = spawn_gltf(&mut app, path);
    let entities = joint_entities(&mut app, &sampler);
    let frames_at_rest = rest_frames(&mut app, &entities);
    app.world_mut()
        .entity_mut(root)
        .insert(motionenc_bevy::McurveRig::new([clip]));
    let nodes = bind(&mut app, root);
    assert!(
        nodes.mismatches.iter().all(|m| m.is_empty()),
        "{:?}",
        nodes.mismatches
    );
    let skeleton = sampler.skeleton();
    let mut pose = LocalPose::new(skeleton.len());
    let (mut distance, mut angle) = (0.0_f64, 0.0_f64);
    for _ in 0..frames {
        app.update();
        let t = seek_time(&app, nodes.player, nodes.nodes[0]);
        // The transforms the animation wrote are propagated in the same frame.
        sampler.sample_into(f64::from(t), &mut pose);
        let rotations: Vec<glam::DQuat> = pose.rotations.iter().map(|q| q.as_dquat()).collect();
        let translations: Vec<glam::DVec3> =
            pose.translations.iter().map(|p| p.as_dvec3()).collect();
        let mut orient = vec![glam::DQuat::IDENTITY; skeleton.len()];
        let mut pos = vec![glam::DVec3::ZERO; skeleton.len()];
        skeleton.world_transforms(&rotations, &translations, &mut orient, &mut pos);
        for (j, &e) in entities.iter().enumerate() {
            let global = app.world().get::<GlobalTransform>(e).expect("propagated");
            let (_, rotation, translation) = global.to_scale_rotation_translation();
            let want = DVec3::from_array(pos[j].to_array()) * scale;
            distance = distance.max(translation.as_dvec3().distance(want));
            let want = DQuat::from_array(orient[j].to_array()) * frames_at_rest[j];
            angle = angle.max(small_angle(rotation.as_dquat(), want));
        }
    }
    (distance, angle, nodes.player, root)
}

/// The angle between two rotations, accurate when it is small (unlike `acos` of their dot
/// product, which single-precision rotations read as a milliradian or so).
fn small_angle(a: DQuat, b: DQuat) -> f64 {
    let turn = a.conjugate() * b;
    2.0 * turn.xyz().length().min(1.0).asin()
}

#[test]
fn the_walk_plays_on_blenders_export_of_its_bvh() {
    let Some(shared) = motionenc_testdata::skip_unless(motionenc_testdata::shared_dir(), "shared/")
    else {
        return;
    };
    let path = shared.join("data/dcc/m21-walk.glb");
    let walk = bvh::read(bundled("m21-walk.bvh")).expect("walk");
    let bytes = encode(&walk);
    let size = walk.skeleton().rest_extent();
    let (distance, angle, player, root) = play(&bytes, &path, 1.0 / 60.0, 150, 1.0);
    eprintln!("Blender's walk: {distance:.6} units ({size:.1} figure), {angle:.2e} rad");
    // Blender's rest offsets and frames are single precision.
    assert!(distance < 1e-4 * size, "a joint is {distance} units off");
    assert!(angle < 1e-4, "a joint is turned {angle} rad off");
    // The clips play through the glTF's own player (on `Armature`), not a new one.
    assert_ne!(player, root);
}

#[test]
fn the_walk_plays_on_its_own_stick_figure_in_metres() {
    let walk = bvh::read(bundled("m21-walk.bvh")).expect("walk");
    let bytes = encode(&walk);
    let export = Export::new(
        &walk,
        &ExportOptions {
            mesh: MeshKind::Sticks,
            ..ExportOptions::default()
        },
    )
    .expect("export");
    let dir = std::env::temp_dir().join(format!("motionenc-bevy-sticks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("walk-sticks.glb");
    std::fs::write(&path, export.to_glb().expect("glb")).expect("write glb");
    let metres = walk.skeleton().metres_per_unit();
    let size = walk.skeleton().rest_extent() * metres;
    let (distance, angle, _, _) = play(&bytes, &path, 1.0 / 60.0, 150, metres);
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("stick figure: {distance:.2e} m ({size:.2} m figure), {angle:.2e} rad");
    assert!(distance < 1e-5 * size, "a joint is {distance} m off");
    assert!(angle < 1e-5, "a joint is turned {angle} rad off");
}
