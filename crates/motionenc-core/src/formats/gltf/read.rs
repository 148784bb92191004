//! Reading a glTF file's animations into clips (see the module's documentation).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3};
use gltf_json as json;
use json::accessor::Type;
use json::animation::{Interpolation, Property};
use json::validation::{Checked, Validate};

use super::accessor::Views;
use super::buffers::{decode_views, load_buffers};
use super::error::GltfError;
use super::error::GltfErrorKind as Kind;
use super::glb;
use super::keys::{key_times, Interp, Path3, Sampled, Track, Tracks};
use crate::clip::Clip;
use crate::formats::nodes::{self, Hierarchy, Node, RestFrames, Trs};
use crate::formats::{sniff, AnimationInfo, ReadClip};

/// A clip read from a glTF file, with what the reader noticed on the way.
#[derive(Clone, Debug)]
pub(crate) struct GltfClip {
    /// The motion.
    pub clip: Clip,
    /// The animation it is (`None` for a file without animations, read as its rest pose).
    pub animation: Option<AnimationInfo>,
    /// What was left out or changed, one line each (ignored channels, renamed joints).
    pub notes: Vec<String>,
    /// How the clip's joints turn into the file's nodes.
    pub(crate) frames: RestFrames,
}

impl GltfClip {
    /// The clip as every reader gives one, with its file's `animations`.
    pub(crate) fn with_animations(self, animations: Vec<AnimationInfo>) -> ReadClip {
        ReadClip {
            clip: self.clip,
            animation: self.animation,
            animations,
            notes: self.notes,
        }
    }
}

/// A glTF file opened for reading: its JSON, the bytes of the buffers its animations read
/// (meshopt views decoded) and its node hierarchy.
#[derive(Debug)]
pub struct GltfFile {
    path: Option<PathBuf>,
    root: json::Root,
    buffers: Vec<Option<Vec<u8>>>,
    decoded: HashMap<usize, Vec<u8>>,
    hierarchy: Hierarchy,
}

impl GltfFile {
    /// Reads the `.glb` or `.gltf` file at `path` (external buffers relative to its folder).
    pub fn open(path: impl AsRef<Path>) -> Result<GltfFile, GltfError> {
        let path = path.as_ref();
        let at = |e: GltfError| GltfError {
            path: Some(path.to_path_buf()),
            ..e
        };
        let bytes = std::fs::read(path).map_err(|e| at(Kind::Io(e).into()))?;
        GltfFile::at(&bytes, path)
    }

    /// Reads a glTF file from its bytes, read from `path` (which errors name).
    pub(crate) fn at(bytes: &[u8], path: &Path) -> Result<GltfFile, GltfError> {
        let mut file = GltfFile::parse(bytes, path.parent()).map_err(|e| GltfError {
            path: Some(path.to_path_buf()),
            ..e
        })?;
        file.path = Some(path.to_path_buf());
        Ok(file)
    }

    /// Reads a glTF file from its bytes; external buffers are read relative to `folder`
    /// (none without one).
    pub fn from_slice(bytes: &[u8], folder: Option<&Path>) -> Result<GltfFile, GltfError> {
        GltfFile::parse(bytes, folder)
    }

    fn parse(bytes: &[u8], folder: Option<&Path>) -> Result<GltfFile, GltfError> {
        let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
            let glb = glb::split(bytes).map_err(Kind::Container)?;
            (glb.json, glb.bin)
        } else {
            match sniff::kind(bytes) {
                Some(k) if k.starts_with("a JSON") => (bytes, None),
                Some(k) => return Err(Kind::NotGltf(k).into()),
                None => return Err(Kind::Unrecognised.into()),
            }
        };
        let root: json::Root = serde_json::from_slice(json_bytes).map_err(Kind::Json)?;
        validate(&root)?;
        let hierarchy = hierarchy(&root)?;
        let buffers = load_buffers(&root, bin, folder)?;
        let decoded = decode_views(&root, &buffers)?;
        Ok(GltfFile {
            path: None,
            root,
            buffers,
            decoded,
            hierarchy,
        })
    }

    fn views(&self) -> Views<'_> {
        Views {
            root: &self.root,
            buffers: &self.buffers,
            decoded: &self.decoded,
        }
    }

    fn located(&self, kind: Kind) -> GltfError {
        GltfError {
            path: self.path.clone(),
            ..kind.into()
        }
    }

    /// How many animations the file has.
    #[must_use]
    pub fn animation_count(&self) -> usize {
        self.root.animations.len()
    }

    /// The file's animations, in order.
    pub fn animations(&self) -> Result<Vec<AnimationInfo>, GltfError> {
        let views = self.views();
        let mut times: HashMap<usize, Vec<f64>> = HashMap::new();
        let mut out = Vec::with_capacity(self.root.animations.len());
        for (index, animation) in self.root.animations.iter().enumerate() {
            let label = label(index, animation);
            let mut span: Option<(f64, f64)> = None;
            for (s, sampler) in animation.samplers.iter().enumerate() {
                let input = sampler.input.value();
                let keys = match times.entry(input) {
                    std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                    std::collections::hash_map::Entry::Vacant(e) => e.insert(
                        key_times(&views, input)
                            .map_err(|p| sampler_error(&label, s, p))
                            .map_err(|k| self.located(k))?,
                    ),
                };
                if let (Some(&a), Some(&b)) = (keys.first(), keys.last()) {
                    span = Some(span.map_or((a, b), |(lo, hi)| (lo.min(a), hi.max(b))));
                }
            }
            out.push(AnimationInfo {
                index,
                name: animation.name.clone(),
                channels: animation.channels.len(),
                span: span.unwrap_or((0.0, 0.0)),
            });
        }
        Ok(out)
    }

    /// The index of the animation called `name`, or numbered `name` when no animation has
    /// that name.
    pub fn find_animation(&self, name: &str) -> Result<usize, GltfError> {
        let animations = &self.root.animations;
        animations
            .iter()
            .position(|a| a.name.as_deref() == Some(name))
            .or_else(|| name.parse().ok().filter(|&i: &usize| i < animations.len()))
            .ok_or_else(|| {
                let available = match animations.len() {
                    0 => String::from("none"),
                    n => {
                        let names: Vec<String> = animations
                            .iter()
                            .enumerate()
                            .map(|(i, a)| label(i, a))
                            .collect();
                        format!("{n}: {}", names.join(", "))
                    }
                };
                self.located(Kind::NoSuchAnimation {
                    wanted: format!("`{name}`"),
                    available,
                })
            })
    }

    /// Animation `index` (default: the first) as a clip. A file without animations reads as
    /// its rest pose, one frame, with a note.
    pub fn clip(&self, index: Option<usize>) -> Result<ReadClip, GltfError> {
        self.clip_among(index, self.animations()?)
    }

    /// [`GltfFile::clip`], with the file's `animations` listed already.
    pub(crate) fn clip_among(
        &self,
        index: Option<usize>,
        animations: Vec<AnimationInfo>,
    ) -> Result<ReadClip, GltfError> {
        self.read(index)
            .map(|read| read.with_animations(animations))
            .map_err(|k| self.located(k))
    }

    fn read(&self, index: Option<usize>) -> Result<GltfClip, Kind> {
        let mut notes = Vec::new();
        let animation = match (index, self.root.animations.len()) {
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
        let tracks = match animation {
            Some(a) => self.tracks(a, &mut notes)?,
            None => Tracks::default(),
        };
        let joints = self.skeleton(&tracks, &mut notes)?;
        let info = match animation {
            Some(a) => {
                let mut keys = tracks.times.iter().flatten();
                let first = keys.next().copied().unwrap_or(0.0);
                let span = keys.fold((first, first), |(lo, hi), &t| (lo.min(t), hi.max(t)));
                Some(AnimationInfo {
                    index: a,
                    name: self.root.animations[a].name.clone(),
                    channels: self.root.animations[a].channels.len(),
                    span,
                })
            }
            None => {
                notes.push(String::from(
                    "the file has no animation: its rest pose is read as one frame",
                ));
                None
            }
        };
        let motion = Sampled::new(&self.hierarchy, &joints, &tracks)?;
        let (clip, frames) = nodes::to_clip(
            &self.hierarchy,
            &joints,
            motion.timeline.clone(),
            &motion,
            &mut notes,
        )?;
        Ok(GltfClip {
            clip,
            animation: info,
            notes,
            frames,
        })
    }

    /// The file's skeleton in its rest pose, one frame, with how its joints turn into the
    /// file's nodes: what writing a clip onto the file needs. Its joints are those any of its
    /// animations would give.
    pub(crate) fn rig(&self) -> Result<GltfClip, GltfError> {
        let mut tracks = Tracks::default();
        for animation in &self.root.animations {
            for channel in &animation.channels {
                if let Checked::Valid(
                    Property::Translation | Property::Rotation | Property::Scale,
                ) = channel.target.path
                {
                    tracks
                        .by_node
                        .entry(channel.target.node.value())
                        .or_default();
                }
            }
        }
        let read = || -> Result<GltfClip, Kind> {
            let joints = self.skeleton(&tracks, &mut Vec::new())?;
            let motion = Sampled::new(&self.hierarchy, &joints, &tracks)?;
            let (clip, frames) = nodes::to_clip(
                &self.hierarchy,
                &joints,
                motion.timeline.clone(),
                &motion,
                &mut Vec::new(),
            )?;
            Ok(GltfClip {
                clip,
                animation: None,
                notes: Vec::new(),
                frames,
            })
        };
        read().map_err(|k| self.located(k))
    }

    /// The nodes of the skeleton: the skins' joints and the animated nodes above or below
    /// them (or, without a skin, the animated nodes), with the nodes between them.
    fn skeleton(&self, tracks: &Tracks, notes: &mut Vec<String>) -> Result<Vec<usize>, Kind> {
        let n = self.hierarchy.len();
        let mut seeds = vec![false; n];
        for skin in &self.root.skins {
            for joint in &skin.joints {
                seeds[joint.value()] = true;
            }
        }
        let animated: Vec<usize> = tracks.by_node.keys().copied().collect();
        if seeds.iter().any(|&s| s) {
            let in_skin = seeds.clone();
            let related = |i: usize| {
                let mut up = Some(i);
                while let Some(p) = up {
                    if in_skin[p] {
                        return true;
                    }
                    up = self.hierarchy.parent(p);
                }
                // Or above a joint.
                (0..n).any(|j| in_skin[j] && self.is_ancestor(i, j))
            };
            let mut ignored = Vec::new();
            for &i in &animated {
                if related(i) {
                    seeds[i] = true;
                } else {
                    ignored.push(self.hierarchy.label(i));
                }
            }
            if !ignored.is_empty() {
                ignored.sort();
                notes.push(format!(
                    "channels on {} nodes outside the skeleton are ignored: {}",
                    ignored.len(),
                    ignored.join(", ")
                ));
            }
        } else {
            if animated.is_empty() {
                return Err(Kind::NoSkeleton);
            }
            for &i in &animated {
                seeds[i] = true;
            }
        }
        Ok(self.hierarchy.skeleton_nodes(&seeds))
    }

    fn is_ancestor(&self, a: usize, mut b: usize) -> bool {
        while let Some(p) = self.hierarchy.parent(b) {
            if p == a {
                return true;
            }
            b = p;
        }
        false
    }

    /// The translation, rotation and scale tracks of animation `index`.
    fn tracks(&self, index: usize, notes: &mut Vec<String>) -> Result<Tracks, Kind> {
        let animation = &self.root.animations[index];
        let name = label(index, animation);
        let views = self.views();
        let mut tracks = Tracks::default();
        let mut inputs: HashMap<usize, usize> = HashMap::new();
        let mut weights = 0;
        for channel in &animation.channels {
            let node = channel.target.node.value();
            let path = match channel.target.path {
                Checked::Valid(Property::Translation) => Path3::Translation,
                Checked::Valid(Property::Rotation) => Path3::Rotation,
                Checked::Valid(Property::Scale) => Path3::Scale,
                Checked::Valid(Property::MorphTargetWeights) => {
                    weights += 1;
                    continue;
                }
                Checked::Invalid => continue,
            };
            let s = channel.sampler.value();
            let sampler = animation.samplers.get(s).ok_or_else(|| Kind::Animation {
                animation: name.clone(),
                problem: format!("a channel names sampler {s}, which it does not have"),
            })?;
            let interpolation = match sampler.interpolation {
                Checked::Valid(Interpolation::Linear) => Interp::Linear,
                Checked::Valid(Interpolation::Step) => Interp::Step,
                Checked::Valid(Interpolation::CubicSpline) => Interp::Cubic,
                Checked::Invalid => Interp::Linear,
            };
            let input = sampler.input.value();
            let times = match inputs.get(&input) {
                Some(&k) => k,
                None => {
                    let t = key_times(&views, input).map_err(|p| sampler_error(&name, s, p))?;
                    tracks.times.push(t);
                    inputs.insert(input, tracks.times.len() - 1);
                    tracks.times.len() - 1
                }
            };
            let keys = tracks.times[times].len();
            let per_key = if interpolation == Interp::Cubic { 3 } else { 1 };
            let type_ = if path == Path3::Rotation {
                Type::Vec4
            } else {
                Type::Vec3
            };
            let output = sampler.output.value();
            let values = views
                .floats(output, &[type_], keys * per_key)
                .map_err(|p| sampler_error(&name, s, p))?;
            if values.len() != keys * per_key {
                return Err(Kind::Sampler {
                    animation: name,
                    sampler: s,
                    problem: format!(
                        "{} output values for {keys} key times (expected {})",
                        values.len(),
                        keys * per_key
                    ),
                });
            }
            if let Some(bad) = values.data.iter().position(|v| !v.is_finite()) {
                return Err(Kind::Sampler {
                    animation: name,
                    sampler: s,
                    problem: format!("output value {} is not finite", bad / values.width),
                });
            }
            let slot = &mut tracks.by_node.entry(node).or_default()[path as usize];
            if slot.is_some() {
                return Err(Kind::Animation {
                    animation: name,
                    problem: format!(
                        "two channels animate the {} of node {}",
                        path.name(),
                        self.hierarchy.label(node)
                    ),
                });
            }
            *slot = Some(Track {
                times,
                values,
                interpolation,
            });
        }
        if weights > 0 {
            notes.push(format!(
                "{weights} morph-target weight channels are ignored (a clip has no morph targets)"
            ));
        }
        Ok(tracks)
    }
}

fn label(index: usize, animation: &json::Animation) -> String {
    match &animation.name {
        Some(name) => format!("{index} (`{name}`)"),
        None => index.to_string(),
    }
}

fn sampler_error(animation: &str, sampler: usize, problem: Kind) -> Kind {
    match problem {
        Kind::Sampler { .. } | Kind::Animation { .. } => problem,
        other => Kind::Sampler {
            animation: animation.to_string(),
            sampler,
            problem: other.to_string(),
        },
    }
}

/// Checks what gltf-json checks (indices in range, known enum values, required fields) of the
/// parts this reader reads: buffers, views, accessors, nodes, skins and animations. Meshes,
/// materials and the file's list of required extensions are not read here (gltf-json's check
/// of a mesh indexes its POSITION accessor unchecked, and the extensions files require
/// concern meshes and materials but for meshopt, which this reader decodes).
fn validate(root: &json::Root) -> Result<(), Kind> {
    let mut first: Option<(String, &'static str)> = None;
    let mut report = |path: &dyn Fn() -> json::Path, error| {
        if first.is_some() {
            return;
        }
        let problem = match error {
            json::validation::Error::IndexOutOfBounds => "index out of range",
            json::validation::Error::Invalid => "invalid value",
            json::validation::Error::Missing => "required value missing",
            json::validation::Error::Oversize => "size or offset beyond this machine's limits",
            json::validation::Error::Unsupported => "unsupported",
        };
        first = Some((path().to_string(), problem));
    };
    let at = |field: &'static str| move || json::Path::new().field(field);
    root.buffers.validate(root, at("buffers"), &mut report);
    root.buffer_views
        .validate(root, at("bufferViews"), &mut report);
    root.accessors.validate(root, at("accessors"), &mut report);
    root.nodes.validate(root, at("nodes"), &mut report);
    root.skins.validate(root, at("skins"), &mut report);
    root.animations
        .validate(root, at("animations"), &mut report);
    if let Some(at) = first_missing_target(root) {
        first.get_or_insert((at, "index out of range"));
    }
    match first {
        Some((at, problem)) => Err(Kind::Invalid { at, problem }),
        None => Ok(()),
    }
}

/// The first animation channel aimed at a node the file does not have: gltf-json checks an
/// animation's samplers but not its channels' targets.
fn first_missing_target(root: &json::Root) -> Option<String> {
    root.animations
        .iter()
        .enumerate()
        .find_map(|(a, animation)| {
            let c = animation
                .channels
                .iter()
                .position(|c| c.target.node.value() >= root.nodes.len())?;
            Some(format!("animations[{a}].channels[{c}].target.node"))
        })
}

/// The file's nodes with their rest transforms and children, checked for cycles and shared
/// children.
fn hierarchy(root: &json::Root) -> Result<Hierarchy, Kind> {
    let f = |v: f32| f64::from(v);
    let nodes = root
        .nodes
        .iter()
        .map(|node| {
            let rest = match node.matrix {
                Some(m) => {
                    let m = DMat4::from_cols_array(&m.map(f));
                    let (scale, rotation, translation) = m.to_scale_rotation_translation();
                    Trs {
                        translation,
                        rotation,
                        scale,
                    }
                }
                None => Trs {
                    translation: node
                        .translation
                        .map_or(DVec3::ZERO, |t| DVec3::from(t.map(f))),
                    rotation: node
                        .rotation
                        .map_or(DQuat::IDENTITY, |q| DQuat::from_array(q.0.map(f))),
                    scale: node.scale.map_or(DVec3::ONE, |s| DVec3::from(s.map(f))),
                },
            };
            Node {
                name: node.name.clone(),
                rest,
                children: node.children.iter().flatten().map(|c| c.value()).collect(),
            }
        })
        .collect();
    Ok(Hierarchy::new(nodes)?)
}
