//! Poses from any `.mcurve` file at any time: what an engine calls every frame.
//!
//! [`Sampler`] opens a file once (from a path or its bytes; latent files of another model
//! through `Sampler::with_model`, feature `model`) and then writes every joint's local
//! rotation and translation at a time into the caller's [`LocalPose`], without allocating;
//! [`Sampler::clip`] and [`Sampler::frames`] decode a whole timeline. It is the one way to
//! decode a file, and samples the three kinds of file alike:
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
use crate::curve::ParamsError;
use crate::formats::mcurve::{self, Mcurve, McurveError};
use crate::formats::tracks::TrackFile;
use crate::formats::windows::WindowFile;
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

#[cfg(feature = "encode")]
pub(crate) use tracks::{reference_rotation, At, Controls, RotationCurve, TranslationCurve};
#[cfg(all(test, feature = "encode"))]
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
    /// The file cannot be read, or its bytes are not a `.mcurve` file (the message names it).
    #[error(transparent)]
    File(McurveError),
    #[error(transparent)]
    Format(#[from] McurveError),
    #[error("window {window}: {source}")]
    Window {
        window: usize,
        #[source]
        source: ParamsError,
    },
    #[error(transparent)]
    Piecewise(ParamsError),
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
    /// The poses sampled do not make a clip (decoding a whole timeline).
    #[error("decoded poses: {0}")]
    Clip(#[from] ClipError),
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
    /// Reads and opens a `.mcurve` file of any kind: tracks, windows, or latent windows of the
    /// embedded model (a file of another model opens through `Sampler::with_model`, feature `model`).
    pub fn open(path: impl AsRef<Path>) -> Result<Sampler, SamplerError> {
        Sampler::of_file(&mcurve::read(path.as_ref()).map_err(SamplerError::File)?)
    }

    /// Opens the bytes of a `.mcurve` file, as [`open`](Sampler::open) does.
    pub fn from_bytes(bytes: &[u8]) -> Result<Sampler, SamplerError> {
        Sampler::of_file(&mcurve::from_bytes(bytes)?)
    }

    /// Opens files whose latent windows decode through `model` (the one that made them:
    /// a file names its model, `model::model_id`, and any other is refused); other
    /// files open as they do without it.
    ///
    /// ```no_run
    /// use motionenc_core::{model::PoseModel, Sampler};
    /// let model = PoseModel::load("my-model.safetensors".as_ref())?;
    /// let sampler = Sampler::with_model(&model).open("walk.mcurve")?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[cfg(feature = "model")]
    #[must_use]
    pub fn with_model(model: &crate::model::PoseModel) -> WithModel<'_> {
        WithModel { model }
    }

    /// A sampler of error-bounded tracks (expanded once).
    pub(crate) fn of_tracks(file: &TrackFile) -> Sampler {
        Sampler {
            skeleton: file.skeleton.clone(),
            timeline: file.timeline.clone(),
            source: Source::Tracks(Tracks::new(file)),
        }
    }

    /// A sampler of a parsed file; latent windows must be of the embedded model.
    pub(crate) fn of_file(file: &Mcurve) -> Result<Sampler, SamplerError> {
        match file {
            Mcurve::Tracks(tracks) => Ok(Sampler::of_tracks(tracks)),
            Mcurve::Windows(windows) => Sampler::of_windows(windows),
        }
    }

    /// A sampler of fixed-shape windows; latent ones must be of the embedded model.
    pub(crate) fn of_windows(file: &WindowFile) -> Result<Sampler, SamplerError> {
        Ok(Sampler::windows(file, Windows::new(file)?))
    }

    /// A sampler of a parsed file, latent windows decoded by `model`.
    #[cfg(feature = "model")]
    pub(crate) fn of_file_with(
        file: &Mcurve,
        model: &crate::model::PoseModel,
    ) -> Result<Sampler, SamplerError> {
        match file {
            Mcurve::Tracks(tracks) => Ok(Sampler::of_tracks(tracks)),
            Mcurve::Windows(windows) => Ok(Sampler::windows(
                windows,
                Windows::with_model(windows, model)?,
            )),
        }
    }

    /// A sampler of joint-space `curves` of `layout` fitted at the times of `timeline` (no
    /// file: full precision).
    #[cfg(all(test, feature = "encode"))]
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

    fn windows(file: &WindowFile, windows: Windows) -> Sampler {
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

    /// The poses at the (file) times of `timeline`, in f64, one frame at a time for a writer
    /// that streams: track files are sampled as each frame is asked for (memory follows one
    /// pose, however long the timeline; the rotations as sampled, which [`clip`](Self::clip)
    /// normalises again in f64), window files decoded first, as `clip` does (latent codes as
    /// one batch).
    pub fn frames<'a>(&'a self, timeline: &'a Timeline) -> Result<Frames<'a>, ClipError> {
        Ok(Frames(match &self.source {
            Source::Tracks(_) => FramesOf::Tracks {
                sampler: self,
                timeline,
                pose: LocalPose::new(self.skeleton.len()),
            },
            Source::Windows(_) => FramesOf::Clip(self.clip(timeline)?),
        }))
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

/// Opens files with a given pose model ([`Sampler::with_model`]).
#[cfg(feature = "model")]
#[derive(Clone, Copy, Debug)]
pub struct WithModel<'m> {
    model: &'m crate::model::PoseModel,
}

#[cfg(feature = "model")]
impl WithModel<'_> {
    /// Reads and opens a `.mcurve` file of any kind, latent windows through the model.
    pub fn open(self, path: impl AsRef<Path>) -> Result<Sampler, SamplerError> {
        Sampler::of_file_with(
            &mcurve::read(path.as_ref()).map_err(SamplerError::File)?,
            self.model,
        )
    }

    /// Opens the bytes of a `.mcurve` file, latent windows through the model.
    pub fn from_bytes(self, bytes: &[u8]) -> Result<Sampler, SamplerError> {
        Sampler::of_file_with(&mcurve::from_bytes(bytes)?, self.model)
    }
}

/// The clip the bytes of a `.mcurve` file hold at the times of `timeline`, latent codes
/// through `model`.
#[cfg(feature = "encode")]
pub(crate) fn decode_bytes(
    bytes: &[u8],
    timeline: &Timeline,
    model: Option<&crate::model::PoseModel>,
) -> Result<Clip, SamplerError> {
    let sampler = match model {
        Some(model) => Sampler::with_model(model).from_bytes(bytes)?,
        None => Sampler::from_bytes(bytes)?,
    };
    Ok(sampler.clip(timeline)?)
}

/// The poses of a timeline, frame by frame ([`Sampler::frames`]).
#[derive(Debug)]
pub struct Frames<'a>(FramesOf<'a>);

#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per decoding; a box would only move the clip"
)]
enum FramesOf<'a> {
    Tracks {
        sampler: &'a Sampler,
        timeline: &'a Timeline,
        pose: LocalPose,
    },
    Clip(Clip),
}

impl Frames<'_> {
    /// Writes the rotations and translations of frame `f` of the timeline.
    ///
    /// # Panics
    /// If `f` is not a frame of the timeline, or the slices do not have one entry per joint.
    pub fn fill(&mut self, f: usize, rotations: &mut [DQuat], translations: &mut [DVec3]) {
        match &mut self.0 {
            FramesOf::Tracks {
                sampler,
                timeline,
                pose,
            } => {
                sampler.sample_at_file_time(timeline.time(f), pose);
                for (out, q) in rotations.iter_mut().zip(&pose.rotations) {
                    *out = q.as_dquat();
                }
                for (out, t) in translations.iter_mut().zip(&pose.translations) {
                    *out = t.as_dvec3();
                }
            }
            FramesOf::Clip(clip) => {
                rotations.copy_from_slice(clip.rotations(f));
                translations.copy_from_slice(clip.translations(f));
            }
        }
    }
}

/// Frame-major rotations and translations of `frames` poses of `joints` joints.
type Poses = (Vec<DQuat>, Vec<DVec3>);

#[cfg(all(test, feature = "encode", feature = "bvh"))]
mod tests {
    use super::*;

    /// Frame by frame are the poses of the whole clip: a track file's as sampled (which the
    /// clip only normalises in f64), a window file's to the bit.
    #[test]
    fn frames_are_the_clips_poses() {
        let data = motionenc_testdata::workspace_root().join("examples/data");
        let clip = crate::formats::bvh::read(data.join("m21-walk.bvh")).unwrap();
        let windows = crate::encode::windows::encode(&clip, &crate::encode::WindowsSpec::default())
            .unwrap()
            .bytes;
        let tracks = std::fs::read(data.join("m21-walk.mcurve")).unwrap();
        for (bytes, normalise) in [(tracks, true), (windows, false)] {
            let sampler = Sampler::from_bytes(&bytes).unwrap();
            let at = Timeline::uniform(0.1, 0.05, 40).unwrap();
            let whole = sampler.clip(&at).unwrap();
            let mut frames = sampler.frames(&at).unwrap();
            let n = sampler.skeleton().len();
            let (mut r, mut t) = (vec![DQuat::IDENTITY; n], vec![DVec3::ZERO; n]);
            for f in 0..at.len() {
                frames.fill(f, &mut r, &mut t);
                if normalise {
                    r.iter_mut().for_each(|q| *q = q.normalize());
                }
                assert_eq!(r, whole.rotations(f));
                assert_eq!(t, whole.translations(f));
            }
        }
    }
}
