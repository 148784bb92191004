//! File formats, one module each, reading and writing side by side.

#[cfg(feature = "bvh")]
pub mod bvh;
#[cfg(feature = "gltf")]
pub mod gltf;
pub mod mcurve;
#[cfg(any(feature = "gltf", feature = "fbx"))]
mod nodes;
#[cfg(feature = "npz")]
pub mod npy;
#[cfg(feature = "npz")]
pub mod npz;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
mod open;
pub mod sniff;
pub mod tracks;

#[cfg(any(feature = "gltf", feature = "fbx"))]
pub use nodes::NodesError;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
pub use open::{
    is_clip_file, list_animations, read_clip, read_every_clip, AnimationInfo, ReadClip, ReadError,
    ReadOptions, CLIP_EXTENSIONS,
};

use std::path::Path;

/// The lower-case extension of `path` ("" when it has none), which says what format a file
/// is.
#[must_use]
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether `path` ends in `.{ext}` (`ext` in lower case; the file's in any case).
#[must_use]
pub fn has_extension(path: &Path, ext: &str) -> bool {
    extension(path) == ext
}
