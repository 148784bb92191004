//! Continuous-time curves `F(t)` through per-frame vectors: the representation of motion.
//!
//! The base trait is small, in the manner of kurbo's `ParamCurve` and Bevy's `Curve`: a domain
//! and sampling into a caller's buffer (no allocation per sample).
//!
//! The paper's window curves are time-channel Bezier curves (inverted exactly when sampled),
//! sums of global and local sines with shared frequencies, and straight lines; which one, with
//! its settings, is an [`Encoding`]. A [`Piecewise`] curve joins windows that share their
//! boundary samples into one curve over a whole clip: what `fit::fit_piecewise` makes (feature
//! `encode`) and what a window file's curves are (`WindowFile::curves`).
//!
//! ```
//! use motionenc_core::curve::{Encoding, Interval};
//!
//! // A Bezier window of 4 free control points over 3 dims: 4 time fractions, then the 6
//! // points' values.
//! assert_eq!(Encoding::DEFAULT_BEZIER.param_count(3), 4 + 6 * 3);
//! assert_eq!(Encoding::DEFAULT_SINE.label(), "sine-3");
//! assert!(Interval::new(0.0, 1.0).contains(0.5));
//! ```

use serde::{Deserialize, Serialize};

// Building curves from parameters and fitting them is the encoder's (feature `encode`); a
// reader only samples them.
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
pub(crate) mod bezier;
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
pub(crate) mod bspline;
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
pub(crate) mod lerp;
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
pub(crate) mod piecewise;
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
pub(crate) mod sine;

pub(crate) use bezier::{Bezier, Inversion};
pub(crate) use lerp::Lerp;
pub use piecewise::Piecewise;
pub(crate) use piecewise::WindowCurve;
#[cfg(feature = "model")]
pub(crate) use piecewise::MAX_ROWS;
pub(crate) use sine::Sine;

/// A closed time interval `[start, end]` in seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub start: f64,
    pub end: f64,
}

impl Interval {
    /// The interval `[start, end]`.
    #[must_use]
    pub fn new(start: f64, end: f64) -> Self {
        Self { start, end }
    }

    /// Whether `t` lies in the interval.
    #[must_use]
    #[inline]
    pub fn contains(&self, t: f64) -> bool {
        self.start <= t && t <= self.end
    }

    /// `t` clamped into the interval.
    #[must_use]
    #[inline]
    pub fn clamp(&self, t: f64) -> f64 {
        t.clamp(self.start, self.end)
    }

    /// `end - start`.
    #[must_use]
    #[inline]
    pub fn length(&self) -> f64 {
        self.end - self.start
    }
}

/// A curve from a time interval into `R^dims`.
pub trait Curve {
    /// Number of values per sample.
    fn dims(&self) -> usize;

    /// The times the curve is defined at.
    fn domain(&self) -> Interval;

    /// Writes `F(t)` into `out` (of length [`dims`](Curve::dims)); `t` must lie in the domain.
    fn sample_unchecked(&self, t: f64, out: &mut [f64]);

    /// Writes `F(t)` into `out`, or returns `false` (leaving `out` alone) when `t` is outside
    /// the domain.
    fn sample(&self, t: f64, out: &mut [f64]) -> bool {
        if self.domain().contains(t) {
            self.sample_unchecked(t, out);
            true
        } else {
            false
        }
    }

    /// Writes `F(t)` for `t` clamped into the domain.
    fn sample_clamped(&self, t: f64, out: &mut [f64]) {
        self.sample_unchecked(self.domain().clamp(t), out);
    }
}

/// Which curve family represents each window, with its settings. Stored in `.mcurve` files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Encoding {
    /// Time-channel Bezier curve with `control_points` free control points between the two
    /// endpoints, which are the window's first and last samples.
    Bezier { control_points: usize },
    /// `c + sum_k a_k sin(w_k t + phi_k)` with `curves` global sines and `local_curves` sines
    /// that act on part of the window only.
    Sine { curves: usize, local_curves: usize },
    /// Straight line between the window's endpoint samples (the paper's baseline).
    Lerp,
}

impl Encoding {
    /// The paper's Bezier setting: 4 free control points.
    pub const DEFAULT_BEZIER: Encoding = Encoding::Bezier { control_points: 4 };
    /// The paper's sine setting: 3 global curves, no local ones.
    pub const DEFAULT_SINE: Encoding = Encoding::Sine {
        curves: 3,
        local_curves: 0,
    };

    /// Number of parameters of one window curve of `dims` dims, in the layout of
    /// `docs/mcurve.md` ("Parameters of one window").
    #[must_use]
    pub fn param_count(&self, dims: usize) -> usize {
        match *self {
            Encoding::Bezier { control_points } => Bezier::param_count(control_points, dims),
            Encoding::Sine {
                curves,
                local_curves,
            } => Sine::param_count(curves + local_curves, dims),
            Encoding::Lerp => Lerp::param_count(dims),
        }
    }

    /// A short name: `bezier`, `sine` or `lerp`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Encoding::Bezier { .. } => "bezier",
            Encoding::Sine { .. } => "sine",
            Encoding::Lerp => "lerp",
        }
    }

    /// A short label with the settings: `bezier-4`, `sine-3`, `sine-3+3`, `lerp`.
    #[must_use]
    pub fn label(&self) -> String {
        match *self {
            Encoding::Bezier { control_points } => format!("bezier-{control_points}"),
            Encoding::Sine {
                curves,
                local_curves: 0,
            } => format!("sine-{curves}"),
            Encoding::Sine {
                curves,
                local_curves,
            } => format!("sine-{curves}+{local_curves}"),
            Encoding::Lerp => "lerp".into(),
        }
    }
}

/// Why a window curve cannot be built from the given values, or windows cannot be joined
/// into a [`Piecewise`] curve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    /// The parameter slice does not have the length the encoding needs.
    #[error("a {encoding} window of {dims} dims needs {expected} parameters, got {got}")]
    WrongLength {
        encoding: &'static str,
        dims: usize,
        expected: usize,
        got: usize,
    },
    /// A parameter is NaN or infinite.
    #[error("parameter {index} is not finite ({value})")]
    NotFinite { index: usize, value: f64 },
    /// The domain is empty, reversed or not finite.
    #[error("window domain [{start}, {end}] is not a finite interval of positive length")]
    BadDomain { start: f64, end: f64 },
    /// A curve needs at least one dimension.
    #[error("a curve needs at least one dimension")]
    NoDims,
    /// The Bezier time control points make a time channel that goes back somewhere.
    #[error(
        "Bezier time control points {fractions:?} (fractions of the window) make time go backwards"
    )]
    NonMonotoneTime { fractions: Vec<f64> },
    /// The encoding asks for more curves or control points than a window supports.
    #[error("{what} = {got} is more than the supported {max}")]
    TooLarge {
        what: &'static str,
        got: usize,
        max: usize,
    },
    /// A piecewise curve was given no windows.
    #[error("a piecewise curve needs at least one window")]
    Empty,
    /// The windows of a piecewise curve differ in their dims.
    #[error("window {index} has {got} dims, window 0 has {expected}")]
    DimsMismatch {
        index: usize,
        expected: usize,
        got: usize,
    },
    /// A window of a piecewise curve does not start where the previous one ends.
    #[error("window {index} starts at {start} but the previous window ends at {previous_end}")]
    NotContiguous {
        index: usize,
        start: f64,
        previous_end: f64,
    },
}

/// Checks the common preconditions of a window curve: dims, domain, length, finiteness.
pub(crate) fn check_params(
    encoding: &'static str,
    dims: usize,
    domain: Interval,
    expected: usize,
    params: &[f64],
) -> Result<(), ParamsError> {
    if dims == 0 {
        return Err(ParamsError::NoDims);
    }
    if !(domain.start.is_finite() && domain.end.is_finite() && domain.start < domain.end) {
        return Err(ParamsError::BadDomain {
            start: domain.start,
            end: domain.end,
        });
    }
    if params.len() != expected {
        return Err(ParamsError::WrongLength {
            encoding,
            dims,
            expected,
            got: params.len(),
        });
    }
    if let Some((index, &value)) = params.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ParamsError::NotFinite { index, value });
    }
    Ok(())
}
