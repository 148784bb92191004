//! File formats, one module each, reading and writing side by side.

#[cfg(feature = "bvh")]
pub mod bvh;
#[cfg(feature = "fbx")]
pub mod fbx;
#[cfg(feature = "gltf")]
pub mod gltf;
pub(crate) mod mcurve;
#[cfg(any(feature = "gltf", feature = "fbx"))]
// Writing onto a file's own nodes is glTF's only.
#[cfg_attr(not(feature = "gltf"), allow(dead_code))]
mod nodes;
#[cfg(feature = "npz")]
pub mod npy;
#[cfg(feature = "npz")]
pub mod npz;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
mod open;
#[cfg(feature = "npz")]
pub mod smpl;
pub(crate) mod sniff;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
mod times;
pub(crate) mod tracks;
pub(crate) mod windows;

#[cfg(any(feature = "gltf", feature = "fbx"))]
pub use nodes::NodesError;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
pub use open::{
    clip_files, read_clip, read_every_clip, AnimationInfo, ReadClip, ReadError, ReadOptions,
    CLIP_EXTENSIONS,
};

#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
pub use times::TimesError;

#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
use std::path::Path;

/// The lower-case extension of `path` ("" when it has none), which says what format a file
/// is.
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
#[must_use]
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Writes a reader's error as every message of a file names it: `FILE:LINE: what`, without
/// the parts that are not known (`path` `None`, `line` 0).
#[cfg(any(feature = "bvh", feature = "gltf", feature = "fbx"))]
pub(crate) fn write_located(
    f: &mut std::fmt::Formatter<'_>,
    path: Option<&Path>,
    line: usize,
    what: &dyn std::fmt::Display,
) -> std::fmt::Result {
    match (path, line) {
        (Some(p), 0) => write!(f, "{}: {what}", p.display()),
        (Some(p), line) => write!(f, "{}:{line}: {what}", p.display()),
        (None, 0) => write!(f, "{what}"),
        (None, line) => write!(f, "line {line}: {what}"),
    }
}
