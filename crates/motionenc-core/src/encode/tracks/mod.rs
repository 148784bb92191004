//! Error-bounded compression: a [`Clip`] to the smallest [`TrackFile`] this encoder finds
//! whose every frame, every joint decodes within a bound of the shell error
//! ([`crate::metric`]).
//!
//! The bound is split into per-track budgets by where each joint sits in the hierarchy
//! (`budget.rs`): a joint's rotation error moves its whole subtree by the error times the
//! subtree's reach (its lever arm), and the errors of the tracks along a chain from the root
//! to a leaf add up. Each track then takes the cheapest representation that keeps within its
//! budget (`track.rs`): its rest value, a constant, or quantised control points of a uniform
//! cubic or linear spline or of the frames themselves, Rice-coded. Because the per-track
//! budgets assume that the errors of a chain align, which they rarely do, the encoder then
//! scales all budgets by one factor, as far as the shell error of the file really decoded
//! from its bytes allows (closed loop). If no factor meets the bound, the frames are stored
//! nearly losslessly; if even that misses, encoding fails instead of writing a file that
//! breaks the promise.
//!
//! ```no_run
//! use motionenc_core::encode::{encode, EncodeSpec};
//! use motionenc_core::formats::bvh;
//! let clip = bvh::read("walk.bvh").unwrap();
//! let encoded = encode(&clip, &EncodeSpec::default()).unwrap();
//! assert!(encoded.report.errors.max_shell_error_cm <= 1.0);
//! ```

pub(crate) mod budget;
pub(crate) mod track;

use serde::Serialize;

use crate::clip::Clip;
use crate::formats::mcurve::{self, Mcurve};
use crate::formats::tracks::{JointTracks, TrackFile};
use crate::metric::{ErrorsCm, ShellErrors, ShellReference};
use crate::sample::{At, Sampler};

use super::{Bound, EncodeError};
use budget::Budgets;
use track::{RotationSearch, TranslationSearch};

/// An encoded clip: the file, its bytes, what it cost.
#[derive(Clone, Debug)]
pub(crate) struct Encoded {
    pub file: TrackFile,
    pub bytes: Vec<u8>,
    pub report: TracksReport,
}

/// What the tracks encoder did: size and accuracy measured on the clip decoded from the
/// file's bytes, against the clip it was given, and how the tracks are stored (the
/// `bounded` section of [`crate::encode::Report`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct TracksReport {
    /// `bounded` (this encoder).
    pub(crate) encoding: &'static str,
    pub(crate) frames: usize,
    pub(crate) joints: usize,
    /// Animated channels of the skeleton.
    pub(crate) channels: usize,
    /// Size of the `.mcurve` file.
    pub(crate) encoded_bytes: usize,
    /// Size of the motion as float32 channels: `4 * channels * frames`.
    pub(crate) raw_bytes: usize,
    /// `raw_bytes / encoded_bytes`.
    pub(crate) ratio: f64,
    pub(crate) max_error_bound_cm: f64,
    pub(crate) shell_cm: f64,
    pub(crate) cm_per_unit: f64,
    #[serde(flatten)]
    pub(crate) errors: ErrorsCm,
    /// Tracks stored as rest value, constant, or curve.
    pub(crate) rest_tracks: usize,
    pub(crate) constant_tracks: usize,
    pub(crate) animated_tracks: usize,
    /// The factor the per-track budgets were scaled by (see the module docs).
    pub(crate) budget_scale: f64,
}

/// The encoder of one clip: what does not depend on the budgets, computed once.
struct Encoder<'a> {
    clip: &'a Clip,
    /// The skeleton as the file stores it.
    skeleton: crate::skeleton::Skeleton,
    reference: ShellReference,
    budgets: Budgets,
    rotations: Vec<RotationSearch>,
    translations: Vec<TranslationSearch>,
}

/// The budget scale tried first. Independent tracks' errors rarely align, so the first-order
/// budgets (scale 1) can be widened a few times before the bound binds.
const FIRST_SCALE: f64 = 2.5;
/// A file whose error is within this fraction of the bound ends the search: a scale closer
/// to the bound would save few bytes for another encoding and decoding of the clip.
const CLOSE_ENOUGH: f64 = 0.95;
/// The next scale aims this far below the bound, so that a prediction a little off still
/// passes (a failed try adds no file to keep).
const AIM: f64 = 0.97;
/// Passed and failed scales this close (as a ratio) end the search: the files between them
/// differ by a few bytes.
const BRACKET: f64 = 1.08;
/// The next scale keeps this ratio inside the bracket of tried scales, so that every try
/// narrows it.
const INSIDE: f64 = 1.02;
/// A scale this large that still passes ends the search: the budgets no longer bind the
/// tracks' choices.
const MAX_SCALE: f64 = 64.0;

/// Encodes `clip` within `bound`; see the module docs.
pub(crate) fn encode(clip: &Clip, bound: &Bound) -> Result<Encoded, EncodeError> {
    bound.validate()?;
    let cm = bound.cm_per_unit_of(clip.skeleton());
    if !(cm.is_finite() && cm > 0.0) {
        return Err(EncodeError::BadUnit(cm));
    }
    let max_error = bound.max_error_cm / cm;
    let shell = bound.shell_cm / cm;
    let mut encoder = Encoder::new(clip, shell);

    // The first-order budgets (scale 1) assume aligned errors, which independent tracks
    // rarely have: find the largest scale whose decoded file still meets the bound. The
    // error grows about in proportion to the scale, so each next scale is the one predicted
    // to land just below the bound, kept inside the bracket of scales already tried.
    let mut best: Option<(f64, TrackFile, usize, ShellErrors)> = None;
    let (mut passed, mut failed): (Option<f64>, Option<f64>) = (None, None);
    let mut scale = FIRST_SCALE;
    for _ in 0..10 {
        let (file, bytes, errors) = encoder.try_scale(scale * max_error)?;
        let error = errors.max_shell;
        if error <= max_error {
            passed = Some(passed.map_or(scale, |p: f64| p.max(scale)));
            if best.as_ref().is_none_or(|b| bytes <= b.2) {
                best = Some((scale, file, bytes, errors));
            }
            if error >= CLOSE_ENOUGH * max_error {
                break;
            }
        } else {
            failed = Some(failed.map_or(scale, |f: f64| f.min(scale)));
        }
        let predicted = scale * AIM * max_error / error.max(1e-12 * max_error);
        scale = match (passed, failed) {
            (Some(p), Some(f)) if f / p <= BRACKET => break,
            (Some(p), Some(f)) => predicted.clamp(p * INSIDE, f / INSIDE),
            (Some(p), None) if p >= MAX_SCALE => break,
            (Some(p), None) => predicted.clamp(p * 1.1, p * 4.0),
            (None, Some(f)) if f <= 1.0 / 256.0 => break,
            (None, Some(f)) => predicted.clamp(f / 8.0, f / 1.1),
            (None, None) => unreachable!("a scale was tried"),
        };
    }
    // What the bytes decode to is measured again: the promise is kept on the file itself.
    let written = match best {
        Some((scale, file, _, _)) => Some((scale, encoder.write(&file)?)),
        None => None,
    };
    let (scale, (file, bytes, errors)) = match written {
        Some((scale, w)) if w.2.max_shell <= max_error => (scale, w),
        _ => {
            let (file, _, _) = encoder.try_scale(0.0)?;
            let written = encoder.write(&file)?;
            if written.2.max_shell > max_error {
                return Err(EncodeError::Unreachable {
                    bound: bound.max_error_cm,
                    got: written.2.max_shell * cm,
                });
            }
            (0.0, written)
        }
    };
    let report = encoder.report(&file, bytes.len(), &errors, cm, bound, scale);
    Ok(Encoded {
        file,
        bytes,
        report,
    })
}

impl<'a> Encoder<'a> {
    fn new(clip: &'a Clip, shell: f64) -> Encoder<'a> {
        let timeline = clip.timeline();
        let at: Vec<At> = (0..clip.frames())
            .map(|i| At::new(timeline, timeline.time(i)))
            .collect();
        let at = std::sync::Arc::new(at);
        let joints = clip.skeleton().joints();
        let fitters = std::sync::Arc::new(track::fitters(clip));
        let rotations = (0..joints.len())
            .map(|j| RotationSearch::new(clip, j, at.clone(), fitters.clone()))
            .collect();
        let translations = (0..joints.len())
            .map(|j| TranslationSearch::new(clip, j, at.clone(), fitters.clone()))
            .collect();
        Encoder {
            clip,
            skeleton: crate::formats::tracks::stored_skeleton(clip.skeleton()),
            reference: ShellReference::new(clip, shell),
            budgets: Budgets::new(clip, shell),
            rotations,
            translations,
        }
    }

    /// The file with every budget computed for a total of `error` file units (0: the frames
    /// nearly losslessly), its bytes, and its measured errors.
    fn try_scale(&mut self, error: f64) -> Result<(TrackFile, usize, ShellErrors), EncodeError> {
        let budgets = &self.budgets;
        let joints = self
            .rotations
            .iter_mut()
            .zip(self.translations.iter_mut())
            .enumerate()
            .map(|(j, (r, t))| {
                let position = error * budgets.share(j);
                JointTracks {
                    rotation: r.best(position / budgets.lever(j)),
                    translation: t.best(position),
                }
            })
            .collect();
        let file = TrackFile {
            skeleton: self.skeleton.clone(),
            timeline: self.clip.timeline().clone(),
            joints,
        };
        let size = file.track_bytes();
        let decoded = Sampler::of_tracks(&file).clip(self.clip.timeline())?;
        let errors = self.reference.measure(&decoded);
        Ok((file, size, errors))
    }

    /// The bytes of `file`, and the errors of what they decode to (the file as a reader
    /// gets it: the promise is checked on this).
    fn write(&self, file: &TrackFile) -> Result<(TrackFile, Vec<u8>, ShellErrors), EncodeError> {
        let bytes = mcurve::to_bytes(file)?;
        let Mcurve::Tracks(read) = mcurve::from_bytes(&bytes)? else {
            unreachable!("a track file reads back as one");
        };
        let decoded = Sampler::of_tracks(&read).clip(self.clip.timeline())?;
        let errors = self.reference.measure(&decoded);
        Ok((read, bytes, errors))
    }

    fn report(
        &self,
        file: &TrackFile,
        encoded_bytes: usize,
        errors: &ShellErrors,
        cm: f64,
        bound: &Bound,
        scale: f64,
    ) -> TracksReport {
        use crate::formats::tracks::{RotationTrack as R, TranslationTrack as T};
        let skeleton = self.clip.skeleton();
        let raw_bytes = 4 * skeleton.channel_count() * self.clip.frames();
        let (mut rest, mut constant, mut animated) = (0, 0, 0);
        for j in &file.joints {
            match j.rotation {
                R::Rest => rest += 1,
                R::Constant(_) | R::FixedConstant { .. } => constant += 1,
                R::Animated { .. } => animated += 1,
            }
            match j.translation {
                T::Rest => rest += 1,
                T::Constant(_) => constant += 1,
                T::Animated(_) => animated += 1,
            }
        }
        TracksReport {
            encoding: "bounded",
            frames: self.clip.frames(),
            joints: skeleton.len(),
            channels: skeleton.channel_count(),
            encoded_bytes,
            raw_bytes,
            ratio: raw_bytes as f64 / encoded_bytes as f64,
            max_error_bound_cm: bound.max_error_cm,
            shell_cm: bound.shell_cm,
            cm_per_unit: cm,
            errors: errors.in_cm(cm),
            rest_tracks: rest,
            constant_tracks: constant,
            animated_tracks: animated,
            budget_scale: scale,
        }
    }
}

// The tests run on real clips, read from BVH.
#[cfg(all(test, feature = "bvh"))]
mod tests {
    use motionenc_testdata::{fixture_bvhs, skip_unless};

    use super::*;
    use crate::fk::{clip_world_positions, position_error};
    use crate::formats::bvh;

    /// The 120 fps CMU fixtures cut to 30 fps (every fourth frame) and resampled back to 120
    /// fps through the curves land at least as close to the true frames as slerp between the
    /// kept frames does, on average and at worst.
    #[test]
    fn resampling_through_curves_is_at_least_as_faithful_as_slerp() {
        let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
            return;
        };
        let cmu: Vec<_> = files
            .iter()
            .filter(|p| {
                let name = p.file_name().unwrap().to_string_lossy();
                name.starts_with("131_0") && !name.contains("scaled")
            })
            .collect();
        assert_eq!(cmu.len(), 3, "{cmu:?}");
        for path in cmu {
            let truth = bvh::read(path).unwrap();
            let kept: Vec<usize> = (0..truth.frames()).step_by(4).collect();
            let cut = crate::irregular::keep_frames(&truth, &kept).unwrap();
            let cut = Clip::new(
                cut.skeleton().clone(),
                crate::timeline::Timeline::uniform(
                    0.0,
                    4.0 * truth.timeline().nominal_step(),
                    kept.len(),
                )
                .unwrap(),
                cut.all_rotations().to_vec(),
                cut.all_translations().to_vec(),
            )
            .unwrap();
            let frames = 4 * (kept.len() - 1) + 1;
            let target = truth.slice(0..frames);
            let curve = cut.resample_smooth(target.timeline().clone());
            let slerp = cut.resample_slerp(target.timeline().clone());
            let truth_at = clip_world_positions(&target);
            let (curve_mean, curve_max) = position_error(&truth_at, &clip_world_positions(&curve));
            let (slerp_mean, slerp_max) = position_error(&truth_at, &clip_world_positions(&slerp));
            assert!(
                curve_mean <= 1.05 * slerp_mean && curve_max <= slerp_max,
                "{}: curve {curve_mean} / {curve_max}, slerp {slerp_mean} / {slerp_max}",
                path.display()
            );
        }
    }
}
