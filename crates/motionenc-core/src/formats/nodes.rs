//! Node hierarchies, as glTF and FBX store a character: every node has a rest transform
//! (translation, rotation, scale) and the skeleton's nodes are animated over time. This module
//! turns one into a [`Clip`], one way for both formats.
//!
//! A clip is in the convention BVH files use and the rest of the library expects: in the rest
//! pose every joint's rotation is the identity and its offset points from its parent in world
//! axes. A glTF or FBX node instead carries a rest rotation of its own (Blender's bones point
//! along their local Y, say). So each joint's local frame is turned by its constant rest world
//! rotation `W0`: the clip's rotation of joint `j` with parent `p` is `W0_p * q_j * W0_j⁻¹` and
//! its translation `W0_p * t_j`. World positions are unchanged (the joints move exactly as the
//! file says), an unanimated joint has the identity rotation, and a BVH clip that went through
//! Blender comes back with its own rotations and offsets. [`RestFrames::to_file`] undoes it,
//! to write a clip onto a file's own nodes.
//!
//! Nodes above the skeleton's roots (Blender's `Armature`, a scene's scaling node) are static:
//! their transform is folded into each root. Scale is folded into the translations below it
//! when it is uniform and constant over the clip (Blender writes scale keys of 0.9999999); a
//! non-uniform or animated scale is an error naming the node, never dropped.

use glam::{DQuat, DVec3};
use thiserror::Error;

use crate::clip::{Clip, ClipError};
use crate::skeleton::{Channel, Joint, Skeleton, SkeletonError};
use crate::timeline::Timeline;

/// Relative difference under which two scales are the same (exporters round scale 1 to
/// 0.9999999 in single precision).
const SCALE_TOLERANCE: f64 = 1e-4;

/// Relative difference (to the figure's extent) under which an animated translation is taken
/// as the joint's rest offset, so that exporters' constant translation keys (Blender writes
/// them for every bone) do not make every joint a translated one.
const TRANSLATION_TOLERANCE: f64 = 1e-6;

/// A node's transform: translation, then rotation, then scale, as glTF and FBX compose them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Trs {
    pub translation: DVec3,
    pub rotation: DQuat,
    pub scale: DVec3,
}

impl Default for Trs {
    fn default() -> Self {
        Trs {
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
            scale: DVec3::ONE,
        }
    }
}

/// One node of a [`Hierarchy`].
#[derive(Clone, Debug)]
pub(crate) struct Node {
    /// The file's name for it, if any.
    pub name: Option<String>,
    /// Its transform when nothing animates it.
    pub rest: Trs,
    /// Its children, in file order.
    pub children: Vec<usize>,
}

/// What is wrong with a node hierarchy or its motion. Nodes are named by their file's name
/// and index.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum NodesError {
    #[error("node {node} lists child {child}, out of range ({nodes} nodes)")]
    ChildOutOfRange {
        node: String,
        child: usize,
        nodes: usize,
    },
    #[error("node {node} has two parents ({first} and {second})")]
    TwoParents {
        node: String,
        first: String,
        second: String,
    },
    #[error("node {node} is its own ancestor (the hierarchy has a cycle)")]
    Cycle { node: String },
    #[error("node {node}: non-uniform scale {scale:?} is not supported (a clip has no scale)")]
    NonUniformScale { node: String, scale: [f64; 3] },
    #[error(
        "node {node}: animated scale (from {from} to {to} over the clip) is not supported \
         (a clip has no scale)"
    )]
    AnimatedScale { node: String, from: f64, to: f64 },
    #[error("node {node}: a transform is not finite")]
    NotFinite { node: String },
    #[error("no node to make a skeleton of")]
    NoJoints,
    #[error("{0}")]
    Skeleton(#[from] SkeletonError),
    #[error("{0}")]
    Clip(#[from] ClipError),
}

/// A forest of nodes with their parents, checked: every child in range, one parent each, no
/// cycle.
#[derive(Clone, Debug)]
pub(crate) struct Hierarchy {
    nodes: Vec<Node>,
    parents: Vec<Option<usize>>,
}

impl Hierarchy {
    /// Checks the nodes' children lists and finds each node's parent.
    pub(super) fn new(nodes: Vec<Node>) -> Result<Hierarchy, NodesError> {
        let n = nodes.len();
        let mut parents: Vec<Option<usize>> = vec![None; n];
        for (p, node) in nodes.iter().enumerate() {
            for &c in &node.children {
                if c >= n {
                    return Err(NodesError::ChildOutOfRange {
                        node: label(&nodes, p),
                        child: c,
                        nodes: n,
                    });
                }
                if let Some(first) = parents[c] {
                    let label = |i: usize| label(&nodes, i);
                    return Err(NodesError::TwoParents {
                        node: label(c),
                        first: label(first),
                        second: label(p),
                    });
                }
                parents[c] = Some(p);
            }
        }
        // With one parent each, a cycle is a walk up that never ends: mark the nodes seen from
        // a root down, and any node left unmarked lies on (or below) a cycle.
        let mut reached = vec![false; n];
        let mut stack: Vec<usize> = (0..n).filter(|&i| parents[i].is_none()).collect();
        while let Some(i) = stack.pop() {
            reached[i] = true;
            stack.extend(&nodes[i].children);
        }
        if let Some(i) = reached.iter().position(|r| !r) {
            return Err(NodesError::Cycle {
                node: label(&nodes, i),
            });
        }
        Ok(Hierarchy { nodes, parents })
    }

    /// Number of nodes.
    pub(super) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The nodes, in file order.
    pub(super) fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The parent of node `i`.
    pub(super) fn parent(&self, i: usize) -> Option<usize> {
        self.parents[i]
    }

    /// How errors and notes name node `i`: its name and index.
    pub(super) fn label(&self, i: usize) -> String {
        label(&self.nodes, i)
    }

    /// The nodes a skeleton is made of: those marked in `seeds` (a skin's joints, or the
    /// animated nodes) and every node on the way from one of them up to the next, in
    /// depth-first order (parents first, children in file order).
    pub(super) fn skeleton_nodes(&self, seeds: &[bool]) -> Vec<usize> {
        let mut keep = seeds.to_vec();
        for s in (0..self.len()).filter(|&s| seeds[s]) {
            let mut path = Vec::new();
            let mut up = self.parents[s];
            while let Some(p) = up {
                if seeds[p] {
                    for &i in &path {
                        keep[i] = true;
                    }
                    break;
                }
                path.push(p);
                up = self.parents[p];
            }
        }
        let mut order = Vec::new();
        let mut stack: Vec<usize> = (0..self.len())
            .filter(|&i| self.parents[i].is_none())
            .rev()
            .collect();
        while let Some(i) = stack.pop() {
            if keep[i] {
                order.push(i);
            }
            stack.extend(self.nodes[i].children.iter().rev());
        }
        order
    }

    /// The joint names of `joints`: each node's own name, made unique (a repeated or missing
    /// name gets the node's index), with a note for each one changed.
    pub(super) fn joint_names(&self, joints: &[usize], notes: &mut Vec<String>) -> Vec<String> {
        let mut names: Vec<String> = Vec::with_capacity(joints.len());
        let mut renamed = Vec::new();
        for &i in joints {
            let own = self.nodes[i].name.as_deref().filter(|n| !n.is_empty());
            let name = match own {
                Some(n) if !names.iter().any(|m| m == n) => n.to_string(),
                _ => {
                    let made = format!("{}#{i}", own.unwrap_or("node"));
                    renamed.push(made.clone());
                    made
                }
            };
            names.push(name);
        }
        if !renamed.is_empty() {
            notes.push(format!(
                "{} joints without a name of their own were named by their node index: {}",
                renamed.len(),
                renamed.join(", ")
            ));
        }
        names
    }
}

fn label(nodes: &[Node], i: usize) -> String {
    match &nodes[i].name {
        Some(name) => format!("{i} (`{name}`)"),
        None => i.to_string(),
    }
}

/// How each joint's frame is turned between a file's nodes and a clip (see the module's
/// documentation): for joint `k`, `q_clip = parent_frame * q_file * frame⁻¹` and `t_clip =
/// base + parent_frame * (parent_scale * t_file)`.
#[derive(Clone, Debug)]
pub(crate) struct RestFrames {
    joints: Vec<usize>,
    parents: Vec<Option<usize>>,
    parent_frame: Vec<DQuat>,
    frame: Vec<DQuat>,
    parent_scale: Vec<f64>,
    base: Vec<DVec3>,
}

impl RestFrames {
    /// The frames of `joints` (parents first, as [`Hierarchy::skeleton_nodes`] gives them),
    /// with `scale(k)` the constant uniform scale of joint `k` over the clip.
    fn new(
        hierarchy: &Hierarchy,
        joints: &[usize],
        scale: impl Fn(usize) -> f64,
    ) -> Result<RestFrames, NodesError> {
        let n = joints.len();
        let mut index = vec![None; hierarchy.len()];
        for (k, &i) in joints.iter().enumerate() {
            index[i] = Some(k);
        }
        let mut frames = RestFrames {
            joints: joints.to_vec(),
            parents: Vec::with_capacity(n),
            parent_frame: Vec::with_capacity(n),
            frame: Vec::with_capacity(n),
            parent_scale: Vec::with_capacity(n),
            base: Vec::with_capacity(n),
        };
        let mut world_scale = Vec::with_capacity(n);
        for (k, &i) in joints.iter().enumerate() {
            let parent = hierarchy.parent(i).and_then(|p| index[p]);
            let (parent_frame, parent_scale, base) = match parent {
                Some(p) => (frames.frame[p], world_scale[p], DVec3::ZERO),
                None => above(hierarchy, i)?,
            };
            let rest = hierarchy.nodes()[i].rest;
            if !(rest.rotation.is_finite() && rest.rotation.length_squared() > 0.0) {
                return Err(NodesError::NotFinite {
                    node: hierarchy.label(i),
                });
            }
            frames.parents.push(parent);
            frames.parent_frame.push(parent_frame);
            frames
                .frame
                .push((parent_frame * rest.rotation.normalize()).normalize());
            frames.parent_scale.push(parent_scale);
            frames.base.push(base);
            world_scale.push(parent_scale * scale(k));
        }
        Ok(frames)
    }

    /// Joint `k`'s local transform in the clip's convention, from the file's.
    #[inline]
    pub(crate) fn to_clip(&self, k: usize, rotation: DQuat, translation: DVec3) -> (DQuat, DVec3) {
        (
            self.parent_frame[k] * rotation * self.frame[k].conjugate(),
            self.base[k] + self.parent_frame[k] * (self.parent_scale[k] * translation),
        )
    }

    /// Joint `k`'s local transform in the file's convention, from the clip's: the inverse of
    /// [`RestFrames::to_clip`].
    #[inline]
    pub(crate) fn to_file(&self, k: usize, rotation: DQuat, translation: DVec3) -> (DQuat, DVec3) {
        let inverse = self.parent_frame[k].conjugate();
        (
            inverse * rotation * self.frame[k],
            inverse * (translation - self.base[k]) / self.parent_scale[k],
        )
    }

    /// The node index of joint `k`.
    pub(crate) fn node(&self, k: usize) -> usize {
        self.joints[k]
    }

    /// The joint index of joint `k`'s parent.
    pub(crate) fn parent(&self, k: usize) -> Option<usize> {
        self.parents[k]
    }

    /// Number of joints.
    pub(crate) fn len(&self) -> usize {
        self.joints.len()
    }
}

/// The static transform of the nodes above root joint `i`, as (world rotation, uniform scale,
/// world translation).
fn above(hierarchy: &Hierarchy, i: usize) -> Result<(DQuat, f64, DVec3), NodesError> {
    let mut chain = Vec::new();
    let mut up = hierarchy.parent(i);
    while let Some(p) = up {
        chain.push(p);
        up = hierarchy.parent(p);
    }
    let (mut rotation, mut scale, mut translation) = (DQuat::IDENTITY, 1.0, DVec3::ZERO);
    for &p in chain.iter().rev() {
        let rest = hierarchy.nodes()[p].rest;
        let s = uniform(hierarchy, p, rest.scale)?;
        if !(rest.translation.is_finite()
            && rest.rotation.is_finite()
            && rest.rotation.length_squared() > 0.0)
        {
            return Err(NodesError::NotFinite {
                node: hierarchy.label(p),
            });
        }
        translation += rotation * (scale * rest.translation);
        rotation = (rotation * rest.rotation.normalize()).normalize();
        scale *= s;
    }
    Ok((rotation, scale, translation))
}

/// The one factor of a uniform `scale`, or why it is not one.
fn uniform(hierarchy: &Hierarchy, node: usize, scale: DVec3) -> Result<f64, NodesError> {
    let (lo, hi) = (scale.min_element(), scale.max_element());
    if !(scale.is_finite() && lo > 0.0) || hi > lo * (1.0 + SCALE_TOLERANCE) {
        return Err(NodesError::NonUniformScale {
            node: hierarchy.label(node),
            scale: scale.to_array(),
        });
    }
    Ok((lo + hi) / 2.0)
}

/// A skeleton's nodes animated over a timeline: the local transform of every joint in every
/// frame, from the file. [`to_clip`] reads it on several threads, each through frames in time
/// order with a cursor of its own.
pub(crate) trait Motion: Sync {
    /// Where a reader is in the motion's curves between frames (`()` for a motion that finds
    /// any frame alone).
    type Cursor;

    /// A cursor at the start of the motion.
    fn cursor(&self) -> Self::Cursor;

    /// Joint `k`'s local transform (file convention) in frame `frame`.
    fn local(&self, cursor: &mut Self::Cursor, frame: usize, k: usize) -> Trs;

    /// The scale of [`Motion::local`] (for a motion that finds it faster alone).
    fn scale(&self, cursor: &mut Self::Cursor, frame: usize, k: usize) -> DVec3 {
        self.local(cursor, frame, k).scale
    }

    /// Joint `k`'s scale when the motion knows, without reading its frames, that it never
    /// changes.
    fn fixed_scale(&self, _k: usize) -> Option<DVec3> {
        None
    }
}

/// Joint-frames that make it worth reading a motion on one more thread.
const PER_THREAD: usize = 1 << 16;

/// Frames [`to_clip`] reads joint by joint (their poses stay in cache meanwhile).
const BLOCK_FRAMES: usize = 256;

/// The clip of the nodes `joints` of `hierarchy` (parents first, as
/// [`Hierarchy::skeleton_nodes`] gives them) moving as `motion` says at the times of
/// `timeline`, with the frames that turn between the file's and the clip's convention.
pub(crate) fn to_clip(
    hierarchy: &Hierarchy,
    joints: &[usize],
    timeline: Timeline,
    motion: &impl Motion,
    notes: &mut Vec<String>,
) -> Result<(Clip, RestFrames), NodesError> {
    if joints.is_empty() {
        return Err(NodesError::NoJoints);
    }
    let (n, frames) = (joints.len(), timeline.len());
    // Each joint's scale, which must stay the same (and uniform) over the clip.
    let mut scales = Vec::with_capacity(n);
    let mut cursor = motion.cursor();
    for (k, &i) in joints.iter().enumerate() {
        if let Some(scale) = motion.fixed_scale(k) {
            scales.push(uniform(hierarchy, i, scale)?);
            continue;
        }
        let first = uniform(hierarchy, i, motion.scale(&mut cursor, 0, k))?;
        let (mut lo, mut hi) = (first, first);
        for f in 1..frames {
            let s = uniform(hierarchy, i, motion.scale(&mut cursor, f, k))?;
            lo = lo.min(s);
            hi = hi.max(s);
        }
        if hi > lo * (1.0 + SCALE_TOLERANCE) {
            return Err(NodesError::AnimatedScale {
                node: hierarchy.label(i),
                from: lo,
                to: hi,
            });
        }
        scales.push(first);
    }
    let rest = RestFrames::new(hierarchy, joints, |k| scales[k])?;

    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(n * frames / PER_THREAD)
        .max(1);
    let (rotations, mut translations) = poses(motion, &rest, n, frames, threads);
    let names = hierarchy.joint_names(joints, notes);
    let offsets: Vec<DVec3> = joints
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let r = hierarchy.nodes()[i].rest;
            rest.to_clip(k, r.rotation.normalize(), r.translation).1
        })
        .collect();
    // A joint whose translation never leaves its rest offset has no position channels.
    let extent = offsets
        .iter()
        .map(|o| o.length())
        .fold(0.0_f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let tolerance = TRANSLATION_TOLERANCE * extent;
    let moves: Vec<bool> = (0..n)
        .map(|k| (0..frames).any(|f| translations[f * n + k].distance(offsets[k]) > tolerance))
        .collect();
    for k in 0..n {
        if !moves[k] {
            for f in 0..frames {
                translations[f * n + k] = offsets[k];
            }
        }
    }
    let skeleton = Skeleton::new(
        names
            .into_iter()
            .enumerate()
            .map(|(k, name)| Joint {
                name,
                parent: rest.parent(k),
                offset: offsets[k],
                channels: if moves[k] {
                    POSITION_AND_ROTATION.to_vec()
                } else {
                    POSITION_AND_ROTATION[3..].to_vec()
                },
                end_site: None,
            })
            .collect(),
    )?;
    let clip = Clip::new(skeleton, timeline, rotations, translations)?;
    Ok((clip, rest))
}

/// Every joint's rotation and translation in the clip's convention, frame-major, read on
/// `threads` threads: each fills a run of frames.
fn poses(
    motion: &impl Motion,
    rest: &RestFrames,
    n: usize,
    frames: usize,
    threads: usize,
) -> (Vec<DQuat>, Vec<DVec3>) {
    // Zeroed pages are only touched (and faulted in) by the thread that fills them.
    let mut rotations: Vec<DQuat> = bytemuck::zeroed_vec(n * frames);
    let mut translations: Vec<DVec3> = bytemuck::zeroed_vec(n * frames);
    let run = frames.div_ceil(threads).max(1) * n;
    // A block of frames at a time, joint by joint within it: each curve is read a stretch at a
    // time, where reading every joint's curves frame by frame jumps between dozens of arrays.
    let fill = |first: usize, rotations: &mut [DQuat], translations: &mut [DVec3]| {
        let mut cursor = motion.cursor();
        let block = BLOCK_FRAMES * n;
        let blocks = rotations
            .chunks_mut(block)
            .zip(translations.chunks_mut(block));
        for (b, (rotations, translations)) in blocks.enumerate() {
            let start = first + b * BLOCK_FRAMES;
            for k in 0..n {
                for (i, f) in (start..start + rotations.len() / n).enumerate() {
                    let trs = motion.local(&mut cursor, f, k);
                    (rotations[i * n + k], translations[i * n + k]) =
                        rest.to_clip(k, trs.rotation.normalize(), trs.translation);
                }
            }
        }
    };
    let fill = &fill;
    std::thread::scope(|s| {
        let mut runs = rotations.chunks_mut(run).zip(translations.chunks_mut(run));
        let here = runs.next();
        for (r, (rotations, translations)) in runs.enumerate() {
            s.spawn(move || fill((r + 1) * run / n, rotations, translations));
        }
        if let Some((rotations, translations)) = here {
            fill(0, rotations, translations);
        }
    });
    (rotations, translations)
}

/// The channels a joint from a node hierarchy gets, as BVH writes them (rotations in the order
/// most BVH files use).
const POSITION_AND_ROTATION: [Channel; 6] = [
    Channel::Xposition,
    Channel::Yposition,
    Channel::Zposition,
    Channel::Zrotation,
    Channel::Xrotation,
    Channel::Yrotation,
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fk;

    fn node(name: &str, rest: Trs, children: Vec<usize>) -> Node {
        Node {
            name: Some(name.into()),
            rest,
            children,
        }
    }

    /// A root node scaled by 2 and turned about Z, above a hip with a rest rotation, above a
    /// knee with another.
    fn rig() -> Hierarchy {
        let turn = |axis: DVec3, angle: f64| DQuat::from_axis_angle(axis, angle);
        Hierarchy::new(vec![
            node(
                "Armature",
                Trs {
                    translation: DVec3::new(1.0, 0.0, 0.0),
                    rotation: turn(DVec3::Z, 0.3),
                    scale: DVec3::splat(2.0),
                },
                vec![1],
            ),
            node(
                "hip",
                Trs {
                    translation: DVec3::new(0.0, 1.0, 0.0),
                    rotation: turn(DVec3::X, 0.7),
                    scale: DVec3::ONE,
                },
                vec![2],
            ),
            node(
                "knee",
                Trs {
                    translation: DVec3::new(0.0, 0.5, 0.0),
                    rotation: turn(DVec3::new(1.0, 2.0, 3.0).normalize(), 1.1),
                    scale: DVec3::ONE,
                },
                vec![],
            ),
        ])
        .unwrap()
    }

    struct Swing(Vec<Trs>);

    impl Motion for Swing {
        type Cursor = ();
        fn cursor(&self) {}
        fn local(&self, _: &mut (), frame: usize, k: usize) -> Trs {
            let mut trs = self.0[k];
            trs.rotation = DQuat::from_rotation_y(0.2 * frame as f64) * trs.rotation;
            trs.translation += DVec3::new(0.0, 0.0, 0.1 * frame as f64) * (k == 0) as u8 as f64;
            trs
        }
    }

    /// World positions of the nodes of `hierarchy`, composing every node's TRS.
    fn file_world(h: &Hierarchy, local: impl Fn(usize) -> Trs) -> Vec<DVec3> {
        let mut world = vec![(DQuat::IDENTITY, 1.0, DVec3::ZERO); h.len()];
        let mut out = vec![DVec3::ZERO; h.len()];
        for i in h.skeleton_nodes(&vec![true; h.len()]) {
            let (pr, ps, pt) = h
                .parent(i)
                .map_or((DQuat::IDENTITY, 1.0, DVec3::ZERO), |p| world[p]);
            let l = local(i);
            let t = pt + pr * (ps * l.translation);
            world[i] = (pr * l.rotation, ps * l.scale.x, t);
            out[i] = t;
        }
        out
    }

    #[test]
    fn a_clip_moves_its_joints_where_the_file_says_with_identity_rest() {
        let h = rig();
        let joints = h.skeleton_nodes(&[false, true, true]);
        assert_eq!(joints, [1, 2]);
        let motion = Swing(vec![h.nodes()[1].rest, h.nodes()[2].rest]);
        let timeline = Timeline::uniform(0.0, 0.1, 4).unwrap();
        let mut notes = Vec::new();
        let (clip, rest) = to_clip(&h, &joints, timeline, &motion, &mut notes).unwrap();
        assert!(notes.is_empty());
        assert_eq!(clip.skeleton().joints()[0].name, "hip");
        assert!(clip.skeleton().joints()[0].has_position());
        assert!(!clip.skeleton().joints()[1].has_position());
        for f in 0..4 {
            let ours =
                fk::world_positions(clip.skeleton(), clip.rotations(f), clip.translations(f));
            let theirs = file_world(&h, |i| match joints.iter().position(|&j| j == i) {
                Some(k) => motion.local(&mut (), f, k),
                None => h.nodes()[i].rest,
            });
            for (k, &i) in joints.iter().enumerate() {
                assert!(ours[k].distance(theirs[i]) < 1e-12, "frame {f} joint {k}");
            }
        }
        // Frame 0 is the rest pose (the swing starts at zero), so every joint has the
        // identity rotation there, whatever its node's rest rotation.
        for k in 0..2 {
            assert!(clip.rotations(0)[k].angle_between(DQuat::IDENTITY) < 1e-7);
        }
        // And the frames turn back exactly.
        let trs = motion.local(&mut (), 2, 1);
        let (q, t) = rest.to_clip(1, trs.rotation, trs.translation);
        let (q2, t2) = rest.to_file(1, q, t);
        assert!(q2.angle_between(trs.rotation) < 1e-12);
        assert!(t2.distance(trs.translation) < 1e-12);
    }

    /// A motion that each reader must walk forward in time, joint by joint.
    struct Forward(Vec<Trs>);

    impl Motion for Forward {
        /// The last frame each joint was read at.
        type Cursor = Vec<Option<usize>>;
        fn cursor(&self) -> Vec<Option<usize>> {
            vec![None; self.0.len()]
        }
        fn local(&self, cursor: &mut Vec<Option<usize>>, frame: usize, k: usize) -> Trs {
            assert!(
                cursor[k].is_none_or(|last| last < frame),
                "joint {k} read back"
            );
            cursor[k] = Some(frame);
            let mut trs = self.0[k];
            trs.rotation = DQuat::from_rotation_x(0.01 * frame as f64 + k as f64) * trs.rotation;
            trs.translation.y += 0.001 * frame as f64;
            trs
        }
    }

    #[test]
    fn poses_read_on_several_threads_are_those_read_on_one() {
        let h = rig();
        let joints = [1, 2];
        let rest = RestFrames::new(&h, &joints, |_| 1.0).unwrap();
        let motion = Forward(vec![h.nodes()[1].rest, h.nodes()[2].rest]);
        // Runs and blocks that do not divide the frames.
        let frames = 2 * BLOCK_FRAMES + 37;
        let one = poses(&motion, &rest, 2, frames, 1);
        for threads in [2, 3, 7] {
            assert_eq!(
                poses(&motion, &rest, 2, frames, threads),
                one,
                "{threads} threads"
            );
        }
        let trs = motion.local(&mut motion.cursor(), frames - 1, 1);
        let last = rest.to_clip(1, trs.rotation.normalize(), trs.translation);
        assert_eq!((one.0[2 * frames - 1], one.1[2 * frames - 1]), last);
        // More threads than frames.
        assert_eq!(
            poses(&motion, &rest, 2, 2, 5),
            poses(&motion, &rest, 2, 2, 1)
        );
    }

    #[test]
    fn scale_that_varies_or_is_not_uniform_is_named() {
        let h = rig();
        struct Grow;
        impl Motion for Grow {
            type Cursor = ();
            fn cursor(&self) {}
            fn local(&self, _: &mut (), frame: usize, _: usize) -> Trs {
                Trs {
                    scale: DVec3::splat(1.0 + frame as f64),
                    ..Trs::default()
                }
            }
        }
        let timeline = Timeline::uniform(0.0, 0.1, 3).unwrap();
        let err = to_clip(&h, &[1, 2], timeline.clone(), &Grow, &mut Vec::new()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "node 1 (`hip`): animated scale (from 1 to 3 over the clip) is not supported (a clip has no scale)"
        );
        let mut flat = rig();
        flat.nodes[0].rest.scale = DVec3::new(1.0, 2.0, 1.0);
        struct Still;
        impl Motion for Still {
            type Cursor = ();
            fn cursor(&self) {}
            fn local(&self, _: &mut (), _: usize, _: usize) -> Trs {
                Trs::default()
            }
        }
        let err = to_clip(&flat, &[1, 2], timeline, &Still, &mut Vec::new()).unwrap_err();
        assert!(
            matches!(err, NodesError::NonUniformScale { ref node, .. } if node == "0 (`Armature`)")
        );
    }

    #[test]
    fn hierarchies_with_cycles_or_shared_children_are_refused() {
        let plain = |children| Node {
            name: None,
            rest: Trs::default(),
            children,
        };
        let two = Hierarchy::new(vec![plain(vec![2]), plain(vec![2]), plain(vec![])]).unwrap_err();
        assert_eq!(
            two,
            NodesError::TwoParents {
                node: "2".into(),
                first: "0".into(),
                second: "1".into()
            }
        );
        let cycle = Hierarchy::new(vec![plain(vec![1]), plain(vec![0])]).unwrap_err();
        assert!(matches!(cycle, NodesError::Cycle { .. }));
        let own = Hierarchy::new(vec![plain(vec![0])]).unwrap_err();
        assert!(matches!(
            own,
            NodesError::TwoParents { .. } | NodesError::Cycle { .. }
        ));
        let out = Hierarchy::new(vec![plain(vec![5])]).unwrap_err();
        assert!(matches!(
            out,
            NodesError::ChildOutOfRange {
                child: 5,
                nodes: 1,
                ..
            }
        ));
    }

    #[test]
    fn the_skeleton_takes_the_nodes_between_its_joints_in_depth_first_order() {
        let plain = |children| Node {
            name: None,
            rest: Trs::default(),
            children,
        };
        // 0 -> 3 -> 1 -> 2, and 0 -> 4: seeds 3 and 2 pull in 1; 4 is not a seed.
        let h = Hierarchy::new(vec![
            plain(vec![3, 4]),
            plain(vec![2]),
            plain(vec![]),
            plain(vec![1]),
            plain(vec![]),
        ])
        .unwrap();
        assert_eq!(
            h.skeleton_nodes(&[false, false, true, true, false]),
            [3, 1, 2]
        );
        let mut notes = Vec::new();
        assert_eq!(h.joint_names(&[3, 1], &mut notes), ["node#3", "node#1"]);
        assert_eq!(notes.len(), 1);
    }
}
