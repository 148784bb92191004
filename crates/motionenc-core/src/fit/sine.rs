//! Fitting [`Sine`] windows: only the shared frequencies are nonlinear.
//!
//! For fixed frequencies the design is `[1, h_k sin(w_k tau), h_k cos(w_k tau)]` (with
//! `h_k = 1` for global sines and the Hann bump for local ones), and constants, `alpha =
//! a cos(phi)` and `beta = a sin(phi)` follow by linear least squares. Frequencies start at
//! the largest peaks of the window's spectrum (summed over dims, as the reference does) and
//! are refined by Levenberg-Marquardt on the projected objective, within the band
//! [`LOWEST_PHASE`] to Nyquist. Evenly spaced samples get their sines by rotation rather
//! than one libm call each.

use std::f64::consts::PI;

use super::dense::{axpy, dot, matmul, row_gram};
use super::lm::{LevenbergMarquardt, Separable};
use super::lsq::Linear;
use super::{FitError, Window};
use crate::curve::sine::local_weight;
use crate::curve::Sine;

/// The lowest frequency a fit may use, as the phase it turns through over the window: an
/// eighth of a cycle. Below it a sine is nearly a straight line over the window, the design
/// turns singular, and the fit pays for a tiny gain with huge, cancelling amplitudes (which
/// then fail in float16 and ring between samples). The bound also keeps the solver moving:
/// an unbounded frequency can drift towards zero, where the cost is flat and it stalls.
const LOWEST_PHASE: f64 = PI / 4.0;

/// The projected sine problem of one window.
///
/// The objective sees the data only through its Gram matrix `G = Z Z^T` (`rows x rows`):
/// for a design `A` the coefficients are `c = C Z` for a `cols x rows` operator `C`, so the
/// cost and its derivatives need `C G` and `C G C^T` only, and one evaluation costs the same
/// for 3 dims or 300. The coefficients themselves are solved once, at the end.
struct SineProblem<'a> {
    window: Window<'a>,
    pinned: bool,
    /// Number of global sines (the first ones; the rest are local, weighted by `h_k`).
    global: usize,
    /// `h_k(tau_m)`, curve-major.
    weights: Vec<f64>,
    /// `Z Z^T`, `rows x rows`, and its trace.
    gram: Vec<f64>,
    trace: f64,
    /// `rows x (1 + 2p)`, column-major (so row-major `A^T`).
    design: Vec<f64>,
    /// Derivatives of the sin and cos columns with respect to their frequency, curve-major.
    dsin: Vec<f64>,
    dcos: Vec<f64>,
    /// Of the last cost: `C G` (`cols x rows`), `C G C^T` (`c c^T`, `cols x cols`) and the
    /// residual's products with the coefficients, `E^T = C G C^T A^T - C G` (row `j` is
    /// `sum_d (A c - Z)[:, d] c[j, d]`, `cols x rows`).
    cg: Vec<f64>,
    cgc: Vec<f64>,
    residual: Vec<f64>,
    /// Pinned only: the multipliers' operator `Lambda` (`2 x rows`, `lambda = Lambda Z`).
    multipliers: Vec<f64>,
    /// The sample spacing when the samples are evenly spaced.
    step: Option<f64>,
    linear: Linear,
}

impl<'a> SineProblem<'a> {
    fn new(window: Window<'a>, global: usize, local: usize, pinned: bool) -> Self {
        let (rows, dims) = (window.rows, window.dims);
        let curves = global + local;
        let length = window.tau[rows - 1];
        let mut weights = vec![1.0; curves * rows];
        for j in 0..local {
            for (m, &t) in window.tau.iter().enumerate() {
                weights[(global + j) * rows + m] = local_weight(j, local, t / length);
            }
        }
        let gram = row_gram(rows, dims, window.z);
        let trace = (0..rows).map(|m| gram[m * rows + m]).sum();
        let cols = 1 + 2 * curves;
        Self {
            window,
            pinned,
            global,
            weights,
            gram,
            trace,
            design: vec![0.0; cols * rows],
            dsin: vec![0.0; curves * rows],
            dcos: vec![0.0; curves * rows],
            cg: vec![0.0; cols * rows],
            cgc: vec![0.0; cols * cols],
            residual: vec![0.0; cols * rows],
            multipliers: Vec::new(),
            step: even_step(window.tau),
            linear: Linear::default(),
        }
    }

    fn curves(&self) -> usize {
        self.weights.len() / self.window.rows
    }

    /// The design `[1, h_k sin(w_k tau), h_k cos(w_k tau)]`.
    fn build_design(&mut self, freqs: &[f64]) {
        let rows = self.window.rows;
        self.design[..rows].fill(1.0);
        for (k, &w) in freqs.iter().enumerate() {
            let (sin_col, rest) = self.design[(1 + 2 * k) * rows..].split_at_mut(rows);
            let cos_col = &mut rest[..rows];
            sin_cos_at(w, self.window.tau, self.step, sin_col, cos_col);
            if k >= self.global {
                let weights = &self.weights[k * rows..(k + 1) * rows];
                for ((s, c), h) in sin_col.iter_mut().zip(cos_col.iter_mut()).zip(weights) {
                    *s *= h;
                    *c *= h;
                }
            }
        }
    }

    /// The coefficients at `freqs` (`cols x dims`), by a direct solve on the data.
    fn coefficients(&mut self, freqs: &[f64]) -> &[f64] {
        self.build_design(freqs);
        let (rows, dims) = (self.window.rows, self.window.dims);
        self.linear
            .solve(&self.design, self.window.z, rows, dims, self.pinned);
        self.linear.coefficients()
    }
}

impl Separable for SineProblem<'_> {
    fn cost(&mut self, freqs: &[f64]) -> f64 {
        let (rows, dims) = (self.window.rows, self.window.dims);
        self.build_design(freqs);
        self.linear.factor(&self.design, rows, dims, self.pinned);
        let cols = self.design.len() / rows;
        let op = self.linear.operator();
        // C G (G is symmetric), C G C^T (symmetric too), and C G C^T A^T.
        matmul(cols, rows, rows, op, &self.gram, &mut self.cg);
        for j in 0..cols {
            let cg = &self.cg[j * rows..(j + 1) * rows];
            for l in j..cols {
                let v = dot(cg, &op[l * rows..(l + 1) * rows]);
                self.cgc[j * cols + l] = v;
                self.cgc[l * cols + j] = v;
            }
        }
        let (cgc, design) = (&self.cgc, &self.design);
        matmul(cols, cols, rows, cgc, design, &mut self.residual);
        // |A c - Z|^2 + ridge^2 |c|^2 = tr G - 2 tr(A C G) + tr(A C G C^T A^T)
        //                              + ridge^2 tr(C G C^T).
        let cross = dot(&self.design, &self.cg);
        let fit_term = dot(&self.design, &self.residual);
        let norm: f64 = (0..cols).map(|j| self.cgc[j * cols + j]).sum();
        for (e, cg) in self.residual.iter_mut().zip(&self.cg) {
            *e -= cg;
        }
        let ridge = self.linear.ridge();
        0.5 * (self.trace - 2.0 * cross + fit_term + ridge * ridge * norm).max(0.0)
    }

    fn derivatives(&mut self, gradient: &mut [f64], gauss_newton: &mut [f64]) {
        let rows = self.window.rows;
        let p = self.curves();
        let cols = 1 + 2 * p;
        let tau = self.window.tau;
        // d/dw (h sin(w tau)) = tau * (h cos(w tau)), d/dw (h cos(w tau)) = -tau * (h sin).
        for k in 0..p {
            let sin_col = &self.design[(1 + 2 * k) * rows..(2 + 2 * k) * rows];
            let cos_col = &self.design[(2 + 2 * k) * rows..(3 + 2 * k) * rows];
            let dsin = &mut self.dsin[k * rows..(k + 1) * rows];
            let dcos = &mut self.dcos[k * rows..(k + 1) * rows];
            for m in 0..rows {
                dsin[m] = tau[m] * cos_col[m];
                dcos[m] = -tau[m] * sin_col[m];
            }
        }
        let pinned = self.linear.is_pinned();
        if pinned {
            self.multiplier_operator(cols);
        }
        // dC/dw_k = <A c - Z + S^T lambda, u_k alpha_k^T + v_k beta_k^T> (envelope theorem);
        // the multipliers' term S^T lambda lives in rows 0 and last.
        let last = rows - 1;
        for (k, g) in gradient.iter_mut().enumerate() {
            *g = 0.0;
            for (x, col) in [(&self.dsin, 1 + 2 * k), (&self.dcos, 2 + 2 * k)] {
                let x = &x[k * rows..(k + 1) * rows];
                *g += dot(x, &self.residual[col * rows..(col + 1) * rows]);
                if pinned {
                    let cg = &self.cg[col * rows..(col + 1) * rows];
                    *g += x[0] * dot(&self.multipliers[..rows], cg)
                        + x[last] * dot(&self.multipliers[rows..], cg);
                }
            }
        }
        // Kaufman: J_k = P (u_k alpha_k^T + v_k beta_k^T) with P the projection off the design.
        for k in 0..p {
            self.linear
                .project_out(&mut self.dsin[k * rows..(k + 1) * rows]);
            self.linear
                .project_out(&mut self.dcos[k * rows..(k + 1) * rows]);
        }
        let cgc = &self.cgc;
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
                let (aj, bj, al, bl) = (1 + 2 * j, 2 + 2 * j, 1 + 2 * l, 2 + 2 * l);
                let value = dot(uj, ul) * cgc[aj * cols + al]
                    + dot(uj, vl) * cgc[aj * cols + bl]
                    + dot(vj, ul) * cgc[bj * cols + al]
                    + dot(vj, vl) * cgc[bj * cols + bl];
                gauss_newton[j * p + l] = value;
                gauss_newton[l * p + j] = value;
            }
        }
    }
}

impl SineProblem<'_> {
    /// Pinned only: `Lambda` with `lambda = Lambda Z` for the boundary multipliers,
    /// `lambda = -R_e^-1 [(A H)[:, :2]^T (A c - Z) + ridge^2 y1]`, as operators on `Z`.
    fn multiplier_operator(&mut self, cols: usize) {
        let rows = self.window.rows;
        let last = rows - 1;
        let re = self.linear.constraint_triangle();
        let ridge2 = self.linear.ridge() * self.linear.ridge();
        let op = self.linear.operator_values();
        self.multipliers.clear();
        self.multipliers.resize(2 * rows, 0.0);
        for h in 0..2 {
            let column = self.linear.constraint_column(h);
            let out = &mut self.multipliers[h * rows..(h + 1) * rows];
            for j in 0..cols {
                let k = dot(column, &self.design[j * rows..(j + 1) * rows]);
                axpy(k, &op[j * rows..(j + 1) * rows], out);
            }
            axpy(-1.0, column, out);
        }
        // + ridge^2 y1 with y1 = R_e^-T S Z.
        let [y1_0_first, y1_1_first, y1_1_last] = self.linear.boundary_weights();
        self.multipliers[0] += ridge2 * y1_0_first;
        self.multipliers[rows] += ridge2 * y1_1_first;
        self.multipliers[rows + last] += ridge2 * y1_1_last;
        let (g0, g1) = self.multipliers.split_at_mut(rows);
        for (a, b) in g0.iter_mut().zip(g1.iter_mut()) {
            let l1 = -*b / re[3];
            *a = -(*a + re[1] * l1) / re[0];
            *b = l1;
        }
    }
}

/// The spacing of `tau` when its samples are evenly spaced (to a billionth of the window).
fn even_step(tau: &[f64]) -> Option<f64> {
    let last = *tau.last()?;
    let step = last / (tau.len() - 1).max(1) as f64;
    let tolerance = 1e-9 * last;
    tau.iter()
        .enumerate()
        .all(|(m, t)| (t - m as f64 * step).abs() <= tolerance)
        .then_some(step)
}

/// `sin w tau_m` and `cos w tau_m` for every sample, into `sin` and `cos`. Evenly spaced
/// samples are rotated on from the previous one (a few multiplications instead of a libm
/// call), restarted from the exact value every 32 samples so rounding cannot build up.
fn sin_cos_at(w: f64, tau: &[f64], step: Option<f64>, sin: &mut [f64], cos: &mut [f64]) {
    let outputs = sin.iter_mut().zip(cos.iter_mut());
    let Some(step) = step else {
        for ((s, c), t) in outputs.zip(tau) {
            (*s, *c) = (w * t).sin_cos();
        }
        return;
    };
    let (s1, c1) = (w * step).sin_cos();
    let (mut s, mut c) = (0.0, 1.0);
    for (m, ((s_out, c_out), _)) in outputs.zip(tau).enumerate() {
        (s, c) = if m % 32 == 0 {
            (w * step * m as f64).sin_cos()
        } else {
            (s * c1 + c * s1, c * c1 - s * s1)
        };
        (*s_out, *c_out) = (s, c);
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
    let problem = SineProblem::new(window, global, local, pinned);
    let peaks = spectrum_peaks(&window, global.max(local));
    let mut start: Vec<f64> = peaks[..global].to_vec();
    start.extend_from_slice(&peaks[..local]);
    // Between an eighth of a cycle over the window and the Nyquist frequency of its mean
    // sample spacing: above it a sine aliases, fitting the samples with noise in between.
    let lower = vec![LOWEST_PHASE / length; curves];
    let upper = vec![PI * (rows - 1) as f64 / length; curves];
    let (mut problem, theta, cost) = LevenbergMarquardt::default()
        .with_bounds(&lower, &upper)
        .minimise(problem, &start, 100)?;
    let dims = window.dims;
    let coef = problem.coefficients(theta.as_slice());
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
        axpy(1.0 / rows as f64, z, &mut mean);
    }
    let centred: Vec<f64> = window
        .z
        .chunks_exact(dims)
        .flat_map(|z| z.iter().zip(&mean).map(|(v, m)| v - m))
        .collect();
    // The DFT at the bins as one product: rows (cos, -sin) of every bin times the data.
    let bins = rows / 2;
    let even = even_step(window.tau);
    let mut waves = vec![0.0; 2 * bins * rows];
    for (j, pair) in waves.chunks_exact_mut(2 * rows).enumerate() {
        let (cos, sin) = pair.split_at_mut(rows);
        sin_cos_at(base * (j + 1) as f64, window.tau, even, sin, cos);
        for s in sin {
            *s = -*s;
        }
    }
    let mut spectrum = vec![0.0; 2 * bins * dims];
    matmul(2 * bins, rows, dims, &waves, &centred, &mut spectrum);
    let mut bins: Vec<(f64, f64)> = (0..bins)
        .map(|j| {
            let re = &spectrum[2 * j * dims..(2 * j + 1) * dims];
            let im = &spectrum[(2 * j + 1) * dims..(2 * j + 2) * dims];
            let power: f64 = re.iter().zip(im).map(|(a, b)| (a * a + b * b).sqrt()).sum();
            (base * (j + 1) as f64, power)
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
        let (tau, z) = crate::fit::gradient_test_trajectory(rows);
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
                let mut problem = SineProblem::new(window, global, local, pinned);
                let theta: Vec<f64> = [4.0, 6.5, 11.0, 7.5][..curves].to_vec();
                let direct = {
                    problem.build_design(&theta);
                    let design = problem.design.clone();
                    Linear::default().solve(&design, &z, rows, dims, pinned)
                };
                let from_gram = problem.cost(&theta);
                assert!(
                    (from_gram - direct).abs() < 1e-9 * (1.0 + direct),
                    "pinned {pinned} local {local}: Gram cost {from_gram} vs direct {direct}"
                );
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
