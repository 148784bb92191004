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

use super::lm::{LevenbergMarquardt, Separable, MAX_NONLINEAR};
use super::lsq::Linear;
use super::{FitError, Window};
use crate::curve::bezier::{bernstein, invert_time, is_monotone, MAX_DEGREE};
use crate::curve::Bezier;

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
        self.times[0] = 0.0;
        for (t, f) in self.times[1..n].iter_mut().zip(u) {
            *t = f * length;
        }
        self.times[n] = length;
        if !is_monotone(&self.times[..=n]) {
            return f64::INFINITY;
        }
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
        let length = self.window.tau[rows - 1];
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
            if time_slope > 1e-12 * length && m > 0 && m + 1 < rows {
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
    let problem = BezierProblem {
        window,
        degree,
        times: [0.0; MAX_DEGREE + 1],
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
    let start: Vec<f64> = (1..degree).map(|i| i as f64 / degree as f64).collect();
    let (problem, _theta, cost) = LevenbergMarquardt::default().minimise(problem, &start, 100)?;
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

    /// The analytic gradient of the projected objective against central differences.
    #[test]
    fn gradient_matches_finite_differences() {
        let (rows, dims) = (30, 3);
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
        let window = Window {
            domain: Interval::new(0.0, tau[rows - 1]),
            tau: &tau,
            z: &z,
            rows,
            dims,
        };
        let control_points = 4;
        let mut problem = BezierProblem {
            window,
            degree: control_points + 1,
            times: [0.0; MAX_DEGREE + 1],
            s: tau.iter().map(|t| t / tau[rows - 1]).collect(),
            design: vec![0.0; control_points * rows],
            rhs: vec![0.0; rows * dims],
            slope: vec![0.0; rows * dims],
            scaled: vec![0.0; rows * dims],
            projected: Vec::new(),
            ds: Vec::new(),
            speed2: Vec::new(),
            linear: Linear::default(),
        };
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
