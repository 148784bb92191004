//! Reading an FBX file's animation stacks into clips (see the module's documentation).

use std::fmt;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DQuat, DVec3};

use super::curve::{Curve, Curves};
use super::evaluate::{self, Evaluated};
use super::load::{
    binary_v7, check_head, file_cut_short, load, load_error, load_fast, options, HEAD,
};
use super::{FbxError, FbxErrorKind};
use crate::formats::nodes::{self, Hierarchy, Node, Trs};
use crate::formats::{AnimationInfo, ReadClip};
use crate::timeline::Timeline;

type Kind = FbxErrorKind;

/// A stack may make at least this many samples (frames times joints) whatever its keys, and
/// [`SAMPLES_PER_KEY`] per key of the skeleton's curves beyond that: a hand-keyed clip of a
/// few keys still bakes into minutes of frames, but a span of a billion seconds over two keys
/// is an error instead of an allocation the size of the machine.
const MIN_SAMPLES: u64 = 1 << 22;
const SAMPLES_PER_KEY: u64 = 64;

/// A key within this fraction of a frame of the frame rate's grid lies on it (FBX key times
/// are integers of 1/46186158000 s, exporters' frame times round to them).
const GRID_TOLERANCE: f64 = 1e-4;

/// The node properties ufbx composes a node's transform of (its `ufbxi_transform_props_all`).
const TRANSFORM_PROPS: [&str; 10] = [
    "Lcl Rotation",
    "Lcl Scaling",
    "Lcl Translation",
    "PostRotation",
    "PreRotation",
    "RotationOffset",
    "RotationOrder",
    "RotationPivot",
    "ScalingOffset",
    "ScalingPivot",
];

/// An FBX file loaded for reading: its node hierarchy and animation stacks, as ufbx holds them.
pub struct FbxFile {
    path: Option<PathBuf>,
    scene: ufbx::SceneRoot,
    curves: Curves,
}

impl fmt::Debug for FbxFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FbxFile")
            .field("path", &self.path)
            .field("nodes", &self.scene.nodes.len())
            .field("animation_stacks", &self.scene.anim_stacks.len())
            .field("keys_by_ufbx", &self.curves.by_ufbx())
            .finish_non_exhaustive()
    }
}

impl FbxFile {
    /// Loads the FBX file at `path` (binary or ASCII). ufbx reads it as a stream, so the file
    /// is never in memory whole beside the scene. A binary file's keys are read by a pass of
    /// this reader's own where it can (see `binary`), by ufbx otherwise.
    pub fn open(path: impl AsRef<Path>) -> Result<FbxFile, FbxError> {
        Self::open_with(path.as_ref(), true)
    }

    /// Loads the FBX file at `path` as [`FbxFile::open`] does, but with ufbx alone reading
    /// every key: the reader's reference, which [`FbxFile::open`] matches exactly (for
    /// comparisons and benchmarks).
    pub fn open_by_ufbx(path: impl AsRef<Path>) -> Result<FbxFile, FbxError> {
        Self::open_with(path.as_ref(), false)
    }

    fn open_with(path: &Path, fast: bool) -> Result<FbxFile, FbxError> {
        let at = |kind: Kind| FbxError {
            path: Some(path.to_path_buf()),
            kind,
        };
        let io = |e| at(Kind::Io(e));
        let mut file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        let mut head = Vec::with_capacity(HEAD);
        (&mut file)
            .take(HEAD as u64)
            .read_to_end(&mut head)
            .map_err(io)?;
        check_head(&head).map_err(at)?;
        let size = usize::try_from(size).unwrap_or(usize::MAX);
        if fast && binary_v7(&head) {
            let fast = load_fast(
                |opts| ufbx::load_stream_prefix(ufbx::Stream::File(file), &head, opts).ok(),
                || std::fs::File::open(path).ok(),
                size,
            );
            if let Some((scene, curves)) = fast {
                return Ok(FbxFile {
                    path: Some(path.to_path_buf()),
                    scene,
                    curves,
                });
            }
            file = std::fs::File::open(path).map_err(io)?;
            std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(head.len() as u64))
                .map_err(io)?;
        }
        let (opts, limit) = options(size);
        let scene = ufbx::load_stream_prefix(ufbx::Stream::File(file), &head, opts)
            .map_err(|e| at(load_error(&e, limit, size, || file_cut_short(path))))?;
        Ok(FbxFile {
            path: Some(path.to_path_buf()),
            scene,
            curves: Curves(None),
        })
    }

    /// Loads an FBX file from its bytes (the keys as [`FbxFile::open`] reads them).
    pub fn from_slice(bytes: &[u8]) -> Result<FbxFile, FbxError> {
        Self::from_slice_with(bytes, true)
    }

    /// Loads an FBX file from its bytes with ufbx alone, as [`FbxFile::open_by_ufbx`].
    pub fn from_slice_by_ufbx(bytes: &[u8]) -> Result<FbxFile, FbxError> {
        Self::from_slice_with(bytes, false)
    }

    fn from_slice_with(bytes: &[u8], fast: bool) -> Result<FbxFile, FbxError> {
        check_head(&bytes[..bytes.len().min(HEAD)])?;
        if fast && binary_v7(bytes) {
            let fast = load_fast(
                |opts| ufbx::load_memory(bytes, opts).ok(),
                || Some(bytes),
                bytes.len(),
            );
            if let Some((scene, curves)) = fast {
                return Ok(FbxFile {
                    path: None,
                    scene,
                    curves,
                });
            }
        }
        Ok(FbxFile {
            path: None,
            scene: load(bytes)?,
            curves: Curves(None),
        })
    }

    /// Whether ufbx read the keys (else the reader's own pass did).
    #[cfg(test)]
    pub(super) fn keys_by_ufbx(&self) -> bool {
        self.curves.by_ufbx()
    }

    /// The scene as ufbx loaded it.
    #[cfg(test)]
    pub(super) fn scene(&self) -> &ufbx::Scene {
        &self.scene
    }

    fn located(&self, kind: Kind) -> FbxError {
        FbxError {
            path: self.path.clone(),
            kind,
        }
    }

    /// How many animation stacks the file has.
    #[must_use]
    pub fn animation_count(&self) -> usize {
        self.scene.anim_stacks.len()
    }

    /// The file's animation stacks, in order. `channels` counts the animated properties of
    /// each (of every element, in all its layers).
    #[must_use]
    pub fn animations(&self) -> Vec<AnimationInfo> {
        (0..self.animation_count()).map(|i| self.info(i)).collect()
    }

    fn info(&self, index: usize) -> AnimationInfo {
        let stack = &self.scene.anim_stacks[index];
        AnimationInfo {
            index,
            name: Some(stack.element.name.to_string()).filter(|n| !n.is_empty()),
            channels: stack.layers.iter().map(|l| l.anim_props.len()).sum(),
            span: (stack.time_begin, stack.time_end),
        }
    }

    /// The index of the animation stack called `name`, or numbered `name` when no stack has
    /// that name.
    pub fn find_animation(&self, name: &str) -> Result<usize, FbxError> {
        let stacks = &self.scene.anim_stacks;
        let count = stacks.len();
        (0..count)
            .find(|&i| &*stacks[i].element.name == name)
            .or_else(|| name.parse().ok().filter(|&i: &usize| i < count))
            .ok_or_else(|| {
                let available = match count {
                    0 => String::from("none"),
                    n => {
                        let labels: Vec<String> =
                            self.animations().iter().map(AnimationInfo::label).collect();
                        format!("{n}: {}", labels.join(", "))
                    }
                };
                self.located(Kind::NoSuchAnimation {
                    wanted: format!("`{name}`"),
                    available,
                })
            })
    }

    /// Animation stack `index` (default: the first) as a clip. A file without animation reads
    /// as its rest pose, one frame, with a note.
    pub fn clip(&self, index: Option<usize>) -> Result<ReadClip, FbxError> {
        self.read(index).map_err(|k| self.located(k))
    }

    /// Every animation stack as a clip, in file order, read as the iterator is advanced (the
    /// rest pose alone for a file without animation).
    pub fn clips(&self) -> impl Iterator<Item = Result<ReadClip, FbxError>> + '_ {
        let stacks: Vec<Option<usize>> = match self.animation_count() {
            0 => vec![None],
            n => (0..n).map(Some).collect(),
        };
        stacks.into_iter().map(|stack| self.clip(stack))
    }

    fn read(&self, index: Option<usize>) -> Result<ReadClip, Kind> {
        let scene = &*self.scene;
        let count = scene.anim_stacks.len();
        let stack = match (index, count) {
            (None, 0) => None,
            (None, _) => Some(0),
            (Some(i), n) if i < n => Some(i),
            (Some(i), n) => {
                return Err(Kind::NoSuchAnimation {
                    wanted: format!("#{i}"),
                    available: n.to_string(),
                })
            }
        };
        let stack = stack.map(|s| (s, &scene.anim_stacks[s]));
        let nodes: Vec<&ufbx::Node> = scene.nodes.iter().map(|n| &**n).collect();
        let mut notes = Vec::new();

        // Whether each node other than a bone moves (a bone is a joint whether it moves or not;
        // asking would read all its keys).
        let moving: Vec<bool> = match stack {
            Some((_, stack)) => nodes
                .iter()
                .map(|n| n.bone.is_none() && moves(stack, n, &self.curves))
                .collect(),
            None => vec![false; nodes.len()],
        };
        let tree = hierarchy(&nodes, |i| trs(&nodes[i].local_transform))?;
        two_parents(&tree, &nodes)?;
        let joints = skeleton(&tree, &nodes, scene, &moving, &mut notes)?;
        let mut is_joint = vec![false; nodes.len()];
        for &i in &joints {
            is_joint[i] = true;
        }
        // The joints and the nodes above them: what the clip's motion is made of.
        let mut used = is_joint.clone();
        for &j in &joints {
            let mut up = tree.parent(j);
            while let Some(p) = up.filter(|&p| !used[p]) {
                used[p] = true;
                up = tree.parent(p);
            }
        }
        for (i, node) in nodes.iter().enumerate() {
            if used[i]
                && node.use_rotation_space
                && node.rotation_order == ufbx::RotationOrder::Spheric
            {
                return Err(Kind::SphericRotation {
                    node: tree.label(i),
                });
            }
        }

        let (timeline, motion, info) = match stack {
            Some((s, stack)) => {
                let name = self.info(s).label();
                let (timeline, constants) =
                    frames(self, stack, &name, &tree, &nodes, &joints, &mut notes)?;
                let motion =
                    Evaluated::new(stack, &nodes, &joints, &timeline, &constants, &self.curves);
                (timeline, motion, Some(self.info(s)))
            }
            None => {
                notes.push(String::from(
                    "the file has no animation: its rest pose is read as one frame",
                ));
                let fps = scene.settings.frames_per_second;
                let step = if fps.is_finite() && fps > 0.0 {
                    1.0 / fps
                } else {
                    1.0 / 30.0
                };
                let timeline = Timeline::uniform(0.0, step, 1)?;
                let motion = Evaluated::given(
                    joints.len(),
                    joints
                        .iter()
                        .map(|&i| trs(&nodes[i].local_transform))
                        .collect(),
                );
                (timeline, motion, None)
            }
        };
        // The nodes above the skeleton as they stand at its first frame (their animation, if
        // any, is constant: a moving one is a joint); the joints' rest is their own transform.
        let tree = match stack {
            Some((_, stack)) => {
                let start = timeline.time(0);
                hierarchy(&nodes, |i| {
                    if is_joint[i] {
                        trs(&nodes[i].local_transform)
                    } else {
                        evaluate::transform_at(stack, nodes[i], &self.curves, start)
                    }
                })?
            }
            None => tree,
        };
        let (clip, _) = nodes::to_clip(&tree, &joints, timeline, &motion, &mut notes)?;
        Ok(ReadClip {
            clip,
            animation: info,
            animations: self.animations(),
            notes,
        })
    }
}

pub(super) fn trs(t: &ufbx::Transform) -> Trs {
    Trs {
        translation: DVec3::new(t.translation.x, t.translation.y, t.translation.z),
        rotation: DQuat::from_xyzw(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
        scale: DVec3::new(t.scale.x, t.scale.y, t.scale.z),
    }
}

/// The scene's nodes as a hierarchy, each with the transform `rest` gives it.
fn hierarchy(
    nodes: &[&ufbx::Node],
    rest: impl Fn(usize) -> Trs,
) -> Result<Hierarchy, nodes::NodesError> {
    Hierarchy::new(
        nodes
            .iter()
            .enumerate()
            .map(|(i, node)| Node {
                name: Some(node.element.name.to_string()).filter(|n| !n.is_empty()),
                rest: rest(i),
                children: node
                    .children
                    .iter()
                    .map(|c| c.element.typed_id as usize)
                    .collect(),
            })
            .collect(),
    )
}

/// An error naming a node the file connects to two parent nodes (ufbx keeps the last of them
/// without a word, which would move the joint elsewhere in the skeleton).
fn two_parents(tree: &Hierarchy, nodes: &[&ufbx::Node]) -> Result<(), nodes::NodesError> {
    for (i, node) in nodes.iter().enumerate() {
        let mut parents = node
            .element
            .connections_src
            .iter()
            .filter(|c| {
                c.dst.type_ == ufbx::ElementType::Node
                    && c.src_prop.is_empty()
                    && c.dst_prop.is_empty()
            })
            .map(|c| c.dst.typed_id as usize)
            .filter(|&p| p < nodes.len());
        let Some(first) = parents.next() else {
            continue;
        };
        if let Some(second) = parents.find(|&p| p != first) {
            return Err(nodes::NodesError::TwoParents {
                node: tree.label(i),
                first: tree.label(first),
                second: tree.label(second),
            });
        }
    }
    Ok(())
}

/// Whether `node`'s transform changes over `stack`: one of its transform properties has a
/// curve whose keys differ (or bend between equal values) in some layer.
fn moves(stack: &ufbx::AnimStack, node: &ufbx::Node, curves: &Curves) -> bool {
    stack.layers.iter().any(|layer| {
        ufbx::find_anim_props(layer, &node.element)
            .iter()
            .filter(|p| TRANSFORM_PROPS.contains(&&*p.prop_name))
            .flat_map(|p| p.anim_value.curves.iter().flatten())
            .any(|curve| {
                let curve = curves.get(curve);
                let (lo, hi) = curve.range();
                lo != hi || curve.bends()
            })
    })
}

/// The nodes of the skeleton (see the module's documentation), parents first.
fn skeleton(
    tree: &Hierarchy,
    nodes: &[&ufbx::Node],
    scene: &ufbx::Scene,
    moving: &[bool],
    notes: &mut Vec<String>,
) -> Result<Vec<usize>, Kind> {
    let n = tree.len();
    let mut bone: Vec<bool> = nodes.iter().map(|node| node.bone.is_some()).collect();
    for cluster in &scene.skin_clusters {
        if let Some(node) = &cluster.bone_node {
            if let Some(b) = bone.get_mut(node.element.typed_id as usize) {
                *b = true;
            }
        }
    }
    let order = tree.skeleton_nodes(&vec![true; n]);
    let mut seeds = bone.clone();
    if bone.iter().any(|&b| b) {
        // Below a bone (parents come first in `order`), and above one.
        let mut below = vec![false; n];
        for &i in &order {
            below[i] = tree.parent(i).is_some_and(|p| bone[p] || below[p]);
        }
        let mut above = vec![false; n];
        for &i in order.iter().rev() {
            if bone[i] || above[i] {
                if let Some(p) = tree.parent(i) {
                    above[p] = true;
                }
            }
        }
        let mut ignored = Vec::new();
        for i in 0..n {
            let null =
                nodes[i].attrib.is_none() || nodes[i].attrib_type == ufbx::ElementType::Empty;
            if below[i] && null {
                seeds[i] = true;
            }
            if moving[i] && !nodes[i].is_root && !bone[i] {
                if below[i] || above[i] {
                    seeds[i] = true;
                    if above[i] {
                        notes.push(format!(
                            "node {} above the bones moves: it is a joint of the clip",
                            tree.label(i)
                        ));
                    }
                } else {
                    ignored.push(tree.label(i));
                }
            }
        }
        if !ignored.is_empty() {
            notes.push(format!(
                "the animation of {} nodes outside the skeleton is ignored: {}",
                ignored.len(),
                ignored.join(", ")
            ));
        }
    } else {
        for i in 0..n {
            seeds[i] = moving[i] && !nodes[i].is_root;
        }
        if !seeds.iter().any(|&s| s) {
            return Err(Kind::NoSkeleton);
        }
    }
    Ok(tree.skeleton_nodes(&seeds))
}

/// The frames of `stack` (see the module's documentation), after checking the skeleton's keys
/// (finite, in time order) and that the frames are not more than those keys allow; and the
/// curves that hold one value.
fn frames(
    file: &FbxFile,
    stack: &ufbx::AnimStack,
    name: &str,
    tree: &Hierarchy,
    nodes: &[&ufbx::Node],
    joints: &[usize],
    notes: &mut Vec<String>,
) -> Result<(Timeline, Constants), Kind> {
    let (scene, keys) = (&*file.scene, &file.curves);
    let fps = scene.settings.frames_per_second;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Kind::FrameRate(fps));
    }
    let (mut begin, mut end) = (stack.time_begin, stack.time_end);
    if !(begin.is_finite() && end.is_finite() && end >= begin) {
        return Err(Kind::Span {
            animation: name.to_string(),
            begin,
            end,
        });
    }
    // The curves of the joints' transforms, each with its node and property.
    let curves: Vec<(usize, &str, Curve)> = joints
        .iter()
        .flat_map(|&i| {
            stack.layers.iter().flat_map(move |layer| {
                ufbx::find_anim_props(layer, &nodes[i].element)
                    .iter()
                    .filter(|p| TRANSFORM_PROPS.contains(&&*p.prop_name))
                    .flat_map(move |p| {
                        let name: &str = &p.prop_name;
                        p.anim_value
                            .curves
                            .iter()
                            .flatten()
                            .map(move |c| (i, name, keys.get(c)))
                    })
            })
        })
        .collect();
    let keys: usize = curves.iter().map(|(_, _, c)| c.len()).sum();
    if end == begin {
        // A stack that declares no span: its keys' span, if they have one.
        let with_keys = || curves.iter().filter(|(_, _, c)| c.len() > 0);
        let (lo, hi) = (
            with_keys()
                .map(|(_, _, c)| c.time(0))
                .fold(f64::INFINITY, f64::min),
            with_keys()
                .map(|(_, _, c)| c.time(c.len() - 1))
                .fold(f64::NEG_INFINITY, f64::max),
        );
        if lo.is_finite() && hi.is_finite() && hi > lo {
            notes.push(format!(
                "animation {name} declares no time span: read over its keys, {lo} s to {hi} s"
            ));
            (begin, end) = (lo, hi);
        }
    }
    let step = 1.0 / fps;
    let span_frames = ((end - begin) * fps + GRID_TOLERANCE).floor() + 1.0;
    let limit = MIN_SAMPLES.max(SAMPLES_PER_KEY.saturating_mul(keys as u64));
    let too_long = |frames: f64| Kind::TooLong {
        animation: name.to_string(),
        frames: frames as u64,
        joints: joints.len(),
        seconds: end - begin,
        fps,
        keys,
        limit,
    };
    if span_frames * joints.len() as f64 > limit as f64 {
        return Err(too_long(span_frames));
    }
    let frames = span_frames as usize;
    // One pass over the keys: finite, in time order, and (within the span) on the grid or not;
    // and which curves hold one value. Times shared with a curve checked before are that
    // curve's: only the values are new.
    let tolerance = GRID_TOLERANCE * step;
    let mut off: Vec<f64> = Vec::new();
    let mut constants = Constants(vec![None; scene.anim_curves.len()]);
    let mut checked: Vec<&Arc<[f64]>> = Vec::new();
    for &(node, property, curve) in &curves {
        let mut previous = f64::NEG_INFINITY;
        let n = curve.len();
        let first = if n > 0 { curve.value(0) } else { 0.0 };
        let mut one_value = true;
        let times = curve.shared_times();
        let known = times.is_some_and(|t| checked.iter().any(|c| Arc::ptr_eq(c, t)));
        // Known times: the values alone, at once.
        let keys = if known { 0 } else { n };
        if known {
            one_value = curve.one_value();
            if let Some(key) = curve.not_finite() {
                return Err(Kind::NotFiniteKey {
                    animation: name.to_string(),
                    node: tree.label(node),
                    property: property.to_string(),
                    key,
                });
            }
        }
        for key in 0..keys {
            let value = curve.value(key);
            one_value &= value == first && curve.interpolation(key) != ufbx::Interpolation::Cubic;
            let at = || (name.to_string(), tree.label(node), property.to_string());
            let t = curve.time(key);
            if !(t.is_finite() && value.is_finite()) {
                let (animation, node, property) = at();
                return Err(Kind::NotFiniteKey {
                    animation,
                    node,
                    property,
                    key,
                });
            }
            if t < previous {
                let (animation, node, property) = at();
                return Err(Kind::KeysGoBack {
                    animation,
                    node,
                    property,
                    key,
                    time: t,
                    previous,
                });
            }
            previous = t;
            if t >= begin - tolerance && t <= end + tolerance {
                // The nearest frame (a cast, not `round`: this runs for every key).
                let i = ((t - begin) * fps + 0.5).max(0.0) as u64 as f64;
                if (t - (begin + i * step)).abs() > tolerance {
                    off.push(t);
                }
            }
        }
        if let Some(t) = times.filter(|_| !known) {
            checked.push(t);
        }
        if one_value && n > 0 && repeats_ends(curve.element()) {
            if let Some(c) = constants
                .0
                .get_mut(curve.element().element.typed_id as usize)
            {
                *c = Some(first);
            }
        }
    }
    if off.is_empty() {
        return Ok((Timeline::uniform(begin, step, frames)?, constants));
    }
    let mut times: Vec<f64> = (0..frames).map(|i| begin + i as f64 * step).collect();
    times.extend(off);
    times.sort_by(f64::total_cmp);
    times.dedup_by(|b, a| *b - *a <= tolerance);
    if times.len() as f64 * joints.len() as f64 > limit as f64 {
        return Err(too_long(times.len() as f64));
    }
    notes.push(format!(
        "keys of animation {name} are off its {fps} fps grid: its frames are the grid's and the \
         keys' own times (a variable frame rate)"
    ));
    Ok((Timeline::variable(times)?, constants))
}

/// The one value of each curve (by its index in the scene) that holds one at every time: keys
/// of one value, no cubic segment, extrapolated by repeating them. Blender writes such curves
/// for every bone's translation and scale; a walk need not read them.
pub(super) struct Constants(Vec<Option<f64>>);

impl Constants {
    /// None known.
    pub(super) fn none() -> Constants {
        Constants(Vec::new())
    }

    /// The one value of `curve`, if it has one.
    pub(super) fn get(&self, curve: &ufbx::AnimCurve) -> Option<f64> {
        self.0
            .get(curve.element.typed_id as usize)
            .copied()
            .flatten()
    }
}

/// Whether `curve` is extrapolated before and after its keys by repeating them.
fn repeats_ends(curve: &ufbx::AnimCurve) -> bool {
    use ufbx::ExtrapolationMode::{Constant, Mirror, Repeat};
    let repeats = |e: &ufbx::Extrapolation| matches!(e.mode, Constant | Repeat | Mirror);
    repeats(&curve.pre_extrapolation) && repeats(&curve.post_extrapolation)
}
