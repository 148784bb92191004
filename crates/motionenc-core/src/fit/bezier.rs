//! Fitting [`Bezier`] windows: only the free time control points are nonlinear.
//!
//! The nonlinear parameters are the interior time control points as fractions of the window,
//! starting evenly spaced. They are free as long as the time channel stays monotone (a convex
//! set: `T'(s) >= 0` is linear in them for every `s`); a step that leaves it is rejected, which
//! makes the damped solver shorten it. Requiring ordered control points instead would be
//! simpler but fits worse: many real windows are best fitted with a time channel that
//! slows almost to a stop, which needs unordered control points.
//! For fixed time control points each sample time is inverted exactly (`T(s_m) = tau_m`),
//! and the data control points follow by linear least squares; the endpoints are the
//! window's first and last samples, so the unknowns are the interior points' offsets from the
//! straight line between them (`B(s) = z_0 + s (z_n - z_0) + sum_i B_i(s) delta_i`, by the
//! linear precision of Bernstein polynomials).

use super::dense::{dot, matmul, row_gram};
use super::lm::{LevenbergMarquardt, Separable};
use super::lsq::Linear;
use super::{FitError, Window};
use crate::curve::bezier::{bernstein, invert_monotone, rises_at_least, MAX_DEGREE};
use crate::curve::Bezier;

/// The slowest the fitted time channel may run, per degree, as a fraction of its mean rate:
/// `T'(s) >= MIN_TIME_SLOPE * n * length`. Rounding the time fractions to float16 (relative
/// error `2^-11`) moves `T'` by at most about `n * 1e-3 * length`, so a fit that keeps this
/// margin stays monotone when stored in float16 (without it, a real Bandai clip failed to
/// store), at a cost in fitted error too small to matter (`docs/results.md`).
const MIN_TIME_SLOPE: f64 = 1e-3;

/// A polynomial in the power basis, `sum_k c_k s^k`: the time channel as the inner loop of
/// the fit inverts it (Horner's rule costs a tenth of the Bernstein triangle per step).
struct PowerPolynomial {
    degree: usize,
    coefficients: [f64; MAX_DEGREE + 1],
}

impl PowerPolynomial {
    /// The power form of the Bernstein polynomial with control values `values`:
    /// `c_k = C(n, k) sum_{i<=k} (-1)^(k-i) C(k, i) values_i`.
    fn from_bernstein(values: &[f64]) -> Self {
        let degree = values.len() - 1;
        let mut coefficients = [0.0; MAX_DEGREE + 1];
        // Forward differences: the k-th difference at 0 times C(n, k).
        let mut diff = [0.0; MAX_DEGREE + 1];
        diff[..=degree].copy_from_slice(values);
        let mut binomial = 1.0;
        for k in 0..=degree {
            coefficients[k] = binomial * diff[0];
            for i in 0..degree - k {
                diff[i] = diff[i + 1] - diff[i];
            }
            binomial = binomial * (degree - k) as f64 / (k + 1) as f64;
        }
        Self {
            degree,
            coefficients,
        }
    }

    /// `(p(s), p'(s))` by Horner's rule.
    #[inline]
    fn value_and_slope(&self, s: f64) -> (f64, f64) {
        let c = &self.coefficients;
        let (mut value, mut slope) = (c[self.degree], 0.0);
        for k in (0..self.degree).rev() {
            slope = slope * s + value;
            value = value * s + c[k];
        }
        (value, slope)
    }
}

/// A window's data as the Bezier objective reads it, whatever its number of dims: with
/// `Y' = Y - 1 z_0^T` (offsets from the first sample) and `Delta = z_last - z_0`, the Gram
/// matrix `G' = Y' Y'^T`, `h = Y' Delta` and `|Delta|^2`.
struct BezierData {
    gram: Vec<f64>,
    h: Vec<f64>,
    delta2: f64,
}

impl BezierData {
    fn new(window: &Window<'_>) -> Self {
        let (rows, dims) = (window.rows, window.dims);
        let (first, last) = window.ends();
        let delta: Vec<f64> = last.iter().zip(first).map(|(l, f)| l - f).collect();
        let offsets: Vec<f64> = window
            .z
            .chunks_exact(dims)
            .flat_map(|z| z.iter().zip(first).map(|(v, f)| v - f))
            .collect();
        let gram = row_gram(rows, dims, &offsets);
        let h = offsets
            .chunks_exact(dims)
            .map(|row| dot(row, &delta))
            .collect();
        Self {
            gram,
            h,
            delta2: dot(&delta, &delta),
        }
    }
}

/// The projected Bezier problem of one window.
struct BezierProblem<'a> {
    window: Window<'a>,
    degree: usize,
    /// Window-local time control points `tau_0 = 0 ..= tau_n = length`.
    times: [f64; MAX_DEGREE + 1],
    /// Curve parameter of each sample, kept to warm-start the next inversion.
    s: Vec<f64>,
    /// Interior Bernstein columns `B_1..B_{n-1}` at `s_m`, column-major.
    design: Vec<f64>,
    /// `z_m - (z_0 + s_m (z_last - z_0))`, row-major.
    rhs: Vec<f64>,
    /// The data in the form the objective reads it.
    data: BezierData,
    /// Of the last cost: `C G'` (`p x rows`), `C s`, `C h` and the offsets' Gram matrix
    /// `delta delta^T` (`p x p`).
    cg: Vec<f64>,
    cs: [f64; MAX_DEGREE],
    ch: [f64; MAX_DEGREE],
    dd: [f64; MAX_DEGREE * MAX_DEGREE],
    /// The coordinates of `F'(s_m)` in `span`, sample-major (`(p + 1)` per sample).
    coords: Vec<f64>,
    /// `Q^T diag(ds/dtau_j) F'` per interior time control point, in `span` coordinates, then
    /// the same times the Gram matrix of `span`; and the per-sample products they are
    /// summed from.
    projected: Vec<f64>,
    weighted: Vec<f64>,
    /// `d s_m / d tau_j` per interior time control point, and `|F'(s_m)|^2`.
    ds: Vec<f64>,
    speed2: Vec<f64>,
    linear: Linear,
}

impl<'a> BezierProblem<'a> {
    /// The problem of fitting a degree-`degree` curve to `window`, time running evenly.
    fn new(window: Window<'a>, degree: usize) -> Self {
        let (rows, dims) = (window.rows, window.dims);
        let length = window.tau[rows - 1];
        BezierProblem {
            window,
            degree,
            times: [0.0; MAX_DEGREE + 1],
            s: window.tau.iter().map(|t| t / length).collect(),
            design: vec![0.0; (degree - 1) * rows],
            rhs: vec![0.0; rows * dims],
            data: BezierData::new(&window),
            cg: Vec::new(),
            cs: [0.0; MAX_DEGREE],
            ch: [0.0; MAX_DEGREE],
            dd: [0.0; MAX_DEGREE * MAX_DEGREE],
            coords: Vec::new(),
            projected: Vec::new(),
            weighted: Vec::new(),
            ds: Vec::new(),
            speed2: Vec::new(),
            linear: Linear::default(),
        }
    }

    /// Solves the offsets directly on the data at the last cost's sample parameters, for
    /// [`points`](BezierProblem::points).
    fn solve_offsets(&mut self) {
        let (rows, dims) = (self.window.rows, self.window.dims);
        let (first, last) = self.window.ends();
        for m in 0..rows {
            let s = self.s[m];
            let z = &self.window.z[m * dims..(m + 1) * dims];
            for d in 0..dims {
                self.rhs[m * dims + d] = z[d] - (first[d] + s * (last[d] - first[d]));
            }
        }
        self.linear
            .solve(&self.design, &self.rhs, rows, dims, false);
    }

    /// The data control points `P_0..=P_n` from the last direct solve, point-major.
    fn points(&self) -> Vec<f64> {
        let (n, dims) = (self.degree, self.window.dims);
        let (first, last) = self.window.ends();
        let delta = self.linear.coefficients();
        let mut points = Vec::with_capacity((n + 1) * dims);
        for i in 0..=n {
            let u = i as f64 / n as f64;
            for d in 0..dims {
                let line = first[d] + u * (last[d] - first[d]);
                let offset = if i == 0 || i == n {
                    0.0
                } else {
                    delta[(i - 1) * dims + d]
                };
                points.push(line + offset);
            }
        }
        points
    }
}

impl Separable for BezierProblem<'_> {
    fn cost(&mut self, u: &[f64]) -> f64 {
        let (n, rows, dims) = (self.degree, self.window.rows, self.window.dims);
        let length = self.window.tau[rows - 1];
        self.times[0] = 0.0;
        for (t, f) in self.times[1..n].iter_mut().zip(u) {
            *t = f * length;
        }
        self.times[n] = length;
        if !rises_at_least(&self.times[..=n], MIN_TIME_SLOPE * n as f64 * length) {
            return f64::INFINITY;
        }
        let mut basis = [0.0; MAX_DEGREE + 1];
        let time = PowerPolynomial::from_bernstein(&self.times[..=n]);
        let span = (0.0, length);
        invert_monotone(
            |s| time.value_and_slope(s),
            span,
            self.window.tau,
            &mut self.s,
        );
        for m in 0..rows {
            let s = self.s[m];
            bernstein(n, s, &mut basis[..=n]);
            for i in 1..n {
                self.design[(i - 1) * rows + m] = basis[i];
            }
        }
        // The right-hand side is rhs = Y' - s Delta^T with Y' = Y - 1 z_0^T, the offsets
        // delta = C rhs for the operator C of the design: everything below is a product of
        // two such data-linear factors, read off G' = Y' Y'^T, h = Y' Delta and |Delta|^2.
        let p = n - 1;
        self.linear.factor(&self.design, rows, dims, false);
        let op = self.linear.operator();
        let d2 = self.data.delta2;
        self.cg.clear();
        self.cg.resize(p * rows, 0.0);
        matmul(p, rows, rows, op, &self.data.gram, &mut self.cg);
        for i in 0..p {
            self.cs[i] = dot(&op[i * rows..(i + 1) * rows], &self.s);
            self.ch[i] = dot(&op[i * rows..(i + 1) * rows], &self.data.h);
        }
        for i in 0..p {
            for j in i..p {
                let v = dot(
                    &self.cg[i * rows..(i + 1) * rows],
                    &op[j * rows..(j + 1) * rows],
                ) - self.cs[i] * self.ch[j]
                    - self.ch[i] * self.cs[j]
                    + self.cs[i] * self.cs[j] * d2;
                self.dd[i * p + j] = v;
                self.dd[j * p + i] = v;
            }
        }
        // |rhs|^2 - |Q^T rhs|^2 with Q^T rhs = R delta.
        let total: f64 = (0..rows)
            .map(|m| {
                let s = self.s[m];
                self.data.gram[m * rows + m] - 2.0 * s * self.data.h[m] + s * s * d2
            })
            .sum();
        let r = self.linear.triangle();
        let mut explained = 0.0;
        for i in 0..p {
            for j in 0..p {
                // (R^T R)_ij = sum_k r_ki r_kj over k <= min(i, j).
                let rtr: f64 = (0..=i.min(j)).map(|k| r[k * p + i] * r[k * p + j]).sum();
                explained += rtr * self.dd[i * p + j];
            }
        }
        0.5 * (total - explained).max(0.0)
    }

    fn derivatives(&mut self, gradient: &mut [f64], gauss_newton: &mut [f64]) {
        let (n, rows) = (self.degree, self.window.rows);
        let p = n - 1;
        let length = self.window.tau[rows - 1];
        // F'(s) = Delta + sum_j D_j(s) delta_j with Delta = z_last - z_0 and
        // D_j = n (B^{n-1}_{j-1} - B^{n-1}_j): every slope lies in the span of the p + 1
        // vectors b = [Delta, delta_1..delta_p], so all that the derivatives need of the
        // dims is their Gram matrix and their products with the right-hand side, both left
        // by the cost in data-free form.
        let basis_vectors = p + 1;
        let d2 = self.data.delta2;
        let mut gram = [0.0; MAX_DEGREE * MAX_DEGREE];
        gram[0] = d2;
        for i in 0..p {
            let v = self.ch[i] - self.cs[i] * d2;
            gram[1 + i] = v;
            gram[(1 + i) * basis_vectors] = v;
            for j in 0..p {
                gram[(1 + i) * basis_vectors + 1 + j] = self.dd[i * p + j];
            }
        }
        // Per sample: e_m (coordinates of F'(s_m) in b), the residual's product with the
        // slope q_m = r_m . F'_m, |F'_m|^2, and d s_m / d tau_j = -B_j(s_m) / T'(s_m).
        let ds = &mut self.ds;
        ds.clear();
        ds.resize(p * rows, 0.0);
        let coords = &mut self.coords;
        coords.clear();
        coords.resize(basis_vectors * rows, 0.0);
        let speed2 = &mut self.speed2;
        speed2.resize(rows, 0.0);
        let mut g_tau = [0.0; MAX_DEGREE];
        let mut lower = [0.0; MAX_DEGREE + 1];
        for m in 0..rows {
            let s = self.s[m];
            bernstein(n - 1, s, &mut lower[..n]);
            let mut time_slope = 0.0;
            for i in 0..n {
                time_slope += (self.times[i + 1] - self.times[i]) * lower[i];
            }
            time_slope *= n as f64;
            let mut e = [0.0; MAX_DEGREE];
            e[0] = 1.0;
            for j in 1..=p {
                e[j] = n as f64 * (lower[j - 1] - lower[j]);
            }
            let mut ge = [0.0; MAX_DEGREE];
            for k in 0..basis_vectors {
                for l in 0..basis_vectors {
                    ge[k] += gram[k * basis_vectors + l] * e[l];
                }
            }
            let mut speed = 0.0;
            for k in 0..basis_vectors {
                speed += ge[k] * e[k];
                coords[m * basis_vectors + k] = e[k];
            }
            speed2[m] = speed;
            // r_m . F'_m = sum_i A_mi (delta_i . F'_m) - rhs_m . F'_m.
            // rhs_m . Delta and rhs_m . delta_i.
            let (s, h) = (self.s[m], self.data.h[m]);
            let mut q = -e[0] * (h - s * d2);
            for i in 0..p {
                let rhs_delta =
                    self.cg[i * rows + m] - self.cs[i] * h - s * self.ch[i] + s * self.cs[i] * d2;
                q -= e[1 + i] * rhs_delta;
            }
            for i in 0..p {
                q += self.design[i * rows + m] * ge[1 + i];
            }
            if time_slope > 1e-12 * length && m > 0 && m + 1 < rows {
                for j in 0..p {
                    let w = -self.design[j * rows + m] / time_slope;
                    ds[j * rows + m] = w;
                    g_tau[j] += q * w;
                }
            }
        }
        // Gauss-Newton in tau: <P D_j, P D_l> = <D_j, D_l> - <Q^T D_j, Q^T D_l> for
        // D_j = diag(ds_j) F', where Q^T D_j = V_j b with V_j = Q^T diag(ds_j) E
        // (free x (p + 1)) for the coordinates E of the slopes.
        let free = self.linear.free_columns();
        let size = free * basis_vectors;
        let v = &mut self.projected;
        v.clear();
        v.resize(2 * p * size, 0.0);
        let (v, gv) = v.split_at_mut(p * size);
        // V_j[i][k] = sum_m ds_j[m] (Q[m][i] E[m][k]): all of them as one product of
        // ds (p x rows) and the per-sample products W[m][i * (p + 1) + k] (rows x size).
        let products = &mut self.weighted;
        products.clear();
        products.resize(rows * size, 0.0);
        for i in 0..free {
            let q = self.linear.q_column(i);
            let rows_of_products = products.chunks_exact_mut(size);
            for ((row, e), &qm) in rows_of_products
                .zip(coords.chunks_exact(basis_vectors))
                .zip(q)
            {
                for (out, e) in row[i * basis_vectors..(i + 1) * basis_vectors]
                    .iter_mut()
                    .zip(e)
                {
                    *out = qm * e;
                }
            }
        }
        matmul(p, rows, size, ds, products, v);
        // (V_j Gamma) for every j and row of V_j at once.
        let gamma = &gram[..basis_vectors * basis_vectors];
        matmul(p * free, basis_vectors, basis_vectors, v, gamma, gv);
        let mut h_tau = [0.0; MAX_DEGREE * MAX_DEGREE];
        for j in 0..p {
            for l in j..p {
                let mut value = 0.0;
                for m in 0..rows {
                    value += ds[j * rows + m] * ds[l * rows + m] * speed2[m];
                }
                value -= dot(&gv[j * size..(j + 1) * size], &v[l * size..(l + 1) * size]);
                h_tau[j * p + l] = value;
                h_tau[l * p + j] = value;
            }
        }
        // Chain rule to the fractions: tau_j = length * u_j.
        for j in 0..p {
            gradient[j] = length * g_tau[j];
            for l in 0..p {
                gauss_newton[j * p + l] = length * length * h_tau[j * p + l];
            }
        }
    }
}

/// Fits a Bezier curve with `control_points` free control points to the window.
pub(super) fn fit(window: Window<'_>, control_points: usize) -> Result<(Bezier, f64), FitError> {
    let degree = control_points + 1;
    if degree > MAX_DEGREE {
        return Err(crate::curve::ParamsError::TooLarge {
            what: "control points",
            got: control_points,
            max: MAX_DEGREE - 1,
        }
        .into());
    }
    let (rows, dims) = (window.rows, window.dims);
    let length = window.tau[rows - 1];
    let problem = BezierProblem::new(window, degree);
    let start: Vec<f64> = (1..degree).map(|i| i as f64 / degree as f64).collect();
    let (mut problem, _theta, cost) =
        LevenbergMarquardt::default().minimise(problem, &start, 100)?;
    problem.solve_offsets();
    let fractions: Vec<f64> = problem.times[1..degree]
        .iter()
        .map(|t| t / length)
        .collect();
    let curve = Bezier::new(window.domain, dims, &fractions, problem.points())?;
    Ok((curve, cost))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::Interval;

    #[test]
    fn the_power_form_matches_the_bernstein_form() {
        use crate::curve::bezier::time_and_slope;
        let times = [0.0, 0.05, 0.9, 0.9, 0.95, 1.3];
        let power = PowerPolynomial::from_bernstein(&times);
        for i in 0..=50 {
            let s = i as f64 / 50.0;
            let (value, slope) = power.value_and_slope(s);
            let (want_value, want_slope) = time_and_slope(&times, s);
            assert!((value - want_value).abs() < 1e-13, "T({s})");
            assert!((slope - want_slope).abs() < 1e-12, "T'({s})");
        }
    }

    /// The analytic gradient of the projected objective against central differences.
    #[test]
    fn gradient_matches_finite_differences() {
        let (rows, dims) = (30, 3);
        let (tau, z) = crate::fit::gradient_test_trajectory(rows);
        let window = Window {
            domain: Interval::new(0.0, tau[rows - 1]),
            tau: &tau,
            z: &z,
            rows,
            dims,
        };
        let mut problem = BezierProblem::new(window, 5);
        let theta = [0.3, 0.25, 0.5, 0.9];
        problem.cost(&theta);
        let mut g = [0.0; 4];
        let mut h = [0.0; 16];
        problem.derivatives(&mut g, &mut h);
        for k in 0..4 {
            let e = 1e-6;
            let mut plus = theta;
            plus[k] += e;
            let mut minus = theta;
            minus[k] -= e;
            let numeric = (problem.cost(&plus) - problem.cost(&minus)) / (2.0 * e);
            assert!(
                (numeric - g[k]).abs() < 1e-5 * (1.0 + numeric.abs()),
                "k {k}: {numeric} vs {}",
                g[k]
            );
        }
    }
}
