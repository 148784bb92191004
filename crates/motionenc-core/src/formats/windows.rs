//! The windows body of a `.mcurve` file: fixed-shape windows of curves (the paper's
//! encodings), each window's parameters stored in f32 or f16, neighbours sharing their
//! boundary sample. The container around it (header, checksum, the kind of body) is
//! [`Mcurve`](crate::Mcurve); the wire order is specified in `docs/mcurve.md`.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::curve::{Encoding, Interval};
use crate::features::FeatureLayout;
use crate::formats::mcurve::{validate_timeline, McurveError};
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

/// The longest window, in frames, a file may declare. Windows are short (30 frames by
/// default); the bound keeps a small corrupt file from declaring a huge timeline.
pub(crate) const MAX_WINDOW_FRAMES: u32 = 1024;
/// The most curves (Bezier control points, sines) an encoding may declare.
pub(crate) const MAX_CURVES: usize = 256;

/// Fixed-shape windows of curves. Fields are in wire order (see `docs/mcurve.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowFile {
    /// What the curves' values are.
    pub space: Space,
    /// How a feature vector maps to a pose; holds the skeleton and the static pose.
    pub layout: FeatureLayout,
    /// The timestamps of the clip that was encoded (the default decoding times).
    pub timeline: Timeline,
    /// The curve family of every window.
    pub encoding: Encoding,
    /// Frames per window, including the boundary frame shared with the next window.
    pub window_frames: u32,
    /// How Bezier windows map time to their curve parameter (ignored by other encodings).
    pub inversion: TimeInversion,
    /// The curves, in time order, each starting where the previous one ends; add them with
    /// [`push_window`](WindowFile::push_window), read them with
    /// [`window_params`](WindowFile::window_params).
    pub windows: Vec<Window>,
}

/// The space the curves live in.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Space {
    /// Joint-space features of [`WindowFile::layout`] (6D rotations and scaled translations).
    Joint,
    /// `dims`-dimensional latent codes of the pose model identified by `model` (reserved for
    /// the latent codec; the layout still gives the skeleton and the static pose).
    Latent { model: String, dims: u32 },
}

/// How a time-channel Bezier curve is inverted when sampled: the file's own copy of the
/// curve's setting, so the wire format does not follow changes to the curve types.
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
pub(crate) fn shared_start(encoding: &Encoding, dims: usize) -> Option<Range<usize>> {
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
    /// of it); see [`WindowFile::window_params`] for the curve's parameters.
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

impl WindowFile {
    /// Values per sample of the curves.
    #[must_use]
    pub fn dims(&self) -> usize {
        match &self.space {
            Space::Joint => self.layout.dims(),
            Space::Latent { dims, .. } => *dims as usize,
        }
    }

    /// Appends the next window: its domain and its curve's parameters (as
    /// `docs/mcurve.md` lays them out, [`Encoding::param_count`] of them), stored rounded
    /// to `precision`, without the first sample when the previous window ends with it (Lerp
    /// and Bezier windows after the first).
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

    /// The curve parameters of window `k` (the layout of `docs/mcurve.md`), its shared first sample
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

    /// Bytes of the file that hold the skeleton (postcard, in the layout).
    #[must_use]
    pub(crate) fn skeleton_bytes(&self) -> usize {
        postcard::to_allocvec(self.skeleton()).map_or(0, |b| b.len())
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
        let w = self.window_frames;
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

#[cfg(test)]
pub(crate) mod tests {
    use glam::{DQuat, DVec3};

    use super::*;
    use crate::clip::Pose;
    use crate::formats::mcurve::tests::framed;
    use crate::formats::mcurve::{from_bytes, to_bytes};
    use crate::skeleton::{Channel, Joint};

    /// A one-joint, three-frame file whose only feature is the hips' translation (3 dims),
    /// one Lerp window: small enough to pin byte for byte (the example of `docs/mcurve.md`).
    pub(crate) fn tiny(precision: Precision) -> WindowFile {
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
        WindowFile {
            space: Space::Joint,
            layout: FeatureLayout {
                skeleton,
                rotation_joints: vec![],
                translation_joints: vec![0],
                scale: 100.0,
                static_pose: Pose {
                    rotations: vec![DQuat::IDENTITY],
                    translations: vec![DVec3::new(0.0, 90.0, 0.0)],
                },
            },
            timeline: Timeline::uniform(0.0, 0.5, 3).unwrap(),
            encoding: Encoding::Lerp,
            window_frames: 3,
            inversion: TimeInversion::Exact,
            windows: vec![Window::new(0, UNIT, &LERP, precision).unwrap()],
        }
    }

    const UNIT: Interval = Interval {
        start: 0.0,
        end: 1.0,
    };

    /// The Lerp window of [`tiny`]: hips from (0, 87.5, 0) to (25, 87.5, -50) (in units of
    /// `scale`), exact in both precisions.
    pub(crate) const LERP: [f64; 6] = [0.0, 0.875, 0.0, 0.25, 0.875, -0.5];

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
        type Spoil = fn(&mut WindowFile);
        let cases: [(&str, Spoil); 7] = [
            ("parameters", |f| f.encoding = Encoding::DEFAULT_SINE),
            ("window", |f| f.window_frames = 2),
            ("window", |f| f.window_frames = MAX_WINDOW_FRAMES + 1),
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
}
