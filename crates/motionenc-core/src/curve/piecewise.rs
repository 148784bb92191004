//! Many window curves joined into one curve over a whole clip.
//!
//! A long clip is cut into windows (30 frames by default, as in the paper) whose neighbours
//! share their boundary frame, so window `i` ends exactly where window `i + 1` starts and
//! both pass through the shared sample: sampling is defined, and continuous, on the whole
//! domain. [`WindowCurve`] is the closed set of window families, so a curve file can store
//! each window as its [`Encoding`] and a flat parameter slice.

use super::bezier::{bernstein, TimeInverse, MAX_DEGREE};
use super::sine::MAX_CURVES;
use super::{Bezier, Curve, Encoding, Interval, Lerp, ParamsError, Sine};

/// The most rows a window curve has ([`WindowCurve::rows`]): a constant and a sine and cosine
/// row per sine.
#[cfg_attr(not(feature = "model"), allow(dead_code))]
pub(crate) const MAX_ROWS: usize = if 1 + 2 * MAX_CURVES > MAX_DEGREE + 1 {
    1 + 2 * MAX_CURVES
} else {
    MAX_DEGREE + 1
};

/// One window's curve: one of the families of [`Encoding`].
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum WindowCurve {
    Bezier(Bezier),
    Sine(Sine),
    Lerp(Lerp),
}

impl WindowCurve {
    /// The encoding (family and settings) of this curve.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn encoding(&self) -> Encoding {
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
    pub(crate) fn params(&self) -> Vec<f64> {
        match self {
            WindowCurve::Bezier(b) => b.params(),
            WindowCurve::Sine(s) => s.params(),
            WindowCurve::Lerp(l) => l.params(),
        }
    }

    /// The curve as weighted rows: `F(t) = sum_j w_j(t) row_j`, with `row_j` of
    /// [`dims`](Curve::dims) values (row-major here) and the weights from
    /// [`weights_at`](WindowCurve::weights_at). Every family is linear in its per-value
    /// coefficients: the Bezier's rows are its control points, the sine's its constant and
    /// each sine's sine and cosine coefficients, the line's its two ends. A linear map applied
    /// to the rows once (a decoder's first layer) is then applied to the curve at any time
    /// for the cost of the weights.
    #[must_use]
    pub(crate) fn rows(&self) -> Vec<f64> {
        match self {
            WindowCurve::Bezier(b) => b.points().to_vec(),
            WindowCurve::Sine(s) => s.rows(),
            WindowCurve::Lerp(l) => l.params(),
        }
    }

    /// Number of [`rows`](WindowCurve::rows), at most `MAX_ROWS`.
    #[must_use]
    pub(crate) fn row_count(&self) -> usize {
        match self {
            WindowCurve::Bezier(b) => b.degree() + 1,
            WindowCurve::Sine(s) => 1 + 2 * s.frequencies().len(),
            WindowCurve::Lerp(_) => 2,
        }
    }

    /// Writes the weights of the [`rows`](WindowCurve::rows) at `t` (in the domain) into
    /// `out` (of [`row_count`](WindowCurve::row_count) values).
    #[inline]
    pub(crate) fn weights_at(&self, t: f64, out: &mut [f64]) {
        match self {
            WindowCurve::Bezier(b) => bernstein(b.degree(), b.parameter_at(t), out),
            WindowCurve::Sine(s) => s.weights_at(t, out),
            WindowCurve::Lerp(l) => {
                let u = (t - l.domain().start) / l.domain().length();
                out[0] = 1.0 - u;
                out[1] = u;
            }
        }
    }

    /// Rebuilds a window curve from what [`params`](WindowCurve::params) gave.
    pub(crate) fn from_params(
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

/// Window curves end to end over a clip's whole domain; see the [module docs](crate::curve).
#[derive(Clone, Debug, PartialEq)]
pub struct Piecewise {
    windows: Vec<WindowCurve>,
    /// `windows[i].domain().start`, for locating a time by binary search.
    starts: Vec<f64>,
}

impl Piecewise {
    /// Joins windows that follow each other without gaps (each starts where the previous ends).
    pub(crate) fn new(windows: Vec<WindowCurve>) -> Result<Self, ParamsError> {
        let first = windows.first().ok_or(ParamsError::Empty)?;
        let dims = first.dims();
        let mut previous_end = first.domain().start;
        for (index, w) in windows.iter().enumerate() {
            if w.dims() != dims {
                return Err(ParamsError::DimsMismatch {
                    index,
                    expected: dims,
                    got: w.dims(),
                });
            }
            let domain = w.domain();
            if domain.start != previous_end {
                return Err(ParamsError::NotContiguous {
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
    pub(crate) fn windows(&self) -> &[WindowCurve] {
        &self.windows
    }

    /// The number of windows.
    #[must_use]
    pub fn window_count(&self) -> usize {
        self.windows.len()
    }

    /// The windows, taken back.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn into_windows(self) -> Vec<WindowCurve> {
        self.windows
    }

    /// Index of the window that samples `t` (the later one at a shared boundary, where both
    /// give the same value); times outside the domain map to the first or last window.
    #[must_use]
    #[inline]
    pub(crate) fn window_index(&self, t: f64) -> usize {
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

    /// The module's example.
    #[test]
    fn two_lines_join() {
        let a = WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(0.0, 1.0), &[0.0, 1.0])
            .unwrap();
        let b = WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(1.0, 3.0), &[1.0, 0.0])
            .unwrap();
        let clip = Piecewise::new(vec![a, b]).unwrap();
        let mut out = [0.0];
        clip.sample_unchecked(2.0, &mut out);
        assert_eq!(out, [0.5]);
        assert_eq!(clip.domain(), Interval::new(0.0, 3.0));
    }

    fn lerp(start: f64, end: f64, a: f64, b: f64) -> WindowCurve {
        WindowCurve::from_params(Encoding::Lerp, 1, Interval::new(start, end), &[a, b]).unwrap()
    }

    /// The weighted rows are the curve, for every family.
    #[test]
    fn weighted_rows_sample_as_the_curve() {
        let domain = Interval::new(0.5, 1.5);
        let dims = 3;
        let params = |n: usize| -> Vec<f64> { (0..n).map(|i| (i as f64 * 0.37).sin()).collect() };
        let bezier = Encoding::Bezier { control_points: 2 };
        let mut bezier_params = params(bezier.param_count(dims));
        // Increasing time controls for the inner points.
        bezier_params[0] = 0.3;
        bezier_params[1] = 0.7;
        let sine = Encoding::Sine {
            curves: 2,
            local_curves: 3,
        };
        let mut sine_params = params(sine.param_count(dims));
        for (k, w) in sine_params[..5].iter_mut().enumerate() {
            *w = 2.0 + k as f64;
        }
        for (encoding, p) in [
            (bezier, bezier_params),
            (sine, sine_params),
            (Encoding::Lerp, params(Encoding::Lerp.param_count(dims))),
        ] {
            let curve = WindowCurve::from_params(encoding, dims, domain, &p).unwrap();
            let rows = curve.rows();
            let n = curve.row_count();
            assert!(n <= MAX_ROWS);
            assert_eq!(rows.len(), n * dims, "{encoding:?}");
            let (mut direct, mut weights) = ([0.0; 3], [0.0; MAX_ROWS]);
            for t in [0.5, 0.61, 0.9, 1.33, 1.5] {
                curve.sample_unchecked(t, &mut direct);
                curve.weights_at(t, &mut weights[..n]);
                for d in 0..dims {
                    let weighted: f64 = (0..n).map(|j| weights[j] * rows[j * dims + d]).sum();
                    assert!((weighted - direct[d]).abs() < 1e-12, "{encoding:?} t {t}");
                }
            }
        }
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
            Err(ParamsError::NotContiguous { index: 1, .. })
        ));
        assert_eq!(Piecewise::new(vec![]), Err(ParamsError::Empty));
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
