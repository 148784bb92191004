//! Many window curves joined into one curve over a whole clip.
//!
//! A long clip is cut into windows (30 frames by default, as in the paper) whose neighbours
//! share their boundary frame, so window `i` ends exactly where window `i + 1` starts and
//! both pass through the shared sample: sampling is defined, and continuous, on the whole
//! domain. [`WindowCurve`] is the closed set of window families, so a curve file can store
//! each window as its [`Encoding`] and a flat parameter slice.
//!
//! ```
//! use motionenc_core::curve::{Curve, Encoding, Interval, Piecewise, WindowCurve};
//!
//! let a = WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(0.0, 1.0), &[0.0, 1.0]).unwrap();
//! let b = WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(1.0, 3.0), &[1.0, 0.0]).unwrap();
//! let clip = Piecewise::new(vec![a, b]).unwrap();
//! let mut out = [0.0];
//! clip.sample_unchecked(2.0, &mut out);
//! assert_eq!(out, [0.5]);
//! assert_eq!(clip.domain(), Interval::new(0.0, 3.0));
//! ```

use super::{Bezier, Curve, Encoding, Interval, Lerp, ParamsError, Sine};

/// One window's curve: one of the families of [`Encoding`].
#[derive(Clone, Debug, PartialEq)]
pub enum WindowCurve {
    Bezier(Bezier),
    Sine(Sine),
    Lerp(Lerp),
}

impl WindowCurve {
    /// The encoding (family and settings) of this curve.
    #[must_use]
    pub fn encoding(&self) -> Encoding {
        match self {
            WindowCurve::Bezier(b) => Encoding::Bezier {
                control_points: b.degree() - 1,
            },
            WindowCurve::Sine(s) => Encoding::Sine {
                curves: s.global_curves(),
                local_curves: s.local_curves(),
            },
            WindowCurve::Lerp(_) => Encoding::Lerp,
        }
    }

    /// The curve's parameters as one flat slice, the layout of its family's `params`
    /// ([`Bezier::params`], [`Sine::params`], [`Lerp::params`]); its length is
    /// [`Encoding::param_count`].
    #[must_use]
    pub fn params(&self) -> Vec<f64> {
        match self {
            WindowCurve::Bezier(b) => b.params(),
            WindowCurve::Sine(s) => s.params(),
            WindowCurve::Lerp(l) => l.params(),
        }
    }

    /// Rebuilds a window curve from what [`params`](WindowCurve::params) gave.
    pub fn from_params(
        encoding: Encoding,
        dims: usize,
        domain: Interval,
        params: &[f64],
    ) -> Result<Self, ParamsError> {
        Ok(match encoding {
            Encoding::Bezier { control_points } => {
                WindowCurve::Bezier(Bezier::from_params(control_points, dims, domain, params)?)
            }
            Encoding::Sine {
                curves,
                local_curves,
            } => WindowCurve::Sine(Sine::from_params(
                curves,
                local_curves,
                dims,
                domain,
                params,
            )?),
            Encoding::Lerp => WindowCurve::Lerp(Lerp::from_params(dims, domain, params)?),
        })
    }
}

impl Curve for WindowCurve {
    fn dims(&self) -> usize {
        match self {
            WindowCurve::Bezier(c) => c.dims(),
            WindowCurve::Sine(c) => c.dims(),
            WindowCurve::Lerp(c) => c.dims(),
        }
    }

    fn domain(&self) -> Interval {
        match self {
            WindowCurve::Bezier(c) => c.domain(),
            WindowCurve::Sine(c) => c.domain(),
            WindowCurve::Lerp(c) => c.domain(),
        }
    }

    #[inline]
    fn sample_unchecked(&self, t: f64, out: &mut [f64]) {
        match self {
            WindowCurve::Bezier(c) => c.sample_unchecked(t, out),
            WindowCurve::Sine(c) => c.sample_unchecked(t, out),
            WindowCurve::Lerp(c) => c.sample_unchecked(t, out),
        }
    }
}

impl From<Bezier> for WindowCurve {
    fn from(c: Bezier) -> Self {
        WindowCurve::Bezier(c)
    }
}

impl From<Sine> for WindowCurve {
    fn from(c: Sine) -> Self {
        WindowCurve::Sine(c)
    }
}

impl From<Lerp> for WindowCurve {
    fn from(c: Lerp) -> Self {
        WindowCurve::Lerp(c)
    }
}

/// Why windows cannot be joined into a [`Piecewise`] curve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PiecewiseError {
    #[error("a piecewise curve needs at least one window")]
    Empty,
    #[error("window {index} has {got} dims, window 0 has {expected}")]
    DimsMismatch {
        index: usize,
        expected: usize,
        got: usize,
    },
    #[error("window {index} starts at {start} but the previous window ends at {previous_end}")]
    NotContiguous {
        index: usize,
        start: f64,
        previous_end: f64,
    },
}

/// Window curves end to end over a clip's whole domain; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub struct Piecewise {
    windows: Vec<WindowCurve>,
    /// `windows[i].domain().start`, for locating a time by binary search.
    starts: Vec<f64>,
}

impl Piecewise {
    /// Joins windows that follow each other without gaps (each starts where the previous ends).
    pub fn new(windows: Vec<WindowCurve>) -> Result<Self, PiecewiseError> {
        let first = windows.first().ok_or(PiecewiseError::Empty)?;
        let dims = first.dims();
        let mut previous_end = first.domain().start;
        for (index, w) in windows.iter().enumerate() {
            if w.dims() != dims {
                return Err(PiecewiseError::DimsMismatch {
                    index,
                    expected: dims,
                    got: w.dims(),
                });
            }
            let domain = w.domain();
            if domain.start != previous_end {
                return Err(PiecewiseError::NotContiguous {
                    index,
                    start: domain.start,
                    previous_end,
                });
            }
            previous_end = domain.end;
        }
        let starts = windows.iter().map(|w| w.domain().start).collect();
        Ok(Self { windows, starts })
    }

    /// The windows in time order.
    #[must_use]
    pub fn windows(&self) -> &[WindowCurve] {
        &self.windows
    }

    /// The windows, taken back.
    #[must_use]
    pub fn into_windows(self) -> Vec<WindowCurve> {
        self.windows
    }

    /// Index of the window that samples `t` (the later one at a shared boundary, where both
    /// give the same value); times outside the domain map to the first or last window.
    #[must_use]
    #[inline]
    pub fn window_index(&self, t: f64) -> usize {
        self.starts.partition_point(|&s| s <= t).saturating_sub(1)
    }
}

impl Curve for Piecewise {
    fn dims(&self) -> usize {
        self.windows[0].dims()
    }

    fn domain(&self) -> Interval {
        Interval::new(
            self.starts[0],
            self.windows[self.windows.len() - 1].domain().end,
        )
    }

    #[inline]
    fn sample_unchecked(&self, t: f64, out: &mut [f64]) {
        self.windows[self.window_index(t)].sample_unchecked(t, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lerp(start: f64, end: f64, a: f64, b: f64) -> WindowCurve {
        WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(start, end), &[a, b]).unwrap()
    }

    #[test]
    fn samples_each_window_and_checks_contiguity() {
        let clip =
            Piecewise::new(vec![lerp(0.0, 1.0, 0.0, 2.0), lerp(1.0, 2.0, 2.0, 0.0)]).unwrap();
        let mut out = [0.0];
        for (t, expected) in [(0.0, 0.0), (0.5, 1.0), (1.0, 2.0), (1.5, 1.0), (2.0, 0.0)] {
            assert!(clip.sample(t, &mut out));
            assert_eq!(out[0], expected, "t = {t}");
        }
        assert!(!clip.sample(2.5, &mut out));
        assert_eq!(clip.window_index(-1.0), 0);
        assert_eq!(clip.window_index(9.0), 1);
        assert!(matches!(
            Piecewise::new(vec![lerp(0.0, 1.0, 0.0, 1.0), lerp(1.5, 2.0, 0.0, 1.0)]),
            Err(PiecewiseError::NotContiguous { index: 1, .. })
        ));
        assert_eq!(Piecewise::new(vec![]), Err(PiecewiseError::Empty));
    }

    #[test]
    fn window_params_round_trip_through_the_encoding() {
        for w in [
            lerp(0.0, 1.0, 3.0, 4.0),
            WindowCurve::from_params(
                Encoding::DEFAULT_BEZIER,
                1,
                Interval::new(0.0, 1.0),
                &[0.2, 0.4, 0.6, 0.8, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
            )
            .unwrap(),
        ] {
            let params = w.params();
            assert_eq!(params.len(), w.encoding().param_count(1));
            let again = WindowCurve::from_params(w.encoding(), 1, w.domain(), &params).unwrap();
            let (mut a, mut b) = ([0.0], [0.0]);
            for i in 0..=10 {
                let t = i as f64 / 10.0;
                w.sample_unchecked(t, &mut a);
                again.sample_unchecked(t, &mut b);
                assert!((a[0] - b[0]).abs() < 1e-12);
            }
        }
    }
}
