//! The joints' local transforms at every frame of a stack.
//!
//! ufbx's `evaluate_transform` finds a node's animated properties and searches each curve for
//! the time anew on every call (about a microsecond): an hour of a 22-joint clip would take
//! seconds. Most nodes are simpler than what it handles in general: their `Lcl` curves
//! animated in the stack's only layer (whose values ufbx takes as they are), no pivots,
//! offsets, connections, compensations or special inheritance. For those, [`Walk`] does ufbx's own arithmetic on the same curves, walking
//! them in time order: the key at or before the time and the one after it, the same linear or
//! constant interpolation (ufbx's `evaluate_curve` for cubic segments and extrapolation; a
//! curve that holds one value is that value), the
//! same Euler angles to quaternion (ufbx's `euler_to_quat`) and `pre * R * post⁻¹`. A node
//! takes that walk only when it agrees with ufbx at frames spread over the clip; any other
//! node is evaluated by ufbx at every frame.

use glam::{DQuat, DVec3};

use std::sync::Arc;

use super::curve::{Curve, Curves, Spot};
use super::read::{trs, Constants};
use crate::formats::nodes::{Motion, Trs};
use crate::timeline::Timeline;

/// How many frames, spread over the clip, a walked node is checked at against ufbx.
const CHECKS: usize = 32;

/// Agreement with ufbx that a walk must show: quaternions and translations to this relative
/// difference (a last bit or two of the same arithmetic in another order).
const AGREE: f64 = 1e-9;

/// The joints' local transforms at every frame: a walked joint's evaluated when asked (so a
/// clip's frames are never held twice), any other's as ufbx gives them at every frame.
pub(super) struct Evaluated<'a> {
    times: Vec<f64>,
    joints: Vec<Joint<'a>>,
}

// SAFETY: ufbx's types hold raw pointers, so none of them is `Sync`, but a loaded scene never
// changes (`ufbx::SceneRoot` is declared `Sync` for that reason). An `Evaluated` only reads the
// scene through shared references and calls ufbx's evaluation functions, which read it and
// write nothing but their result; its own data is read-only once built.
unsafe impl Sync for Evaluated<'_> {}

enum Joint<'a> {
    Walked(Box<Walk<'a>>),
    Frames(Vec<Trs>),
}

impl<'a> Evaluated<'a> {
    /// The local transforms of the nodes `joints` over `stack` at the times of `timeline`.
    pub(super) fn new(
        stack: &'a ufbx::AnimStack,
        nodes: &[&'a ufbx::Node],
        joints: &[usize],
        timeline: &Timeline,
        constants: &Constants,
        curves: &'a Curves,
    ) -> Evaluated<'a> {
        let anim = &stack.anim;
        let times = timeline.times();
        let joints = joints
            .iter()
            .map(|&i| {
                let node = nodes[i];
                // Keys that ufbx did not load cannot be checked against it: the load made sure
                // that every animated node has a walk (`walks_every_node`).
                let walk = Walk::plan(stack, node, constants, curves)
                    .filter(|w| !curves.by_ufbx() || w.agrees(anim, node, &times));
                match walk {
                    Some(walk) => Joint::Walked(Box::new(walk)),
                    None => Joint::Frames(
                        times
                            .iter()
                            .map(|&t| trs(&ufbx::evaluate_transform(anim, node, t)))
                            .collect(),
                    ),
                }
            })
            .collect();
        Evaluated { times, joints }
    }

    /// The transforms `locals` of the joints, given at every frame, frame-major.
    pub(super) fn given(joints: usize, locals: Vec<Trs>) -> Evaluated<'a> {
        let frames = locals.len() / joints.max(1);
        Evaluated {
            times: vec![0.0; frames],
            joints: (0..joints)
                .map(|k| Joint::Frames((0..frames).map(|f| locals[f * joints + k]).collect()))
                .collect(),
        }
    }
}

impl Motion for Evaluated<'_> {
    /// Each joint's cursors in its walk's curves.
    type Cursor = Vec<WalkCursors>;

    fn cursor(&self) -> Vec<WalkCursors> {
        vec![WalkCursors::default(); self.joints.len()]
    }

    fn local(&self, cursor: &mut Vec<WalkCursors>, frame: usize, k: usize) -> Trs {
        match &self.joints[k] {
            Joint::Walked(walk) => walk.at(&mut cursor[k], self.times[frame]),
            Joint::Frames(locals) => locals[frame],
        }
    }

    fn scale(&self, cursor: &mut Vec<WalkCursors>, frame: usize, k: usize) -> DVec3 {
        match &self.joints[k] {
            Joint::Walked(walk) => {
                let [x, y, z] = walk
                    .scale
                    .at(&mut cursor[k][2], self.times[frame], &mut None);
                DVec3::new(x, y, z)
            }
            Joint::Frames(locals) => locals[frame].scale,
        }
    }

    fn fixed_scale(&self, k: usize) -> Option<DVec3> {
        match &self.joints[k] {
            Joint::Walked(walk) if walk.scale.curves.iter().all(Option::is_none) => {
                Some(DVec3::from_array(walk.scale.value))
            }
            _ => None,
        }
    }
}

/// Where a walk is in its curves: translation, rotation and scale, three components each (the
/// key at or before the last time asked).
pub(super) type WalkCursors = [[usize; 3]; 3];

/// One `Lcl` property of a node: its value outside the animation, or the layer's value and
/// curves (one per component, where there is one; none where a curve holds one value).
struct Property<'a> {
    value: [f64; 3],
    curves: [Option<Curve<'a>>; 3],
}

impl<'a> Property<'a> {
    fn new(
        layer: &'a ufbx::AnimLayer,
        node: &'a ufbx::Node,
        name: &str,
        default: f64,
        constants: &Constants,
        keys: &'a Curves,
    ) -> Property<'a> {
        match ufbx::find_anim_prop(layer, &node.element, name) {
            Some(prop) => {
                let v = &prop.anim_value.default_value;
                let mut value = [v.x, v.y, v.z];
                let mut curves: [Option<Curve<'a>>; 3] = [None; 3];
                for (c, curve) in prop.anim_value.curves.iter().enumerate() {
                    if let Some(curve) = curve.as_deref() {
                        match constants.get(curve) {
                            Some(v) => value[c] = v,
                            None => curves[c] = Some(keys.get(curve)),
                        }
                    }
                }
                Property { value, curves }
            }
            None => Property {
                value: static_vec3(node, name).unwrap_or([default; 3]),
                curves: [None; 3],
            },
        }
    }

    /// Its value at `t`, with each curve's cursor and `shared` as [`Curve::at`] has them.
    #[inline]
    fn at(
        &self,
        cursors: &mut [usize; 3],
        t: f64,
        shared: &mut Option<(&'a Arc<[f64]>, Spot)>,
    ) -> [f64; 3] {
        let mut out = self.value;
        for ((value, curve), cursor) in out.iter_mut().zip(&self.curves).zip(cursors) {
            if let Some(curve) = curve {
                *value = curve.at(cursor, t, *value, shared);
            }
        }
        out
    }
}

/// A node's static `name` property as a vector, if it has one.
fn static_vec3(node: &ufbx::Node, name: &str) -> Option<[f64; 3]> {
    ufbx::find_prop(&node.element.props, name).map(|p| {
        let v = &p.value_vec4;
        [v.x, v.y, v.z]
    })
}

/// A node whose transform is its `Lcl` properties, with pre- and post-rotation.
struct Walk<'a> {
    translation: Property<'a>,
    rotation: Property<'a>,
    scale: Property<'a>,
    order: ufbx::RotationOrder,
    pre: DQuat,
    post_inverse: DQuat,
}

/// The `Lcl` properties a walk reads.
const WALKED: [&str; 3] = ["Lcl Translation", "Lcl Rotation", "Lcl Scaling"];

/// Pivots and offsets a walked node must not have.
const PIVOTS: [&str; 4] = [
    "RotationOffset",
    "RotationPivot",
    "ScalingOffset",
    "ScalingPivot",
];

impl<'a> Walk<'a> {
    /// The walk of `node` over `stack`, if the node is one a walk can follow.
    fn plan(
        stack: &'a ufbx::AnimStack,
        node: &'a ufbx::Node,
        constants: &Constants,
        curves: &'a Curves,
    ) -> Option<Walk<'a>> {
        let anim = &stack.anim;
        if stack.layers.len() != 1 {
            return None;
        }
        let layer = &stack.layers[0];
        // One layer: ufbx takes its values as they are, whatever its weight and blend mode.
        let plain_anim = anim.layers.len() == 1
            && anim.prop_overrides.is_empty()
            && anim.transform_overrides.is_empty()
            && anim.override_layer_weights.is_empty();
        let plain_node = !node.is_root
            && !node.has_adjust_transform
            && node.adjust_mirror_axis == ufbx::MirrorAxis::None
            && node.inherit_mode == ufbx::InheritMode::Normal
            && !node.is_scale_helper
            && node.scale_helper.is_none()
            && node.inherit_scale_node.is_none()
            && node
                .parent
                .as_ref()
                .is_none_or(|p| p.scale_helper.is_none() && p.inherit_scale_node.is_none())
            && node.rotation_order != ufbx::RotationOrder::Spheric;
        if !(plain_anim && plain_node) {
            return None;
        }
        let only_lcl = ufbx::find_anim_props(layer, &node.element)
            .iter()
            .all(|p| WALKED.contains(&&*p.prop_name));
        // A property connected to another element's is evaluated from there.
        let unconnected = WALKED.iter().all(|name| {
            ufbx::find_prop(&node.element.props, name)
                .is_none_or(|p| !p.flags.has_any(ufbx::PropFlags::CONNECTED))
        });
        let no_pivots = PIVOTS
            .iter()
            .all(|name| static_vec3(node, name).is_none_or(|v| v == [0.0; 3]));
        if !(only_lcl && unconnected && no_pivots) {
            return None;
        }
        let euler = |name: &str| {
            let [x, y, z] = static_vec3(node, name).unwrap_or([0.0; 3]);
            quat(ufbx::euler_to_quat(
                ufbx::Vec3 { x, y, z },
                ufbx::RotationOrder::Xyz,
            ))
        };
        let (order, pre, post_inverse) = if node.use_rotation_space {
            (
                node.rotation_order,
                euler("PreRotation"),
                euler("PostRotation").conjugate(),
            )
        } else {
            (ufbx::RotationOrder::Xyz, DQuat::IDENTITY, DQuat::IDENTITY)
        };
        Some(Walk {
            translation: Property::new(layer, node, WALKED[0], 0.0, constants, curves),
            rotation: Property::new(layer, node, WALKED[1], 0.0, constants, curves),
            scale: Property::new(layer, node, WALKED[2], 1.0, constants, curves),
            order,
            pre,
            post_inverse,
        })
    }

    /// The node's local transform at `t` (fastest when times grow between calls with
    /// `cursors`).
    #[inline]
    fn at(&self, cursors: &mut WalkCursors, t: f64) -> Trs {
        // Curves with the same times (Blender's) find `t` among them once.
        let shared = &mut None;
        let [tx, ty, tz] = self.translation.at(&mut cursors[0], t, shared);
        let [rx, ry, rz] = self.rotation.at(&mut cursors[1], t, shared);
        let [sx, sy, sz] = self.scale.at(&mut cursors[2], t, shared);
        let euler = quat(ufbx::euler_to_quat(
            ufbx::Vec3 {
                x: rx,
                y: ry,
                z: rz,
            },
            self.order,
        ));
        Trs {
            translation: DVec3::new(tx, ty, tz),
            rotation: self.pre * euler * self.post_inverse,
            scale: DVec3::new(sx, sy, sz),
        }
    }

    /// Whether the walk gives what ufbx gives at [`CHECKS`] frames spread over `times`
    /// (first and last among them).
    fn agrees(&self, anim: &ufbx::Anim, node: &ufbx::Node, times: &[f64]) -> bool {
        let mut cursors = WalkCursors::default();
        let last = times.len().saturating_sub(1);
        let checks = CHECKS.min(times.len());
        (0..checks).all(|c| {
            let f = if checks > 1 {
                c * last / (checks - 1)
            } else {
                0
            };
            let t = times[f];
            let ours = self.at(&mut cursors, t);
            let theirs = trs(&ufbx::evaluate_transform(anim, node, t));
            let close = |a: DVec3, b: DVec3| a.distance(b) <= AGREE * (1.0 + b.length());
            ours.rotation.dot(theirs.rotation).abs() >= 1.0 - AGREE
                && close(ours.translation, theirs.translation)
                && close(ours.scale, theirs.scale)
        })
    }
}

/// Whether ufbx need evaluate none of the file's animation: every node animated in a stack
/// has a walk, and every curve of two keys or more is extrapolated by its ends' values. A file
/// whose keys ufbx did not load must be so (ufbx would evaluate its curves without keys).
pub(super) fn walks_every_node(scene: &ufbx::Scene, curves: &Curves) -> bool {
    let constant = |e: &ufbx::Extrapolation| e.mode == ufbx::ExtrapolationMode::Constant;
    let extrapolated = scene.anim_curves.iter().all(|c| {
        curves.get(c).len() < 2
            || (constant(&c.pre_extrapolation) && constant(&c.post_extrapolation))
    });
    extrapolated
        && scene.anim_stacks.iter().all(|stack| {
            stack.layers.len() <= 1
                && scene.nodes.iter().all(|node| {
                    !animated(stack, node)
                        || Walk::plan(stack, node, &Constants::none(), curves).is_some()
                })
        })
}

/// Whether `node` has animated properties in `stack`.
fn animated(stack: &ufbx::AnimStack, node: &ufbx::Node) -> bool {
    stack
        .layers
        .iter()
        .any(|layer| !ufbx::find_anim_props(layer, &node.element).is_empty())
}

/// `node`'s local transform at `t` over `stack`: ufbx's, or its walk's where ufbx did not load
/// the keys and the node is animated.
pub(super) fn transform_at(
    stack: &ufbx::AnimStack,
    node: &ufbx::Node,
    curves: &Curves,
    t: f64,
) -> Trs {
    if !curves.by_ufbx() && animated(stack, node) {
        if let Some(walk) = Walk::plan(stack, node, &Constants::none(), curves) {
            return walk.at(&mut WalkCursors::default(), t);
        }
    }
    trs(&ufbx::evaluate_transform(&stack.anim, node, t))
}

fn quat(q: ufbx::Quat) -> DQuat {
    DQuat::from_xyzw(q.x, q.y, q.z, q.w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every joint of the bundled walk (Blender: `Lcl` curves in one layer) takes the walk,
    /// and the walk gives what ufbx gives at every frame.
    #[test]
    fn the_walk_agrees_with_ufbx_at_every_frame() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/data/m21-walk.fbx"
        );
        let file = super::super::FbxFile::open_by_ufbx(path).unwrap();
        let scene = file.scene();
        let stack = &scene.anim_stacks[0];
        let nodes: Vec<&ufbx::Node> = scene.nodes.iter().map(|n| &**n).collect();
        let timeline = Timeline::uniform(stack.time_begin, 1.0 / 60.0, 170).unwrap();
        let mut walks = 0;
        for node in nodes.iter().filter(|n| n.bone.is_some()) {
            let walk =
                Walk::plan(stack, node, &Constants::none(), &Curves(None)).expect("a walked bone");
            walks += 1;
            let mut cursors = WalkCursors::default();
            for &t in &timeline.times() {
                let ours = walk.at(&mut cursors, t);
                let theirs = trs(&ufbx::evaluate_transform(&stack.anim, node, t));
                assert!(
                    ours.rotation.dot(theirs.rotation).abs() > 1.0 - 1e-12,
                    "{t}"
                );
                assert!(ours.translation.distance(theirs.translation) < 1e-9, "{t}");
                assert!(ours.scale.distance(theirs.scale) < 1e-12, "{t}");
            }
        }
        assert_eq!(walks, 21);
        // The root and its axis turn are ufbx's.
        assert!(Walk::plan(stack, nodes[0], &Constants::none(), &Curves(None)).is_none());
    }

    #[test]
    fn a_curve_walked_forward_or_back_gives_ufbxs_values() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/data/m21-walk.fbx"
        );
        let file = super::super::FbxFile::open_by_ufbx(path).unwrap();
        let curve = &file.scene().anim_curves[100];
        let (lo, hi) = (curve.min_time, curve.max_time);
        let mut cursor = 0;
        // Before, inside (on keys and between) and after the keys, then back again.
        let times: Vec<f64> = (-20..=400)
            .map(|i| lo + (hi - lo) * f64::from(i) / 370.0)
            .chain([lo, 0.5 * (lo + hi)])
            .collect();
        for &t in &times {
            let ours = Curves(None).get(curve).at(&mut cursor, t, -7.0, &mut None);
            assert_eq!(ours, ufbx::evaluate_curve(curve, t, -7.0), "{t}");
        }
    }
}
