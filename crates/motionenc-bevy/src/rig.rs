//! Clips on a character: its joints found by name, each clip turned into a Bevy
//! [`AnimationClip`] for that character's rest pose, and the clips put in an
//! [`AnimationGraph`] that the character's [`AnimationPlayer`] plays.
//!
//! A clip's rotations are in the BVH convention: the identity at rest, offsets along the
//! clip's world axes. A glTF node has a rest rotation of its own (Blender's bones point along
//! their local Y), so each joint is turned by its rest frame, as `formats::nodes` of
//! motionenc-core does when it writes a clip onto a file's nodes: with `frame` the joint's
//! rest rotation relative to the character's root and `parent_frame` its parent's,
//! `q = parent_frame⁻¹ * q_clip * frame`. The clip's root goes where it goes in the clip's
//! world (relative to the rig's root), scaled from the clip's units to the character's by the
//! two figures' sizes; a joint below it that the clip translates moves from the character's
//! rest offset as the clip's moves from its own; every other joint keeps the character's own
//! offset, so a character of other proportions keeps its bones. A character
//! with identity rest rotations and the clip's offsets (what `motionenc export` writes) gets
//! exactly the sampler's rotations and translations.

use std::collections::HashMap;

use bevy_animation::animation_curves::AnimatableCurve;
use bevy_animation::graph::{AnimationGraph, AnimationGraphHandle, AnimationNodeIndex};
use bevy_animation::{
    animated_field, AnimatedBy, AnimationClip, AnimationPlayer, AnimationTargetId,
};
use bevy_asset::{AssetId, Assets, Handle};
use bevy_ecs::prelude::*;
use bevy_math::{DQuat, DVec3, Vec3};
use bevy_transform::components::Transform;
use motionenc_core::{Joint, Skeleton};
use tracing::warn;

use crate::clip::{JointRotation, JointTranslation, McurveClip};

/// Two figures whose sizes differ by less than this (relative) are in the same unit: a
/// character whose offsets were rounded to single precision is not rescaled.
const SAME_SIZE: f64 = 1e-4;

/// Put on a character's root entity (the one holding its glTF scene, or the parent of a
/// hierarchy of named joints): once the clips are loaded and joints with their names are
/// below it, [`McurvePlugin`](crate::McurvePlugin) binds the clips to those joints and adds
/// [`McurveNodes`].
#[derive(Component, Clone, Debug)]
pub struct McurveRig {
    /// The clips, in the order of [`McurveNodes::nodes`].
    pub clips: Vec<Handle<McurveClip>>,
    /// Whether the first clip starts playing, looped, as soon as it is bound.
    pub autoplay: bool,
}

impl McurveRig {
    /// `clips` on this character, the first one playing in a loop once bound.
    #[must_use]
    pub fn new(clips: impl IntoIterator<Item = Handle<McurveClip>>) -> McurveRig {
        McurveRig {
            clips: clips.into_iter().collect(),
            autoplay: true,
        }
    }

    /// The clips bound but none playing: the game starts them through the player.
    #[must_use]
    pub fn paused(mut self) -> McurveRig {
        self.autoplay = false;
        self
    }
}

/// What binding a [`McurveRig`] made, on the same entity: the entity whose
/// [`AnimationPlayer`] plays the clips, and each clip's node in its [`AnimationGraph`]. Play,
/// blend, seek and change speed through the player as with any Bevy clip.
#[derive(Component, Clone, Debug)]
pub struct McurveNodes {
    /// The entity with the [`AnimationPlayer`] and [`AnimationGraphHandle`].
    pub player: Entity,
    /// The graph node of each clip of the rig, in its order.
    pub nodes: Vec<AnimationNodeIndex>,
    /// The joints each clip and the character do not share (empty when they share all).
    pub mismatches: Vec<Mismatch>,
}

/// The joints a clip and a character do not share: the clip plays the others.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Mismatch {
    /// The clip's name (its asset path).
    pub clip: String,
    /// The clip's joints that the character lacks.
    pub missing_in_character: Vec<String>,
    /// The character's joints that the clip does not animate.
    pub missing_in_clip: Vec<String>,
}

impl Mismatch {
    /// Whether the clip and the character share every joint.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.missing_in_character.is_empty() && self.missing_in_clip.is_empty()
    }
}

/// Marks a rig whose descendants share no joint name with its clips, so that it is said once.
#[derive(Component)]
pub(crate) struct Unmatched;

/// The graphs made so far, by what they are made of, so that characters of one kind share
/// one graph and its clips (and a mismatch is said once for all of them).
#[derive(Resource, Default)]
pub(crate) struct Bindings {
    graphs: HashMap<BindingKey, (Handle<AnimationGraph>, Vec<AnimationNodeIndex>)>,
}

/// Every number that goes into a character's clips, bit for bit, and the joints they do not
/// share (so that a character of another kind is warned about in its turn).
#[derive(Clone, PartialEq, Eq, Hash)]
struct BindingKey {
    clips: Vec<AssetId<McurveClip>>,
    joints: Vec<(AnimationTargetId, Vec<u32>)>,
    mismatches: Vec<Mismatch>,
}

/// One node below the rig's root, at rest.
struct Node {
    entity: Entity,
    name: Option<String>,
    parent: Option<usize>,
    rest: Transform,
    /// Rest rotation, position and uniform scale relative to the rig's root.
    frame: DQuat,
    position: DVec3,
    scale: f64,
}

/// The nodes below `root`, parents first (depth first, children in order).
fn nodes_below(
    root: Entity,
    children: &Query<&Children>,
    nodes: &Query<(Option<&Name>, &Transform)>,
) -> Vec<Node> {
    let mut out: Vec<Node> = Vec::new();
    let mut stack: Vec<(Entity, Option<usize>)> = children
        .get(root)
        .map(|c| c.iter().rev().map(|e| (e, None)).collect())
        .unwrap_or_default();
    while let Some((entity, parent)) = stack.pop() {
        let Ok((name, rest)) = nodes.get(entity) else {
            continue;
        };
        let (parent_frame, parent_position, parent_scale) = parent
            .map_or((DQuat::IDENTITY, DVec3::ZERO, 1.0), |p: usize| {
                (out[p].frame, out[p].position, out[p].scale)
            });
        let rotation = rest.rotation.as_dquat().normalize();
        let s = rest.scale.as_dvec3();
        let scale = 0.5 * (s.min_element() + s.max_element());
        out.push(Node {
            entity,
            name: name.map(|n| n.as_str().to_owned()),
            parent,
            rest: *rest,
            frame: (parent_frame * rotation).normalize(),
            position: parent_position + parent_frame * (parent_scale * rest.translation.as_dvec3()),
            scale: parent_scale * scale,
        });
        let k = out.len() - 1;
        if let Ok(c) = children.get(entity) {
            stack.extend(c.iter().rev().map(|e| (e, Some(k))));
        }
    }
    out
}

/// The clip's joints matched to nodes: for each clip joint, its node.
fn match_joints(skeleton: &Skeleton, nodes: &[Node]) -> Vec<Option<usize>> {
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (k, node) in nodes.iter().enumerate() {
        if let Some(name) = &node.name {
            by_name.entry(name.as_str()).or_insert(k);
        }
    }
    skeleton
        .joints()
        .iter()
        .map(|j| by_name.get(j.name.as_str()).copied())
        .collect()
}

/// The nodes of the character's skeleton: everything below (and with) the lowest common
/// ancestor of the matched nodes, so that a mesh beside the skeleton or an armature node above
/// it is not taken for a joint.
fn skeleton_nodes(nodes: &[Node], matched: &[usize]) -> Vec<usize> {
    let chain = |mut k: usize| {
        let mut up = vec![k];
        while let Some(p) = nodes[k].parent {
            up.push(p);
            k = p;
        }
        up.reverse();
        up
    };
    let Some(&first) = matched.first() else {
        return Vec::new();
    };
    let mut common = chain(first);
    for &k in &matched[1..] {
        let other = chain(k);
        let shared = common
            .iter()
            .zip(&other)
            .take_while(|(a, b)| a == b)
            .count();
        common.truncate(shared);
    }
    let Some(&top) = common.last() else {
        // Matched nodes under different top-level nodes: all of them are the skeleton.
        return (0..nodes.len()).collect();
    };
    let mut inside = vec![false; nodes.len()];
    inside[top] = true;
    // Parents come first.
    for k in top + 1..nodes.len() {
        inside[k] = nodes[k].parent.is_some_and(|p| inside[p]);
    }
    (0..nodes.len()).filter(|&k| inside[k]).collect()
}

/// Character size over clip size, measured on the joints they share (no end sites, which a
/// character's nodes do not have), with core's measure of a figure.
fn figure_ratio(clip: &Skeleton, matched: &[Option<usize>], nodes: &[Node]) -> f64 {
    // The clip's rest positions (offsets along world axes).
    let mut world: Vec<DVec3> = Vec::with_capacity(clip.len());
    for joint in clip.joints() {
        let base = joint.parent.map_or(DVec3::ZERO, |p| world[p]);
        world.push(base + DVec3::from_array(joint.offset.to_array()));
    }
    let shared: Vec<usize> = (0..clip.len()).filter(|&j| matched[j].is_some()).collect();
    let figure = |position: &dyn Fn(usize) -> DVec3| {
        let mut joints: Vec<Joint> = Vec::with_capacity(shared.len());
        for (i, &j) in shared.iter().enumerate() {
            // The nearest shared ancestor in the clip.
            let mut up = clip.joints()[j].parent;
            while let Some(p) = up.filter(|p| matched[*p].is_none()) {
                up = clip.joints()[p].parent;
            }
            let parent = up.and_then(|p| shared[..i].iter().position(|&s| s == p));
            let offset = position(j) - parent.map_or(DVec3::ZERO, |p| position(shared[p]));
            joints.push(Joint {
                name: clip.joints()[j].name.clone(),
                parent,
                offset: offset.to_array().into(),
                channels: Vec::new(),
                end_site: None,
            });
        }
        Skeleton::new(joints).map_or(0.0, |s| s.figure_size())
    };
    let ours = figure(&|j| world[j]);
    let theirs = figure(&|j| matched[j].map_or(DVec3::ZERO, |k| nodes[k].position));
    if !(ours > 0.0 && theirs > 0.0 && theirs.is_finite()) {
        return 1.0;
    }
    let ratio = theirs / ours;
    if (ratio - 1.0).abs() < SAME_SIZE {
        1.0
    } else {
        ratio
    }
}

/// The clip on the character's nodes: a rotation curve on every shared joint and a
/// translation curve on those the clip translates, each keyed by `ids[node]`; and the key
/// of those numbers.
fn animation_clip(
    clip: &McurveClip,
    matched: &[Option<usize>],
    nodes: &[Node],
    ids: &HashMap<usize, AnimationTargetId>,
    key: &mut Vec<(AnimationTargetId, Vec<u32>)>,
) -> AnimationClip {
    let skeleton = clip.skeleton();
    let scale = figure_ratio(skeleton, matched, nodes);
    let mut out = AnimationClip::default();
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let Some(k) = matched[j] else { continue };
        let node = &nodes[k];
        let (parent_frame, parent_scale, base) = node
            .parent
            .map_or((DQuat::IDENTITY, 1.0, DVec3::ZERO), |p| {
                (nodes[p].frame, nodes[p].scale, nodes[p].position)
            });
        let id = ids[&k];
        let before = parent_frame.conjugate().as_quat();
        let after = node.frame.as_quat();
        let mut bits: Vec<u32> = before
            .to_array()
            .into_iter()
            .chain(after.to_array())
            .map(f32::to_bits)
            .collect();
        out.add_curve_to_target(
            id,
            AnimatableCurve::new(
                animated_field!(Transform::rotation),
                JointRotation {
                    source: clip.source().clone(),
                    joint: j,
                    before,
                    after,
                },
            ),
        );
        if clip.translates(j) {
            let turn = parent_frame.conjugate();
            let s = scale / parent_scale;
            let shift = if joint.parent.is_none() {
                // The clip's root goes where it goes in the clip's world, to scale.
                -(turn * (base / parent_scale))
            } else {
                // A joint below moves from the character's rest offset as the clip's moves from
                // its own (single precision, as the sampler gives rest translations, so that a
                // character at the sampler's offsets gets exactly the sampler's translation).
                let offset = Vec3::from_array(joint.offset.as_vec3().to_array()).as_dvec3();
                node.rest.translation.as_dvec3() - turn * (s * offset)
            };
            let (turn, s, shift) = (turn.as_quat(), s as f32, shift.as_vec3());
            bits.extend(
                turn.to_array()
                    .into_iter()
                    .chain([s])
                    .chain(shift.to_array())
                    .map(f32::to_bits),
            );
            out.add_curve_to_target(
                id,
                AnimatableCurve::new(
                    animated_field!(Transform::translation),
                    JointTranslation {
                        source: clip.source().clone(),
                        joint: j,
                        turn,
                        scale: s,
                        shift,
                    },
                ),
            );
        }
        key.push((id, bits));
    }
    // The clip's full length, even where its last frames animate no shared joint.
    out.set_duration(clip.duration());
    out
}

/// The ids and player of the matched nodes: those a glTF scene gave them when all share one
/// player, else new ones under the rig's root (the path of names from it, as Bevy's glTF
/// loader makes them).
fn targets(
    root: Entity,
    nodes: &[Node],
    used: &[usize],
    existing: &Query<(&AnimationTargetId, &AnimatedBy)>,
) -> (Entity, HashMap<usize, AnimationTargetId>, bool) {
    let found: Vec<_> = used
        .iter()
        .map(|&k| existing.get(nodes[k].entity).ok())
        .collect();
    if let Some(Some((_, first))) = found.first() {
        let player = first.0;
        if found
            .iter()
            .all(|f| f.is_some_and(|(_, by)| by.0 == player))
        {
            let ids = used
                .iter()
                .zip(&found)
                .filter_map(|(&k, f)| f.map(|(id, _)| (k, *id)))
                .collect();
            return (player, ids, false);
        }
    }
    let ids = used
        .iter()
        .map(|&k| {
            let mut path = Vec::new();
            let mut up = Some(k);
            while let Some(i) = up {
                path.push(nodes[i].name.as_deref().unwrap_or(""));
                up = nodes[i].parent;
            }
            path.reverse();
            (k, AnimationTargetId::from_iter(path))
        })
        .collect();
    (root, ids, true)
}

/// Binds every [`McurveRig`] whose clips are loaded and whose joints are spawned.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub(crate) fn bind_rigs(
    mut commands: Commands,
    rigs: Query<(Entity, &McurveRig, Has<Unmatched>), Without<McurveNodes>>,
    children: Query<&Children>,
    named: Query<(Option<&Name>, &Transform)>,
    existing: Query<(&AnimationTargetId, &AnimatedBy)>,
    mut players: Query<&mut AnimationPlayer>,
    clips: Res<Assets<McurveClip>>,
    mut animation_clips: ResMut<Assets<AnimationClip>>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
    mut bindings: ResMut<Bindings>,
) {
    for (root, rig, said_unmatched) in &rigs {
        let Some(loaded) = rig
            .clips
            .iter()
            .map(|h| clips.get(h))
            .collect::<Option<Vec<&McurveClip>>>()
        else {
            continue;
        };
        let nodes = nodes_below(root, &children, &named);
        if nodes.is_empty() {
            continue;
        }
        let matched: Vec<Vec<Option<usize>>> = loaded
            .iter()
            .map(|c| match_joints(c.skeleton(), &nodes))
            .collect();
        let mut used: Vec<usize> = matched.iter().flatten().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        if used.is_empty() {
            if !said_unmatched {
                let names: Vec<&str> = loaded.iter().map(|c| c.name()).collect();
                warn!(
                    "{}: no joint below entity {root} has a name of the clips' joints; \
                     waiting for one",
                    names.join(", ")
                );
                commands.entity(root).insert(Unmatched);
            }
            continue;
        }
        let (player, ids, new_ids) = targets(root, &nodes, &used, &existing);
        let skeleton = skeleton_nodes(&nodes, &used);
        let mismatches: Vec<Mismatch> = loaded
            .iter()
            .zip(&matched)
            .map(|(clip, m)| mismatch(clip, m, &nodes, &skeleton))
            .collect();

        let mut key = BindingKey {
            clips: rig.clips.iter().map(Handle::id).collect(),
            joints: Vec::new(),
            mismatches: mismatches.clone(),
        };
        let built: Vec<AnimationClip> = loaded
            .iter()
            .zip(&matched)
            .map(|(clip, m)| animation_clip(clip, m, &nodes, &ids, &mut key.joints))
            .collect();
        let (graph, graph_nodes) = bindings
            .graphs
            .entry(key)
            .or_insert_with(|| {
                for m in mismatches.iter().filter(|m| !m.is_empty()) {
                    warn!("{}", describe(m));
                }
                let handles: Vec<Handle<AnimationClip>> =
                    built.into_iter().map(|c| animation_clips.add(c)).collect();
                let (graph, graph_nodes) = AnimationGraph::from_clips(handles);
                (graphs.add(graph), graph_nodes)
            })
            .clone();

        if new_ids {
            for &k in &used {
                commands
                    .entity(nodes[k].entity)
                    .insert((ids[&k], AnimatedBy(player)));
            }
        }
        let autoplay = rig.autoplay.then(|| graph_nodes.first().copied()).flatten();
        match players.get_mut(player) {
            Ok(mut existing) => {
                if let Some(node) = autoplay {
                    existing.play(node).repeat();
                }
            }
            Err(_) => {
                let mut new = AnimationPlayer::default();
                if let Some(node) = autoplay {
                    new.play(node).repeat();
                }
                commands.entity(player).insert(new);
            }
        }
        commands.entity(player).insert(AnimationGraphHandle(graph));
        commands
            .entity(root)
            .remove::<Unmatched>()
            .insert(McurveNodes {
                player,
                nodes: graph_nodes,
                mismatches,
            });
    }
}

/// The joints `clip` and the character's skeleton nodes do not share.
fn mismatch(
    clip: &McurveClip,
    matched: &[Option<usize>],
    nodes: &[Node],
    skeleton: &[usize],
) -> Mismatch {
    let joints = clip.skeleton().joints();
    let missing_in_character = joints
        .iter()
        .zip(matched)
        .filter(|(_, m)| m.is_none())
        .map(|(j, _)| j.name.clone())
        .collect();
    let missing_in_clip = skeleton
        .iter()
        .filter(|k| !matched.contains(&Some(**k)))
        .filter_map(|&k| nodes[k].name.clone())
        .collect();
    Mismatch {
        clip: clip.name().to_owned(),
        missing_in_character,
        missing_in_clip,
    }
}

/// The one warning of a mismatch.
fn describe(m: &Mismatch) -> String {
    let mut parts = Vec::new();
    if !m.missing_in_character.is_empty() {
        parts.push(format!(
            "the character has no joint {}",
            m.missing_in_character.join(", ")
        ));
    }
    if !m.missing_in_clip.is_empty() {
        parts.push(format!(
            "the clip does not animate the character's {}",
            m.missing_in_clip.join(", ")
        ));
    }
    format!(
        "{}: plays the joints it shares with the character; {}",
        m.clip,
        parts.join("; ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mismatch_names_both_sides_in_one_line() {
        let m = Mismatch {
            clip: String::from("walk.mcurve"),
            missing_in_character: vec![String::from("LeftToe")],
            missing_in_clip: vec![String::from("Tail"), String::from("Hat")],
        };
        let line = describe(&m);
        assert!(!line.contains('\n'));
        for name in ["walk.mcurve", "LeftToe", "Tail", "Hat"] {
            assert!(line.contains(name), "{line}");
        }
    }
}
