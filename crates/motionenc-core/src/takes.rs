//! A clip library split into training and validation clips by take, the one split that
//! training and evaluation share: a clip whose file name ends in a take number divisible by
//! 10 (`..._010.bvh`, `..._020.bvh`) is a validation clip, so no frame of a validation take is
//! ever seen in training. Every motion and style of the Bandai-Namco set has takes numbered
//! from 1, so each keeps about a tenth of its takes out.
//!
//! A folder whose names carry no take numbers (CMU, Mixamo, a researcher's own clips) is split
//! by training alone, by a fraction of its files (`motionenc_train::data::held_out_fraction`).
//!
//! ```
//! use std::path::Path;
//! use motionenc_core::takes::is_validation;
//!
//! let clip = Path::new("data/dataset-2_walk_normal_010.bvh");
//! assert!(is_validation(clip));
//! assert!(!is_validation(Path::new("dataset-2_walk_normal_011.bvh")));
//! ```

use std::path::Path;
#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
use std::path::PathBuf;

use thiserror::Error;

#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
use crate::formats::{is_clip_file, CLIP_EXTENSIONS};

/// Why the clips of a folder could not be listed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TakesError {
    #[error("{path}: {source}")]
    ReadDir {
        path: String,
        source: std::io::Error,
    },
    #[error("no clip files (.{}) in {dir}", clip_extensions())]
    NoClips { dir: String },
}

fn clip_extensions() -> String {
    #[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
    return CLIP_EXTENSIONS.join(", .");
    #[cfg(not(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx")))]
    return String::new();
}

/// The take number at the end of a file stem (`dataset-2_walk_normal_010` -> 10).
#[must_use]
pub(crate) fn take_number(path: &Path) -> Option<u32> {
    let stem = path.file_stem()?.to_str()?;
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    stem[stem.len() - digits..].parse().ok()
}

/// Whether a clip belongs to the validation part.
#[must_use]
pub fn is_validation(path: &Path) -> bool {
    take_number(path).is_some_and(|n| n % 10 == 0)
}

#[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
/// Every clip file (BVH, glTF, FBX, ...) directly in the folders, sorted (the order fixes a
/// training run); a folder without one is an error.
pub fn clip_files(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, TakesError> {
    let mut files = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|source| TakesError::ReadDir {
            path: dir.display().to_string(),
            source,
        })?;
        let before = files.len();
        for entry in entries.flatten() {
            let path = entry.path();
            if is_clip_file(&path) {
                files.push(path);
            }
        }
        if files.len() == before {
            return Err(TakesError::NoClips {
                dir: dir.display().to_string(),
            });
        }
    }
    files.sort();
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_numbers_split_every_tenth_take() {
        let p = Path::new("x/dataset-2_walk_normal_010.bvh");
        assert_eq!(take_number(p), Some(10));
        assert!(is_validation(p));
        assert!(!is_validation(Path::new("dataset-2_walk_normal_011.bvh")));
        assert!(!is_validation(Path::new("clip.bvh")));
        assert_eq!(take_number(Path::new("take7.bvh")), Some(7));
    }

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
