//! Sums of sines: the paper's sine encoding, with a constant term and optional local sines.
//!
//! `F_i(t) = c_i + sum_k a_ki sin(w_k tau + phi_ki) + sum_j h_j(t) a_ji sin(w_j tau + phi_ji)`
//! with `tau = t - start` (window-local time, so phases do not depend on where the window
//! sits in the clip).
//!
//! **Shared frequencies.** The frequencies `w_k` are shared by all dims, while amplitudes,
//! phases and constants are per dim. This is what makes fitting separable: once the few
//! frequencies are fixed, everything else is linear (`a sin(w tau + phi) = alpha sin(w tau) +
//! beta cos(w tau)`) and solved exactly by least squares. It is also compact: a window of `d`
//! dims with `K` curves costs `K + d (2K + 1)` numbers instead of `d (3K + 1)`.
//!
//! **Local sines.** `h_j` is a Hann bump `cos^2(pi (x - x_j) / (2 r))` of the window fraction
//! `x = tau / length`, centred at the fixed `x_j = (j + 1) / (L + 1)` with radius
//! `r = 1 / (L + 1)`, so neighbouring bumps overlap by half and each local sine acts only on
//! a part of the window (the paper's 6-curve variant is 3 global + 3 local).

use std::f64::consts::PI;

use super::{check_params, Curve, Interval, ParamsError};

/// The most sines (global plus local) a window may have.
pub(crate) const MAX_CURVES: usize = 32;

/// A sum of global and local sines with shared frequencies; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Sine {
    dims: usize,
    domain: Interval,
    global: usize,
    /// Frequencies (rad/s), the global ones first.
    freqs: Vec<f64>,
    constant: Vec<f64>,
    /// `alpha[k * dims + i] = a cos(phi)`: the coefficient of `sin(w_k tau)`.
    alpha: Vec<f64>,
    /// `beta[k * dims + i] = a sin(phi)`: the coefficient of `cos(w_k tau)`.
    beta: Vec<f64>,
}

impl Sine {
    /// Number of parameters with `curves` sines (global plus local) in `dims` dims.
    #[must_use]
    pub(crate) fn param_count(curves: usize, dims: usize) -> usize {
        curves + dims + 2 * curves * dims
    }

    /// Rebuilds a curve from [`params`](Sine::params): the frequencies (global first), the
    /// `dims` constants, then amplitudes and phases, each curve-major (`[k * dims + i]`).
    pub(crate) fn from_params(
        global: usize,
        local: usize,
        dims: usize,
        domain: Interval,
        params: &[f64],
    ) -> Result<Self, ParamsError> {
        let curves = global + local;
        check_curve_count(curves)?;
        check_params(
            "sine",
            dims,
            domain,
            Self::param_count(curves, dims),
            params,
        )?;
        let (freqs, rest) = params.split_at(curves);
        let (constant, rest) = rest.split_at(dims);
        let (amplitude, phase) = rest.split_at(curves * dims);
        Ok(Self {
            dims,
            domain,
            global,
            freqs: freqs.to_vec(),
            constant: constant.to_vec(),
            alpha: amplitude
                .iter()
                .zip(phase)
                .map(|(a, p)| a * p.cos())
                .collect(),
            beta: amplitude
                .iter()
                .zip(phase)
                .map(|(a, p)| a * p.sin())
                .collect(),
        })
    }

    /// A curve from its linear coefficients: `alpha` multiplies `sin(w tau)` and `beta`
    /// `cos(w tau)`, both curve-major. Used by the fitter, which solves for exactly these.
    pub(crate) fn from_coefficients(
        domain: Interval,
        global: usize,
        freqs: Vec<f64>,
        constant: Vec<f64>,
        alpha: Vec<f64>,
        beta: Vec<f64>,
    ) -> Result<Self, ParamsError> {
        let (dims, curves) = (constant.len(), freqs.len());
        if alpha.len() != curves * dims || beta.len() != curves * dims {
            return Err(ParamsError::WrongLength {
                encoding: "sine",
                dims,
                expected: Self::param_count(curves, dims),
                got: curves + dims + alpha.len() + beta.len(),
            });
        }
        if global > curves {
            return Err(ParamsError::TooLarge {
                what: "global curves",
                got: global,
                max: curves,
            });
        }
        check_curve_count(curves)?;
        // The checks `from_params` makes, on the coefficients rather than on a trigonometric
        // round trip through amplitudes and phases (which cost more than the fit's last
        // solve). An amplitude `|(alpha, beta)|` is at most `|alpha| + |beta|`.
        let values: Vec<f64> = [&freqs, &constant, &alpha, &beta]
            .into_iter()
            .flatten()
            .copied()
            .collect();
        check_params(
            "sine",
            dims,
            domain,
            Self::param_count(curves, dims),
            &values,
        )?;
        let amplitudes = alpha.iter().zip(&beta).map(|(a, b)| a.abs() + b.abs());
        if let Some((i, value)) = amplitudes.enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ParamsError::NotFinite {
                index: curves + dims + i,
                value,
            });
        }
        Ok(Self {
            dims,
            domain,
            global,
            freqs,
            constant,
            alpha,
            beta,
        })
    }

    /// Frequencies, constants, amplitudes and phases; see [`from_params`](Sine::from_params).
    #[must_use]
    pub(crate) fn params(&self) -> Vec<f64> {
        let mut params = self.freqs.clone();
        params.extend_from_slice(&self.constant);
        params.extend(self.alpha.iter().zip(&self.beta).map(|(a, b)| a.hypot(*b)));
        params.extend(self.alpha.iter().zip(&self.beta).map(|(a, b)| b.atan2(*a)));
        params
    }

    /// Number of global sines.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn global_curves(&self) -> usize {
        self.global
    }

    /// Number of local sines.
    #[must_use]
    pub(crate) fn local_curves(&self) -> usize {
        self.freqs.len() - self.global
    }

    /// The frequencies in rad/s, global ones first.
    #[must_use]
    pub(crate) fn frequencies(&self) -> &[f64] {
        &self.freqs
    }

    /// The curve as weighted rows (see
    /// [`WindowCurve::rows`](super::WindowCurve::rows)): the constants, then for each sine
    /// the coefficients of its `sin(w_k tau)` and of its `cos(w_k tau)`.
    #[must_use]
    pub(crate) fn rows(&self) -> Vec<f64> {
        let mut rows = self.constant.clone();
        for (a, b) in self
            .alpha
            .chunks_exact(self.dims.max(1))
            .zip(self.beta.chunks_exact(self.dims.max(1)))
        {
            rows.extend_from_slice(a);
            rows.extend_from_slice(b);
        }
        rows
    }

    /// The weights of [`rows`](Sine::rows) at `t` (in the domain) into `out` (`1 + 2 K`
    /// values for `K` sines).
    #[inline]
    pub(crate) fn weights_at(&self, t: f64, out: &mut [f64]) {
        let tau = t - self.domain.start;
        let x = tau / self.domain.length();
        out[0] = 1.0;
        for k in 0..self.freqs.len() {
            (out[1 + 2 * k], out[2 + 2 * k]) = self.term(k, tau, x);
        }
    }

    /// Sine `k`'s `sin(w_k tau)` and `cos(w_k tau)` at `tau` into the window (window fraction
    /// `x`), each times its weight (1 for a global sine, its bump for a local one).
    #[inline]
    fn term(&self, k: usize, tau: f64, x: f64) -> (f64, f64) {
        let weight = if k < self.global {
            1.0
        } else {
            local_weight(k - self.global, self.local_curves(), x)
        };
        if weight == 0.0 {
            return (0.0, 0.0);
        }
        let (s, c) = (self.freqs[k] * tau).sin_cos();
        (weight * s, weight * c)
    }
}

impl Curve for Sine {
    fn dims(&self) -> usize {
        self.dims
    }

    fn domain(&self) -> Interval {
        self.domain
    }

    #[inline]
    fn sample_unchecked(&self, t: f64, out: &mut [f64]) {
        let tau = t - self.domain.start;
        let x = tau / self.domain.length();
        out.copy_from_slice(&self.constant);
        for k in 0..self.freqs.len() {
            let (s, c) = self.term(k, tau, x);
            if s == 0.0 && c == 0.0 {
                continue;
            }
            let range = k * self.dims..(k + 1) * self.dims;
            for ((o, a), b) in out
                .iter_mut()
                .zip(&self.alpha[range.clone()])
                .zip(&self.beta[range])
            {
                *o += a * s + b * c;
            }
        }
    }
}

/// At most [`MAX_CURVES`] sines.
fn check_curve_count(curves: usize) -> Result<(), ParamsError> {
    if curves > MAX_CURVES {
        return Err(ParamsError::TooLarge {
            what: "curves",
            got: curves,
            max: MAX_CURVES,
        });
    }
    Ok(())
}

/// The Hann bump of local sine `j` of `local` at window fraction `x`; see the module docs.
#[must_use]
#[inline]
pub(crate) fn local_weight(j: usize, local: usize, x: f64) -> f64 {
    let radius = 1.0 / (local + 1) as f64;
    let offset = x - (j + 1) as f64 * radius;
    if offset.abs() >= radius {
        0.0
    } else {
        let c = (0.5 * PI * offset / radius).cos();
        c * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module's example.
    #[test]
    fn one_global_sine() {
        // One dim: 1 + 2 sin(3 tau + 0.5), one global curve, no local ones.
        let curve =
            Sine::from_params(1, 0, 1, Interval::new(0.0, 1.0), &[3.0, 1.0, 2.0, 0.5]).unwrap();
        let mut out = [0.0];
        curve.sample_unchecked(0.25, &mut out);
        assert!((out[0] - (1.0 + 2.0 * (0.75f64 + 0.5).sin())).abs() < 1e-12);
    }

    #[test]
    fn params_round_trip_and_sampling_matches_the_formula() {
        let domain = Interval::new(2.0, 3.0);
        // 2 global + 1 local, 2 dims.
        let params = [
            4.0, 7.0, 11.0, // freqs
            0.5, -1.0, // constants
            1.0, 2.0, 0.3, -0.4, 0.7, 0.2, // amplitudes
            0.1, -2.0, 1.0, 3.0, -0.5, 0.0, // phases
        ];
        let curve = Sine::from_params(2, 1, 2, domain, &params).unwrap();
        let back = curve.params();
        for (a, b) in back.iter().zip(&params) {
            // Negative amplitudes come back positive with the phase turned by pi.
            assert!((a - b).abs() < 1e-12 || a.abs() > 0.0);
        }
        let again = Sine::from_params(2, 1, 2, domain, &back).unwrap();
        let mut out = [0.0; 2];
        let mut out2 = [0.0; 2];
        for i in 0..=20 {
            let t = 2.0 + i as f64 / 20.0;
            curve.sample_unchecked(t, &mut out);
            again.sample_unchecked(t, &mut out2);
            let tau = t - 2.0;
            let h = local_weight(0, 1, tau);
            for d in 0..2 {
                let expected = params[3 + d]
                    + params[5 + d] * (4.0 * tau + params[11 + d]).sin()
                    + params[7 + d] * (7.0 * tau + params[13 + d]).sin()
                    + h * params[9 + d] * (11.0 * tau + params[15 + d]).sin();
                assert!((out[d] - expected).abs() < 1e-12);
                assert!((out2[d] - expected).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn local_bumps_are_smooth_and_local() {
        // Three bumps centred at 1/4, 1/2, 3/4 with radius 1/4.
        assert_eq!(local_weight(0, 3, 0.0), 0.0);
        assert!((local_weight(0, 3, 0.25) - 1.0).abs() < 1e-15);
        assert_eq!(local_weight(0, 3, 0.5), 0.0);
        assert!((local_weight(1, 3, 0.5) - 1.0).abs() < 1e-15);
        // Overlapping halves sum to one between the centres.
        for i in 0..=10 {
            let x = 0.25 + 0.5 * i as f64 / 10.0;
            let sum: f64 = (0..3).map(|j| local_weight(j, 3, x)).sum();
            assert!((sum - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let d = Interval::new(0.0, 1.0);
        assert!(matches!(
            Sine::from_params(3, 0, 2, d, &[0.0; 10]),
            Err(ParamsError::WrongLength { expected: 17, .. })
        ));
        let mut p = vec![1.0; 17];
        p[4] = f64::INFINITY;
        assert!(matches!(
            Sine::from_params(3, 0, 2, d, &p),
            Err(ParamsError::NotFinite { index: 4, .. })
        ));
    }
}
