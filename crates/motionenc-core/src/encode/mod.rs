//! One way to encode a clip: [`encode`] turns a [`Clip`] into the bytes of a `.mcurve` file as
//! an [`EncodeSpec`] asks, and says what it cost in one [`Report`].
//!
//! The spec's [`Bound`] is the promise. By default a clip becomes error-bounded tracks
//! whose every frame and joint decodes within it. A spec may ask for the
//! paper's fixed-shape windows instead ([`WindowsSpec`], [`EncodeSpec::windows`]), in joint space or
//! in the latent space of a pose model; then the encoder decides, in this order:
//! - a clip out of the model's depth (its poses further on average than
//!   [`PoseModel::OUT_OF_DEPTH_CM`] from what the model reproduces) is stored as tracks: latent curves
//!   would carry the model's error on top of their own;
//! - windows that miss the bound are replaced by tracks when the spec enforces the bound, and
//!   kept otherwise, with their error in [`Encoded::beyond_bound`] for the caller to mention.
//!
//! Every figure of the report is measured on what the file's bytes decode to, against every
//! frame of the clip given (also when [`DropFrames`] encoded only some of them).
//!
//! ```
//! use motionenc_core::encode::{encode, EncodeSpec};
//! use motionenc_core::formats::bvh;
//!
//! let clip = bvh::read("../../examples/data/m21-walk.bvh")?;
//! let encoded = encode(&clip, &EncodeSpec::default())?;
//! assert!(encoded.report.errors.max_shell_error_cm <= 1.0);
//! println!("{} bytes, ratio {:.1}", encoded.bytes.len(), encoded.report.ratio);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub(crate) mod tracks;
pub(crate) mod windows;

use std::borrow::Cow;
use std::fmt;

use serde::{Serialize, Serializer};
use thiserror::Error;

use crate::clip::{Clip, ClipError};
use crate::curve::Encoding;
use crate::fit::FitError;
use crate::formats::mcurve::McurveError;
use crate::formats::windows::{Precision, TimeInversion};
use crate::irregular;
use crate::metric::{ErrorsCm, ShellReference};
use crate::model::{ModelError, PoseModel, OUT_OF_DEPTH_CM};
use crate::sample::SamplerError;
use tracks::TracksReport;
use windows::report::WindowsReport;

/// What to encode a clip as. The default is what `motionenc encode` does without flags:
/// error-bounded tracks within [`Bound::default`].
#[derive(Clone, Copy, Debug, Default)]
pub struct EncodeSpec<'m> {
    /// The promise, and the unit and shell distance every error is measured with.
    pub bound: Bound,
    /// The paper's fixed-shape windows instead of tracks.
    pub windows: Option<WindowsSpec<'m>>,
    /// Encode only some of the frames (to study irregular sampling), measuring against all.
    pub drop_frames: Option<DropFrames>,
}

impl<'m> EncodeSpec<'m> {
    /// The paper's fixed-shape windows as `windows` asks (by default kept whatever their
    /// error, which the report says): the encoder of the paper, for studying it. A clip out of
    /// the model's depth is still stored as tracks.
    #[must_use]
    pub fn windows(windows: WindowsSpec<'m>) -> EncodeSpec<'m> {
        EncodeSpec {
            windows: Some(windows),
            ..EncodeSpec::default()
        }
    }
}

/// The promise an encoding keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The largest shell error allowed anywhere, in centimetres.
    pub max_error_cm: f64,
    /// Distance of the virtual vertices from each joint, in centimetres.
    pub shell_cm: f64,
    /// Centimetres per file unit; `None` guesses it from the skeleton's size
    /// ([`Skeleton::cm_per_unit`](crate::Skeleton::cm_per_unit)).
    pub cm_per_unit: Option<f64>,
}

impl Bound {
    /// The default bound, 1 cm.
    pub const DEFAULT_MAX_ERROR_CM: f64 = 1.0;
    /// ACL's default shell distance, 3 cm.
    pub const DEFAULT_SHELL_CM: f64 = 3.0;
    /// The smallest bound accepted: below it the f32 samples of a file cannot be trusted to
    /// hold it on a body-sized skeleton.
    pub const MIN_MAX_ERROR_CM: f64 = 1e-4;
}

impl Bound {
    /// Centimetres per unit of `skeleton`'s clips: the bound's own, or guessed from the
    /// skeleton's size ([`Skeleton::cm_per_unit`](crate::Skeleton::cm_per_unit)).
    #[must_use]
    pub fn cm_per_unit_of(&self, skeleton: &crate::skeleton::Skeleton) -> f64 {
        self.cm_per_unit
            .unwrap_or_else(|| crate::units::cm_per_unit(skeleton))
    }

    /// Checks the numbers before any clip is read.
    pub fn validate(&self) -> Result<(), EncodeError> {
        if !(self.max_error_cm.is_finite() && self.max_error_cm >= Bound::MIN_MAX_ERROR_CM) {
            return Err(EncodeError::BadBound(self.max_error_cm));
        }
        if !(self.shell_cm.is_finite() && self.shell_cm > 0.0) {
            return Err(EncodeError::BadShell(self.shell_cm));
        }
        match self.cm_per_unit {
            Some(cm) if !(cm.is_finite() && cm > 0.0) => Err(EncodeError::BadUnit(cm)),
            _ => Ok(()),
        }
    }
}

impl Default for Bound {
    fn default() -> Self {
        Bound {
            max_error_cm: Self::DEFAULT_MAX_ERROR_CM,
            shell_cm: Self::DEFAULT_SHELL_CM,
            cm_per_unit: None,
        }
    }
}

/// Fixed-shape windows: every window of the same curve family and size, in the latent space
/// of a pose model or in joint space.
#[derive(Clone, Copy, Debug)]
pub struct WindowsSpec<'m> {
    /// The curve family of every window.
    pub encoding: Encoding,
    /// Frames per window, the boundary frame shared with the next window included.
    pub window_frames: u32,
    /// Storage precision of the parameters.
    pub precision: Precision,
    /// How Bezier windows are sampled.
    pub inversion: TimeInversion,
    /// The pose model whose latent codes the curves run through; joint space without one.
    pub model: Option<&'m PoseModel>,
    /// Whether windows that miss the bound are replaced by tracks (the caller asked for the
    /// bound) or kept (the caller asked for the shape; [`Encoded::beyond_bound`] says how far
    /// they are).
    pub enforce_bound: bool,
}

impl WindowsSpec<'_> {
    /// The default encoding (see `Default`).
    pub const DEFAULT_ENCODING: Encoding = Encoding::DEFAULT_BEZIER;
    /// The paper's window, 30 frames (the fitter's default too).
    pub const DEFAULT_WINDOW_FRAMES: u32 = crate::fit::DEFAULT_WINDOW as u32;
}

impl Default for WindowsSpec<'_> {
    /// Bezier with 4 free control points, 30-frame windows, f32 parameters, exact inversion,
    /// in joint space, kept whatever their error. Bezier-4 rather than sine-3: on the Bandai
    /// clips of `tests/float16.rs` it has the lower mean joint error at a higher ratio, and
    /// keeps its accuracy in f16 where sines lose some.
    fn default() -> Self {
        WindowsSpec {
            encoding: Self::DEFAULT_ENCODING,
            window_frames: Self::DEFAULT_WINDOW_FRAMES,
            precision: Precision::F32,
            inversion: TimeInversion::Exact,
            model: None,
            enforce_bound: false,
        }
    }
}

/// A seeded share of a clip's frames to leave out before encoding: the first and last are
/// kept, `round(fraction * (frames - 2))` interior frames go, and the same seed drops the
/// same ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DropFrames {
    fraction: f64,
    seed: u64,
}

impl DropFrames {
    /// Drops `fraction` of the frames, chosen by `seed`; refuses a fraction outside [0, 1)
    /// before any clip is read.
    pub fn new(fraction: f64, seed: u64) -> Result<DropFrames, EncodeError> {
        irregular::drop_frames(3, fraction, seed)
            .map_err(|_| EncodeError::DropFraction(fraction))?;
        Ok(DropFrames { fraction, seed })
    }
}

/// An encoded clip: the file's bytes and what they cost.
#[derive(Clone, Debug)]
pub struct Encoded {
    pub bytes: Vec<u8>,
    pub report: Report,
    /// The shell error (cm, on the frames encoded) of fixed-shape windows kept although it
    /// is beyond a bound the spec did not enforce; enforcing it would have stored tracks.
    pub beyond_bound: Option<f64>,
}

/// Size and accuracy of an encoding, measured on the clip decoded from the file's bytes
/// against every frame of the clip given, with the sections of the encoder that made it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Frames left out by [`DropFrames`] before encoding.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dropped_frames: Option<usize>,
    /// Why fixed-shape windows were asked for and tracks were stored.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback: Option<Fallback>,
    /// Latent windows: the mean distance of the poses from what the model reproduces.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_error_cm: Option<f64>,
    pub frames: usize,
    pub joints: usize,
    /// Size of the `.mcurve` file.
    pub encoded_bytes: usize,
    /// Bytes of the file that hold the skeleton ([`crate::Mcurve::skeleton_bytes`]).
    pub skeleton_bytes: usize,
    /// Size of the motion as float32 channels: `4 * channels * frames`.
    pub raw_bytes: usize,
    /// `raw_bytes / encoded_bytes`.
    pub ratio: f64,
    #[serde(flatten)]
    pub errors: ErrorsCm,
    /// The bound the file keeps: set when tracks were stored or the bound was enforced.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_error_bound_cm: Option<f64>,
    /// The tracks encoder's section (measured on the frames encoded): for the serialised
    /// report, whose readers study the encoder; [`Report::stored`] says what it chose.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) bounded: Option<TracksReport>,
    /// The fixed-shape encoder's section (measured on the frames encoded), likewise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) fixed: Option<WindowsReport>,
}

impl Report {
    /// What the file stores, as `motionenc encode` says it: `bezier-4 (f32), 6 windows`, or
    /// `error-bounded tracks within 1 cm`.
    #[must_use]
    pub fn stored(&self) -> String {
        match (&self.fixed, &self.max_error_bound_cm) {
            (Some(w), _) => format!("{} ({}), {} windows", w.encoding, w.precision, w.windows),
            (None, Some(b)) => format!("error-bounded tracks within {b} cm"),
            (None, None) => "error-bounded tracks".into(),
        }
    }

    /// The encoding of the fixed-shape windows stored (`bezier-4`), if windows were.
    #[must_use]
    pub fn windows_encoding(&self) -> Option<&str> {
        self.fixed.as_ref().map(|w| w.encoding.as_str())
    }
}

/// Why tracks were stored where fixed-shape windows were asked for.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Fallback {
    /// The clip is out of the model's depth: its poses are `error_cm` on average from what
    /// the model reproduces.
    OutOfDepth { error_cm: f64, bound_cm: f64 },
    /// The windows (labelled `encoding`) decode `error_cm` from the clip, beyond the
    /// enforced bound.
    MissedBound {
        encoding: String,
        error_cm: f64,
        bound_cm: f64,
    },
}

impl fmt::Display for Fallback {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fallback::OutOfDepth { error_cm, bound_cm } => write!(
                f,
                "its poses are {error_cm:.2} cm on average from what the model reproduces \
                 (beyond {OUT_OF_DEPTH_CM} cm, docs/model.md); stored as error-bounded tracks \
                 within {bound_cm} cm"
            ),
            Fallback::MissedBound {
                encoding,
                error_cm,
                bound_cm,
            } => write!(
                f,
                "{encoding} misses --max-error {bound_cm} cm ({error_cm:.3} cm); stored as \
                 error-bounded tracks"
            ),
        }
    }
}

impl Serialize for Fallback {
    /// As its sentence: reports are read by people and by scripts that print them.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

/// Why a clip cannot be encoded.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// A [`Bound`] number out of range ([`Bound::validate`]).
    #[error(
        "the error bound must be a number of centimetres from {min}, got {0}",
        min = Bound::MIN_MAX_ERROR_CM
    )]
    BadBound(f64),
    #[error("the shell distance must be a positive number of centimetres, got {0}")]
    BadShell(f64),
    #[error("the centimetres per file unit must be a positive number, got {0}")]
    BadUnit(f64),
    /// Tracks that cannot keep the bound.
    #[error(
        "cannot meet {bound} cm: even the frames stored losslessly decode {got:.6} cm away \
         (f32 precision of this clip's values)"
    )]
    Unreachable { bound: f64, got: f64 },
    /// The tracks' file could not be written or read back.
    #[error(transparent)]
    File(#[from] McurveError),
    #[error("decoding the encoded tracks: {0}")]
    Decode(#[from] ClipError),
    #[error("a clip of {0} frame cannot be fitted with curves: at least 2 frames needed")]
    TooFewFrames(usize),
    #[error("nothing moves in the clip: no feature to fit")]
    Static,
    #[error("windows of {0} frames: 2 to {max} allowed", max = crate::formats::windows::MAX_WINDOW_FRAMES)]
    BadWindow(u32),
    /// The windows' curves could not be fitted.
    #[error("fitting the curves: {0}")]
    Fit(#[from] FitError),
    /// The windows could not be sampled back.
    #[error(transparent)]
    Sample(#[from] SamplerError),
    /// A share of frames to drop outside [0, 1) ([`DropFrames::new`]).
    #[error("the fraction of frames to drop must be in [0, 1), got {0}")]
    DropFraction(f64),
    /// The model refuses the clip ([`ModelError::SkeletonMismatch`]: not its skeleton).
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Fixed-shape windows kept: their bytes, their report, their errors on the frames encoded.
struct KeptWindows {
    bytes: Vec<u8>,
    skeleton_bytes: usize,
    report: WindowsReport,
    errors: ErrorsCm,
}

/// Encodes `clip` as `spec` asks; see the module docs for the choices it makes.
pub fn encode(clip: &Clip, spec: &EncodeSpec<'_>) -> Result<Encoded, EncodeError> {
    let bound = &spec.bound;
    bound.validate()?;
    let cm = bound.cm_per_unit_of(clip.skeleton());
    let shell = bound.shell_cm / cm;
    let (encoded, dropped_frames) = match spec.drop_frames {
        None => (Cow::Borrowed(clip), None),
        Some(DropFrames { fraction, seed }) => {
            // DropFrames::new checked the fraction, and a clip's frames in order make a clip.
            let kept = irregular::drop_frames(clip.frames(), fraction, seed)
                .expect("a fraction in [0, 1)");
            let dropped = clip.frames() - kept.len();
            let thin = irregular::keep_frames(clip, &kept).expect("frames of a clip, in order");
            (Cow::Owned(thin), Some(dropped))
        }
    };

    let mut fallback = None;
    let mut model_error_cm = None;
    let mut beyond_bound = None;
    let mut windows = None;
    if let Some(spec) = &spec.windows {
        if let Some(model) = spec.model {
            let error_cm = model.depth_error_cm(&encoded)?;
            model_error_cm = Some(error_cm);
            if error_cm > OUT_OF_DEPTH_CM {
                fallback = Some(Fallback::OutOfDepth {
                    error_cm,
                    bound_cm: bound.max_error_cm,
                });
            }
        }
        if fallback.is_none() {
            let (file, bytes) = windows::encode_windows(&encoded, spec)?;
            let decoded = crate::sample::decode_bytes(&bytes, encoded.timeline(), spec.model)?;
            let errors = ShellReference::new(&encoded, shell)
                .measure(&decoded)
                .in_cm(cm);
            let error_cm = errors.max_shell_error_cm;
            let report = windows::report::measure(&encoded, &decoded, &file, bytes.len(), cm);
            let missed = error_cm > bound.max_error_cm;
            if missed && spec.enforce_bound {
                fallback = Some(Fallback::MissedBound {
                    encoding: report.encoding,
                    error_cm,
                    bound_cm: bound.max_error_cm,
                });
            } else {
                beyond_bound = missed.then_some(error_cm);
                windows = Some(KeptWindows {
                    bytes,
                    skeleton_bytes: file.skeleton_bytes(),
                    report,
                    errors,
                });
            }
        }
    }
    let enforced = spec.windows.is_none_or(|w| w.enforce_bound);

    let (bytes, skeleton_bytes, errors, bounded, fixed) = match windows {
        Some(w) => {
            let errors = match dropped_frames {
                None => w.errors,
                Some(_) => {
                    let model = spec.windows.and_then(|s| s.model);
                    let all = crate::sample::decode_bytes(&w.bytes, clip.timeline(), model)?;
                    ShellReference::new(clip, shell).measure(&all).in_cm(cm)
                }
            };
            (w.bytes, w.skeleton_bytes, errors, None, Some(w.report))
        }
        None => {
            let tracks = tracks::encode(&encoded, bound)?;
            let errors = match dropped_frames {
                None => tracks.report.errors,
                Some(_) => {
                    let all = crate::sample::Sampler::of_tracks(&tracks.file)
                        .clip(clip.timeline())
                        .map_err(EncodeError::Decode)?;
                    ShellReference::new(clip, shell).measure(&all).in_cm(cm)
                }
            };
            let skeleton_bytes = tracks.file.skeleton_bytes();
            (
                tracks.bytes,
                skeleton_bytes,
                errors,
                Some(tracks.report),
                None,
            )
        }
    };
    let raw_bytes = 4 * clip.skeleton().channel_count() * clip.frames();
    let report = Report {
        dropped_frames,
        fallback,
        model_error_cm,
        frames: clip.frames(),
        joints: clip.skeleton().len(),
        encoded_bytes: bytes.len(),
        skeleton_bytes,
        raw_bytes,
        ratio: raw_bytes as f64 / bytes.len() as f64,
        errors,
        max_error_bound_cm: (enforced || bounded.is_some()).then_some(bound.max_error_cm),
        bounded,
        fixed,
    };
    Ok(Encoded {
        bytes,
        report,
        beyond_bound,
    })
}

#[cfg(all(test, feature = "bvh"))]
mod tests {
    use motionenc_testdata::workspace_root;

    use super::*;
    use crate::formats::bvh;

    fn walk() -> Clip {
        bvh::read(workspace_root().join("examples/data/m21-walk.bvh")).unwrap()
    }

    /// `motionenc encode m21-walk.bvh -o m21-walk.mcurve`, without flags, wrote the bundled
    /// file: the default spec is the command's default, to the byte. (After a deliberate
    /// change of the encoder, write the file again with that command.)
    #[test]
    fn the_default_spec_writes_what_the_command_wrote() {
        let bundled =
            std::fs::read(workspace_root().join("examples/data/m21-walk.mcurve")).unwrap();
        let encoded = encode(&walk(), &EncodeSpec::default()).unwrap();
        assert!(
            encoded.bytes == bundled,
            "the bytes differ from m21-walk.mcurve"
        );
        let r = &encoded.report;
        assert_eq!(r.max_error_bound_cm, Some(Bound::DEFAULT_MAX_ERROR_CM));
        assert!(r.errors.max_shell_error_cm <= Bound::DEFAULT_MAX_ERROR_CM);
        assert_eq!(r.bounded.as_ref().map(|b| b.errors), Some(r.errors));
        assert!(r.fixed.is_none() && r.fallback.is_none() && encoded.beyond_bound.is_none());
    }

    /// Bezier-4 windows decode the walk about 1.5 cm away: beyond an enforced 1 cm they are
    /// replaced by tracks that keep it, said in the fallback; not enforced, they are kept and
    /// their error is handed back.
    #[test]
    fn windows_beyond_the_bound_are_replaced_only_when_it_is_enforced() {
        let clip = walk();
        let windows = |enforce_bound| EncodeSpec {
            windows: Some(WindowsSpec {
                enforce_bound,
                ..WindowsSpec::default()
            }),
            ..EncodeSpec::default()
        };
        let kept = encode(&clip, &windows(false)).unwrap();
        let r = &kept.report;
        let fixed = r.fixed.as_ref().expect("windows kept");
        assert!(r.bounded.is_none() && r.fallback.is_none(), "{r:?}");
        assert_eq!(r.max_error_bound_cm, None);
        assert_eq!(kept.beyond_bound, Some(r.errors.max_shell_error_cm));
        assert!(r.errors.max_shell_error_cm > 1.0, "{r:?}");
        assert_eq!(fixed.mean_joint_error_cm, r.errors.mean_joint_error_cm);

        let replaced = encode(&clip, &windows(true)).unwrap();
        let r = &replaced.report;
        assert!(r.fixed.is_none() && r.bounded.is_some(), "{r:?}");
        assert_eq!(r.max_error_bound_cm, Some(1.0));
        assert!(r.errors.max_shell_error_cm <= 1.0, "{r:?}");
        assert!(replaced.beyond_bound.is_none());
        match &r.fallback {
            Some(Fallback::MissedBound {
                encoding, error_cm, ..
            }) => {
                assert_eq!(encoding, "bezier-4");
                assert_eq!(*error_cm, kept.report.errors.max_shell_error_cm);
            }
            other => panic!("{other:?}"),
        }
    }

    /// The unit given is the unit of every figure, the fixed-shape section's too.
    #[test]
    fn every_section_measures_in_the_bounds_unit() {
        let clip = walk();
        let spec = |cm_per_unit| EncodeSpec {
            bound: Bound {
                cm_per_unit,
                max_error_cm: 100.0,
                ..Bound::default()
            },
            windows: Some(WindowsSpec::default()),
            ..EncodeSpec::default()
        };
        let guessed = encode(&clip, &spec(None)).unwrap().report;
        let doubled = encode(
            &clip,
            &spec(Some(2.0 * crate::units::cm_per_unit(clip.skeleton()))),
        )
        .unwrap()
        .report;
        let (a, b) = (guessed.fixed.unwrap(), doubled.fixed.unwrap());
        assert_eq!(b.cm_per_unit, 2.0 * a.cm_per_unit);
        assert_eq!(b.max_joint_error_cm, doubled.errors.max_joint_error_cm);
        assert!((b.max_joint_error_cm - 2.0 * a.max_joint_error_cm).abs() < 1e-9);
    }

    /// Frames left out are still measured: the report is against every frame, the tracks
    /// encoder's section against those it was given.
    #[test]
    fn dropped_frames_are_measured_too() {
        let clip = walk();
        let spec = EncodeSpec {
            drop_frames: Some(DropFrames::new(0.3, 1).unwrap()),
            ..EncodeSpec::default()
        };
        let r = encode(&clip, &spec).unwrap().report;
        let tracks = r.bounded.as_ref().unwrap();
        let dropped = r.dropped_frames.unwrap();
        assert_eq!(r.frames, clip.frames());
        assert_eq!(tracks.frames + dropped, clip.frames());
        assert!(r.errors.max_shell_error_cm >= tracks.errors.max_shell_error_cm);
        assert!(DropFrames::new(1.0, 1).is_err());
    }
}
