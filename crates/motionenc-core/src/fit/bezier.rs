//! Fitting [`Bezier`] windows: only the free time control points are nonlinear.
//!
//! The time control points are parametrised so that every parameter vector is valid: the
//! `n` gaps between consecutive time control points are `length * softmax(0, u_1..u_{n-1})`,
//! so they are positive and sum to the window; `u = 0` (the start) spaces them uniformly.
//! For fixed time control points each sample time is inverted exactly (`T(s_m) = tau_m`),
//! and the data control points follow by linear least squares; the endpoints are the
//! window's first and last samples, so the unknowns are the interior points' offsets from the
//! straight line between them (`B(s) = z_0 + s (z_n - z_0) + sum_i B_i(s) delta_i`, by the
//! linear precision of Bernstein polynomials).

use super::lm::{LevenbergMarquardt, Separable, MAX_NONLINEAR};
use super::lsq::Linear;
use super::{FitError, Window};
use crate::curve::bezier::{bernstein, invert_time, MAX_DEGREE};
use crate::curve::Bezier;

/// The projected Bezier problem of one window.
struct BezierProblem<'a> {
    window: Window<'a>,
    degree: usize,
    /// Window-local time control points `tau_0 = 0 ..= tau_n = length`.
    times: [f64; MAX_DEGREE + 1],
    /// `softmax(0, u)`: the gaps as fractions of the window.
    fractions: [f64; MAX_DEGREE],
    /// Curve parameter of each sample, kept to warm-start the next inversion.
    s: Vec<f64>,
    /// Interior Bernstein columns `B_1..B_{n-1}` at `s_m`, column-major.
    design: Vec<f64>,
    /// `z_m - (z_0 + s_m (z_last - z_0))`, row-major.
    rhs: Vec<f64>,
    /// Per sample: `dF/ds`, row-major, and scratch of the same size.
    slope: Vec<f64>,
    scaled: Vec<f64>,
    /// `Q^T diag(ds/dtau_j) F'` per interior time control point.
    projected: Vec<f64>,
    /// `d s_m / d tau_j` per interior time control point, and `|F'(s_m)|^2`.
    ds: Vec<f64>,
    speed2: Vec<f64>,
    linear: Linear,
}

impl BezierProblem<'_> {
    /// The data control points `P_0..=P_n` from the last solve, point-major.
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
        // Softmax with the first logit fixed at zero, shifted for stability.
        let top = u.iter().copied().fold(0.0, f64::max);
        self.fractions[0] = (-top).exp();
        for (f, ui) in self.fractions[1..n].iter_mut().zip(u) {
            *f = (ui - top).exp();
        }
        let total: f64 = self.fractions[..n].iter().sum();
        self.times[0] = 0.0;
        for i in 0..n {
            self.fractions[i] /= total;
            self.times[i + 1] = self.times[i] + length * self.fractions[i];
        }
        self.times[n] = length;
        let (first, last) = self.window.ends();
        let mut basis = [0.0; MAX_DEGREE + 1];
        for m in 0..rows {
            let s = invert_time(&self.times[..=n], self.window.tau[m], Some(self.s[m]));
            self.s[m] = s;
            bernstein(n, s, &mut basis[..=n]);
            for i in 1..n {
                self.design[(i - 1) * rows + m] = basis[i];
            }
            let z = &self.window.z[m * dims..(m + 1) * dims];
            for d in 0..dims {
                self.rhs[m * dims + d] = z[d] - (first[d] + s * (last[d] - first[d]));
            }
        }
        self.linear
            .solve(&self.design, &self.rhs, rows, dims, false)
    }

    fn derivatives(&mut self, gradient: &mut [f64], gauss_newton: &mut [f64]) {
        let (n, rows, dims) = (self.degree, self.window.rows, self.window.dims);
        let p = n - 1;
        let points = self.points();
        let delta = self.linear.coefficients();
        let free = self.linear.free_columns();
        let mut basis = [0.0; MAX_DEGREE + 1];
        // d s_m / d tau_j = -B_j(s_m) / T'(s_m), j = 1..n-1.
        let ds = &mut self.ds;
        ds.clear();
        ds.resize(p * rows, 0.0);
        let speed2 = &mut self.speed2;
        speed2.resize(rows, 0.0);
        let mut g_tau = [0.0; MAX_NONLINEAR];
        let mut h_tau = [0.0; MAX_NONLINEAR * MAX_NONLINEAR];
        for m in 0..rows {
            let s = self.s[m];
            bernstein(n - 1, s, &mut basis[..n]);
            let mut time_slope = 0.0;
            for i in 0..n {
                time_slope += (self.times[i + 1] - self.times[i]) * basis[i];
            }
            time_slope *= n as f64;
            let slope = &mut self.slope[m * dims..(m + 1) * dims];
            slope.fill(0.0);
            for i in 0..n {
                let b = n as f64 * basis[i];
                let (a, c) = (
                    &points[i * dims..(i + 1) * dims],
                    &points[(i + 1) * dims..(i + 2) * dims],
                );
                for d in 0..dims {
                    slope[d] += b * (c[d] - a[d]);
                }
            }
            // Residual r_m = sum_i B_i delta_i - rhs_m, and q_m = r_m . F'(s_m).
            let mut q = 0.0;
            for d in 0..dims {
                let mut r = -self.rhs[m * dims + d];
                for i in 0..p {
                    r += self.design[i * rows + m] * delta[i * dims + d];
                }
                q += r * slope[d];
            }
            speed2[m] = slope.iter().map(|v| v * v).sum();
            if time_slope > 0.0 && m > 0 && m + 1 < rows {
                for j in 0..p {
                    let w = -self.design[j * rows + m] / time_slope;
                    ds[j * rows + m] = w;
                    g_tau[j] += q * w;
                }
            }
        }
        // Gauss-Newton in tau: <P D_j, P D_l> = <D_j, D_l> - <Q^T D_j, Q^T D_l>.
        self.projected.clear();
        self.projected.resize(p * free * dims, 0.0);
        for j in 0..p {
            for m in 0..rows {
                let w = ds[j * rows + m];
                for d in 0..dims {
                    self.scaled[m * dims + d] = w * self.slope[m * dims + d];
                }
            }
            self.linear.project_matrix(
                &self.scaled,
                &mut self.projected[j * free * dims..(j + 1) * free * dims],
            );
        }
        for j in 0..p {
            for l in j..p {
                let mut v = 0.0;
                for m in 0..rows {
                    v += ds[j * rows + m] * ds[l * rows + m] * speed2[m];
                }
                let xj = &self.projected[j * free * dims..(j + 1) * free * dims];
                let xl = &self.projected[l * free * dims..(l + 1) * free * dims];
                v -= xj.iter().zip(xl).map(|(a, b)| a * b).sum::<f64>();
                h_tau[j * p + l] = v;
                h_tau[l * p + j] = v;
            }
        }
        // Chain rule to u: d tau_i / d u_l = [l < i] gap_l - fraction_l tau_i (i, l = 1..n-1).
        let length = self.window.tau[rows - 1];
        let mut jac = [0.0; MAX_NONLINEAR * MAX_NONLINEAR];
        for i in 0..p {
            for l in 0..p {
                let gap = length * self.fractions[l + 1];
                let before = if l + 1 < i + 1 { gap } else { 0.0 };
                jac[i * p + l] = before - self.fractions[l + 1] * self.times[i + 1];
            }
        }
        for l in 0..p {
            gradient[l] = (0..p).map(|i| jac[i * p + l] * g_tau[i]).sum();
        }
        for a in 0..p {
            for b in 0..p {
                let mut v = 0.0;
                for i in 0..p {
                    for j in 0..p {
                        v += jac[i * p + a] * h_tau[i * p + j] * jac[j * p + b];
                    }
                }
                gauss_newton[a * p + b] = v;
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
    let problem = BezierProblem {
        window,
        degree,
        times: [0.0; MAX_DEGREE + 1],
        fractions: [0.0; MAX_DEGREE],
        s: window.tau.iter().map(|t| t / length).collect(),
        design: vec![0.0; control_points * rows],
        rhs: vec![0.0; rows * dims],
        slope: vec![0.0; rows * dims],
        scaled: vec![0.0; rows * dims],
        projected: Vec::new(),
        ds: Vec::new(),
        speed2: Vec::new(),
        linear: Linear::default(),
    };
    let start = vec![0.0; control_points];
    let (problem, _theta, cost) = LevenbergMarquardt::default().minimise(problem, &start, 100)?;
    let fractions: Vec<f64> = problem.times[1..degree]
        .iter()
        .map(|t| (t / length).clamp(0.0, 1.0))
        .collect();
    let curve = Bezier::new(window.domain, dims, &fractions, problem.points())?;
    Ok((curve, cost))
}
