//! Fitting [`Sine`] windows: only the shared frequencies are nonlinear.
//!
//! For fixed frequencies the design is `[1, h_k sin(w_k tau), h_k cos(w_k tau)]` (with
//! `h_k = 1` for global sines and the Hann bump for local ones), and constants, `alpha =
//! a cos(phi)` and `beta = a sin(phi)` follow by linear least squares. Frequencies start at
//! the largest peaks of the window's spectrum (summed over dims, as the reference does) and
//! are refined by Levenberg-Marquardt on the projected objective.

use std::f64::consts::PI;

use super::lm::{LevenbergMarquardt, Separable};
use super::lsq::Linear;
use super::{FitError, Window};
use crate::curve::sine::local_weight;
use crate::curve::Sine;

/// The projected sine problem of one window.
struct SineProblem<'a> {
    window: Window<'a>,
    pinned: bool,
    /// `h_k(tau_m)`, curve-major.
    weights: Vec<f64>,
    /// `rows x (1 + 2p)`, column-major.
    design: Vec<f64>,
    /// Derivatives of the sin and cos columns with respect to their frequency, curve-major.
    dsin: Vec<f64>,
    dcos: Vec<f64>,
    residual: Vec<f64>,
    linear: Linear,
}

impl SineProblem<'_> {
    fn curves(&self) -> usize {
        self.weights.len() / self.window.rows
    }
}

impl Separable for SineProblem<'_> {
    fn cost(&mut self, freqs: &[f64]) -> f64 {
        let rows = self.window.rows;
        let tau = self.window.tau;
        self.design[..rows].fill(1.0);
        for (k, &w) in freqs.iter().enumerate() {
            for m in 0..rows {
                let h = self.weights[k * rows + m];
                let (s, c) = (w * tau[m]).sin_cos();
                self.design[(1 + 2 * k) * rows + m] = h * s;
                self.design[(2 + 2 * k) * rows + m] = h * c;
                self.dsin[k * rows + m] = h * tau[m] * c;
                self.dcos[k * rows + m] = -h * tau[m] * s;
            }
        }
        self.linear.solve(
            &self.design,
            self.window.z,
            rows,
            self.window.dims,
            self.pinned,
        )
    }

    fn derivatives(&mut self, gradient: &mut [f64], gauss_newton: &mut [f64]) {
        let (rows, dims) = (self.window.rows, self.window.dims);
        let p = self.curves();
        let coef = self.linear.coefficients();
        let alpha = |k: usize| &coef[(1 + 2 * k) * dims..(2 + 2 * k) * dims];
        let beta = |k: usize| &coef[(2 + 2 * k) * dims..(3 + 2 * k) * dims];
        // g_k = alpha_k . (R^T u_k) + beta_k . (R^T v_k) for the residual R = A c - Z.
        if self.pinned {
            // The constrained residual plus the boundary multipliers (envelope theorem).
            residual(
                &self.design,
                coef,
                self.window.z,
                rows,
                dims,
                &mut self.residual,
            );
            self.linear.add_multipliers(&mut self.residual);
            for (k, g) in gradient.iter_mut().enumerate() {
                let (u, v) = (
                    &self.dsin[k * rows..(k + 1) * rows],
                    &self.dcos[k * rows..(k + 1) * rows],
                );
                *g = rank_two_dot(&self.residual, u, v, alpha(k), beta(k));
            }
        }
        // Kaufman: J_k = P (u_k alpha_k^T + v_k beta_k^T) with P the projection off the design.
        for k in 0..p {
            self.linear
                .project_out(&mut self.dsin[k * rows..(k + 1) * rows]);
            self.linear
                .project_out(&mut self.dcos[k * rows..(k + 1) * rows]);
        }
        if !self.pinned {
            // Unconstrained, R = -P Z (up to the tiny ridge), so R^T u = -Z^T (P u): no
            // residual needed.
            for (k, g) in gradient.iter_mut().enumerate() {
                let (u, v) = (
                    &self.dsin[k * rows..(k + 1) * rows],
                    &self.dcos[k * rows..(k + 1) * rows],
                );
                *g = -rank_two_dot(self.window.z, u, v, alpha(k), beta(k));
            }
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        for j in 0..p {
            for l in j..p {
                let (uj, vj) = (
                    &self.dsin[j * rows..(j + 1) * rows],
                    &self.dcos[j * rows..(j + 1) * rows],
                );
                let (ul, vl) = (
                    &self.dsin[l * rows..(l + 1) * rows],
                    &self.dcos[l * rows..(l + 1) * rows],
                );
                let value = dot(uj, ul) * dot(alpha(j), alpha(l))
                    + dot(uj, vl) * dot(alpha(j), beta(l))
                    + dot(vj, ul) * dot(beta(j), alpha(l))
                    + dot(vj, vl) * dot(beta(j), beta(l));
                gauss_newton[j * p + l] = value;
                gauss_newton[l * p + j] = value;
            }
        }
    }
}

/// `<X, u a^T + v b^T>` for `X` of `rows x dims` (row-major): the gradient's inner product.
fn rank_two_dot(x: &[f64], u: &[f64], v: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let mut sum = 0.0;
    for ((xm, um), vm) in x.chunks_exact(a.len()).zip(u).zip(v) {
        for ((xi, ai), bi) in xm.iter().zip(a).zip(b) {
            sum += xi * (um * ai + vm * bi);
        }
    }
    sum
}

/// `out = A c - Z` for design `a` (column-major), coefficients `c` (row per column).
pub(super) fn residual(
    a: &[f64],
    c: &[f64],
    z: &[f64],
    rows: usize,
    dims: usize,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.extend(z.iter().map(|v| -v));
    for (col, cj) in c.chunks_exact(dims).enumerate() {
        let column = &a[col * rows..(col + 1) * rows];
        for (r, &am) in out.chunks_exact_mut(dims).zip(column) {
            if am != 0.0 {
                for (ri, ci) in r.iter_mut().zip(cj) {
                    *ri += am * ci;
                }
            }
        }
    }
}

/// Fits `global + local` sines to the window; with `pinned` the curve passes exactly through
/// the window's first and last samples (so neighbouring windows meet).
pub(super) fn fit(
    window: Window<'_>,
    global: usize,
    local: usize,
    pinned: bool,
) -> Result<(Sine, f64), FitError> {
    let rows = window.rows;
    let curves = global + local;
    if curves > crate::curve::sine::MAX_CURVES {
        return Err(crate::curve::ParamsError::TooLarge {
            what: "sine curves",
            got: curves,
            max: crate::curve::sine::MAX_CURVES,
        }
        .into());
    }
    let length = window.tau[rows - 1];
    let mut weights = vec![1.0; curves * rows];
    for j in 0..local {
        for (m, &t) in window.tau.iter().enumerate() {
            weights[(global + j) * rows + m] = local_weight(j, local, t / length);
        }
    }
    let problem = SineProblem {
        window,
        pinned,
        weights,
        design: vec![0.0; (1 + 2 * curves) * rows],
        dsin: vec![0.0; curves * rows],
        dcos: vec![0.0; curves * rows],
        residual: Vec::with_capacity(rows * window.dims),
        linear: Linear::default(),
    };
    let peaks = spectrum_peaks(&window, global.max(local));
    let mut start: Vec<f64> = peaks[..global].to_vec();
    start.extend_from_slice(&peaks[..local]);
    let (problem, theta, cost) = LevenbergMarquardt::default().minimise(problem, &start, 100)?;
    let dims = window.dims;
    let coef = problem.linear.coefficients();
    let mut freqs = theta.as_slice().to_vec();
    let mut alpha = Vec::with_capacity(curves * dims);
    let mut beta = Vec::with_capacity(curves * dims);
    for (k, w) in freqs.iter_mut().enumerate() {
        // sin(-w t) = -sin(w t): keep frequencies positive.
        let sign = if *w < 0.0 { -1.0 } else { 1.0 };
        *w *= sign;
        alpha.extend(
            coef[(1 + 2 * k) * dims..(2 + 2 * k) * dims]
                .iter()
                .map(|a| sign * a),
        );
        beta.extend_from_slice(&coef[(2 + 2 * k) * dims..(3 + 2 * k) * dims]);
    }
    let sine = Sine::from_coefficients(
        window.domain,
        global,
        freqs,
        coef[..dims].to_vec(),
        alpha,
        beta,
    )?;
    Ok((sine, cost))
}

/// The `count` frequencies (rad/s) with the largest spectrum summed over dims (the DFT at
/// the bins of `rows` evenly spaced samples over the window, like NumPy's `rfft`), largest
/// first; half bins fill in when the window has fewer bins than `count`.
fn spectrum_peaks(window: &Window<'_>, count: usize) -> Vec<f64> {
    let (rows, dims) = (window.rows, window.dims);
    let step = window.tau[rows - 1] / (rows - 1) as f64;
    let base = 2.0 * PI / (rows as f64 * step);
    let mut mean = vec![0.0; dims];
    for z in window.z.chunks_exact(dims) {
        for (m, v) in mean.iter_mut().zip(z) {
            *m += v / rows as f64;
        }
    }
    let mut re = vec![0.0; dims];
    let mut im = vec![0.0; dims];
    let mut bins: Vec<(f64, f64)> = (1..=rows / 2)
        .map(|j| {
            let w = base * j as f64;
            re.fill(0.0);
            im.fill(0.0);
            for (z, &t) in window.z.chunks_exact(dims).zip(window.tau) {
                let (s, c) = (w * t).sin_cos();
                for i in 0..dims {
                    let v = z[i] - mean[i];
                    re[i] += v * c;
                    im[i] -= v * s;
                }
            }
            let power: f64 = re.iter().zip(&im).map(|(a, b)| a.hypot(*b)).sum();
            (w, power)
        })
        .collect();
    bins.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut peaks: Vec<f64> = bins.iter().map(|b| b.0).take(count).collect();
    let mut half = 0;
    while peaks.len() < count {
        peaks.push(base * (half as f64 + 0.5));
        half += 1;
    }
    peaks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::Interval;

    /// The analytic gradient of the projected objective against central differences.
    #[test]
    fn gradient_matches_finite_differences() {
        let rows = 30;
        let dims = 3;
        let tau: Vec<f64> = (0..rows).map(|i| i as f64 / 30.0).collect();
        let z: Vec<f64> = tau
            .iter()
            .flat_map(|t| {
                [
                    (3.0 * t).sin() + t,
                    (5.0 * t).cos(),
                    (9.0 * t + 1.0).sin() * t,
                ]
            })
            .collect();
        for (global, local) in [(3, 0), (2, 2)] {
            for pinned in [false, true] {
                let window = Window {
                    domain: Interval::new(0.0, tau[rows - 1]),
                    tau: &tau,
                    z: &z,
                    rows,
                    dims,
                };
                let curves = global + local;
                let mut weights = vec![1.0; curves * rows];
                for j in 0..local {
                    for (m, &t) in tau.iter().enumerate() {
                        weights[(global + j) * rows + m] =
                            local_weight(j, local, t / tau[rows - 1]);
                    }
                }
                let mut problem = SineProblem {
                    window,
                    pinned,
                    weights,
                    design: vec![0.0; (1 + 2 * curves) * rows],
                    dsin: vec![0.0; curves * rows],
                    dcos: vec![0.0; curves * rows],
                    residual: Vec::new(),
                    linear: Linear::default(),
                };
                let theta: Vec<f64> = [4.0, 6.5, 11.0, 7.5][..curves].to_vec();
                problem.cost(&theta);
                let mut g = vec![0.0; curves];
                let mut h = vec![0.0; curves * curves];
                problem.derivatives(&mut g, &mut h);
                for k in 0..curves {
                    let e = 1e-6;
                    let mut plus = theta.clone();
                    plus[k] += e;
                    let mut minus = theta.clone();
                    minus[k] -= e;
                    let numeric = (problem.cost(&plus) - problem.cost(&minus)) / (2.0 * e);
                    assert!(
                        (numeric - g[k]).abs() < 1e-5 * (1.0 + numeric.abs()),
                        "pinned {pinned} local {local} k {k}: {numeric} vs {}",
                        g[k]
                    );
                }
            }
        }
    }
}
