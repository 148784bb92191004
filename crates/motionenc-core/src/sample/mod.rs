//! Poses from any `.mcurve` file at any time: what an engine calls every frame.
//!
//! [`Sampler`] opens a file once (from a path, bytes or a parsed [`Mcurve`]) and then writes
//! every joint's local rotation and translation at a time into the caller's [`LocalPose`],
//! without allocating. It samples the three kinds of file alike:
//! - error-bounded tracks (`motionenc encode`): control points expanded once into f32 rows
//!   and summed four channels at a time; the encoder checks its bound through this same code;
//! - the paper's fixed-shape windows in joint space: each window's curve, then 6D rotations;
//! - latent windows (feature `model`): the curve gives a latent code, which the pose VAE's
//!   decoder turns into a body pose, with scratch space kept in the [`LocalPose`].
//!
//! ```no_run
//! use motionenc_core::{LocalPose, Sampler};
//! let sampler = Sampler::open("walk.mcurve")?;
//! let mut pose = LocalPose::new(sampler.skeleton().len());
//! sampler.sample_into(0.5 * sampler.duration(), &mut pose);
//! # Ok::<(), motionenc_core::SamplerError>(())
//! ```

mod tracks;
mod windows;

use std::path::Path;

use glam::{DQuat, DVec3, Quat, Vec3};
use thiserror::Error;

use crate::clip::{Clip, ClipError};
use crate::curve::{ParamsError, PiecewiseError};
use crate::formats::mcurve::{self, CurveFile, Mcurve, McurveError, McurveFileError};
use crate::formats::tracks::TrackFile;
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

#[cfg(feature = "encode")]
pub(crate) use tracks::{reference_rotation, At, Controls, RotationCurve, TranslationCurve};
pub use windows::curves;
#[cfg(feature = "encode")]
pub(crate) use windows::with_inversion;

use tracks::Tracks;
use windows::Windows;

/// Every joint's local rotation and translation, f32 for engines (with the sampler's
/// scratch space, so that sampling never allocates after the first call; poses compare by
/// their rotations and translations only).
#[derive(Clone, Debug)]
pub struct LocalPose {
    pub rotations: Vec<Quat>,
    pub translations: Vec<Vec3>,
    scratch: Scratch,
}

impl LocalPose {
    /// A pose of `joints` identity rotations and zero translations.
    #[must_use]
    pub fn new(joints: usize) -> LocalPose {
        LocalPose {
            rotations: vec![Quat::IDENTITY; joints],
            translations: vec![Vec3::ZERO; joints],
            scratch: Scratch::default(),
        }
    }
}

impl PartialEq for LocalPose {
    fn eq(&self, other: &LocalPose) -> bool {
        self.rotations == other.rotations && self.translations == other.translations
    }
}

/// Working space of one pose, grown on the first call and reused after.
#[derive(Clone, Debug, Default)]
struct Scratch {
    /// Track files: the sums of every group's rows.
    sums: Vec<f32>,
    /// Window files: the curve's value and the pose in f64.
    windows: windows::Scratch,
}

/// Why a file cannot be sampled.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SamplerError {
    #[error(transparent)]
    File(#[from] McurveFileError),
    #[error(transparent)]
    Format(#[from] McurveError),
    #[error("window {window}: {source}")]
    Window {
        window: usize,
        #[source]
        source: ParamsError,
    },
    #[error(transparent)]
    Piecewise(#[from] PiecewiseError),
    #[error("the curves are latent codes of model `{model}`, not of the embedded one")]
    Latent { model: String },
    #[error("the curves are latent codes of model `{file}`, but the model given is `{given}`")]
    WrongModel { file: String, given: String },
    #[cfg(feature = "model")]
    #[error("the embedded model cannot be read: {0}")]
    Model(#[source] &'static crate::model::ModelError),
    #[error("the file holds {file} values per frame, the model needs {model}")]
    LatentDims { file: usize, model: usize },
    #[error(
        "the curves are latent codes of a pose model: sampling them needs motionenc-core's \
         `model` feature"
    )]
    NeedsModel,
}

/// Samples a `.mcurve` file at any time.
#[derive(Clone, Debug)]
pub struct Sampler {
    skeleton: Skeleton,
    timeline: Timeline,
    source: Source,
}

#[derive(Clone, Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per open file; a box would cost every sample an indirection"
)]
enum Source {
    Tracks(Tracks),
    Windows(Windows),
}

impl Sampler {
    /// A sampler of error-bounded tracks (expanded once).
    #[must_use]
    pub fn new(file: &TrackFile) -> Sampler {
        Sampler {
            skeleton: file.skeleton.clone(),
            timeline: file.timeline.clone(),
            source: Source::Tracks(Tracks::new(file)),
        }
    }

    /// Reads and opens a `.mcurve` file of any kind (latent files with the embedded model).
    pub fn open(path: impl AsRef<Path>) -> Result<Sampler, SamplerError> {
        Sampler::from_mcurve(&mcurve::read(path.as_ref())?)
    }

    /// Opens the bytes of a `.mcurve` file, as [`open`](Sampler::open) does.
    pub fn from_bytes(bytes: &[u8]) -> Result<Sampler, SamplerError> {
        Sampler::from_mcurve(&mcurve::from_bytes(bytes)?)
    }

    /// Opens a parsed file: tracks, or windows (see [`from_windows`](Sampler::from_windows)).
    pub fn from_mcurve(file: &Mcurve) -> Result<Sampler, SamplerError> {
        match file {
            Mcurve::Tracks(tracks) => Ok(Sampler::new(tracks)),
            Mcurve::Windows(windows) => Sampler::from_windows(windows),
        }
    }

    /// A sampler of fixed-shape windows; latent ones must have been made with the embedded
    /// model (else `with_model`, feature `model`).
    pub fn from_windows(file: &CurveFile) -> Result<Sampler, SamplerError> {
        Ok(Sampler::of_windows(file, Windows::new(file)?))
    }

    /// A sampler of fixed-shape windows whose latent codes are decoded by `model`, identified
    /// by `model_id` ([`crate::model::model_id`] of its file); joint-space windows ignore it.
    #[cfg(feature = "model")]
    pub fn with_model(
        file: &CurveFile,
        model: &crate::model::PoseModel,
        model_id: &str,
    ) -> Result<Sampler, SamplerError> {
        Ok(Sampler::of_windows(
            file,
            Windows::with_model(file, model, model_id)?,
        ))
    }

    /// A sampler of joint-space `curves` of `layout` fitted at the times of `timeline` (no
    /// file: full precision).
    #[cfg(feature = "encode")]
    pub(crate) fn of_curves(
        layout: crate::features::FeatureLayout,
        curves: crate::curve::Piecewise,
        timeline: Timeline,
    ) -> Sampler {
        Sampler {
            skeleton: layout.skeleton.clone(),
            timeline,
            source: Source::Windows(Windows::joint(curves, layout)),
        }
    }

    fn of_windows(file: &CurveFile, windows: Windows) -> Sampler {
        Sampler {
            skeleton: file.layout.skeleton.clone(),
            timeline: file.timeline.clone(),
            source: Source::Windows(windows),
        }
    }

    /// The joint hierarchy the poses are for.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The timestamps of the clip that was encoded.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// Seconds from the first frame to the last.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.timeline.duration()
    }

    /// The pose at `t` seconds from the first frame (clamped to the clip), written into
    /// `pose` (which must have one entry per joint).
    ///
    /// # Panics
    /// If `pose` was not made for this skeleton (`LocalPose::new(sampler.skeleton().len())`).
    #[inline]
    pub fn sample_into(&self, t: f64, pose: &mut LocalPose) {
        self.sample_at_file_time(self.timeline.time(0) + t, pose);
    }

    /// The pose at file time `t` (the timeline's own clock, which may not start at 0).
    #[inline]
    pub fn sample_at_file_time(&self, t: f64, pose: &mut LocalPose) {
        match &self.source {
            Source::Tracks(tracks) => tracks.sample(&self.timeline, t, pose),
            Source::Windows(windows) => {
                let scratch = &mut pose.scratch.windows;
                windows.sample(t, scratch);
                let (rotations, translations) = scratch.pose();
                for (out, q) in pose.rotations.iter_mut().zip(rotations) {
                    *out = q.as_quat();
                }
                for (out, p) in pose.translations.iter_mut().zip(translations) {
                    *out = p.as_vec3();
                }
            }
        }
    }

    /// The clip sampled at the (file) times of `timeline`, in f64 (window files are sampled
    /// in f64 throughout, latent codes decoded as one batch).
    pub fn clip(&self, timeline: &Timeline) -> Result<Clip, ClipError> {
        let (rotations, translations) = match &self.source {
            Source::Tracks(_) => {
                let joints = self.skeleton.len();
                let mut pose = LocalPose::new(joints);
                let mut rotations = Vec::with_capacity(timeline.len() * joints);
                let mut translations = Vec::with_capacity(timeline.len() * joints);
                for i in 0..timeline.len() {
                    self.sample_at_file_time(timeline.time(i), &mut pose);
                    rotations.extend(pose.rotations.iter().map(|q| q.as_dquat()));
                    translations.extend(pose.translations.iter().map(|t| t.as_dvec3()));
                }
                (rotations, translations)
            }
            Source::Windows(windows) => windows.poses(timeline),
        };
        Clip::new(
            self.skeleton.clone(),
            timeline.clone(),
            rotations,
            translations,
        )
    }
}

/// Frame-major rotations and translations of `frames` poses of `joints` joints.
type Poses = (Vec<DQuat>, Vec<DVec3>);
