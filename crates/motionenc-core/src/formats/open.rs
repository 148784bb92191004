//! A clip from any file the library reads, chosen by its extension: the one way in for every
//! tool that takes motion (BVH, AMASS `.npz`, glTF, FBX). Files that hold several animations
//! (glTF, FBX) give the one [`ReadOptions::animation`] names, or the first.
//!
//! ```
//! use motionenc_core::formats::{read_clip, ReadOptions};
//! let read = read_clip("../../examples/data/m21-walk.bvh", &ReadOptions::default())?;
//! assert_eq!(read.clip.frames(), 162);
//! assert!(read.animation.is_none(), "a BVH file is one clip");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::times::{at_times_of, TimesError};
use crate::clip::Clip;
#[cfg(feature = "bvh")]
use crate::formats::bvh::{self, BvhError};
#[cfg(feature = "fbx")]
use crate::formats::fbx::{self, FbxError};
#[cfg(feature = "gltf")]
use crate::formats::gltf::{GltfError, GltfFile};
#[cfg(feature = "npz")]
use crate::formats::npz::{self, NpzError};
#[cfg(doc)]
use crate::Timeline;
/// The extensions of the clip files this build reads, in lower case.
pub const CLIP_EXTENSIONS: &[&str] = &[
    #[cfg(feature = "bvh")]
    "bvh",
    #[cfg(feature = "npz")]
    "npz",
    #[cfg(feature = "gltf")]
    "glb",
    #[cfg(feature = "gltf")]
    "gltf",
    #[cfg(feature = "fbx")]
    "fbx",
];

/// How to read a clip file, beyond its path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// Which animation of a file that holds several (glTF, FBX): its name, or its index when
    /// no animation has that name. `None` takes the first.
    pub animation: Option<String>,
    /// The rest skeleton of an `.npz` (SMPL) clip: a BVH file whose joints carry SMPL's names
    /// (pelvis, left_hip, ...). `None` uses the built-in neutral body.
    pub skeleton: Option<PathBuf>,
    /// The true capture times of the frames: a times file (see [`Timeline::read`]) with one
    /// timestamp per frame. `None` keeps the file's own timeline.
    pub times: Option<PathBuf>,
}

/// One animation of a file that holds several (glTF, FBX).
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationInfo {
    /// Its place in the file's list.
    pub index: usize,
    /// Its name in the file, if it has one.
    pub name: Option<String>,
    /// Number of channels (animated node properties).
    pub channels: usize,
    /// Its first and last key time, in seconds (both 0 with no keys).
    pub span: (f64, f64),
}

impl AnimationInfo {
    /// How messages name it: `` `walk` ``, or `#2` without a name.
    #[must_use]
    pub fn label(&self) -> String {
        match &self.name {
            Some(name) => format!("`{name}`"),
            None => format!("#{}", self.index),
        }
    }
}

/// A clip read from a file, with what the reader noticed.
#[derive(Clone, Debug)]
pub struct ReadClip {
    /// The motion.
    pub clip: Clip,
    /// Which animation of the file it is, for formats that hold several.
    pub animation: Option<AnimationInfo>,
    /// The file's animations, for formats that hold several (none for BVH and `.npz`).
    pub animations: Vec<AnimationInfo>,
    /// What the reader left out or changed, one line each.
    pub notes: Vec<String>,
}

/// Why a clip file could not be read. The readers' own errors are boxed: they carry the file
/// and where in it, and this travels in every `Result` of a clip.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReadError {
    #[cfg(feature = "bvh")]
    #[error("{0}")]
    Bvh(Box<BvhError>),
    #[cfg(feature = "npz")]
    #[error("{0}")]
    Npz(Box<NpzError>),
    #[cfg(feature = "gltf")]
    #[error("{0}")]
    Gltf(Box<GltfError>),
    #[cfg(feature = "fbx")]
    #[error("{0}")]
    Fbx(Box<FbxError>),
    #[cfg(all(feature = "npz", feature = "bvh"))]
    #[error("{}: cannot use it as the rest skeleton of {}: {source}", skeleton.display(), path.display())]
    SmplSkeleton {
        path: PathBuf,
        skeleton: PathBuf,
        source: Box<NpzError>,
    },
    #[error("{}: a rest skeleton applies to .npz (SMPL) clips only", path.display())]
    SkeletonNotNpz { path: PathBuf },
    #[error("{}: a BVH or .npz file holds one clip, not animation `{animation}`", path.display())]
    OneClip { path: PathBuf, animation: String },
    #[error("{}: unsupported clip format (expected a file ending in .{})", path.display(), CLIP_EXTENSIONS.join(", ."))]
    Unsupported { path: PathBuf },
    /// A folder of clips could not be listed.
    #[error("{}: {source}", dir.display())]
    Folder {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("no clip files (.{}) in {}", CLIP_EXTENSIONS.join(", ."), dir.display())]
    NoClips { dir: PathBuf },
    #[error(transparent)]
    Times(#[from] TimesError),
}

macro_rules! boxed_from {
    ($($feature:literal, $variant:ident, $error:ty;)*) => {$(
        #[cfg(feature = $feature)]
        impl From<$error> for ReadError {
            fn from(e: $error) -> ReadError {
                ReadError::$variant(Box::new(e))
            }
        }
    )*};
}

boxed_from! {
    "bvh", Bvh, BvhError;
    "npz", Npz, NpzError;
    "gltf", Gltf, GltfError;
    "fbx", Fbx, FbxError;
}

/// The format of a clip file, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    #[cfg(feature = "bvh")]
    Bvh,
    #[cfg(feature = "npz")]
    Npz,
    #[cfg(feature = "gltf")]
    Gltf,
    #[cfg(feature = "fbx")]
    Fbx,
}

fn format(path: &Path) -> Result<Format, ReadError> {
    Ok(match super::extension(path).as_str() {
        #[cfg(feature = "bvh")]
        "bvh" => Format::Bvh,
        #[cfg(feature = "npz")]
        "npz" => Format::Npz,
        #[cfg(feature = "gltf")]
        "glb" | "gltf" => Format::Gltf,
        #[cfg(feature = "fbx")]
        "fbx" => Format::Fbx,
        _ => {
            return Err(ReadError::Unsupported {
                path: path.to_path_buf(),
            })
        }
    })
}

/// Whether this build reads clips from files like `path` (by its extension).
#[must_use]
fn is_clip_file(path: &Path) -> bool {
    format(path).is_ok()
}

/// Reads the clip at `path` (the animation `options` names, for glTF and FBX, at the times of
/// its times file).
pub fn read_clip(path: impl AsRef<Path>, options: &ReadOptions) -> Result<ReadClip, ReadError> {
    let mut read = read_file(path.as_ref(), options)?;
    if let Some(times) = &options.times {
        read.clip = at_times_of(read.clip, times)?;
    }
    Ok(read)
}

/// [`read_clip`] on the file's own timeline.
fn read_file(path: &Path, options: &ReadOptions) -> Result<ReadClip, ReadError> {
    let format = format(path)?;
    #[cfg(feature = "npz")]
    let npz = format == Format::Npz;
    #[cfg(not(feature = "npz"))]
    let npz = false;
    if options.skeleton.is_some() && !npz {
        return Err(ReadError::SkeletonNotNpz {
            path: path.to_path_buf(),
        });
    }
    match format {
        #[cfg(feature = "bvh")]
        Format::Bvh => one_clip(path, options, || Ok(bvh::read(path)?)),
        #[cfg(feature = "npz")]
        Format::Npz => one_clip(path, options, || {
            read_npz(path, options.skeleton.as_deref())
        }),
        #[cfg(feature = "gltf")]
        Format::Gltf => {
            let file = GltfFile::open(path)?;
            let index = match &options.animation {
                Some(name) => Some(file.find_animation(name)?),
                None => None,
            };
            Ok(file.clip(index)?)
        }
        #[cfg(feature = "fbx")]
        Format::Fbx => Ok(fbx::read_clip(path, options.animation.as_deref())?),
    }
}

/// The clip of a format that holds one (BVH, `.npz`), which no animation name can pick.
#[cfg(any(feature = "bvh", feature = "npz"))]
fn one_clip(
    path: &Path,
    options: &ReadOptions,
    read: impl FnOnce() -> Result<Clip, ReadError>,
) -> Result<ReadClip, ReadError> {
    if let Some(animation) = &options.animation {
        return Err(ReadError::OneClip {
            path: path.to_path_buf(),
            animation: animation.clone(),
        });
    }
    Ok(ReadClip {
        clip: read()?,
        animation: None,
        animations: Vec::new(),
        notes: Vec::new(),
    })
}

/// The clip files (those [`CLIP_EXTENSIONS`] name) of each folder of `dirs`, sorted; a folder
/// without one is an error, since a dataset that silently lost a folder trains on less.
pub fn clip_files(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, ReadError> {
    let mut files = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|source| ReadError::Folder {
            dir: dir.clone(),
            source,
        })?;
        let before = files.len();
        files.extend(
            entries
                .flatten()
                .map(|entry| entry.path())
                .filter(|path| is_clip_file(path)),
        );
        if files.len() == before {
            return Err(ReadError::NoClips { dir: dir.clone() });
        }
    }
    files.sort();
    Ok(files)
}

/// Every animation of the file at `path` as a clip (one for a BVH or `.npz` file), each at
/// the times of `options`' times file.
pub fn read_every_clip(
    path: impl AsRef<Path>,
    options: &ReadOptions,
) -> Result<Vec<ReadClip>, ReadError> {
    let path = path.as_ref();
    let clips = every_clip(path, options)?;
    let Some(times) = &options.times else {
        return Ok(clips);
    };
    clips
        .into_iter()
        .map(|mut read| {
            read.clip = at_times_of(read.clip, times)?;
            Ok(read)
        })
        .collect()
}

/// [`read_every_clip`] on the file's own timelines.
fn every_clip(path: &Path, options: &ReadOptions) -> Result<Vec<ReadClip>, ReadError> {
    match format(path)? {
        #[cfg(feature = "gltf")]
        Format::Gltf => {
            let file = GltfFile::open(path)?;
            if file.animation_count() == 0 {
                return Ok(vec![file.clip(None)?]);
            }
            let animations = file.animations()?;
            let clips = (0..file.animation_count())
                .map(|i| file.clip_among(Some(i), animations.clone()))
                .collect::<Result<Vec<_>, _>>();
            Ok(clips?)
        }
        #[cfg(feature = "fbx")]
        Format::Fbx => Ok(fbx::read_every_clip(path)?),
        #[allow(unreachable_patterns)]
        _ => Ok(vec![read_file(path, options)?]),
    }
}

#[cfg(feature = "npz")]
fn read_npz(path: &Path, skeleton: Option<&Path>) -> Result<Clip, ReadError> {
    let motion = npz::AmassMotion::read(path)?;
    #[cfg(feature = "bvh")]
    let rest = match skeleton {
        None => None,
        Some(file) => {
            let rest = bvh::read(file)?;
            let smpl = motion
                .layout
                .skeleton_from(rest.skeleton())
                .map_err(|source| ReadError::SmplSkeleton {
                    path: path.to_path_buf(),
                    skeleton: file.to_path_buf(),
                    source: Box::new(source),
                })?;
            Some(smpl)
        }
    };
    #[cfg(not(feature = "bvh"))]
    let rest = {
        let _ = skeleton;
        None
    };
    motion.to_clip(rest.as_ref()).map_err(|source| {
        ReadError::from(NpzError::Motion {
            file: path.display().to_string(),
            source: Box::new(source),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(feature = "bvh")]
    fn folders_list_their_clip_files_sorted_and_an_empty_one_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["b_002.BVH", "a_010.bvh", "c_001.glb", "notes.txt"] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        let files = clip_files(&[dir.path().to_path_buf()]).unwrap();
        let names: Vec<_> = files.iter().map(|p| p.file_name().unwrap()).collect();
        assert_eq!(names, ["a_010.bvh", "b_002.BVH", "c_001.glb"]);
        let empty = tempfile::tempdir().unwrap();
        let err = clip_files(&[empty.path().to_path_buf()]).unwrap_err();
        assert!(
            err.to_string().starts_with("no clip files (.bvh, "),
            "{err}"
        );
    }
}
