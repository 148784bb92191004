//! Continuous-time curves `F(t)` through per-frame vectors: the representation of motion.
//!
//! The base trait is small, in the manner of kurbo's `ParamCurve` and Bevy's `Curve`: a domain
//! and sampling into a caller's buffer (no allocation per sample). Further abilities are traits
//! of their own, implemented only where a curve really has them.
//!
//! (Skeleton by the lead: the curve types, the piecewise container and the fitters are filled
//! in by the curves work; `Encoding` is shared with the `.mcurve` format.)

use serde::{Deserialize, Serialize};

/// A closed time interval `[start, end]` in seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub start: f64,
    pub end: f64,
}

impl Interval {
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
