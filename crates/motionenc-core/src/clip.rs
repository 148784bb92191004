//! A motion clip: a skeleton plus, for every frame at its own timestamp, each joint's local
//! rotation and translation. This is the in-memory model every format reads into and writes
//! from.
//!
//! A joint's local translation is its rest offset unless the joint has position channels, in
//! which case the channels REPLACE the offset (as BVH exporters mean them; adding the two
//! would double every bone of a file like Bandai-Namco's).

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

/// What is wrong with the parts of a clip.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ClipError {
    #[error("expected {expected} {what} ({frames} frames x {joints} joints), got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
        frames: usize,
        joints: usize,
    },
    #[error("frame {frame}, joint `{joint}`: {what} is not finite")]
    NotFinite {
        frame: usize,
        joint: String,
        what: &'static str,
    },
}

/// One pose: every joint's local rotation and translation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub rotations: Vec<DQuat>,
    pub translations: Vec<DVec3>,
}

/// A skeleton animated over a timeline. Rotations and translations are stored frame-major:
/// joint `j` of frame `f` is at index `f * joints + j`.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    skeleton: Skeleton,
    timeline: Timeline,
    rotations: Vec<DQuat>,
    translations: Vec<DVec3>,
}

impl Clip {
    /// Builds a clip, checking that there is one finite rotation and translation per joint
    /// and frame. Rotations are normalised.
    pub fn new(
        skeleton: Skeleton,
        timeline: Timeline,
        mut rotations: Vec<DQuat>,
        translations: Vec<DVec3>,
    ) -> Result<Clip, ClipError> {
        let (frames, joints) = (timeline.len(), skeleton.len());
        let expected = frames * joints;
        for (what, got) in [
            ("rotations", rotations.len()),
            ("translations", translations.len()),
        ] {
            if got != expected {
                return Err(ClipError::WrongLength {
                    what,
                    expected,
                    got,
                    frames,
                    joints,
                });
            }
        }
        for (i, (q, t)) in rotations.iter_mut().zip(&translations).enumerate() {
            let bad = if !q.is_finite() || q.length_squared() == 0.0 {
                Some("rotation")
            } else if !t.is_finite() {
                Some("translation")
            } else {
                None
            };
            if let Some(what) = bad {
                return Err(ClipError::NotFinite {
                    frame: i / joints,
                    joint: skeleton.joints()[i % joints].name.clone(),
                    what,
                });
            }
            *q = q.normalize();
        }
        Ok(Clip {
            skeleton,
            timeline,
            rotations,
            translations,
        })
    }

    /// The joint hierarchy.
    #[must_use]
    #[inline]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// When each frame was captured.
    #[must_use]
    #[inline]
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// Number of frames.
    #[must_use]
    #[inline]
    pub fn frames(&self) -> usize {
        self.timeline.len()
    }

    /// Local rotations of every joint in `frame`.
    #[must_use]
    #[inline]
    pub fn rotations(&self, frame: usize) -> &[DQuat] {
        let j = self.skeleton.len();
        &self.rotations[frame * j..(frame + 1) * j]
    }

    /// Local translations of every joint in `frame`.
    #[must_use]
    #[inline]
    pub fn translations(&self, frame: usize) -> &[DVec3] {
        let j = self.skeleton.len();
        &self.translations[frame * j..(frame + 1) * j]
    }

    /// All rotations, frame-major.
    #[must_use]
    pub fn all_rotations(&self) -> &[DQuat] {
        &self.rotations
    }

    /// All translations, frame-major.
    #[must_use]
    pub fn all_translations(&self) -> &[DVec3] {
        &self.translations
    }

    /// The pose of `frame`.
    #[must_use]
    pub fn pose(&self, frame: usize) -> Pose {
        Pose {
            rotations: self.rotations(frame).to_vec(),
            translations: self.translations(frame).to_vec(),
        }
    }

    /// The pose at time `t` by slerp of rotations and lerp of translations between the two
    /// neighbouring frames (clamped to the clip's span).
    #[must_use]
    pub fn pose_at(&self, t: f64) -> Pose {
        let (i, f) = self.timeline.locate(t);
        if self.frames() == 1 || f == 0.0 {
            return self.pose(i);
        }
        let (r0, r1) = (self.rotations(i), self.rotations(i + 1));
        let (t0, t1) = (self.translations(i), self.translations(i + 1));
        Pose {
            rotations: r0.iter().zip(r1).map(|(a, b)| a.slerp(*b, f)).collect(),
            translations: t0.iter().zip(t1).map(|(a, b)| a.lerp(*b, f)).collect(),
        }
    }

    /// The same frames at the times of `timeline` (one time per frame): a clip re-timed
    /// without copying its poses.
    #[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
    pub(crate) fn retimed(mut self, timeline: Timeline) -> Clip {
        assert_eq!(timeline.len(), self.frames(), "one time per frame");
        self.timeline = timeline;
        self
    }

    /// This clip at the times of `timeline`, by slerp/lerp between neighbouring frames.
    #[must_use]
    pub fn resample_slerp(&self, timeline: Timeline) -> Clip {
        let mut rotations = Vec::with_capacity(timeline.len() * self.skeleton.len());
        let mut translations = Vec::with_capacity(rotations.capacity());
        for i in 0..timeline.len() {
            let pose = self.pose_at(timeline.time(i));
            rotations.extend(pose.rotations);
            translations.extend(pose.translations);
        }
        Clip {
            skeleton: self.skeleton.clone(),
            timeline,
            rotations,
            translations,
        }
    }

    /// This clip at the times of `timeline` through Catmull-Rom cubics between neighbouring
    /// frames: through every frame exactly, with continuous velocity. Rotations are
    /// interpolated component-wise after aligning the four frames' signs, then normalised.
    #[must_use]
    pub fn resample_smooth(&self, timeline: Timeline) -> Clip {
        let n = self.skeleton.len();
        let last = self.frames() - 1;
        let mut rotations = Vec::with_capacity(timeline.len() * n);
        let mut translations = Vec::with_capacity(rotations.capacity());
        for k in 0..timeline.len() {
            let (i, f) = self.timeline.locate(timeline.time(k));
            let frames = [i.saturating_sub(1), i, (i + 1).min(last), (i + 2).min(last)];
            let (f2, f3) = (f * f, f * f * f);
            let w = [
                0.5 * (-f3 + 2.0 * f2 - f),
                0.5 * (3.0 * f3 - 5.0 * f2 + 2.0),
                0.5 * (-3.0 * f3 + 4.0 * f2 + f),
                0.5 * (f3 - f2),
            ];
            for j in 0..n {
                let at = |m: usize| frames[m] * n + j;
                let pivot = self.rotations[at(1)];
                let mut q = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                let mut t = DVec3::ZERO;
                for (m, &w) in w.iter().enumerate() {
                    let r = self.rotations[at(m)];
                    let r = if r.dot(pivot) < 0.0 { -r } else { r };
                    q += r * w;
                    t += self.translations[at(m)] * w;
                }
                rotations.push(if q.length_squared() > 0.0 {
                    q.normalize()
                } else {
                    pivot
                });
                translations.push(t);
            }
        }
        Clip {
            skeleton: self.skeleton.clone(),
            timeline,
            rotations,
            translations,
        }
    }

    /// A clip of the frames `range` of this one, keeping their timestamps.
    #[must_use]
    pub fn slice(&self, range: std::ops::Range<usize>) -> Clip {
        let j = self.skeleton.len();
        let times: Vec<f64> = range.clone().map(|i| self.timeline.time(i)).collect();
        let timeline = match &self.timeline {
            Timeline::Uniform { step, .. } => Timeline::Uniform {
                start: times[0],
                step: *step,
                len: times.len(),
            },
            Timeline::Variable(_) => Timeline::Variable(times),
        };
        Clip {
            skeleton: self.skeleton.clone(),
            timeline,
            rotations: self.rotations[range.start * j..range.end * j].to_vec(),
            translations: self.translations[range.start * j..range.end * j].to_vec(),
        }
    }
}
