//! Training data: folders of BVH clips turned into body features, split into a training and a
//! validation part, and cut into the windows the generators learn from.
//!
//! The split is by take, the one `motionenc eval` scores on too
//! ([`Protocol::is_validation`]): no frame of a validation take is ever seen in training.
//! Whole styles can be held out besides ([`Selection::valid_styles`]): the dataset-1 subset
//! has one or two takes per motion and style, so it is split by style, and its held-out
//! clips are motion styles never seen.
//!
//! Clips of any other skeleton or naming are split either by a folder of validation clips of
//! their own ([`Selection::valid_dirs`]) or by a fraction of the files chosen by a hash of
//! their names ([`Selection::valid_fraction`], [`held_out_fraction`]).
//! [`Selection::describe_split`] says in one line which rule a run used.
//!
//! Training clips can be doubled by their left/right mirror images ([`crate::augment`]).
//!
//! The generators learn from windows of several lengths, one per gap between their keys
//! (10 to 60 frames), each starting every `stride` frames (10, as in the paper, whose windows
//! were all 30 frames), after an optional subsampling that keeps every `subsample`-th frame
//! (the paper subsampled 5x for long-term motion).

use std::path::{Path, PathBuf};

use motionenc_core::formats::clip_files;
use motionenc_core::formats::{read_clip, ReadError, ReadOptions};
use motionenc_core::model::Protocol;
use motionenc_core::model::{BodyLayout, ModelError};
use motionenc_core::Axis;
use motionenc_core::{Clip, Timeline};
use rayon::prelude::*;
use thiserror::Error;

/// Why the training data could not be loaded.
#[derive(Debug, Error)]
pub enum DataError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Layout(#[from] ModelError),
    #[error(
        "no validation clips (no take number divisible by 10, no held-out style) among {0} \
         clips: give a folder of validation clips (`--valid DIR`) or a fraction of the clips \
         to hold out (`--valid-fraction 0.2`)"
    )]
    NoValidation(usize),
    #[error("validation fraction {0}: must be above 0 and below 1")]
    Fraction(f64),
    #[error("cannot mirror the clips: {0}")]
    Mirror(#[from] crate::augment::MirrorError),
}

/// Which clips are read, which are held out, and how the training part is augmented.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Selection {
    /// Use only the first N clips of the sorted list (tests and quick runs).
    pub limit: Option<usize>,
    /// Styles held out for validation besides every tenth take: a clip whose name's
    /// second-to-last field is one of them (`dataset-1_bow_sad_001` has style `sad`).
    pub valid_styles: Vec<String>,
    /// Add every training clip's left/right mirror image.
    pub mirror: bool,
    /// How many times each folder's training clips are used, one count per folder in order
    /// (missing counts are 1): a small set of motion unlike a large one's would otherwise
    /// hardly count. Validation clips are used once.
    pub repeat: Vec<usize>,
    /// Folders of validation clips: when given, every clip of the training folders trains
    /// and these validate (no clip is split off by name).
    pub valid_dirs: Vec<PathBuf>,
    /// Hold out this fraction of the clips (0 to 1), chosen by a hash of their file names
    /// and `split_seed`, instead of the Bandai take rule: for folders whose names carry no
    /// take numbers. Ignored with `valid_dirs`.
    pub valid_fraction: Option<f64>,
    /// The seed of `valid_fraction`'s choice.
    pub split_seed: u64,
}

impl Selection {
    /// The rule that splits the clips into training and validation clips, in one line.
    #[must_use]
    pub fn describe_split(&self) -> String {
        if !self.valid_dirs.is_empty() {
            let dirs: Vec<String> = self
                .valid_dirs
                .iter()
                .map(|d| d.display().to_string())
                .collect();
            return format!("validation: the clips of {}", dirs.join(", "));
        }
        if let Some(f) = self.valid_fraction {
            return format!(
                "validation: {:.0}% of the clips, chosen by a hash of their file names (seed {})",
                f * 100.0,
                self.split_seed
            );
        }
        let mut rule = "validation: takes numbered ..0 (Bandai names)".to_string();
        if !self.valid_styles.is_empty() {
            rule += &format!(" and the styles {}", self.valid_styles.join(", "));
        }
        rule
    }
}

/// How clips become training samples.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Windowing {
    /// Frames per window of the paper's reconstruction (what `eval` scores by default).
    pub window: usize,
    /// Frames between the two keys of the generators' windows (windows of gap + 1 frames).
    pub gaps: Vec<usize>,
    /// Frames between window starts.
    pub stride: usize,
    /// Keep every `subsample`-th frame (1 keeps all).
    pub subsample: usize,
}

impl Default for Windowing {
    fn default() -> Self {
        Windowing {
            window: 30,
            gaps: vec![10, 20, 30, 45, 60],
            stride: 10,
            subsample: 1,
        }
    }
}

/// One clip's features.
#[derive(Clone, Debug)]
pub struct ClipFeatures {
    /// Where the clip came from.
    pub path: PathBuf,
    /// The clip itself (after subsampling).
    pub clip: Clip,
    /// Body features, `frames * body_dims`, frame-major.
    pub body: Vec<f32>,
}

impl ClipFeatures {
    /// Number of frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.clip.frames()
    }
}

/// Training and validation clips sharing one body layout.
#[derive(Clone, Debug)]
pub struct Dataset {
    pub layout: BodyLayout,
    pub windowing: Windowing,
    pub train: Vec<ClipFeatures>,
    pub valid: Vec<ClipFeatures>,
}

/// Keeps every `k`-th frame of a clip (the timeline keeps the kept frames' own times).
#[must_use]
pub fn subsample(clip: &Clip, k: usize) -> Clip {
    if k <= 1 {
        return clip.clone();
    }
    let keep: Vec<usize> = (0..clip.frames()).step_by(k).collect();
    let times: Vec<f64> = keep.iter().map(|&f| clip.timeline().time(f)).collect();
    let timeline = match clip.timeline().step() {
        Some(step) => Timeline::uniform(times[0], step * k as f64, keep.len()),
        None => Timeline::variable(times),
    }
    .expect("subsampled times of a valid timeline stay increasing");
    let rotations = keep
        .iter()
        .flat_map(|&f| clip.rotations(f).iter().copied())
        .collect();
    let translations = keep
        .iter()
        .flat_map(|&f| clip.translations(f).iter().copied())
        .collect();
    Clip::new(clip.skeleton().clone(), timeline, rotations, translations)
        .expect("frames of a valid clip stay valid")
}

/// A clip with the file it came from.
pub type NamedClip = (PathBuf, Clip);

/// Reads (in parallel) and subsamples the clips of the folders, split into training and
/// validation clips by the selection's rule ([`Selection::describe_split`]).
pub fn read_split(
    dirs: &[PathBuf],
    windowing: &Windowing,
    selection: &Selection,
) -> Result<(Vec<NamedClip>, Vec<NamedClip>), DataError> {
    if let Some(f) = selection.valid_fraction {
        let within = f > 0.0 && f < 1.0;
        if !within {
            return Err(DataError::Fraction(f));
        }
    }
    // Each file with its folder's repeat count.
    let mut files = Vec::new();
    for (i, dir) in dirs.iter().enumerate() {
        let count = selection.repeat.get(i).copied().unwrap_or(1);
        files.extend(
            clip_files(std::slice::from_ref(dir))?
                .into_iter()
                .map(|p| (p, count)),
        );
    }
    files.sort();
    if let Some(n) = selection.limit {
        files.truncate(n);
    }
    let read = |files: &[(PathBuf, usize)]| -> Result<Vec<(NamedClip, usize)>, DataError> {
        files
            .par_iter()
            .map(|(p, count)| {
                read_clip(p, &ReadOptions::default()).map(|read| {
                    (
                        (p.clone(), subsample(&read.clip, windowing.subsample)),
                        *count,
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(DataError::from)
    };
    let (valid, train): (Vec<_>, Vec<_>) = if selection.valid_dirs.is_empty() {
        let paths: Vec<&PathBuf> = files.iter().map(|(p, _)| p).collect();
        let held = match selection.valid_fraction {
            Some(f) => held_out_fraction(&paths, f, selection.split_seed),
            None => paths
                .iter()
                .map(|p| is_held_out(p, &selection.valid_styles))
                .collect(),
        };
        let clips = read(&files)?;
        let (valid, train): (Vec<_>, Vec<_>) =
            clips.into_iter().zip(held).partition(|(_, held)| *held);
        (
            valid.into_iter().map(|(c, _)| c).collect(),
            train.into_iter().map(|(c, _)| c).collect(),
        )
    } else {
        let valid: Vec<(PathBuf, usize)> = clip_files(&selection.valid_dirs)?
            .into_iter()
            .map(|p| (p, 1))
            .collect();
        (read(&valid)?, read(&files)?)
    };
    if valid.is_empty() {
        return Err(DataError::NoValidation(train.len()));
    }
    let train = train
        .into_iter()
        .flat_map(|(clip, count)| std::iter::repeat_n(clip, count))
        .collect();
    Ok((train, valid.into_iter().map(|(clip, _)| clip).collect()))
}

/// The training clips, followed by their mirror images if the selection asks for them (named
/// `<stem>-mirrored.bvh`).
fn mirrored(mut train: Vec<NamedClip>, selection: &Selection) -> Result<Vec<NamedClip>, DataError> {
    if !selection.mirror || train.is_empty() {
        return Ok(train);
    }
    let refs: Vec<&Clip> = train.iter().map(|(_, c)| c).collect();
    let mirror = crate::augment::Mirror::new(&refs, Axis::Y)?;
    let images: Vec<NamedClip> = train
        .par_iter()
        .map(|(path, clip)| {
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
            (
                path.with_file_name(format!("{stem}-mirrored.bvh")),
                mirror.apply(clip),
            )
        })
        .collect();
    train.extend(images);
    Ok(train)
}

impl Dataset {
    /// Reads every BVH file of the folders (in parallel), builds the body layout from the
    /// training clips, and extracts the features.
    pub fn load(
        dirs: &[PathBuf],
        windowing: Windowing,
        selection: &Selection,
    ) -> Result<Dataset, DataError> {
        let (train, valid) = read_split(dirs, &windowing, selection)?;
        let refs: Vec<&Clip> = train.iter().map(|(_, c)| c).collect();
        let layout = BodyLayout::for_clips(&refs, Axis::Y)?;
        Dataset::with_layout(layout, windowing, mirrored(train, selection)?, valid)
    }

    /// Like [`load`](Self::load), with the body layout of an existing model.
    pub fn load_with_layout(
        dirs: &[PathBuf],
        layout: BodyLayout,
        windowing: Windowing,
        selection: &Selection,
    ) -> Result<Dataset, DataError> {
        let (train, valid) = read_split(dirs, &windowing, selection)?;
        Dataset::with_layout(layout, windowing, mirrored(train, selection)?, valid)
    }

    /// Features of clips under a given layout (every clip must have its skeleton).
    pub fn with_layout(
        layout: BodyLayout,
        windowing: Windowing,
        train: Vec<NamedClip>,
        valid: Vec<NamedClip>,
    ) -> Result<Dataset, DataError> {
        let features = |clips: Vec<NamedClip>| -> Result<Vec<ClipFeatures>, DataError> {
            clips
                .into_par_iter()
                .map(|(path, clip)| {
                    if !layout.matches(clip.skeleton()) {
                        return Err(DataError::Layout(ModelError::MixedSkeletons {
                            index: 0,
                            expected: layout.skeleton.describe(),
                            found: clip.skeleton().describe(),
                        }));
                    }
                    let (_, body) = layout.split_clip(&clip);
                    let body = body.into_iter().map(|v| v as f32).collect();
                    Ok(ClipFeatures { path, clip, body })
                })
                .collect()
        };
        Ok(Dataset {
            train: features(train)?,
            valid: features(valid)?,
            layout,
            windowing,
        })
    }

    /// Values per frame.
    #[must_use]
    pub fn dims(&self) -> usize {
        self.layout.body_dims()
    }

    /// Every training frame's features, frame-major.
    #[must_use]
    pub fn train_frames(&self) -> Vec<f32> {
        self.train
            .iter()
            .flat_map(|c| c.body.iter().copied())
            .collect()
    }

    /// Every validation frame's features, frame-major.
    #[must_use]
    pub fn valid_frames(&self) -> Vec<f32> {
        self.valid
            .iter()
            .flat_map(|c| c.body.iter().copied())
            .collect()
    }

    /// Per-dimension mean and standard deviation of the training frames (the standard
    /// deviation floored at 1e-3 so near-constant channels are not blown up).
    #[must_use]
    pub fn normalisation(&self) -> (Vec<f32>, Vec<f32>) {
        let d = self.dims();
        let mut sum = vec![0.0f64; d];
        let mut sq = vec![0.0f64; d];
        let mut n = 0usize;
        for c in &self.train {
            for row in c.body.chunks_exact(d) {
                for (k, &v) in row.iter().enumerate() {
                    sum[k] += f64::from(v);
                    sq[k] += f64::from(v) * f64::from(v);
                }
                n += 1;
            }
        }
        let n = n.max(1) as f64;
        let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
        let std = sum
            .iter()
            .zip(&sq)
            .map(|(s, q)| ((q / n - (s / n).powi(2)).max(0.0).sqrt().max(1e-3)) as f32)
            .collect();
        (mean, std)
    }
}

/// Start frames `(clip index, first frame)` of every full window of `frames` frames of the
/// clips, one every `stride` frames.
#[must_use]
pub fn windows(clips: &[ClipFeatures], frames: usize, stride: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, c) in clips.iter().enumerate() {
        let mut start = 0;
        while start + frames <= c.frames() {
            out.push((i, start));
            start += stride.max(1);
        }
    }
    out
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
    Protocol::is_validation(path) || style(path).is_some_and(|s| styles.iter().any(|v| v == s))
}

/// Which of `paths` are held out for validation when a folder is split by a fraction of its
/// files rather than by take: the `round(fraction * n)` files whose names hash lowest under
/// `seed` (at least one and at most `n - 1` when there are two files or more and `fraction`
/// is above 0). Only the file name counts, not its folder or its place in the list.
///
/// ```
/// use std::path::PathBuf;
/// use motionenc_train::data::held_out_fraction;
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
    fn a_repeated_folder_counts_its_training_clips_that_many_times() {
        let clip = motionenc_testdata::workspace_root()
            .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
        let temp: Vec<_> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
        let dirs: Vec<PathBuf> = temp.iter().map(|d| d.path().to_path_buf()).collect();
        // Folder 0: a training take and a validation take (number divisible by 10); folder 1:
        // one training take.
        for (dir, name) in [(0, "a_walk_001"), (0, "a_walk_010"), (1, "b_bow_001")] {
            std::fs::copy(&clip, dirs[dir].join(format!("{name}.bvh"))).unwrap();
        }
        let selection = Selection {
            repeat: vec![1, 3],
            ..Selection::default()
        };
        let (train, valid) = read_split(&dirs, &Windowing::default(), &selection).unwrap();
        let mut names: Vec<String> = train
            .iter()
            .map(|(p, _)| p.file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["a_walk_001", "b_bow_001", "b_bow_001", "b_bow_001"]);
        assert_eq!(valid.len(), 1);
    }

    /// Clips named without take numbers are refused by the default rule, with the two ways
    /// out named; a folder of validation clips, or a fraction of the files, splits them.
    #[test]
    fn clips_without_take_numbers_split_by_a_validation_folder_or_a_fraction() {
        let clip = motionenc_testdata::workspace_root().join("examples/data/cmu-131_01.bvh");
        let (data, valid_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        for name in ["131_01", "131_02", "131_03", "131_04"] {
            std::fs::copy(&clip, data.path().join(format!("{name}.bvh"))).unwrap();
        }
        std::fs::copy(&clip, valid_dir.path().join("held.bvh")).unwrap();
        let dirs = [data.path().to_path_buf()];
        let windowing = Windowing {
            subsample: 20,
            ..Windowing::default()
        };
        let err = read_split(&dirs, &windowing, &Selection::default()).unwrap_err();
        assert!(err.to_string().contains("--valid DIR"), "{err}");

        let by_folder = Selection {
            valid_dirs: vec![valid_dir.path().to_path_buf()],
            ..Selection::default()
        };
        let (train, valid) = read_split(&dirs, &windowing, &by_folder).unwrap();
        assert_eq!((train.len(), valid.len()), (4, 1));
        assert!(valid[0].0.ends_with("held.bvh"));
        assert!(by_folder
            .describe_split()
            .starts_with("validation: the clips of "));

        let by_fraction = Selection {
            valid_fraction: Some(0.25),
            split_seed: 3,
            ..Selection::default()
        };
        let (train, valid) = read_split(&dirs, &windowing, &by_fraction).unwrap();
        assert_eq!((train.len(), valid.len()), (3, 1));
        let (_, again) = read_split(&dirs, &windowing, &by_fraction).unwrap();
        assert_eq!(valid[0].0, again[0].0, "the same file every time");
        assert!(by_fraction.describe_split().contains("25% of the clips"));
        let wrong = Selection {
            valid_fraction: Some(1.0),
            ..Selection::default()
        };
        assert!(matches!(
            read_split(&dirs, &windowing, &wrong),
            Err(DataError::Fraction(_))
        ));
    }
}
