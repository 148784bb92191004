//! When a clip's frames were captured: evenly (a frame rate) or at explicit, strictly
//! increasing timestamps (variable frame rate is a first-class case, not an afterthought).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What is wrong with a list of timestamps.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TimelineError {
    #[error("no frames")]
    Empty,
    #[error("timestamp {index} is not finite")]
    NotFinite { index: usize },
    #[error("timestamps must increase strictly: frame {index} is at {time} s, after {previous} s")]
    NotIncreasing {
        index: usize,
        time: f64,
        previous: f64,
    },
    #[error("frame time must be a positive finite number of seconds, got {0}")]
    BadStep(f64),
}

/// The timestamps of a clip's frames, in seconds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Timeline {
    /// `len` frames at `start + i * step`.
    Uniform { start: f64, step: f64, len: usize },
    /// Explicit, strictly increasing times.
    Variable(Vec<f64>),
}

impl Timeline {
    /// `len` frames every `step` seconds from `start`.
    pub fn uniform(start: f64, step: f64, len: usize) -> Result<Timeline, TimelineError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(TimelineError::BadStep(step));
        }
        if !start.is_finite() {
            return Err(TimelineError::NotFinite { index: 0 });
        }
        if len == 0 {
            return Err(TimelineError::Empty);
        }
        Ok(Timeline::Uniform { start, step, len })
    }

    /// Frames at explicit times, which must be finite and strictly increasing.
    pub fn variable(times: Vec<f64>) -> Result<Timeline, TimelineError> {
        if times.is_empty() {
            return Err(TimelineError::Empty);
        }
        for (index, &time) in times.iter().enumerate() {
            if !time.is_finite() {
                return Err(TimelineError::NotFinite { index });
            }
            if index > 0 && time <= times[index - 1] {
                return Err(TimelineError::NotIncreasing {
                    index,
                    time,
                    previous: times[index - 1],
                });
            }
        }
        Ok(Timeline::Variable(times))
    }

    /// `floor(duration * fps) + 1` frames at `fps` from `start`: the frames a resample to
    /// `fps` of a clip spanning `[start, start + duration]` produces.
    pub fn at_rate(start: f64, duration: f64, fps: f64) -> Result<Timeline, TimelineError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(TimelineError::BadStep(1.0 / fps));
        }
        // A hair of slack so that 3.0 s at 30 fps gives 91 frames, not 90 from rounding.
        let len = (duration * fps + 1e-9).floor() as usize + 1;
        Timeline::uniform(start, 1.0 / fps, len)
    }

    /// Number of frames.
    #[must_use]
    #[inline]
    pub fn len(&self) -> usize {
        match self {
            Timeline::Uniform { len, .. } => *len,
            Timeline::Variable(t) => t.len(),
        }
    }

    /// Always false: a timeline has at least one frame.
    #[must_use]
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The time of frame `i`.
    #[must_use]
    #[inline]
    pub fn time(&self, i: usize) -> f64 {
        match self {
            Timeline::Uniform { start, step, .. } => start + i as f64 * step,
            Timeline::Variable(t) => t[i],
        }
    }

    /// All timestamps.
    #[must_use]
    pub fn times(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.time(i)).collect()
    }

    /// First and last timestamp.
    #[must_use]
    pub fn span(&self) -> (f64, f64) {
        (self.time(0), self.time(self.len() - 1))
    }

    /// Last minus first timestamp.
    #[must_use]
    pub fn duration(&self) -> f64 {
        let (a, b) = self.span();
        b - a
    }

    /// The frame time when frames are evenly spaced.
    #[must_use]
    pub fn step(&self) -> Option<f64> {
        match self {
            Timeline::Uniform { step, .. } => Some(*step),
            Timeline::Variable(_) => None,
        }
    }

    /// Frames per second when frames are evenly spaced.
    #[must_use]
    pub fn fps(&self) -> Option<f64> {
        self.step().map(|s| 1.0 / s)
    }

    /// The frame time a BVH file must declare: the step when uniform, else the median gap
    /// (a single-frame variable timeline has none and gets 1/30 s).
    #[must_use]
    pub fn nominal_step(&self) -> f64 {
        match self {
            Timeline::Uniform { step, .. } => *step,
            Timeline::Variable(t) if t.len() > 1 => {
                let mut gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
                gaps.sort_by(f64::total_cmp);
                gaps[gaps.len() / 2]
            }
            Timeline::Variable(_) => 1.0 / 30.0,
        }
    }

    /// A uniform timeline over the same span, for formats that store one frame time: the
    /// grid the times lie on when they are a subset of one (frames dropped from a uniform
    /// clip; `true`), otherwise frames at about the median spacing, the first and last at the
    /// span's ends (`false`).
    #[must_use]
    pub fn uniform_cover(&self) -> (Timeline, bool) {
        let Timeline::Variable(times) = self else {
            return (self.clone(), true);
        };
        let (start, end) = self.span();
        if times.len() < 2 {
            return (self.clone(), true);
        }
        let gap = times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let on_grid = times.iter().all(|t| {
            let k = (t - start) / gap;
            (k - k.round()).abs() < 1e-4
        });
        if on_grid {
            let spans = ((end - start) / gap).round();
            let step = (end - start) / spans;
            let len = spans as usize + 1;
            return (Timeline::Uniform { start, step, len }, true);
        }
        let spans = ((end - start) / self.nominal_step()).round().max(1.0);
        let step = (end - start) / spans;
        (
            Timeline::Uniform {
                start,
                step,
                len: spans as usize + 1,
            },
            false,
        )
    }

    /// The index `i` with `time(i) <= t < time(i+1)` (clamped to the ends) and the fraction
    /// of the way from frame `i` to `i+1`, for interpolating between neighbouring frames.
    #[must_use]
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let n = self.len();
        if n == 1 || t <= self.time(0) {
            return (0, 0.0);
        }
        if t >= self.time(n - 1) {
            return (n - 2, 1.0);
        }
        let i = match self {
            Timeline::Uniform { start, step, .. } => {
                (((t - start) / step).floor() as usize).min(n - 2)
            }
            Timeline::Variable(times) => times.partition_point(|&x| x <= t) - 1,
        };
        let (a, b) = (self.time(i), self.time(i + 1));
        (i, ((t - a) / (b - a)).clamp(0.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_count_at_rate() {
        let t = Timeline::at_rate(0.0, 3.0, 30.0).unwrap();
        assert_eq!(t.len(), 91);
        let t = Timeline::at_rate(0.5, 89.0 / 30.0, 60.0).unwrap();
        assert_eq!(t.len(), 179);
        assert_eq!(t.time(0), 0.5);
    }

    #[test]
    fn rejects_bad_times() {
        assert!(matches!(
            Timeline::variable(vec![0.0, 0.1, 0.1]),
            Err(TimelineError::NotIncreasing { index: 2, .. })
        ));
        assert!(Timeline::variable(vec![0.0, f64::NAN]).is_err());
        assert!(Timeline::uniform(0.0, 0.0, 3).is_err());
        assert!(Timeline::uniform(0.0, -1.0, 3).is_err());
        assert!(Timeline::uniform(0.0, f64::NAN, 3).is_err());
    }

    #[test]
    fn uniform_cover_finds_the_grid_of_dropped_frames() {
        let kept = Timeline::variable(vec![0.5, 0.6, 0.9, 1.0, 1.3]).unwrap();
        let (cover, on_grid) = kept.uniform_cover();
        assert!(on_grid);
        assert_eq!(cover.len(), 9);
        assert!((cover.time(8) - 1.3).abs() < 1e-12);
        let uneven = Timeline::variable(vec![0.0, 0.033, 0.07, 0.1]).unwrap();
        let (cover, on_grid) = uneven.uniform_cover();
        assert!(!on_grid);
        assert_eq!(cover.span(), (0.0, 0.1));
    }

    #[test]
    fn locate_uniform_and_variable() {
        let u = Timeline::uniform(0.0, 0.5, 5).unwrap();
        assert_eq!(u.locate(0.75), (1, 0.5));
        assert_eq!(u.locate(-1.0), (0, 0.0));
        assert_eq!(u.locate(10.0), (3, 1.0));
        let v = Timeline::variable(vec![0.0, 0.1, 0.4, 1.0]).unwrap();
        let (i, f) = v.locate(0.25);
        assert_eq!(i, 1);
        assert!((f - 0.5).abs() < 1e-12);
        assert!((v.nominal_step() - 0.3).abs() < 1e-12);
    }
}
