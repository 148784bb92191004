//! FBX, the file DCC tools (Maya, MotionBuilder, 3ds Max, Blender) and asset stores hand
//! characters around in: every animation stack of a binary or ASCII file (versions 6.1 to
//! 7.7) read into a clip, through [ufbx](https://github.com/ufbx/ufbx).
//!
//! [`FbxFile::open`] loads a file (no geometry, no embedded media: only its nodes and
//! animation) and [`FbxFile::clip`] reads one of its animation stacks:
//!
//! - **Skeleton**: the bone nodes (FBX `LimbNode`, `Limb` and `Root` attributes, and any node
//!   a skin cluster deforms a mesh with), the null nodes under them, and the nodes between,
//!   in depth-first file order. A file without bones takes its animated nodes. Nodes above
//!   the skeleton (Blender's `Armature` object, the file's root) are folded into the root
//!   joints as they stand at the clip's start; one of them that moves over the stack becomes a
//!   joint itself, so its motion is never dropped. Animated nodes elsewhere (a camera) are
//!   ignored with a note.
//! - **Frames**: the stack's time span at the file's own frame rate (its scene settings),
//!   when every key of the skeleton lies on that grid; otherwise the grid and the keys' own
//!   times together, a variable-rate clip that holds every key exactly.
//! - **Poses**: each joint's local transform evaluated by ufbx at each frame, in the
//!   convention of every clip of the library (identity rotation at rest, world positions as
//!   the file has them; see `formats::nodes`), the same as glTF clips. Rest is the nodes'
//!   own transforms outside the animation (their static properties). Blender writes there
//!   the pose of the frame it exported from, so a BVH clip that went through it reads back
//!   with that frame as its rest; a skin's bind pose is not consulted.
//! - **Units and axes**: positions in the file's own units (no unit conversion: Blender's
//!   exporter writes one BVH unit as 100 FBX units, and so they read), axes turned to Y up,
//!   right-handed (X right, Z towards the viewer), as BVH has them. The turn sits in the
//!   file's root node, above the skeleton.
//!
//! What is read, and what is not:
//!
//! | FBX feature | |
//! |---|---|
//! | `Lcl Translation`, `Lcl Rotation`, `Lcl Scaling` curves: constant, linear and cubic (Bezier tangents) keys, pre/post extrapolation | read |
//! | rotation order (`RotationOrder`: XYZ, XZY, YZX, YXZ, ZXY, ZYX) | read |
//! | `PreRotation`, `PostRotation` (with `RotationActive`) | read |
//! | rotation and scaling pivots and offsets | read |
//! | inherit types `RrSs`, `RSrs`, `Rrs` (segment scale compensation) | read: ufbx compensates a constant uniform parent scale; under a non-uniform or animated one the clip would be wrong, and that scale is already an error |
//! | several animation layers (weights, additive, override) | read, blended by ufbx |
//! | uniform constant scale (Blender's 100 on its `Armature`) | folded into the translations below it |
//! | non-uniform or animated scale | an error naming the node (a clip has no scale) |
//! | rotation order `SphericXYZ` | an error naming the node |
//! | a node connected to two parents | an error naming the node and both parents (ufbx alone would keep the last) |
//! | a node cycle | an error (`cyclic node hierarchy`, ufbx's check) |
//! | geometric transforms | not needed: they move the geometry on a node, never its children |
//! | meshes, skins' weights, blend shapes, materials, cameras, lights | not read |
//! | constraints, IK, character (HumanIK) definitions | not evaluated: the clip is what the curves say (exporters bake constraints into curves) |
//!
//! ufbx is C (built from the crate's bundled `ufbx.c`). It is meant for untrusted input, is
//! run here with memory limits bounded by the file's size and a limit on the node hierarchy's
//! depth, and is fuzzed with the rest of the readers (`docs/fuzzing.md`). Every problem is an
//! [`FbxError`] naming the file. ufbx reports no position of a fault, so unlike BVH and glTF
//! errors these carry no line.
//!
//! Big files: a binary file (7.0 and up) whose animation is plain (linear or constant keys, one
//! layer, no pivots; Blender's) has only its structure loaded by ufbx, and its keys read by a
//! pass of this reader's own, compactly, as ufbx would read them; any other file is loaded by
//! ufbx whole. The clip is the same either way ([`FbxFile::open_by_ufbx`] is the reference).
//!
//! ```
//! use motionenc_core::formats::fbx::FbxFile;
//! let file = FbxFile::open("../../examples/data/m21-walk.fbx")?;
//! let read = file.clip(None)?;
//! assert_eq!(read.clip.skeleton().len(), 21);
//! assert_eq!(read.clip.frames(), 162);
//! assert_eq!(read.animation.map(|a| a.name), Some(Some(String::from("Scene"))));
//! // Blender writes one BVH unit as 100 FBX units: the BVH's hips start 94.537 up.
//! let hips = read.clip.skeleton().find("Hips").ok_or("no hips")?;
//! assert!((read.clip.translations(0)[hips].y - 9453.7).abs() < 0.1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::formats::nodes::NodesError;
use crate::formats::ReadClip;
use crate::timeline::TimelineError;

mod binary;
mod curve;
mod evaluate;
mod load;
mod read;

pub use read::FbxFile;

/// What is wrong with an FBX file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FbxErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[source] std::io::Error),
    #[error("empty file (not an FBX file)")]
    Empty,
    #[error("not an FBX file: this is {0}")]
    NotFbx(&'static str),
    #[error("not an FBX file (neither binary FBX nor FBX text)")]
    Unrecognised,
    #[error("truncated FBX file: it ends inside its data")]
    Truncated,
    #[error("FBX version {0} is not supported (ufbx reads 3000 to 7700)")]
    UnsupportedVersion(String),
    #[error(
        "reading it needs more than {limit_mb} MB of memory, the most a file of {bytes} bytes \
         may take (a damaged or hostile file?)"
    )]
    MemoryLimit { limit_mb: usize, bytes: usize },
    #[error("its node hierarchy is deeper than {0} levels")]
    DepthLimit(u32),
    #[error("not a valid FBX file: {0}")]
    Malformed(String),
    #[error("no animation {wanted}: the file has {available}")]
    NoSuchAnimation { wanted: String, available: String },
    #[error("no skeleton: the file has no bone (limb node) and no animated node")]
    NoSkeleton,
    #[error(
        "the frame rate of its scene settings, {0}, is not a positive number of frames per second"
    )]
    FrameRate(f64),
    #[error("animation {animation}: its time span ({begin} s to {end} s) is not a span of time")]
    Span {
        animation: String,
        begin: f64,
        end: f64,
    },
    #[error(
        "animation {animation}: {frames} frames of {joints} joints ({seconds} s at {fps} fps) \
         are more than its {keys} keys allow ({limit} samples)"
    )]
    TooLong {
        animation: String,
        frames: u64,
        joints: usize,
        seconds: f64,
        fps: f64,
        keys: usize,
        limit: u64,
    },
    #[error("animation {animation}: node {node}, `{property}`: key {key} is not finite")]
    NotFiniteKey {
        animation: String,
        node: String,
        property: String,
        key: usize,
    },
    #[error(
        "animation {animation}: node {node}, `{property}`: key {key} at {time} s goes back \
         from {previous} s"
    )]
    KeysGoBack {
        animation: String,
        node: String,
        property: String,
        key: usize,
        time: f64,
        previous: f64,
    },
    #[error("node {node}: rotation order SphericXYZ is not supported")]
    SphericRotation { node: String },
    #[error("{0}")]
    Nodes(#[from] NodesError),
    #[error("{0}")]
    Timeline(#[from] TimelineError),
}

/// An [`FbxErrorKind`] with the file it is about (when known).
#[derive(Debug)]
pub struct FbxError {
    pub path: Option<PathBuf>,
    pub kind: FbxErrorKind,
}

impl fmt::Display for FbxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::formats::write_located(f, self.path.as_deref(), 0, &self.kind)
    }
}

impl std::error::Error for FbxError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.kind.source()
    }
}

impl From<FbxErrorKind> for FbxError {
    fn from(kind: FbxErrorKind) -> Self {
        FbxError { path: None, kind }
    }
}

/// Animation stack `animation` (its name, or its index when no stack has that name; `None`:
/// the first) of the FBX file at `path`, as a clip. A file without animation reads as its
/// rest pose, one frame, with a note.
pub(crate) fn read_clip(path: &Path, animation: Option<&str>) -> Result<ReadClip, FbxError> {
    let file = FbxFile::open(path)?;
    let index = animation.map(|a| file.find_animation(a)).transpose()?;
    file.clip(index)
}

/// Every animation stack of the FBX file at `path` as a clip, in file order (its rest pose,
/// one frame, for a file without animation).
pub(crate) fn read_every_clip(path: &Path) -> Result<Vec<ReadClip>, FbxError> {
    FbxFile::open(path)?.clips().collect()
}

#[cfg(test)]
mod tests;
