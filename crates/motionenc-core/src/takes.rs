//! A clip library split into training and validation clips by take, the one split that
//! training and evaluation share: a clip whose file name ends in a take number divisible by
//! 10 (`..._010.bvh`, `..._020.bvh`) is a validation clip, so no frame of a validation take is
//! ever seen in training. Every motion and style of the Bandai-Namco set has takes numbered
//! from 1, so each keeps about a tenth of its takes out.
//!
//! A folder whose names carry no take numbers (CMU, Mixamo, a researcher's own clips) is split
//! by [`held_out_fraction`] instead: a fixed share of its files, chosen by a hash of each
//! file's name and a seed, the same on every machine and in every order the files are listed.
//!
//! ```
//! use std::path::Path;
//! use motionenc_core::takes::{is_validation, take_number};
//!
//! let clip = Path::new("data/dataset-2_walk_normal_010.bvh");
//! assert_eq!(take_number(clip), Some(10));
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
pub fn take_number(path: &Path) -> Option<u32> {
    let stem = path.file_stem()?.to_str()?;
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    stem[stem.len() - digits..].parse().ok()
}

/// Whether a clip belongs to the validation part.
#[must_use]
pub fn is_validation(path: &Path) -> bool {
    take_number(path).is_some_and(|n| n % 10 == 0)
}

/// The style field of a Bandai-style file stem (`dataset-1_bow_sad_001` -> `sad`).
#[must_use]
pub fn style(path: &Path) -> Option<&str> {
    let fields: Vec<&str> = path.file_stem()?.to_str()?.split('_').collect();
    (fields.len() >= 3).then(|| fields[fields.len() - 2])
}

/// Whether a clip is held out of training: a validation take, or one of `styles`.
#[must_use]
pub fn is_held_out(path: &Path, styles: &[String]) -> bool {
    is_validation(path) || style(path).is_some_and(|s| styles.iter().any(|v| v == s))
}

/// Which of `paths` are held out for validation when a folder is split by a fraction of its
/// files rather than by take: the `round(fraction * n)` files whose names hash lowest under
/// `seed` (at least one and at most `n - 1` when there are two files or more and `fraction`
/// is above 0). Only the file name counts, not its folder or its place in the list.
///
/// ```
/// use std::path::PathBuf;
/// use motionenc_core::takes::held_out_fraction;
///
/// let files: Vec<PathBuf> = (1..=10).map(|i| PathBuf::from(format!("131_{i:02}.bvh"))).collect();
/// let held = held_out_fraction(&files, 0.2, 0);
/// assert_eq!(held.iter().filter(|&&h| h).count(), 2);
/// assert_eq!(held, held_out_fraction(&files, 0.2, 0));
/// ```
#[must_use]
pub fn held_out_fraction(paths: &[impl AsRef<Path>], fraction: f64, seed: u64) -> Vec<bool> {
    let n = paths.len();
    let mut held = vec![false; n];
    if n < 2 || fraction.is_nan() || fraction <= 0.0 {
        return held;
    }
    let count = ((fraction * n as f64).round() as usize).clamp(1, n - 1);
    let mut order: Vec<(u64, usize)> = paths
        .iter()
        .enumerate()
        .map(|(i, p)| (name_hash(p.as_ref(), seed), i))
        .collect();
    order.sort_unstable();
    for &(_, i) in &order[..count] {
        held[i] = true;
    }
    held
}

/// FNV-1a of a file name's bytes, mixed with a seed (splitmix64's finaliser): stable across
/// platforms and releases, unlike `std`'s hasher.
fn name_hash(path: &Path, seed: u64) -> u64 {
    let name = path
        .file_name()
        .map_or_else(Default::default, |n| n.to_string_lossy());
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in name.as_bytes() {
        h = (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = h ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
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
    fn whole_styles_can_be_held_out() {
        let sad = ["sad".to_string()];
        assert!(is_held_out(Path::new("dataset-1_bow_sad_001.bvh"), &sad));
        assert!(!is_held_out(Path::new("dataset-1_bow_proud_001.bvh"), &sad));
        assert!(is_held_out(Path::new("dataset-1_bow_proud_010.bvh"), &sad));
        assert_eq!(
            style(Path::new("d/dataset-1_walk-back_not-confident_001.bvh")),
            Some("not-confident")
        );
    }

    #[test]
    fn a_fraction_holds_out_the_same_files_whatever_their_order_or_folder() {
        let files: Vec<String> = (1..=20).map(|i| format!("cmu/131_{i:02}.bvh")).collect();
        let held = held_out_fraction(&files, 0.25, 7);
        assert_eq!(held.iter().filter(|&&h| h).count(), 5);
        let moved: Vec<String> = files
            .iter()
            .rev()
            .map(|f| f.replace("cmu/", "elsewhere/"))
            .collect();
        let mut again = held_out_fraction(&moved, 0.25, 7);
        again.reverse();
        assert_eq!(held, again);
        // Another seed, another choice; a tiny folder still keeps one of each.
        assert_ne!(held, held_out_fraction(&files, 0.25, 8));
        assert_eq!(
            held_out_fraction(&files[..2], 0.01, 0)
                .iter()
                .filter(|&&h| h)
                .count(),
            1
        );
        assert_eq!(
            held_out_fraction(&files[..2], 0.99, 0)
                .iter()
                .filter(|&&h| h)
                .count(),
            1
        );
        assert!(!held_out_fraction(&files[..1], 0.5, 0)[0]);
        assert!(held_out_fraction(&files, 0.0, 0).iter().all(|&h| !h));
    }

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
