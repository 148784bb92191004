//! `.mcurve` clips played by Bevy's own animation systems, headless (`MinimalPlugins`, no
//! window, no GPU), on characters with the clip's skeleton: every joint's `Transform` after
//! each frame is the sampler's pose at the player's seek time, alone and blended, at any
//! speed, after a seek and across the loop.

mod common;

use bevy_animation::animatable::Animatable;
use bevy_animation::AnimationPlayer;
use bevy_app::App;
use bevy_ecs::prelude::*;
use bevy_math::{Quat, Vec3};
use bevy_transform::components::Transform;
use common::*;
use motionenc_bevy::McurveNodes;
use motionenc_core::formats::bvh;
use motionenc_core::{LocalPose, Sampler};

/// How far Bevy's transforms may be from the sampler's pose.
const TOLERANCE: f32 = 1e-5;

/// Checks every joint of the character against `pose`; returns the largest differences of
/// rotation and translation.
fn compare(app: &App, joints: &[Option<Entity>], want: &[(Quat, Vec3)]) -> (f32, f32) {
    let (mut rotation, mut translation) = (0.0_f32, 0.0_f32);
    for (e, (q, p)) in joints.iter().zip(want) {
        let Some(e) = e else { continue };
        let got = app
            .world()
            .get::<Transform>(*e)
            .expect("a joint's transform");
        rotation = rotation.max(quat_diff(got.rotation, *q));
        translation = translation.max(vec_diff(got.translation, *p));
    }
    (rotation, translation)
}

/// The sampler's pose at `t`, as Bevy's types.
fn sampled(sampler: &Sampler, t: f32, pose: &mut LocalPose) -> Vec<(Quat, Vec3)> {
    sampler.sample_into(f64::from(t), pose);
    pose.rotations
        .iter()
        .zip(&pose.translations)
        .map(|(q, p)| (quat(*q), vec3(*p)))
        .collect()
}

/// Plays the clip of `bytes` on a character of its skeleton for `frames` updates of `step`
/// seconds and checks every joint at every frame; returns the seek times seen.
fn play_and_check(bytes: &[u8], step: f64, frames: usize) -> Vec<f32> {
    let sampler = Sampler::from_bytes(bytes).expect("open clip");
    let mut app = app(step);
    let clip = add_clip(&mut app, bytes, "clip");
    let (root, joints) = spawn_skeleton(&mut app, sampler.skeleton(), &[]);
    app.world_mut()
        .entity_mut(root)
        .insert(motionenc_bevy::McurveRig::new([clip]));
    let nodes = bind(&mut app, root);
    assert!(nodes.mismatches.iter().all(|m| m.is_empty()));
    let mut pose = LocalPose::new(sampler.skeleton().len());
    let mut times = Vec::with_capacity(frames);
    for frame in 0..frames {
        app.update();
        let t = seek_time(&app, nodes.player, nodes.nodes[0]);
        let (rotation, translation) = compare(&app, &joints, &sampled(&sampler, t, &mut pose));
        assert!(
            rotation <= TOLERANCE && translation <= TOLERANCE,
            "frame {frame}, t = {t}: rotation off by {rotation}, translation by {translation}"
        );
        times.push(t);
    }
    times
}

#[test]
fn every_joint_is_the_samplers_pose_at_every_frame_of_a_ten_second_clip() {
    let Some(clip) = ten_seconds() else { return };
    let bytes = encode(&clip);
    let step = clip.timeline().step().expect("a uniform clip");
    let frames = clip.frames();
    // Every frame of the clip, then a second round: the player loops it.
    let times = play_and_check(&bytes, step, 2 * frames);
    let duration = clip.timeline().duration() as f32;
    let last = times.iter().copied().fold(0.0_f32, f32::max);
    assert!(
        last > duration - 1.5 * step as f32,
        "reached {last} of {duration} s"
    );
    assert!(
        times.windows(2).any(|w| w[1] < w[0]),
        "the clip never looped"
    );
}

#[test]
fn the_bundled_walk_plays_its_samplers_pose_at_sixty_frames_a_second() {
    let bytes = std::fs::read(bundled("m21-walk.mcurve")).expect("bundled clip");
    play_and_check(&bytes, 1.0 / 60.0, 200);
}

#[test]
fn speed_seeking_and_looping_are_the_players() {
    let bytes = std::fs::read(bundled("m21-walk.mcurve")).expect("bundled clip");
    let sampler = Sampler::from_bytes(&bytes).expect("open clip");
    let duration = sampler.duration() as f32;
    let step = 1.0 / 50.0;
    let mut app = app(step);
    let clip = add_clip(&mut app, &bytes, "walk");
    let (root, joints) = spawn_skeleton(&mut app, sampler.skeleton(), &[]);
    app.world_mut()
        .entity_mut(root)
        .insert(motionenc_bevy::McurveRig::new([clip]));
    let nodes = bind(&mut app, root);
    let node = nodes.nodes[0];
    let mut pose = LocalPose::new(sampler.skeleton().len());
    // Seek to the middle, double the speed.
    {
        let mut p = app
            .world_mut()
            .get_mut::<AnimationPlayer>(nodes.player)
            .expect("player");
        p.animation_mut(node)
            .expect("playing")
            .seek_to(0.5 * duration)
            .set_speed(2.0);
    }
    app.update();
    let t = seek_time(&app, nodes.player, node);
    assert!(
        (t - (0.5 * duration + 2.0 * step as f32)).abs() < 1e-4,
        "after a seek and one frame at double speed: {t}"
    );
    let mut wrapped = false;
    let mut last = t;
    for _ in 0..100 {
        app.update();
        let t = seek_time(&app, nodes.player, node);
        wrapped |= t < last;
        last = t;
        let (rotation, translation) = compare(&app, &joints, &sampled(&sampler, t, &mut pose));
        assert!(rotation <= TOLERANCE && translation <= TOLERANCE, "t = {t}");
    }
    assert!(
        wrapped,
        "double speed for 2 s never looped a {duration} s clip"
    );
}

#[test]
fn two_clips_blend_as_the_weighted_blend_of_their_samples() {
    let walk = bvh::read(bundled("m21-walk.bvh")).expect("walk");
    let (a, b) = (encode(&walk), encode(&reversed(&walk)));
    let samplers = [&a, &b].map(|bytes| Sampler::from_bytes(bytes).expect("open clip"));
    let step = 1.0 / 60.0;
    let mut app = app(step);
    let clips = [
        add_clip(&mut app, &a, "walk"),
        add_clip(&mut app, &b, "back"),
    ];
    let (root, joints) = spawn_skeleton(&mut app, samplers[0].skeleton(), &[]);
    app.world_mut()
        .entity_mut(root)
        .insert(motionenc_bevy::McurveRig::new(clips).paused());
    let nodes = bind(&mut app, root);
    let weights = [0.7_f32, 0.3];
    {
        let mut player = app
            .world_mut()
            .get_mut::<AnimationPlayer>(nodes.player)
            .expect("player");
        player.play(nodes.nodes[0]).set_weight(weights[0]).repeat();
        player
            .play(nodes.nodes[1])
            .set_weight(weights[1])
            .repeat()
            .seek_to(0.4);
    }
    let mut poses = [0, 1].map(|i| LocalPose::new(samplers[i].skeleton().len()));
    let fraction = weights[1] / (weights[0] + weights[1]);
    let mut largest = (0.0_f32, 0.0_f32);
    for frame in 0..120 {
        app.update();
        let [pa, pb] = [0, 1].map(|i| {
            let t = seek_time(&app, nodes.player, nodes.nodes[i]);
            sampled(&samplers[i], t, &mut poses[i])
        });
        let want: Vec<(Quat, Vec3)> = pa
            .iter()
            .zip(&pb)
            .map(|((qa, ta), (qb, tb))| {
                (
                    <Quat as Animatable>::interpolate(qa, qb, fraction),
                    <Vec3 as Animatable>::interpolate(ta, tb, fraction),
                )
            })
            .collect();
        let (rotation, translation) = compare(&app, &joints, &want);
        assert!(
            rotation <= TOLERANCE && translation <= TOLERANCE,
            "frame {frame}: rotation off by {rotation}, translation by {translation}"
        );
        largest = (largest.0.max(rotation), largest.1.max(translation));
        // Not a blend that happens to equal one clip: the two differ.
        if frame == 60 {
            let apart = pa
                .iter()
                .zip(&pb)
                .map(|((qa, _), (qb, _))| quat_diff(*qa, *qb))
                .fold(0.0_f32, f32::max);
            assert!(apart > 0.1, "the clips differ by {apart} only");
        }
    }
    eprintln!("blend: largest differences {largest:?}");
}

#[test]
fn characters_of_one_kind_share_one_graph() {
    let bytes = std::fs::read(bundled("m21-walk.mcurve")).expect("bundled clip");
    let sampler = Sampler::from_bytes(&bytes).expect("open clip");
    let mut app = app(1.0 / 60.0);
    let clip = add_clip(&mut app, &bytes, "walk");
    let roots: Vec<Entity> = (0..3)
        .map(|_| {
            let (root, _) = spawn_skeleton(&mut app, sampler.skeleton(), &[]);
            app.world_mut()
                .entity_mut(root)
                .insert(motionenc_bevy::McurveRig::new([clip.clone()]));
            root
        })
        .collect();
    app.update();
    app.update();
    let graphs: Vec<_> = roots
        .iter()
        .map(|r| {
            let nodes = app.world().get::<McurveNodes>(*r).expect("bound");
            app.world()
                .get::<bevy_animation::graph::AnimationGraphHandle>(nodes.player)
                .expect("graph")
                .id()
        })
        .collect();
    assert!(graphs.windows(2).all(|w| w[0] == w[1]));
}
