//! The `.mcurve` curve file: a clip stored as the curves fitted to it, window by window, with
//! everything needed to sample poses back at any time (skeleton, feature layout, static pose,
//! the original timeline). The byte layout is specified in `docs/mcurve.md`.
//!
//! A file is a fixed 20-byte header (magic, format version, payload length, CRC-32 of the
//! payload) followed by the [`CurveFile`] encoded with postcard, whose wire format is stable
//! and documented. Reading checks everything before anything is trusted: a claimed length is
//! compared with the bytes really present before any allocation, the checksum before decoding,
//! and the decoded model (skeleton, layout, timeline, windows, finite parameters) before it is
//! returned. Writing is deterministic: the same file gives the same bytes.
//!
//! ```
//! use motionenc_core::curve::{Encoding, Interval};
//! use motionenc_core::formats::mcurve::{self, CurveFile, FitSettings, Precision, Space, TimeInversion};
//! use motionenc_core::features::{FeatureLayout, StaticPose};
//! use motionenc_core::{Joint, Skeleton, Timeline};
//! use glam::{DQuat, DVec3};
//!
//! let root = Joint { name: "Hips".into(), parent: None, offset: DVec3::ZERO,
//!                    channels: vec![], end_site: Some(DVec3::Y) };
//! let skeleton = Skeleton::new(vec![root]).unwrap();
//! let layout = FeatureLayout {
//!     skeleton, rotation_joints: vec![], translation_joints: vec![], scale: 1.0,
//!     static_pose: StaticPose { rotations: vec![DQuat::IDENTITY], translations: vec![DVec3::ZERO] },
//! };
//! let timeline = Timeline::uniform(0.0, 0.5, 3).unwrap();
//! let mut file = CurveFile {
//!     space: Space::Joint, layout, timeline, encoding: Encoding::Lerp,
//!     fit: FitSettings { window_frames: 30, inversion: TimeInversion::Exact }, windows: vec![],
//! };
//! file.push_window(Interval { start: 0.0, end: 1.0 }, &[], Precision::F32).unwrap();
//! let bytes = mcurve::to_bytes(&file).unwrap();
//! assert_eq!(mcurve::from_bytes(&bytes).unwrap().into_windows(), Some(file));
//! assert!(mcurve::from_bytes(&bytes[..bytes.len() - 1]).is_err());
//! ```

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::curve::{Encoding, Interval};
use crate::features::FeatureLayout;
use crate::formats::sniff;
use crate::formats::tracks::{TrackError, TrackFile, TrackWire};
use crate::skeleton::{Skeleton, SkeletonError};
use crate::timeline::{Timeline, TimelineError};

/// The first 8 bytes of every `.mcurve` file. The high first byte and the line feed catch
/// files mangled by text-mode transfers (as PNG's signature does).
pub const MAGIC: [u8; 8] = *b"\x89MCURVE\n";
/// The format version this crate writes.
pub const FORMAT_VERSION: u32 = 2;
/// The format versions this crate reads: 1 (fixed-shape windows only) and 2.
pub const READ_VERSIONS: [u32; 2] = [1, 2];
/// Bytes before the payload: magic, version, payload length, CRC-32.
pub const HEADER_LEN: usize = 20;
/// The longest window, in frames, a file may declare. Windows are short (30 frames by
/// default); the bound keeps a small corrupt file from declaring a huge timeline.
pub const MAX_WINDOW_FRAMES: u32 = 1024;
/// The most curves (Bezier control points, sines) an encoding may declare.
pub const MAX_CURVES: usize = 256;

/// What a `.mcurve` file holds: fixed-shape windows (the paper's encodings) or error-bounded
/// tracks (`encode --max-error`).
#[derive(Clone, Debug, PartialEq)]
pub enum Mcurve {
    Windows(CurveFile),
    Tracks(TrackFile),
}

/// A borrowed [`Mcurve`], what [`to_bytes`] writes.
#[derive(Clone, Copy, Debug)]
pub enum McurveRef<'a> {
    Windows(&'a CurveFile),
    Tracks(&'a TrackFile),
}

impl<'a> From<&'a CurveFile> for McurveRef<'a> {
    fn from(file: &'a CurveFile) -> Self {
        McurveRef::Windows(file)
    }
}

impl<'a> From<&'a TrackFile> for McurveRef<'a> {
    fn from(file: &'a TrackFile) -> Self {
        McurveRef::Tracks(file)
    }
}

impl<'a> From<&'a Mcurve> for McurveRef<'a> {
    fn from(file: &'a Mcurve) -> Self {
        match file {
            Mcurve::Windows(w) => McurveRef::Windows(w),
            Mcurve::Tracks(t) => McurveRef::Tracks(t),
        }
    }
}

impl Mcurve {
    /// The skeleton the file animates.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        match self {
            Mcurve::Windows(w) => w.skeleton(),
            Mcurve::Tracks(t) => &t.skeleton,
        }
    }

    /// The timestamps of the clip that was encoded.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        match self {
            Mcurve::Windows(w) => &w.timeline,
            Mcurve::Tracks(t) => &t.timeline,
        }
    }

    /// The fixed-shape windows, if the file holds them.
    #[must_use]
    pub fn into_windows(self) -> Option<CurveFile> {
        match self {
            Mcurve::Windows(w) => Some(w),
            Mcurve::Tracks(_) => None,
        }
    }
}

/// The version-2 payload: which kind of file, then its record.
#[derive(Serialize)]
enum PayloadOut<'a> {
    Windows(&'a CurveFile),
    Tracks(TrackWire),
}

#[derive(Deserialize)]
enum PayloadIn {
    Windows(CurveFile),
    Tracks(TrackWire),
}

/// Fixed-shape windows of curves. Fields are in wire order (see `docs/mcurve.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurveFile {
    /// What the curves' values are.
    pub space: Space,
    /// How a feature vector maps to a pose; holds the skeleton and the static pose.
    pub layout: FeatureLayout,
    /// The timestamps of the clip that was encoded (the default decoding times).
    pub timeline: Timeline,
    /// The curve family of every window.
    pub encoding: Encoding,
    /// How the windows were cut.
    pub fit: FitSettings,
    /// The curves, in time order, each starting where the previous one ends; add them with
    /// [`push_window`](CurveFile::push_window), read them with
    /// [`window_params`](CurveFile::window_params).
    pub windows: Vec<Window>,
}

/// The space the curves live in.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Space {
    /// Joint-space features of [`CurveFile::layout`] (6D rotations and scaled translations).
    Joint,
    /// `dims`-dimensional latent codes of the pose model identified by `model` (reserved for
    /// the latent codec; the layout still gives the skeleton and the static pose).
    Latent { model: String, dims: u32 },
}

/// Settings the curves were fitted with and are sampled with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FitSettings {
    /// Frames per window, including the boundary frame shared with the next window.
    pub window_frames: u32,
    /// How Bezier windows map time to their curve parameter (ignored by other encodings).
    pub inversion: TimeInversion,
}

/// How a time-channel Bezier curve is inverted when sampled: the file's own copy of
/// [`curve::Inversion`](crate::curve::Inversion), so the wire format does not follow
/// changes to the curve types.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TimeInversion {
    /// Newton's method with a bisection fallback (exact).
    #[default]
    Exact,
    /// The paper's nearest of `samples` evenly spaced curve parameters.
    Lookup { samples: u32 },
}

/// Storage precision of curve parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Precision {
    /// IEEE binary32 (the default).
    F32,
    /// IEEE binary16, half the size.
    F16,
}

impl Precision {
    /// `"f32"` or `"f16"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F16 => "f16",
        }
    }
}

/// One window: its time domain and its curve's parameters, as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// The times the window's curve covers.
    pub domain: Interval,
    params: Params,
}

/// Parameters in their storage precision.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Params {
    F32(Vec<f32>),
    /// binary16 bit patterns, little-endian.
    F16(Vec<[u8; 2]>),
}

/// Where a window's first sample sits among its curve parameters, for the encodings whose
/// curves begin exactly at their window's first sample (Bezier after its time fractions, Lerp
/// first). Windows after the first do not store these values: they are the previous window's
/// last sample, its last `dims` parameters.
#[must_use]
pub fn shared_start(encoding: &Encoding, dims: usize) -> Option<Range<usize>> {
    match *encoding {
        Encoding::Bezier { control_points } => Some(control_points..control_points + dims),
        Encoding::Lerp => Some(0..dims),
        Encoding::Sine { .. } => None,
    }
}

impl Window {
    /// A window storing `params` (window `window` of its file) rounded to `precision` (to
    /// nearest). Fails if a parameter is not finite or does not fit the precision.
    fn new(
        window: usize,
        domain: Interval,
        params: &[f64],
        precision: Precision,
    ) -> Result<Window, McurveError> {
        let too_big = |index: usize, value: f64| McurveError::OutOfRange {
            window,
            index,
            value,
            precision: precision.name(),
        };
        if let Some(index) = params.iter().position(|p| !p.is_finite()) {
            return Err(McurveError::NonFiniteParameter { window, index });
        }
        let params = match precision {
            Precision::F32 => Params::F32(
                params
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| {
                        let q = p as f32;
                        q.is_finite().then_some(q).ok_or(too_big(i, p))
                    })
                    .collect::<Result<_, _>>()?,
            ),
            Precision::F16 => Params::F16(
                params
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| {
                        let q = half::f16::from_f64(p);
                        q.is_finite()
                            .then_some(q.to_le_bytes())
                            .ok_or(too_big(i, p))
                    })
                    .collect::<Result<_, _>>()?,
            ),
        };
        Ok(Window { domain, params })
    }

    /// The precision the parameters are stored in.
    #[must_use]
    pub fn precision(&self) -> Precision {
        match self.params {
            Params::F32(_) => Precision::F32,
            Params::F16(_) => Precision::F16,
        }
    }

    /// Number of stored parameters.
    #[must_use]
    pub fn param_count(&self) -> usize {
        match &self.params {
            Params::F32(p) => p.len(),
            Params::F16(p) => p.len(),
        }
    }

    /// The stored parameters widened to `f64` (exactly: both storage precisions are subsets
    /// of it); see [`CurveFile::window_params`] for the curve's parameters.
    #[must_use]
    pub(crate) fn stored_params(&self) -> Vec<f64> {
        match &self.params {
            Params::F32(p) => p.iter().map(|&x| f64::from(x)).collect(),
            Params::F16(p) => p
                .iter()
                .map(|&b| half::f16::from_le_bytes(b).to_f64())
                .collect(),
        }
    }
}

impl CurveFile {
    /// Values per sample of the curves.
    #[must_use]
    pub fn dims(&self) -> usize {
        match &self.space {
            Space::Joint => self.layout.dims(),
            Space::Latent { dims, .. } => *dims as usize,
        }
    }

    /// Appends the next window: its domain and its curve's parameters (as
    /// [`WindowCurve::params`](crate::curve::WindowCurve::params) gives them), stored rounded
    /// to `precision`, without the first sample when the previous window ends with it (see
    /// [`shared_start`]).
    pub fn push_window(
        &mut self,
        domain: Interval,
        params: &[f64],
        precision: Precision,
    ) -> Result<(), McurveError> {
        let k = self.windows.len();
        let window = match shared_start(&self.encoding, self.dims()) {
            Some(start) if k > 0 && start.end <= params.len() => {
                let kept = [&params[..start.start], &params[start.end..]].concat();
                Window::new(k, domain, &kept, precision)?
            }
            _ => Window::new(k, domain, params, precision)?,
        };
        self.windows.push(window);
        Ok(())
    }

    /// The curve parameters of window `k` (the layout of
    /// [`WindowCurve::params`](crate::curve::WindowCurve::params)), its shared first sample
    /// restored from the previous window.
    ///
    /// # Panics
    /// If `k` is not a window of a validated file.
    #[must_use]
    pub fn window_params(&self, k: usize) -> Vec<f64> {
        let stored = self.windows[k].stored_params();
        let dims = self.dims();
        match shared_start(&self.encoding, dims) {
            Some(start) if k > 0 => {
                let previous = self.windows[k - 1].stored_params();
                let end_sample = &previous[previous.len() - dims..];
                [&stored[..start.start], end_sample, &stored[start.start..]].concat()
            }
            _ => stored,
        }
    }

    /// The precision of the parameters (every window has the same one), F32 for no window.
    #[must_use]
    pub fn precision(&self) -> Precision {
        self.windows
            .first()
            .map_or(Precision::F32, Window::precision)
    }

    /// The skeleton the curves animate.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.layout.skeleton
    }

    /// Checks what the type system cannot: a valid skeleton and layout, a valid timeline
    /// covered exactly by contiguous windows of the declared length, one precision, finite
    /// parameters. Both writing and reading run it.
    pub fn validate(&self) -> Result<(), McurveError> {
        let invalid = |what: String| Err(McurveError::Invalid(what));
        Skeleton::new(self.skeleton().joints().to_vec())?;
        validate_layout(&self.layout)?;
        let timeline = validate_timeline(&self.timeline)?;
        match self.encoding {
            Encoding::Bezier { control_points } if control_points > MAX_CURVES => {
                return invalid(format!("{control_points} Bezier control points"));
            }
            Encoding::Sine {
                curves,
                local_curves,
            } if curves > MAX_CURVES || local_curves > MAX_CURVES => {
                return invalid(format!("{curves} + {local_curves} sine curves"));
            }
            _ => {}
        }
        let w = self.fit.window_frames;
        if !(2..=MAX_WINDOW_FRAMES).contains(&w) {
            return invalid(format!(
                "window of {w} frames (2 to {MAX_WINDOW_FRAMES} allowed)"
            ));
        }
        // Windows step by `w - 1` frames (neighbours share their boundary frame).
        let step = w as usize - 1;
        let frames = timeline.len();
        let expected = (frames - 1).div_ceil(step).max(1);
        if self.windows.len() != expected {
            return invalid(format!(
                "{} windows for {frames} frames of {w}-frame windows (expected {expected})",
                self.windows.len()
            ));
        }
        let precision = self.precision();
        let dims = self.dims();
        let full = self.encoding.param_count(dims);
        let shared = shared_start(&self.encoding, dims).map_or(0, |r| r.len());
        for (k, window) in self.windows.iter().enumerate() {
            let params = if k > 0 { full - shared } else { full };
            let first = k * step;
            let last = ((k + 1) * step).min(frames - 1);
            let domain = Interval {
                start: timeline.time(first),
                end: timeline.time(last),
            };
            if window.domain != domain {
                return invalid(format!(
                    "window {k} covers {:?}, not frames {first}..={last} at {:?}",
                    window.domain, domain
                ));
            }
            if window.param_count() != params {
                return invalid(format!(
                    "window {k} stores {} parameters, a {dims}-dim {} window {params}",
                    window.param_count(),
                    self.encoding.name()
                ));
            }
            if window.precision() != precision {
                return invalid(format!("window {k} mixes f16 and f32 parameters"));
            }
            if let Some(index) = window.stored_params().iter().position(|p| !p.is_finite()) {
                return Err(McurveError::NonFiniteParameter { window: k, index });
            }
        }
        Ok(())
    }
}

fn validate_layout(layout: &FeatureLayout) -> Result<(), McurveError> {
    let joints = layout.skeleton.len();
    let invalid = |what: String| Err(McurveError::Invalid(format!("feature layout: {what}")));
    for (what, list) in [
        ("rotation", &layout.rotation_joints),
        ("translation", &layout.translation_joints),
    ] {
        if list.windows(2).any(|p| p[0] >= p[1]) || list.last().is_some_and(|&j| j >= joints) {
            return invalid(format!(
                "{what} joints are not increasing indices below {joints}"
            ));
        }
    }
    if !(layout.scale.is_finite() && layout.scale > 0.0) {
        return invalid(format!("scale {}", layout.scale));
    }
    let pose = &layout.static_pose;
    if pose.rotations.len() != joints || pose.translations.len() != joints {
        return invalid(format!(
            "static pose of {} rotations and {} translations for {joints} joints",
            pose.rotations.len(),
            pose.translations.len()
        ));
    }
    if pose
        .rotations
        .iter()
        .any(|q| !q.is_finite() || q.length_squared() == 0.0)
        || pose.translations.iter().any(|t| !t.is_finite())
    {
        return invalid("static pose is not finite".into());
    }
    Ok(())
}

/// What is wrong with `.mcurve` bytes (or with a curve file to be written).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum McurveError {
    #[error("empty file, not a .mcurve file")]
    Empty,
    #[error("not a .mcurve file: {}", describe_start(.start))]
    NotMcurve { start: Vec<u8> },
    #[error("unsupported .mcurve format version {found} (this build reads versions 1 and 2)")]
    UnsupportedVersion { found: u32 },
    #[error("truncated .mcurve file: {got} bytes, expected {expected}")]
    Truncated { expected: u64, got: u64 },
    #[error("{extra} unexpected bytes after the .mcurve payload")]
    TrailingBytes { extra: u64 },
    #[error(
        "corrupt .mcurve file: checksum {computed:08x} does not match the stored {stored:08x}"
    )]
    Checksum { stored: u32, computed: u32 },
    #[error("malformed .mcurve payload: {0}")]
    Malformed(postcard::Error),
    #[error("invalid .mcurve contents: {0}")]
    Invalid(String),
    #[error("invalid .mcurve contents: skeleton: {0}")]
    Skeleton(#[from] SkeletonError),
    #[error("invalid .mcurve contents: timeline: {0}")]
    Timeline(#[from] TimelineError),
    #[error("window {window}: parameter {index} is not finite")]
    NonFiniteParameter { window: usize, index: usize },
    #[error("window {window}: parameter {index} = {value} does not fit in {precision}")]
    OutOfRange {
        window: usize,
        index: usize,
        value: f64,
        precision: &'static str,
    },
    #[error("{0} bytes is too large for a .mcurve file")]
    TooLarge(u64),
    #[error("invalid .mcurve tracks: {0}")]
    Tracks(#[from] TrackError),
}

/// A read or write error with the file it concerns.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum McurveFileError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Format { path: PathBuf, source: McurveError },
}

/// Names what a non-`.mcurve` file looks like, for the error message.
fn describe_start(start: &[u8]) -> String {
    let hex: Vec<String> = start.iter().map(|b| format!("{b:02x}")).collect();
    match sniff::kind(start) {
        Some(kind) => format!("this is {kind} (it starts with bytes {})", hex.join(" ")),
        None => format!("it starts with bytes {}", hex.join(" ")),
    }
}

/// The file's bytes (format version 2): header then postcard payload. Validates first.
pub fn to_bytes<'a>(file: impl Into<McurveRef<'a>>) -> Result<Vec<u8>, McurveError> {
    let payload = match file.into() {
        McurveRef::Windows(w) => {
            w.validate()?;
            PayloadOut::Windows(w)
        }
        McurveRef::Tracks(t) => {
            t.validate()?;
            PayloadOut::Tracks(t.to_wire())
        }
    };
    let payload = postcard::to_allocvec(&payload).map_err(McurveError::Malformed)?;
    let len =
        u32::try_from(payload.len()).map_err(|_| McurveError::TooLarge(payload.len() as u64))?;
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&len.to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// Reads a word of the header (the caller has checked the length).
fn le_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

/// Parses and validates a file's bytes (format version 1 or 2).
pub fn from_bytes(bytes: &[u8]) -> Result<Mcurve, McurveError> {
    if bytes.is_empty() {
        return Err(McurveError::Empty);
    }
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(McurveError::NotMcurve {
            start: bytes[..magic_len].to_vec(),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(McurveError::Truncated {
            expected: HEADER_LEN as u64,
            got: bytes.len() as u64,
        });
    }
    let version = le_u32(bytes, 8);
    if !READ_VERSIONS.contains(&version) {
        return Err(McurveError::UnsupportedVersion { found: version });
    }
    let expected = HEADER_LEN as u64 + u64::from(le_u32(bytes, 12));
    let got = bytes.len() as u64;
    if got < expected {
        return Err(McurveError::Truncated { expected, got });
    }
    if got > expected {
        return Err(McurveError::TrailingBytes {
            extra: got - expected,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    let stored = le_u32(bytes, 16);
    let computed = crc32fast::hash(payload);
    if stored != computed {
        return Err(McurveError::Checksum { stored, computed });
    }
    // postcard never preallocates more than the remaining bytes can hold, so a corrupt
    // length inside the payload fails as end-of-input instead of allocating.
    if version == 1 {
        let file: CurveFile = take_all(payload)?;
        file.validate()?;
        return Ok(Mcurve::Windows(file));
    }
    match take_all(payload)? {
        PayloadIn::Windows(file) => {
            file.validate()?;
            Ok(Mcurve::Windows(file))
        }
        PayloadIn::Tracks(wire) => {
            validate_timeline(&wire.timeline)?;
            Ok(Mcurve::Tracks(TrackFile::from_wire(wire)?))
        }
    }
}

/// The record `payload` holds, refusing bytes after it.
fn take_all<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T, McurveError> {
    let (value, rest): (T, &[u8]) =
        postcard::take_from_bytes(payload).map_err(McurveError::Malformed)?;
    if !rest.is_empty() {
        return Err(McurveError::TrailingBytes {
            extra: rest.len() as u64,
        });
    }
    Ok(value)
}

/// Checks a decoded timeline as its constructors would.
pub(crate) fn validate_timeline(timeline: &Timeline) -> Result<Timeline, McurveError> {
    match timeline {
        Timeline::Uniform { start, step, len } => Timeline::uniform(*start, *step, *len),
        Timeline::Variable(times) => Timeline::variable(times.clone()),
    }
    .map_err(McurveError::from)
}

/// Reads and validates a `.mcurve` file.
pub fn read(path: &Path) -> Result<Mcurve, McurveFileError> {
    let io = |source| McurveFileError::Io {
        path: path.to_owned(),
        source,
    };
    let format = |source| McurveFileError::Format {
        path: path.to_owned(),
        source,
    };
    // Never read more than a header can declare, whatever the file's size.
    let size = std::fs::metadata(path).map_err(io)?.len();
    let limit = HEADER_LEN as u64 + u64::from(u32::MAX);
    if size > limit {
        return Err(format(McurveError::TooLarge(size)));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    from_bytes(&bytes).map_err(format)
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::*;
    use crate::features::StaticPose;
    use crate::skeleton::{Channel, Joint};

    /// A one-joint, three-frame file whose only feature is the hips' translation (3 dims),
    /// one Lerp window: small enough to pin byte for byte (the example of `docs/mcurve.md`).
    fn tiny(precision: Precision) -> CurveFile {
        use Channel::*;
        let hips = Joint {
            name: "Hips".into(),
            parent: None,
            offset: DVec3::new(0.0, 90.0, 0.0),
            channels: vec![
                Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation,
            ],
            end_site: Some(DVec3::new(0.0, 10.0, 0.0)),
        };
        let skeleton = Skeleton::new(vec![hips]).unwrap();
        CurveFile {
            space: Space::Joint,
            layout: FeatureLayout {
                skeleton,
                rotation_joints: vec![],
                translation_joints: vec![0],
                scale: 100.0,
                static_pose: StaticPose {
                    rotations: vec![DQuat::IDENTITY],
                    translations: vec![DVec3::new(0.0, 90.0, 0.0)],
                },
            },
            timeline: Timeline::uniform(0.0, 0.5, 3).unwrap(),
            encoding: Encoding::Lerp,
            fit: FitSettings {
                window_frames: 3,
                inversion: TimeInversion::Exact,
            },
            windows: vec![Window::new(0, UNIT, &LERP, precision).unwrap()],
        }
    }

    const UNIT: Interval = Interval {
        start: 0.0,
        end: 1.0,
    };

    /// The Lerp window of [`tiny`]: hips from (0, 87.5, 0) to (25, 87.5, -50) (in units of
    /// `scale`), exact in both precisions.
    const LERP: [f64; 6] = [0.0, 0.875, 0.0, 0.25, 0.875, -0.5];

    /// A version-1 file: header plus `payload` (a bare [`CurveFile`], as version 1 stores
    /// it), with a correct length and checksum.
    fn framed(payload: &[u8]) -> Vec<u8> {
        framed_as(1, payload)
    }

    /// Header of format `version` plus `payload`, with a correct length and checksum.
    fn framed_as(version: u32, payload: &[u8]) -> Vec<u8> {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        bytes.extend_from_slice(payload);
        bytes
    }

    fn hex(bytes: &[u8]) -> String {
        bytes.iter().map(|b| format!("{b:02x}")).collect()
    }

    #[test]
    fn round_trips_in_both_precisions() {
        for precision in [Precision::F32, Precision::F16] {
            let file = tiny(precision);
            let bytes = to_bytes(&file).unwrap();
            let back = from_bytes(&bytes).unwrap().into_windows().unwrap();
            assert_eq!(back, file);
            assert_eq!(back.precision(), precision);
            assert_eq!(back.window_params(0), LERP);
        }
        let f32_len = to_bytes(&tiny(Precision::F32)).unwrap().len();
        let f16_len = to_bytes(&tiny(Precision::F16)).unwrap().len();
        assert_eq!(f32_len - f16_len, 2 * LERP.len());
    }

    /// The payload of [`tiny`] in F16 (the record of a version-1 file, and of a version-2
    /// file after its `00` Windows tag), annotated: hex bytes, `#` comments.
    macro_rules! tiny_f16_record {
        () => {
            "
        00                                           # space: Joint
        01                                           # skeleton: 1 joint
        04 48697073 00                               #   name \"Hips\", parent None
        0000000000000000 0000000000805640 0000000000000000 # offset (0, 90, 0)
        06 00 01 02 05 03 04                         #   6 channels: Xp Yp Zp Zr Xr Yr
        01 0000000000000000 0000000000002440 0000000000000000 # end site Some((0, 10, 0))
        00                                           # rotation joints []
        01 00                                        # translation joints [0]
        0000000000005940                             # scale 100.0
        01 0000000000000000 0000000000000000 0000000000000000 000000000000f03f # static rotations
        01 0000000000000000 0000000000805640 0000000000000000 # static translations
        00 0000000000000000 000000000000e03f 03      # timeline: Uniform, start 0, step 0.5, len 3
        02                                           # encoding: Lerp
        03 00                                        # window frames 3, inversion Exact
        01                                           # 1 window
        0000000000000000 000000000000f03f            #   domain [0, 1]
        01 06 0000 003b 0000 0034 003b 00b8          #   F16, 6 params: 0 .875 0 .25 .875 -.5
            "
        };
    }

    /// The example file of `docs/mcurve.md` as this crate writes it (version 2).
    const TINY_F16_HEX: &str = concat!(
        "894d43555256450a 02000000 ba000000 cf32fc21  # magic, version 2, length 186, CRC-32
         00                                           # payload: Windows",
        tiny_f16_record!()
    );

    /// The same file as version 1 wrote it (no payload tag): still read.
    const TINY_F16_V1_HEX: &str = concat!(
        "894d43555256450a 01000000 b9000000 68c089c4  # magic, version 1, length 185, CRC-32",
        tiny_f16_record!()
    );

    /// The bytes of an annotated hex dump (`#` starts a comment).
    fn unhex(annotated: &str) -> Vec<u8> {
        let digits: String = annotated
            .lines()
            .flat_map(|line| line.split('#').next())
            .flat_map(str::split_whitespace)
            .collect();
        (0..digits.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&digits[i..i + 2], 16).unwrap())
            .collect()
    }

    /// Pins the wire format: any change to the data model shows here and must bump
    /// `FORMAT_VERSION` (and update the hexdump in `docs/mcurve.md`).
    #[test]
    fn bytes_are_pinned() {
        let bytes = to_bytes(&tiny(Precision::F16)).unwrap();
        assert_eq!(hex(&bytes), hex(&unhex(TINY_F16_HEX)));
    }

    /// A version-1 file (payload without the kind tag) reads as the same windows.
    #[test]
    fn version_1_files_still_read() {
        let v1 = unhex(TINY_F16_V1_HEX);
        assert_eq!(
            hex(&v1),
            hex(&framed(
                &postcard::to_allocvec(&tiny(Precision::F16)).unwrap()
            ))
        );
        let file = from_bytes(&v1).unwrap().into_windows().unwrap();
        assert_eq!(file, tiny(Precision::F16));
        assert_eq!(file.window_params(0), LERP);
        // Writing it again gives the version-2 bytes.
        assert_eq!(hex(&to_bytes(&file).unwrap()), hex(&unhex(TINY_F16_HEX)));
        // A version-1 payload is a bare record: the version-2 tag in a version-1 file is not.
        let v2 = unhex(TINY_F16_HEX);
        assert!(from_bytes(&framed(&v2[HEADER_LEN..])).is_err());
        // Nor is a bare record in a version-2 file.
        assert!(from_bytes(&framed_as(2, &v1[HEADER_LEN..])).is_err());
    }

    /// A two-joint, three-frame track file with every kind of track: the hips' rotation
    /// animated (vector part, samples), their translation a linear spline of one span, the
    /// head's rotation constant, its translation at rest. Offsets are exact in f32, as the
    /// file stores them.
    fn tiny_tracks() -> TrackFile {
        use crate::curve::bspline::Spline;
        use crate::formats::tracks::{Basis, Body, JointTracks, RotationTrack, TranslationTrack};
        use Channel::*;
        let hips = Joint {
            name: "Hips".into(),
            parent: None,
            offset: DVec3::new(0.0, 90.0, 0.0),
            channels: vec![
                Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation,
            ],
            end_site: None,
        };
        let head = Joint {
            name: "Head".into(),
            parent: Some(0),
            offset: DVec3::new(0.0, 10.0, 0.0),
            channels: vec![Zrotation, Xrotation, Yrotation],
            end_site: Some(DVec3::new(0.0, 5.0, 0.0)),
        };
        TrackFile {
            skeleton: Skeleton::new(vec![hips, head]).unwrap(),
            timeline: Timeline::uniform(0.0, 0.5, 3).unwrap(),
            joints: vec![
                JointTracks {
                    rotation: RotationTrack::Animated {
                        reference: [0, 0, 16384],
                        full: false,
                        body: Body {
                            basis: Basis::Samples,
                            step: half::f16::from_f32(1.0 / 1024.0).to_bits(),
                            order: 1,
                            values: vec![0, 0, 0, 1, 0, -1, 2, 0, -3],
                        },
                    },
                    translation: TranslationTrack::Animated(Body {
                        basis: Basis::Spline(Spline {
                            degree: 1,
                            segments: 1,
                        }),
                        step: half::f16::from_f32(0.5).to_bits(),
                        order: 2,
                        values: vec![0, 180, 0, 10, 180, -20],
                    }),
                },
                JointTracks {
                    rotation: RotationTrack::Constant([0.0, 0.6, 0.0, 0.8]),
                    translation: TranslationTrack::Rest,
                },
            ],
        }
    }

    /// The version-2 payload of a track file: its skeleton (deflated), timeline and bits.
    fn track_wire(bytes: &[u8]) -> TrackWire {
        match take_all::<PayloadIn>(&bytes[HEADER_LEN..]).unwrap() {
            PayloadIn::Tracks(wire) => wire,
            PayloadIn::Windows(_) => panic!("windows, not tracks"),
        }
    }

    #[test]
    fn track_files_round_trip() {
        let file = tiny_tracks();
        let bytes = to_bytes(&file).unwrap();
        let back = from_bytes(&bytes).unwrap();
        assert_eq!(back.skeleton(), &file.skeleton);
        assert_eq!(back.timeline(), &file.timeline);
        assert_eq!(back, Mcurve::Tracks(file.clone()));
        assert_eq!(to_bytes(&back).unwrap(), bytes);
        assert_eq!(back.into_windows(), None);
        // A version-1 file cannot hold tracks: the same payload under version 1 is refused.
        assert!(from_bytes(&framed(&bytes[HEADER_LEN..])).is_err());
    }

    /// [`tiny_tracks`] as this crate writes it: hex bytes, `#` comments.
    const TINY_TRACKS_HEX: &str = "
        894d43555256450a 02000000 75000000 d172c5fa  # magic, version 2, length 117, CRC-32
        01                                           # payload: Tracks
        36                                           # skeleton: 54 bytes, deflated
        2dc9b11100100c85e148c21c46419535             #   (TINY_TRACKS_SKELETON_HEX inflated)
        dc51e8dc59c810062427aff88aff21cb
        980bfe4e510338f4c4c0d26b7376c5ac
        d2eb5676522f
        00 0000000000000000 000000000000e03f 03      # timeline: Uniform, start 0, step 0.5, len 3
        2a                                           # tracks: 42 bytes
        8000000010000140001b0001748000009c00461a1f68 #   (TINY_TRACKS_BITS)
        00187ba000000007e333334000000007e99999a0
    ";

    /// The skeleton of [`tiny_tracks`] before deflating: postcard, offsets in f32.
    const TINY_TRACKS_SKELETON_HEX: &str = "
        02                                           # 2 joints
        04 48697073 00                               #   name \"Hips\", parent None
        00000000 0000b442 00000000                   #   offset (0, 90, 0)
        06 00 01 02 05 03 04                         #   6 channels: Xp Yp Zp Zr Xr Yr
        00                                           #   end site None
        04 48656164 01 00                            #   name \"Head\", parent Some(0)
        00000000 00002041 00000000                   #   offset (0, 10, 0)
        03 05 03 04                                  #   3 channels: Zr Xr Yr
        01 00000000 0000a040 00000000                #   end site Some((0, 5, 0))
    ";

    /// The track bits of [`tiny_tracks`], most significant first, then zeros to a byte:
    /// binary digits, `#` comments. Rice codes: `k` (5 bits), then per residual its quotient
    /// in unary (ones ended by a zero) and its `k` low bits.
    const TINY_TRACKS_BITS: &str = "
        10                                           # Hips rotation: animated, vector part
        0000000000000000 0000000000000000            #   reference x 0, y 0,
        0100000000000000                             #   z 16384 (of 32767)
        00 0001010000000000 0                        #   samples, step 0x1400 (2^-10), order 1
        00000 0 110 110                              #   x: k 0, residuals 0 +1 +1 (zig-zag 0 2 2)
        00000 0 0 0                                  #   y: k 0, 0 0 0
        00000 0 10 1110                              #   z: k 0, 0 -1 -2 (zig-zag 0 1 3)
        10                                           # Hips translation: animated
        01 000000000000000000000001                  #   linear spline of 1 segment (2 controls)
        0011100000000000 1                           #   step 0x3800 (0.5), order 2
        00011 0 000 110 100                          #   x: k 3, 0 +10 (zig-zag 0 20)
        00111 110 1101000 0 0000000                  #   y: k 7, +180 0 (zig-zag 360 0)
        00011 0 000 11110 111                        #   z: k 3, 0 -20 (zig-zag 0 39)
        01                                           # Head rotation: constant, f32 x y z w
        00000000000000000000000000000000             #   0
        00111111000110011001100110011010             #   0.6
        00000000000000000000000000000000             #   0
        00111111010011001100110011001101             #   0.8
        00                                           # Head translation: rest
        000                                          # to a byte
    ";

    /// Pins the track wire format: the file, its skeleton and its bits. Any change shows
    /// here and must bump `FORMAT_VERSION` (and update section 9 of `docs/mcurve.md`).
    #[test]
    fn track_bytes_are_pinned() {
        let bytes = to_bytes(&tiny_tracks()).unwrap();
        assert_eq!(hex(&bytes), hex(&unhex(TINY_TRACKS_HEX)));
        let wire = track_wire(&bytes);
        let skeleton = miniz_oxide::inflate::decompress_to_vec(&wire.skeleton).unwrap();
        assert_eq!(hex(&skeleton), hex(&unhex(TINY_TRACKS_SKELETON_HEX)));
        let bits: String = wire.bits.iter().map(|b| format!("{b:08b}")).collect();
        let expected: String = TINY_TRACKS_BITS
            .lines()
            .flat_map(|line| line.split('#').next())
            .flat_map(str::split_whitespace)
            .collect();
        assert_eq!(bits, expected);
        // The pinned bytes read back as the file.
        let back = from_bytes(&unhex(TINY_TRACKS_HEX)).unwrap();
        assert_eq!(back, Mcurve::Tracks(tiny_tracks()));
    }

    /// Every cut and every flipped byte of a track file is an error; past the checksum (its
    /// length and CRC recomputed), every cut of the payload and every flipped bit of the
    /// skeleton, timeline or tracks is an error or another valid file, never a panic.
    #[test]
    fn damaged_track_files_are_errors() {
        let bytes = to_bytes(&tiny_tracks()).unwrap();
        for len in 1..bytes.len() {
            match from_bytes(&bytes[..len]) {
                Err(McurveError::Truncated { got, .. }) => assert_eq!(got, len as u64),
                other => panic!("{len} bytes: {other:?}"),
            }
        }
        for i in HEADER_LEN..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            assert!(
                matches!(from_bytes(&bad), Err(McurveError::Checksum { .. })),
                "byte {i}"
            );
        }
        let payload = &bytes[HEADER_LEN..];
        for len in 0..payload.len() {
            assert!(
                from_bytes(&framed_as(2, &payload[..len])).is_err(),
                "payload cut to {len} bytes"
            );
        }
        let mut rejected = 0;
        for i in 0..payload.len() {
            for bit in 0..8 {
                let mut bad = payload.to_vec();
                bad[i] ^= 1 << bit;
                match from_bytes(&framed_as(2, &bad)) {
                    Err(_) => rejected += 1,
                    Ok(file) => {
                        let written = to_bytes(&file).unwrap();
                        assert_eq!(from_bytes(&written).unwrap(), file, "byte {i} bit {bit}");
                    }
                }
            }
        }
        // The kind tag, the deflated skeleton and the lengths leave little that still reads.
        assert!(rejected > 8 * payload.len() / 2, "{rejected} rejected");
    }

    /// Lerp and Bezier windows after the first store no first sample: it is the previous
    /// window's last one, restored on reading.
    #[test]
    fn shared_starts_are_stored_once() {
        let mut file = tiny(Precision::F32);
        file.timeline = Timeline::uniform(0.0, 0.5, 5).unwrap();
        let second = [0.25, 0.875, -0.5, 0.5, 1.0, 0.0];
        file.push_window(Interval::new(1.0, 2.0), &second, Precision::F32)
            .unwrap();
        assert_eq!(file.windows[1].param_count(), 3);
        let back = from_bytes(&to_bytes(&file).unwrap())
            .unwrap()
            .into_windows()
            .unwrap();
        assert_eq!(back.window_params(0), LERP);
        assert_eq!(back.window_params(1), second);
        assert_eq!(shared_start(&Encoding::DEFAULT_BEZIER, 3), Some(4..7));
        assert_eq!(shared_start(&Encoding::DEFAULT_SINE, 3), None);
        // A second window storing the full sample is refused.
        file.windows[1] = Window::new(1, Interval::new(1.0, 2.0), &second, Precision::F32).unwrap();
        let e = from_bytes(&framed(&postcard::to_allocvec(&file).unwrap())).unwrap_err();
        assert!(
            e.to_string().contains("window 1 stores 6 parameters"),
            "{e}"
        );
    }

    #[test]
    fn quantises_to_nearest() {
        let w = Window::new(0, UNIT, &[0.1, 1.0 / 3.0], Precision::F16).unwrap();
        for (q, x) in w.stored_params().iter().zip([0.1, 1.0 / 3.0]) {
            assert!((q - x).abs() <= x * 2f64.powi(-11), "{q} vs {x}");
        }
        let w = Window::new(0, UNIT, &[0.1], Precision::F32).unwrap();
        assert_eq!(w.stored_params()[0], f64::from(0.1f32));
        assert!(matches!(
            Window::new(0, UNIT, &[1e6], Precision::F16),
            Err(McurveError::OutOfRange { index: 0, .. })
        ));
        assert!(matches!(
            Window::new(0, UNIT, &[0.0, f64::NAN], Precision::F32),
            Err(McurveError::NonFiniteParameter {
                window: 0,
                index: 1
            })
        ));
    }

    #[test]
    fn empty_and_foreign_files() {
        assert!(matches!(from_bytes(b""), Err(McurveError::Empty)));
        let bvh = b"HIERARCHY\nROOT Hips\n{\n";
        let e = from_bytes(bvh).unwrap_err();
        assert!(matches!(e, McurveError::NotMcurve { .. }));
        assert!(e.to_string().contains("BVH"), "{e}");
        let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";
        let e = from_bytes(png).unwrap_err();
        assert!(e.to_string().contains("PNG"), "{e}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for len in 1..bytes.len() {
            match from_bytes(&bytes[..len]) {
                Err(McurveError::Truncated { got, .. }) => assert_eq!(got, len as u64),
                other => panic!("{len} bytes: {other:?}"),
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            from_bytes(&longer),
            Err(McurveError::TrailingBytes { extra: 1 })
        ));
    }

    #[test]
    fn every_flipped_byte_is_an_error() {
        let bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            let e = from_bytes(&bad).unwrap_err();
            let fitting = match i {
                0..8 => matches!(e, McurveError::NotMcurve { .. }),
                8..12 => matches!(e, McurveError::UnsupportedVersion { .. }),
                12..16 => matches!(
                    e,
                    McurveError::Truncated { .. } | McurveError::TrailingBytes { .. }
                ),
                _ => matches!(e, McurveError::Checksum { .. }),
            };
            assert!(fitting, "byte {i}: {e}");
        }
    }

    #[test]
    fn rejects_other_versions() {
        let mut bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for version in [0, 3, u32::MAX] {
            bytes[8..12].copy_from_slice(&version.to_le_bytes());
            let e = from_bytes(&bytes).unwrap_err();
            assert!(
                matches!(e, McurveError::UnsupportedVersion { found } if found == version),
                "{e}"
            );
            assert!(
                e.to_string().contains(&format!("version {version} ")),
                "{e}"
            );
        }
    }

    #[test]
    fn absurd_lengths_fail_without_allocating() {
        // Space::Joint, then a skeleton claiming 2^64 - 1 joints, then nothing.
        let mut payload = vec![0x00];
        payload.extend_from_slice(&[0xff; 9]);
        payload.push(0x01);
        assert!(matches!(
            from_bytes(&framed(&payload)),
            Err(McurveError::Malformed(_))
        ));
        // A valid file whose parameter vector claims 2^32 entries.
        let file = tiny(Precision::F32);
        let mut payload = postcard::to_allocvec(&file).unwrap();
        let n = payload.len();
        // The payload ends with: variant F32 (00), count 6 (06), six f32.
        assert_eq!(&payload[n - 26..n - 24], &[0x00, 0x06]);
        payload.splice(n - 25..n - 24, [0x80, 0x80, 0x80, 0x80, 0x10]);
        assert!(matches!(
            from_bytes(&framed(&payload)),
            Err(McurveError::Malformed(_))
        ));
    }

    #[test]
    fn rejects_non_finite_parameters() {
        let mut file = tiny(Precision::F32);
        file.windows[0].params = Params::F32(vec![1.0, f32::NAN, 0.0, 0.0, 0.0, 0.0]);
        assert!(matches!(
            to_bytes(&file),
            Err(McurveError::NonFiniteParameter { .. })
        ));
        let payload = postcard::to_allocvec(&file).unwrap();
        let e = from_bytes(&framed(&payload)).unwrap_err();
        assert!(
            matches!(
                e,
                McurveError::NonFiniteParameter {
                    window: 0,
                    index: 1
                }
            ),
            "{e}"
        );
        file.windows[0].params = Params::F16(vec![half::f16::INFINITY.to_le_bytes(); 6]);
        let e = from_bytes(&framed(&postcard::to_allocvec(&file).unwrap())).unwrap_err();
        assert!(matches!(e, McurveError::NonFiniteParameter { .. }), "{e}");
    }

    #[test]
    fn rejects_inconsistent_contents() {
        type Spoil = fn(&mut CurveFile);
        let cases: [(&str, Spoil); 7] = [
            ("parameters", |f| f.encoding = Encoding::DEFAULT_SINE),
            ("window", |f| f.fit.window_frames = 2),
            ("window", |f| f.fit.window_frames = MAX_WINDOW_FRAMES + 1),
            ("covers", |f| f.windows[0].domain.end = 0.9),
            ("timeline", |f| {
                f.timeline = Timeline::Uniform {
                    start: 0.0,
                    step: -1.0,
                    len: 3,
                }
            }),
            ("feature layout", |f| f.layout.rotation_joints = vec![3]),
            ("feature layout", |f| {
                f.layout.static_pose.translations.clear()
            }),
        ];
        for (what, spoil) in cases {
            let mut file = tiny(Precision::F32);
            spoil(&mut file);
            let e = from_bytes(&framed(&postcard::to_allocvec(&file).unwrap())).unwrap_err();
            assert!(
                matches!(e, McurveError::Invalid(_) | McurveError::Timeline(_))
                    && e.to_string().contains(what),
                "{e}"
            );
        }
    }

    #[test]
    fn read_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.mcurve");
        std::fs::write(&path, b"").unwrap();
        let e = read(&path).unwrap_err();
        assert!(e.to_string().contains("x.mcurve: empty file"), "{e}");
        let missing = read(&dir.path().join("missing.mcurve")).unwrap_err();
        assert!(matches!(missing, McurveFileError::Io { .. }));
    }
}
