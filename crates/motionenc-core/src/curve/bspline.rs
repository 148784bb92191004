//! Uniform B-splines over one interval: the segments of the error-bounded tracks.
//!
//! A spline of degree 1 or 3 with `segments` equal spans over `[start, end]` has
//! `segments + degree` control points; between knots it is a polynomial (a cubic span is a
//! cubic Bezier segment whose time channel is the identity, so it needs no inversion), and the
//! spans join with continuous position (degree 1) or continuous velocity and acceleration
//! (degree 3). The basis weights are non-negative and sum to one, which is what lets the
//! encoder bound the effect of rounding the control points: no sample moves further than the
//! largest rounding of its control points.

/// The shape of a uniform spline: its degree (1 or 3) and number of equal spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Spline {
    pub degree: u32,
    pub segments: u32,
}

impl Spline {
    /// Number of control points.
    #[must_use]
    #[inline]
    pub(crate) fn controls(self) -> usize {
        (self.segments + self.degree) as usize
    }

    /// The first control point acting at parameter `u` (in spans, clamped to
    /// `[0, segments]`) and the `degree + 1` weights of it and its successors (unused weights
    /// are zero).
    #[must_use]
    #[inline]
    pub(crate) fn weights(self, u: f64) -> (usize, [f64; 4]) {
        let last = f64::from(self.segments - 1);
        let span = u.clamp(0.0, last).floor();
        let f = (u - span).clamp(0.0, 1.0);
        let w = if self.degree == 1 {
            [1.0 - f, f, 0.0, 0.0]
        } else {
            cubic_weights(f)
        };
        (span as usize, w)
    }
}

/// The four uniform cubic B-spline weights at fraction `f` of a span.
#[must_use]
#[inline]
pub(crate) fn cubic_weights<T>(f: T) -> [T; 4]
where
    T: Copy
        + std::ops::Mul<Output = T>
        + std::ops::Div<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Add<Output = T>
        + From<f32>,
{
    // Small integers only: exact in any float type.
    let one = T::from(1.0);
    let six = T::from(6.0);
    let g = one - f;
    let f2 = f * f;
    let f3 = f2 * f;
    [
        g * g * g / six,
        (T::from(3.0) * f3 - T::from(6.0) * f2 + T::from(4.0)) / six,
        (T::from(-3.0) * f3 + T::from(3.0) * f2 + T::from(3.0) * f + one) / six,
        f3 / six,
    ]
}

/// Why a spline cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub(crate) enum SplineFitError {
    #[error("a spline of degree {0} is not supported (1 or 3)")]
    Degree(u32),
    #[error("{values} values for {times} times of {dims} dims")]
    Shape {
        values: usize,
        times: usize,
        dims: usize,
    },
    #[error("the least-squares system is singular")]
    Singular,
}

/// Least-squares fits of one spline shape at one set of times: the normal matrix is factored
/// once and reused for every track sampled at those times.
#[derive(Clone, Debug)]
pub(crate) struct Fitter {
    spline: Spline,
    /// Per time: the first control point and the weights.
    terms: Vec<(usize, [f64; 4])>,
    normal: Banded,
}

impl Fitter {
    /// The fitter of `spline` over `[start, end]` at `times`.
    pub(crate) fn new(
        spline: Spline,
        start: f64,
        end: f64,
        times: &[f64],
    ) -> Result<Fitter, SplineFitError> {
        if spline.degree != 1 && spline.degree != 3 {
            return Err(SplineFitError::Degree(spline.degree));
        }
        if spline.segments == 0 {
            return Err(SplineFitError::Shape {
                values: 0,
                times: times.len(),
                dims: 0,
            });
        }
        let n = spline.controls();
        let band = spline.degree.max(2) as usize; // the smoothing penalty reaches two neighbours
        let mut normal = Banded::new(n, band);
        let scale = f64::from(spline.segments) / (end - start).max(f64::MIN_POSITIVE);
        let k = spline.degree as usize + 1;
        let terms: Vec<(usize, [f64; 4])> = times
            .iter()
            .map(|&t| spline.weights((t - start) * scale))
            .collect();
        for (first, w) in &terms {
            for a in 0..k {
                for b in 0..=a {
                    normal.add(first + a, first + b, w[a] * w[b]);
                }
            }
        }
        let penalty = 1e-9 * (times.len() as f64 / n as f64).max(1.0);
        for c in 0..n.saturating_sub(2) {
            let d = [1.0, -2.0, 1.0];
            for a in 0..3 {
                for b in 0..=a {
                    normal.add(c + a, c + b, penalty * d[a] * d[b]);
                }
            }
        }
        normal.cholesky()?;
        Ok(Fitter {
            spline,
            terms,
            normal,
        })
    }

    /// The spline this fitter fits.
    #[cfg_attr(not(feature = "encode"), allow(dead_code))]
    #[must_use]
    pub(crate) fn spline(&self) -> Spline {
        self.spline
    }

    /// The control points closest to `values` (frame-major, `dims` per time).
    pub(crate) fn fit(&self, values: &[f64], dims: usize) -> Result<Vec<f64>, SplineFitError> {
        if values.len() != self.terms.len() * dims {
            return Err(SplineFitError::Shape {
                values: values.len(),
                times: self.terms.len(),
                dims,
            });
        }
        let k = self.spline.degree as usize + 1;
        let mut rhs = vec![0.0; self.spline.controls() * dims];
        for ((first, w), sample) in self.terms.iter().zip(values.chunks_exact(dims)) {
            let rows = &mut rhs[first * dims..(first + k) * dims];
            for (row, &wa) in rows.chunks_exact_mut(dims).zip(&w[..k]) {
                for (r, &v) in row.iter_mut().zip(sample) {
                    *r += wa * v;
                }
            }
        }
        self.normal.solve(&mut rhs, dims);
        Ok(rhs)
    }
}

/// A symmetric positive definite band matrix, its lower band stored row by row.
#[derive(Clone, Debug)]
struct Banded {
    n: usize,
    band: usize,
    /// `a[i * (band + 1) + (band - (i - j))]` holds `A[i][j]` for `i - band <= j <= i`.
    a: Vec<f64>,
}

impl Banded {
    fn new(n: usize, band: usize) -> Banded {
        Banded {
            n,
            band,
            a: vec![0.0; n * (band + 1)],
        }
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        i * (self.band + 1) + self.band - (i - j)
    }

    #[inline]
    fn add(&mut self, i: usize, j: usize, v: f64) {
        let at = self.at(i, j);
        self.a[at] += v;
    }

    /// In-place Cholesky factor `L` (LAPACK's `dpbtrf` for the lower band).
    fn cholesky(&mut self) -> Result<(), SplineFitError> {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.band);
            for j in lo..=i {
                let mut sum = self.a[self.at(i, j)];
                for k in lo.max(j.saturating_sub(self.band))..j {
                    sum -= self.a[self.at(i, k)] * self.a[self.at(j, k)];
                }
                if i == j {
                    if sum <= 0.0 || !sum.is_finite() {
                        return Err(SplineFitError::Singular);
                    }
                    let at = self.at(i, i);
                    self.a[at] = sum.sqrt();
                } else {
                    let at = self.at(i, j);
                    self.a[at] = sum / self.a[self.at(j, j)];
                }
            }
        }
        Ok(())
    }

    /// Solves `L L^T x = b` in place for `dims` right-hand sides stored row-interleaved.
    fn solve(&self, b: &mut [f64], dims: usize) {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.band);
            for d in 0..dims {
                let mut sum = b[i * dims + d];
                for k in lo..i {
                    sum -= self.a[self.at(i, k)] * b[k * dims + d];
                }
                b[i * dims + d] = sum / self.a[self.at(i, i)];
            }
        }
        for i in (0..self.n).rev() {
            let hi = (i + self.band).min(self.n - 1);
            for d in 0..dims {
                let mut sum = b[i * dims + d];
                for k in i + 1..=hi {
                    sum -= self.a[self.at(k, i)] * b[k * dims + d];
                }
                b[i * dims + d] = sum / self.a[self.at(i, i)];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The control points of `spline` over `[start, end]` closest in least squares to
    /// `values` at `times`.
    fn fit(
        spline: Spline,
        start: f64,
        end: f64,
        times: &[f64],
        values: &[f64],
        dims: usize,
    ) -> Result<Vec<f64>, SplineFitError> {
        Fitter::new(spline, start, end, times)?.fit(values, dims)
    }

    #[test]
    fn a_line_is_reproduced() {
        let times: Vec<f64> = (0..20).map(|i| f64::from(i) / 19.0).collect();
        let values: Vec<f64> = times.iter().map(|t| 2.0 * t + 1.0).collect();
        let spline = Spline {
            degree: 3,
            segments: 4,
        };
        let controls = fit(spline, 0.0, 1.0, &times, &values, 1).unwrap();
        let (first, weights) = spline.weights(0.5 * 4.0); // t = 0.5 is 2 of the 4 spans
        let y: f64 = (0..4).map(|k| weights[k] * controls[first + k]).sum();
        assert!((y - 2.0).abs() < 1e-9);
    }

    #[test]
    fn weights_sum_to_one_and_are_never_negative() {
        for degree in [1, 3] {
            let s = Spline {
                degree,
                segments: 5,
            };
            for i in 0..=100 {
                let (first, w) = s.weights(f64::from(i) * 0.05);
                assert!(first + (degree as usize) < s.controls());
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                assert!(w.iter().all(|&x| x >= 0.0));
            }
        }
    }

    #[test]
    fn a_cubic_is_recovered_at_uneven_times() {
        // A cubic polynomial lies in the space of any cubic spline: the fit reproduces it.
        let times: Vec<f64> = (0..40).map(|i| (f64::from(i) / 39.0).powf(1.3)).collect();
        let poly = |t: f64| [t * t * t - 2.0 * t, 0.5 - t * t];
        let values: Vec<f64> = times.iter().flat_map(|&t| poly(t)).collect();
        let spline = Spline {
            degree: 3,
            segments: 7,
        };
        let c = fit(spline, 0.0, 1.0, &times, &values, 2).unwrap();
        for t in [0.0, 0.13, 0.5, 0.77, 1.0] {
            let (first, w) = spline.weights(t * 7.0);
            for d in 0..2 {
                let y: f64 = (0..4).map(|k| w[k] * c[(first + k) * 2 + d]).sum();
                assert!((y - poly(t)[d]).abs() < 1e-6, "{t} {d}: {y}");
            }
        }
    }

    #[test]
    fn spans_without_samples_stay_defined() {
        let times = [0.0, 0.01, 0.99, 1.0];
        let values = [0.0, 0.0, 1.0, 1.0];
        let spline = Spline {
            degree: 3,
            segments: 10,
        };
        let c = fit(spline, 0.0, 1.0, &times, &values, 1).unwrap();
        assert!(c.iter().all(|v| v.is_finite()));
    }
}
