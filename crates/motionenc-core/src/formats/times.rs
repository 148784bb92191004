//! Times files: the true capture times of a clip's frames, one timestamp (seconds) per
//! line, for clips captured at their own, uneven times.

use std::path::Path;

use thiserror::Error;

use crate::clip::Clip;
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

impl Timeline {
    /// Reads a times file: one timestamp (seconds) per line, strictly increasing; blank lines
    /// and `#` comments are skipped. Errors name the file and the line.
    pub fn read(path: impl AsRef<Path>) -> Result<Timeline, TimesError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| TimesError::Unreadable {
            file: file.clone(),
            source,
        })?;
        let times = parse_times(&text, &file)?;
        Timeline::variable(times).map_err(|source| TimesError::Timeline { file, source })
    }
}

/// `clip` with its frames at the times of the times file at `path` instead of its own.
pub(crate) fn at_times_of(clip: Clip, path: &Path) -> Result<Clip, TimesError> {
    let timeline = Timeline::read(path)?;
    if timeline.len() != clip.frames() {
        return Err(TimesError::WrongCount {
            file: path.display().to_string(),
            times: timeline.len(),
            frames: clip.frames(),
        });
    }
    Ok(clip.retimed(timeline))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_files_name_the_bad_line() {
        let times = parse_times("0\n0.04\n0.07\n0.12\n", "walk.times").unwrap();
        assert_eq!(times, [0.0, 0.04, 0.07, 0.12]);
        let err = parse_times("0\n0.04\n0.04\n", "walk.times").unwrap_err();
        assert_eq!(
            err.to_string(),
            "walk.times:3: timestamp 0.04 is not after the previous one (0.04); times must increase strictly"
        );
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
        let missing = Timeline::read("/nonexistent/t.txt").unwrap_err();
        let text = missing.to_string();
        assert!(text.starts_with("/nonexistent/t.txt: "), "{text}");
        // The cause is the reader's own error, for a caller that asks what went wrong.
        let io = std::error::Error::source(&missing)
            .and_then(|e| e.downcast_ref::<std::io::Error>())
            .expect("an io::Error source");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn a_clip_takes_the_times_of_a_file_with_one_per_frame() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        let hips = crate::Joint {
            name: "hips".into(),
            parent: None,
            offset: glam::DVec3::ZERO,
            channels: Vec::new(),
            end_site: None,
        };
        let skeleton = crate::Skeleton::new(vec![hips]).unwrap();
        let clip = |frames| {
            Clip::new(
                skeleton.clone(),
                Timeline::uniform(0.0, 1.0 / 30.0, frames).unwrap(),
                vec![glam::DQuat::IDENTITY; frames],
                vec![glam::DVec3::ZERO; frames],
            )
            .unwrap()
        };
        std::fs::write(&path, "0\n0.03\n0.07\n").unwrap();
        let moved = at_times_of(clip(3), &path).unwrap();
        assert_eq!(moved.timeline().times(), [0.0, 0.03, 0.07]);
        let err = at_times_of(clip(5), &path).unwrap_err().to_string();
        assert!(
            err.ends_with("t.txt: 3 timestamps for a clip of 5 frames (one per frame is needed)"),
            "{err}"
        );
    }
}
