//! Irregularly sampled input: clips whose frames were captured at their own timestamps
//! (given in a times file, one per line) and clips thinned at random to study how the curve
//! fits cope with uneven sampling.

use std::path::Path;

use thiserror::Error;

use crate::clip::{Clip, ClipError};
use crate::timeline::{Timeline, TimelineError};

/// What is wrong with a times file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TimesError {
    #[error("{file}: {source}")]
    Unreadable {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: `{text}` is not a timestamp in seconds")]
    NotANumber {
        file: String,
        line: usize,
        text: String,
    },
    #[error("{file}:{line}: timestamp {time} is not finite")]
    NotFinite {
        file: String,
        line: usize,
        time: f64,
    },
    #[error("{file}:{line}: timestamp {time} is not after the previous one ({previous}); times must increase strictly")]
    NotIncreasing {
        file: String,
        line: usize,
        time: f64,
        previous: f64,
    },
    #[error("{file}: {source}")]
    Timeline { file: String, source: TimelineError },
    #[error("{file}: no timestamps")]
    Empty { file: String },
    #[error("{file}: {times} timestamps for a clip of {frames} frames (one per frame is needed)")]
    WrongCount {
        file: String,
        times: usize,
        frames: usize,
    },
}

/// Parses one timestamp (seconds) per line; blank lines and `#` comments are skipped.
pub(crate) fn parse_times(text: &str, file: &str) -> Result<Vec<f64>, TimesError> {
    let mut times: Vec<f64> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let time: f64 = content.parse().map_err(|_| TimesError::NotANumber {
            file: file.to_string(),
            line,
            text: content.chars().take(40).collect(),
        })?;
        if !time.is_finite() {
            return Err(TimesError::NotFinite {
                file: file.to_string(),
                line,
                time,
            });
        }
        if let Some(&previous) = times.last() {
            if time <= previous {
                return Err(TimesError::NotIncreasing {
                    file: file.to_string(),
                    line,
                    time,
                    previous,
                });
            }
        }
        times.push(time);
    }
    if times.is_empty() {
        return Err(TimesError::Empty {
            file: file.to_string(),
        });
    }
    Ok(times)
}

/// Reads a times file: one timestamp (seconds) per line, strictly increasing; blank lines
/// and `#` comments are skipped. Errors name the file and the line.
pub fn read_times(path: &Path) -> Result<Vec<f64>, TimesError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TimesError::Unreadable {
        file: file.clone(),
        source,
    })?;
    parse_times(&text, &file)
}

/// `clip` with its frames at `times` instead of its own timeline.
pub fn with_times(clip: &Clip, times: Vec<f64>, file: &str) -> Result<Clip, TimesError> {
    if times.len() != clip.frames() {
        return Err(TimesError::WrongCount {
            file: file.to_string(),
            times: times.len(),
            frames: clip.frames(),
        });
    }
    let timeline = Timeline::variable(times).map_err(|source| TimesError::Timeline {
        file: file.to_string(),
        source,
    })?;
    let clip = Clip::new(
        clip.skeleton().clone(),
        timeline,
        clip.all_rotations().to_vec(),
        clip.all_translations().to_vec(),
    );
    Ok(clip.expect("a valid clip stays valid on new times"))
}

/// What stops frames from being dropped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub(crate) enum DropFramesError {
    #[error("the fraction of frames to drop must be in [0, 1), got {0}")]
    BadFraction(f64),
    #[error(transparent)]
    Timeline(#[from] TimelineError),
    #[error(transparent)]
    Clip(#[from] ClipError),
}

/// The frames (sorted indices into `frames`) that remain after dropping `fraction` of them
/// at random, always keeping the first and the last so the clip's span is unchanged.
/// `round(fraction * (frames - 2))` interior frames go; the same `seed` drops the same ones.
pub(crate) fn drop_frames(
    frames: usize,
    fraction: f64,
    seed: u64,
) -> Result<Vec<usize>, DropFramesError> {
    if !(0.0..1.0).contains(&fraction) {
        return Err(DropFramesError::BadFraction(fraction));
    }
    if frames <= 2 {
        return Ok((0..frames).collect());
    }
    let mut interior: Vec<usize> = (1..frames - 1).collect();
    let dropped = (fraction * interior.len() as f64).round() as usize;
    fastrand::Rng::with_seed(seed).shuffle(&mut interior);
    let mut kept = interior.split_off(dropped);
    kept.push(0);
    kept.push(frames - 1);
    kept.sort_unstable();
    Ok(kept)
}

/// The frames `kept` of `clip` (sorted indices), at their original timestamps.
pub(crate) fn keep_frames(clip: &Clip, kept: &[usize]) -> Result<Clip, DropFramesError> {
    let joints = clip.skeleton().len();
    let mut rotations = Vec::with_capacity(kept.len() * joints);
    let mut translations = Vec::with_capacity(kept.len() * joints);
    for &f in kept {
        rotations.extend_from_slice(clip.rotations(f));
        translations.extend_from_slice(clip.translations(f));
    }
    let times = kept.iter().map(|&f| clip.timeline().time(f)).collect();
    Ok(Clip::new(
        clip.skeleton().clone(),
        Timeline::variable(times)?,
        rotations,
        translations,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Times files and dropped frames, as the module docs promise.
    #[test]
    fn times_parse_and_frames_drop_as_documented() {
        let times = parse_times("0\n0.04\n0.07\n0.12\n", "walk.times").unwrap();
        assert_eq!(times, [0.0, 0.04, 0.07, 0.12]);
        let err = parse_times("0\n0.04\n0.04\n", "walk.times").unwrap_err();
        assert_eq!(
            err.to_string(),
            "walk.times:3: timestamp 0.04 is not after the previous one (0.04); times must increase strictly"
        );
        // Dropping 30% of the 100 interior frames keeps the first and last frames, and the same
        // seed drops the same ones.
        let kept = drop_frames(102, 0.3, 7).unwrap();
        assert_eq!(kept.len(), 72);
        assert_eq!((kept[0], kept[71]), (0, 101));
        assert_eq!(kept, drop_frames(102, 0.3, 7).unwrap());
    }

    #[test]
    fn times_files_name_the_bad_line() {
        assert_eq!(
            parse_times("# captured by a phone\n0.0\n\n0.033 # late\n0.07\n", "t").unwrap(),
            [0.0, 0.033, 0.07]
        );
        let err = |text: &str| parse_times(text, "t.txt").unwrap_err().to_string();
        assert_eq!(
            err("0\nabc\n"),
            "t.txt:2: `abc` is not a timestamp in seconds"
        );
        assert_eq!(err("0\n1\n0.5\n"), "t.txt:3: timestamp 0.5 is not after the previous one (1); times must increase strictly");
        assert_eq!(err("0\ninf\n"), "t.txt:2: timestamp inf is not finite");
        assert_eq!(err("\n# nothing\n"), "t.txt: no timestamps");
        let missing = read_times(Path::new("/nonexistent/t.txt")).unwrap_err();
        let text = missing.to_string();
        assert!(text.starts_with("/nonexistent/t.txt: "), "{text}");
        // The cause is the reader's own error, for a caller that asks what went wrong.
        let io = std::error::Error::source(&missing)
            .and_then(|e| e.downcast_ref::<std::io::Error>())
            .expect("an io::Error source");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn dropping_keeps_the_ends_and_the_seed_decides() {
        let a = drop_frames(301, 0.3, 1).unwrap();
        // 299 interior frames, round(0.3 * 299) = 90 of them dropped.
        assert_eq!(a.len(), 211);
        assert_eq!((a[0], *a.last().unwrap()), (0, 300));
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(a, drop_frames(301, 0.3, 1).unwrap());
        assert_ne!(a, drop_frames(301, 0.3, 2).unwrap());
        assert_eq!(
            drop_frames(10, 0.0, 5).unwrap(),
            (0..10).collect::<Vec<_>>()
        );
        assert_eq!(drop_frames(2, 0.9, 5).unwrap(), [0, 1]);
        assert!(drop_frames(10, 1.0, 5).is_err());
        assert!(drop_frames(10, -0.1, 5).is_err());
        assert!(drop_frames(10, f64::NAN, 5).is_err());
    }

    #[cfg(feature = "npz")] // on the SMPL skeleton
    #[test]
    fn kept_frames_stay_at_their_times() {
        use crate::formats::smpl::SmplLayout;
        use glam::{DQuat, DVec3};

        let skeleton = SmplLayout::Body.rest_skeleton();
        let frames = 30;
        let offsets: Vec<DVec3> = skeleton.joints().iter().map(|j| j.offset).collect();
        let rotations = (0..frames * 22)
            .map(|i| DQuat::from_rotation_x(i as f64 * 0.001))
            .collect();
        let translations = (0..frames).flat_map(|_| offsets.clone()).collect();
        let clip = Clip::new(
            skeleton,
            Timeline::uniform(0.0, 1.0 / 30.0, frames).unwrap(),
            rotations,
            translations,
        )
        .unwrap();
        let kept = drop_frames(frames, 0.5, 3).unwrap();
        let thin = keep_frames(&clip, &kept).unwrap();
        assert_eq!(thin.frames(), kept.len());
        for (i, &f) in kept.iter().enumerate() {
            assert_eq!(thin.timeline().time(i), clip.timeline().time(f));
            let same = thin.rotations(i).iter().zip(clip.rotations(f));
            assert!(same.into_iter().all(|(a, b)| a.abs_diff_eq(*b, 1e-15)));
        }
        let times: Vec<f64> = (0..frames).map(|i| (i * i) as f64 * 0.001).collect();
        let moved = with_times(&clip, times.clone(), "t").unwrap();
        assert_eq!(moved.timeline().times(), times);
        let err = with_times(&clip, times[..5].to_vec(), "t").unwrap_err();
        assert_eq!(
            err.to_string(),
            "t: 5 timestamps for a clip of 30 frames (one per frame is needed)"
        );
    }
}
