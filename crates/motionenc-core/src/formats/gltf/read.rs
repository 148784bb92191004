//! Reading a glTF file's animations into clips (see the module's documentation).

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{DMat4, DQuat, DVec3};
use gltf_json as json;
use json::accessor::Type;
use json::animation::{Interpolation, Property};
use json::validation::{Checked, Validate};
use thiserror::Error;

use super::accessor::{Floats, Views};
use super::{glb, meshopt};
use crate::clip::Clip;
use crate::formats::nodes::{self, Hierarchy, Motion, Node, NodesError, RestFrames, Trs};
use crate::formats::{sniff, AnimationInfo, ReadClip};
use crate::timeline::{Timeline, TimelineError};

/// What is wrong with a glTF file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GltfReadErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[source] std::io::Error),
    #[error("not a glTF file: this is {0}")]
    NotGltf(&'static str),
    #[error("not a glTF file (neither a binary .glb nor glTF JSON)")]
    Unrecognised,
    #[error("{0}")]
    Container(String),
    #[error("not valid glTF JSON: {0}")]
    Json(#[source] serde_json::Error),
    #[error("`{at}`: {problem}")]
    Invalid { at: String, problem: &'static str },
    #[error("buffer {buffer}: {problem}")]
    Buffer { buffer: usize, problem: String },
    #[error("buffer view {view} has no data: buffer {buffer} has none (a meshopt fallback?)")]
    NoBufferData { view: usize, buffer: usize },
    #[error(
        "buffer view {view} spans bytes {start}..{} of buffer {buffer}, which has {has}",
        start + length
    )]
    ViewOutOfRange {
        view: usize,
        buffer: usize,
        start: u64,
        length: u64,
        has: usize,
    },
    #[error("buffer view {view}: {problem}")]
    Meshopt { view: usize, problem: String },
    #[error("accessor {accessor} needs {needs} bytes of buffer view {view}, which has {has}")]
    AccessorOutOfRange {
        accessor: usize,
        view: usize,
        needs: u64,
        has: usize,
    },
    #[error("accessor {accessor} has no buffer view and no sparse values for its elements")]
    AccessorNoData { accessor: usize },
    #[error("accessor {accessor}: count {count} is more than this machine can address")]
    AccessorCount { accessor: usize, count: u64 },
    #[error("accessor {accessor} is {found}, expected {expected}")]
    AccessorType {
        accessor: usize,
        found: String,
        expected: String,
    },
    #[error("accessor {accessor}: {problem}")]
    Values { accessor: usize, problem: String },
    #[error("animation {animation}, sampler {sampler}: {problem}")]
    Sampler {
        animation: String,
        sampler: usize,
        problem: String,
    },
    #[error("animation {animation}: {problem}")]
    Animation { animation: String, problem: String },
    #[error("no animation {wanted}: the file has {available}")]
    NoSuchAnimation { wanted: String, available: String },
    #[error("no skeleton: the file has no skin and no animated node")]
    NoSkeleton,
    #[error("{0}")]
    Nodes(#[from] NodesError),
    #[error("{0}")]
    Timeline(#[from] TimelineError),
}

/// A [`GltfReadErrorKind`] with the file it is about (when known) and the line of the JSON
/// (0 when the error is not about one).
#[derive(Debug)]
pub struct GltfReadError {
    pub path: Option<PathBuf>,
    pub line: usize,
    pub kind: GltfReadErrorKind,
}

impl fmt::Display for GltfReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.path, self.line) {
            (Some(p), 0) => write!(f, "{}: {}", p.display(), self.kind),
            (Some(p), line) => write!(f, "{}:{line}: {}", p.display(), self.kind),
            (None, 0) => write!(f, "{}", self.kind),
            (None, line) => write!(f, "line {line}: {}", self.kind),
        }
    }
}

impl std::error::Error for GltfReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.kind.source()
    }
}

impl From<GltfReadErrorKind> for GltfReadError {
    fn from(kind: GltfReadErrorKind) -> Self {
        let line = match &kind {
            GltfReadErrorKind::Json(e) => e.line(),
            _ => 0,
        };
        GltfReadError {
            path: None,
            line,
            kind,
        }
    }
}

type Kind = GltfReadErrorKind;

/// A clip read from a glTF file, with what the reader noticed on the way.
#[derive(Clone, Debug)]
pub struct GltfClip {
    /// The motion.
    pub clip: Clip,
    /// The animation it is (`None` for a file without animations, read as its rest pose).
    pub animation: Option<AnimationInfo>,
    /// How many animations the file has.
    pub animations: usize,
    /// What was left out or changed, one line each (ignored channels, renamed joints).
    pub notes: Vec<String>,
    /// How the clip's joints turn into the file's nodes.
    pub(crate) frames: RestFrames,
}

impl From<GltfClip> for ReadClip {
    fn from(read: GltfClip) -> ReadClip {
        ReadClip {
            clip: read.clip,
            animation: read.animation,
            animations: read.animations,
            notes: read.notes,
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
    pub fn open(path: impl AsRef<Path>) -> Result<GltfFile, GltfReadError> {
        let path = path.as_ref();
        let at = |e: GltfReadError| GltfReadError {
            path: Some(path.to_path_buf()),
            ..e
        };
        let bytes = std::fs::read(path).map_err(|e| at(Kind::Io(e).into()))?;
        GltfFile::at(&bytes, path)
    }

    /// Reads a glTF file from its bytes, read from `path` (which errors name).
    pub(crate) fn at(bytes: &[u8], path: &Path) -> Result<GltfFile, GltfReadError> {
        let mut file = GltfFile::parse(bytes, path.parent()).map_err(|e| GltfReadError {
            path: Some(path.to_path_buf()),
            ..e
        })?;
        file.path = Some(path.to_path_buf());
        Ok(file)
    }

    /// Reads a glTF file from its bytes; external buffers are read relative to `folder`
    /// (none without one).
    pub fn from_slice(bytes: &[u8], folder: Option<&Path>) -> Result<GltfFile, GltfReadError> {
        GltfFile::parse(bytes, folder)
    }

    fn parse(bytes: &[u8], folder: Option<&Path>) -> Result<GltfFile, GltfReadError> {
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

    fn located(&self, kind: Kind) -> GltfReadError {
        GltfReadError {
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
    pub fn animations(&self) -> Result<Vec<AnimationInfo>, GltfReadError> {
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
    pub fn find_animation(&self, name: &str) -> Result<usize, GltfReadError> {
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
    pub fn clip(&self, index: Option<usize>) -> Result<GltfClip, GltfReadError> {
        self.read(index).map_err(|k| self.located(k))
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
            animations: self.root.animations.len(),
            notes,
            frames,
        })
    }

    /// The file's skeleton in its rest pose, one frame, with how its joints turn into the
    /// file's nodes: what writing a clip onto the file needs. Its joints are those any of its
    /// animations would give.
    pub(crate) fn rig(&self) -> Result<GltfClip, GltfReadError> {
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
                animations: self.root.animations.len(),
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

/// Checks what gltf-json checks (indices in range, known enum values, required fields),
/// except its list of supported extensions: this reader needs only meshopt among the ones
/// files require (the others concern meshes and materials, which it does not read).
fn validate(root: &json::Root) -> Result<(), Kind> {
    let mut first: Option<(String, &'static str)> = None;
    root.validate(root, json::Path::new, &mut |path, error| {
        if first.is_some() || error == json::validation::Error::Unsupported {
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
    });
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

/// Which buffer views the animations read: their accessors' views and sparse views.
fn animation_views(root: &json::Root) -> Vec<usize> {
    let mut views = Vec::new();
    let mut add = |accessor: usize| {
        if let Some(a) = root.accessors.get(accessor) {
            views.extend(a.buffer_view.map(|v| v.value()));
            if let Some(s) = &a.sparse {
                views.push(s.indices.buffer_view.value());
                views.push(s.values.buffer_view.value());
            }
        }
    };
    for animation in &root.animations {
        for sampler in &animation.samplers {
            add(sampler.input.value());
            add(sampler.output.value());
        }
    }
    views.sort_unstable();
    views.dedup();
    views
}

fn view_compression(root: &json::Root, view: usize) -> Result<Option<meshopt::Compressed>, Kind> {
    let Some(ext) = &root.buffer_views[view].extensions else {
        return Ok(None);
    };
    meshopt::compressed(&ext.others).map_err(|problem| Kind::Meshopt { view, problem })
}

/// The data of every buffer the animations read; `None` for the others.
fn load_buffers(
    root: &json::Root,
    bin: Option<&[u8]>,
    folder: Option<&Path>,
) -> Result<Vec<Option<Vec<u8>>>, Kind> {
    let mut needed = vec![false; root.buffers.len()];
    for view in animation_views(root) {
        match view_compression(root, view)? {
            Some(c) => {
                let n = needed.len();
                *needed.get_mut(c.buffer).ok_or(Kind::Meshopt {
                    view,
                    problem: format!("compressed data in buffer {}, of {n}", c.buffer),
                })? = true;
            }
            None => needed[root.buffer_views[view].buffer.value()] = true,
        }
    }
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        if !needed[i] {
            buffers.push(None);
            continue;
        }
        let problem = |problem: String| Kind::Buffer { buffer: i, problem };
        let data = match (&buffer.uri, i, bin) {
            (None, 0, Some(bin)) => bin.to_vec(),
            (None, _, _) => {
                buffers.push(None);
                continue;
            }
            (Some(uri), _, _) if uri.starts_with("data:") => {
                let (_, payload) = uri
                    .split_once(";base64,")
                    .ok_or_else(|| problem(String::from("a data URI that is not base64")))?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| problem(format!("bad base64 data: {e}")))?
            }
            (Some(uri), _, _) => {
                let name = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
                if name.contains("://") {
                    return Err(problem(format!("`{uri}` is not a relative file name")));
                }
                let folder = folder.ok_or_else(|| {
                    problem(format!(
                        "external file `{name}` with no folder to find it in"
                    ))
                })?;
                let file = folder.join(name.as_ref());
                std::fs::read(&file)
                    .map_err(|e| problem(format!("cannot read {}: {e}", file.display())))?
            }
        };
        if (data.len() as u64) < buffer.byte_length.0 {
            return Err(problem(format!(
                "{} bytes of data, but it declares {}",
                data.len(),
                buffer.byte_length.0
            )));
        }
        buffers.push(Some(data));
    }
    Ok(buffers)
}

/// The animations' meshopt-compressed views, decoded.
fn decode_views(
    root: &json::Root,
    buffers: &[Option<Vec<u8>>],
) -> Result<HashMap<usize, Vec<u8>>, Kind> {
    let mut decoded = HashMap::new();
    for view in animation_views(root) {
        let Some(c) = view_compression(root, view)? else {
            continue;
        };
        let problem = |problem: String| Kind::Meshopt { view, problem };
        let source = buffers[c.buffer]
            .as_deref()
            .and_then(|b| b.get(c.offset..c.offset.checked_add(c.length)?))
            .ok_or_else(|| {
                problem(format!(
                    "compressed bytes {}..{} are not in buffer {}",
                    c.offset,
                    c.offset.saturating_add(c.length),
                    c.buffer
                ))
            })?;
        let bytes = c.decode(source).map_err(problem)?;
        let declared = root.buffer_views[view].byte_length.0;
        if (bytes.len() as u64) < declared {
            return Err(problem(format!(
                "decodes to {} bytes, but the view declares {declared}",
                bytes.len()
            )));
        }
        decoded.insert(view, bytes);
    }
    Ok(decoded)
}

/// The key times of a sampler's input: finite, and never going back.
fn key_times(views: &Views<'_>, input: usize) -> Result<Vec<f64>, Kind> {
    let times = views.floats(input, &[Type::Scalar], 0)?;
    let mut out: Vec<f64> = Vec::with_capacity(times.len());
    for (i, &t) in times.data.iter().enumerate() {
        let t = f64::from(t);
        if !t.is_finite() {
            return Err(Kind::Values {
                accessor: input,
                problem: format!("key time {i} is not finite"),
            });
        }
        if let Some(&previous) = out.last() {
            if t < previous {
                return Err(Kind::Values {
                    accessor: input,
                    problem: format!("key time {i} ({t} s) goes back from {previous} s"),
                });
            }
        }
        out.push(t);
    }
    Ok(out)
}

/// The animated properties of a node.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Path3 {
    Translation = 0,
    Rotation = 1,
    Scale = 2,
}

impl Path3 {
    fn name(self) -> &'static str {
        match self {
            Path3::Translation => "translation",
            Path3::Rotation => "rotation",
            Path3::Scale => "scale",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Interp {
    Linear,
    Step,
    Cubic,
}

/// One animated property: its key times (an index into [`Tracks::times`]), values and
/// interpolation.
#[derive(Debug)]
struct Track {
    times: usize,
    values: Floats,
    interpolation: Interp,
}

/// An animation's tracks by node, and the key times they share.
#[derive(Debug, Default)]
struct Tracks {
    times: Vec<Vec<f64>>,
    by_node: HashMap<usize, [Option<Track>; 3]>,
}

/// Whether two key times are the same time written twice (in single precision, by different
/// samplers).
fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 2.0 * f64::from(f32::EPSILON) * a.abs().max(b.abs()).max(1e-3)
}

/// The union of key times, as a timeline: one frame rate when they lie on an even grid (to
/// within single precision), else the times themselves.
fn union_timeline(times: &[Vec<f64>]) -> Result<Timeline, TimelineError> {
    let mut all: Vec<f64> = times.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    all.dedup_by(|b, a| same_time(*a, *b));
    match all.len() {
        0 => Timeline::uniform(0.0, 1.0 / 30.0, 1),
        1 => Timeline::uniform(all[0], 1.0 / 30.0, 1),
        n => {
            let (first, last) = (all[0], all[n - 1]);
            let on = |step: f64| {
                all.iter().enumerate().all(|(i, &t)| {
                    same_time(t, first + i as f64 * step)
                        || (t - first - i as f64 * step).abs() < 1e-9
                })
            };
            let step = (last - first) / (n - 1) as f64;
            // Frame rates are whole numbers (or 1000/1001 of one); keys in single precision
            // only say so to within its rounding.
            let fps = 1.0 / step;
            let snapped = [fps.round(), (fps * 1.001).round() / 1.001]
                .into_iter()
                .map(|f| 1.0 / f)
                .find(|&s| (s - step).abs() <= 1e-6 * step && on(s));
            match snapped {
                Some(step) => Timeline::uniform(first, step, n),
                None if on(step) => Timeline::uniform(first, step, n),
                None => Timeline::variable(all),
            }
        }
    }
}

/// Where each frame of the clip falls among a track's keys: the key at or before it and the
/// fraction of the way to the next (0 at a key, and before the first or after the last).
fn cursors(keys: &[f64], timeline: &Timeline) -> Vec<(u32, f32)> {
    let mut out = Vec::with_capacity(timeline.len());
    let mut i = 0;
    for f in 0..timeline.len() {
        let t = timeline.time(f);
        while i + 1 < keys.len() && (keys[i + 1] <= t || same_time(keys[i + 1], t)) {
            i += 1;
        }
        let u = if i + 1 < keys.len() && !same_time(keys[i], t) && t > keys[i] {
            ((t - keys[i]) / (keys[i + 1] - keys[i])).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        out.push((i as u32, u));
    }
    out
}

/// An animation sampled at the clip's frames: each joint's tracks and where each frame falls
/// among their keys.
struct Sampled<'a> {
    timeline: Timeline,
    rest: Vec<Trs>,
    tracks: Vec<[Option<&'a Track>; 3]>,
    cursors: Vec<Vec<(u32, f32)>>,
    times: &'a [Vec<f64>],
}

impl<'a> Sampled<'a> {
    fn new(
        hierarchy: &Hierarchy,
        joints: &[usize],
        tracks: &'a Tracks,
    ) -> Result<Sampled<'a>, Kind> {
        let used: Vec<[Option<&Track>; 3]> = joints
            .iter()
            .map(|i| match tracks.by_node.get(i) {
                Some([t, r, s]) => [t.as_ref(), r.as_ref(), s.as_ref()],
                None => [None, None, None],
            })
            .collect();
        let mut keys_used = vec![false; tracks.times.len()];
        for t in used.iter().flatten().flatten() {
            keys_used[t.times] = true;
        }
        let sets: Vec<Vec<f64>> = tracks
            .times
            .iter()
            .zip(&keys_used)
            .filter(|(_, u)| **u)
            .map(|(t, _)| t.clone())
            .collect();
        let timeline = union_timeline(&sets)?;
        let cursors = tracks
            .times
            .iter()
            .zip(&keys_used)
            .map(|(keys, &u)| {
                if u {
                    cursors(keys, &timeline)
                } else {
                    Vec::new()
                }
            })
            .collect();
        Ok(Sampled {
            timeline,
            rest: joints.iter().map(|&i| hierarchy.nodes()[i].rest).collect(),
            tracks: used,
            cursors,
            times: &tracks.times,
        })
    }

    fn eval3(&self, track: &Track, frame: usize) -> DVec3 {
        let (i, u) = self.cursors[track.times][frame];
        let (i, u) = (i as usize, f64::from(u));
        let v = |k: usize| {
            let c = track.values.get(k);
            DVec3::new(c[0].into(), c[1].into(), c[2].into())
        };
        match track.interpolation {
            Interp::Step => v(i),
            Interp::Linear if u == 0.0 => v(i),
            Interp::Linear => v(i).lerp(v(i + 1), u),
            Interp::Cubic if u == 0.0 => v(3 * i + 1),
            Interp::Cubic => {
                let dt = self.times[track.times][i + 1] - self.times[track.times][i];
                let [a, b, c, d] = hermite(u);
                v(3 * i + 1) * a
                    + v(3 * i + 2) * (b * dt)
                    + v(3 * (i + 1) + 1) * c
                    + v(3 * (i + 1)) * (d * dt)
            }
        }
    }

    fn eval_rotation(&self, track: &Track, frame: usize) -> DQuat {
        let (i, u) = self.cursors[track.times][frame];
        let (i, u) = (i as usize, f64::from(u));
        let q = |k: usize| {
            let c = track.values.get(k);
            DQuat::from_xyzw(c[0].into(), c[1].into(), c[2].into(), c[3].into())
        };
        let unit = |q: DQuat| {
            if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                DQuat::IDENTITY
            }
        };
        match track.interpolation {
            Interp::Step => unit(q(i)),
            Interp::Linear if u == 0.0 => unit(q(i)),
            Interp::Linear => unit(q(i)).slerp(unit(q(i + 1)), u),
            Interp::Cubic if u == 0.0 => unit(q(3 * i + 1)),
            Interp::Cubic => {
                let dt = self.times[track.times][i + 1] - self.times[track.times][i];
                let [a, b, c, d] = hermite(u);
                unit(
                    q(3 * i + 1) * a
                        + q(3 * i + 2) * (b * dt)
                        + q(3 * (i + 1) + 1) * c
                        + q(3 * (i + 1)) * (d * dt),
                )
            }
        }
    }
}

/// The cubic Hermite basis at `u`: weights of the first value, its out-tangent, the second
/// value and its in-tangent.
fn hermite(u: f64) -> [f64; 4] {
    let (u2, u3) = (u * u, u * u * u);
    [
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    ]
}

impl Motion for Sampled<'_> {
    fn local(&self, frame: usize, k: usize) -> Trs {
        let [t, r, s] = self.tracks[k];
        let rest = self.rest[k];
        Trs {
            translation: t.map_or(rest.translation, |t| self.eval3(t, frame)),
            rotation: r.map_or(rest.rotation, |r| self.eval_rotation(r, frame)),
            scale: s.map_or(rest.scale, |s| self.eval3(s, frame)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_times_on_a_grid_make_a_frame_rate_and_others_stay_as_they_are() {
        let sixty: Vec<f64> = (1..=162).map(|i| f64::from(i as f32 / 60.0)).collect();
        let t = union_timeline(std::slice::from_ref(&sixty)).unwrap();
        assert_eq!(t.len(), 162);
        assert_eq!(t.fps(), Some(60.0));
        // Another sampler's keys at the same times, written separately, merge into them.
        let again: Vec<f64> = sixty.iter().map(|t| t + 1e-9).collect();
        assert_eq!(union_timeline(&[sixty.clone(), again]).unwrap().len(), 162);
        // Keys at 30 fps and others at 24 fps: the union, as it is.
        let thirty: Vec<f64> = (0..31).map(|i| f64::from(i as f32 / 30.0)).collect();
        let film: Vec<f64> = (0..25).map(|i| f64::from(i as f32 / 24.0)).collect();
        let mixed = union_timeline(&[thirty, film]).unwrap();
        assert!(mixed.fps().is_none());
        assert_eq!(mixed.len(), 31 + 25 - 7);
    }

    #[test]
    fn cursors_hit_keys_exactly_and_clamp_outside() {
        let keys = [0.0, 1.0, 2.0];
        let t = Timeline::variable(vec![-1.0, 0.0, 0.5, 1.0, 2.0, 3.0]).unwrap();
        assert_eq!(
            cursors(&keys, &t),
            [(0, 0.0), (0, 0.0), (0, 0.5), (1, 0.0), (2, 0.0), (2, 0.0)]
        );
    }

    #[test]
    fn hermite_basis_meets_its_ends() {
        assert_eq!(hermite(0.0), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(hermite(1.0), [0.0, 0.0, 1.0, 0.0]);
    }
}
