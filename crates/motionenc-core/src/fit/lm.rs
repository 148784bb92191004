//! The nonlinear half of variable projection: a Levenberg-Marquardt solver, run by argmin's
//! `Executor`, over the few nonlinear parameters (frequencies, time control points) of a
//! [`Separable`] problem whose linear parameters are solved exactly inside every evaluation.
//!
//! Why our own argmin `Solver` rather than one of argmin's: the projected problem hands out a
//! cheap Gauss-Newton matrix (Kaufman's approximation `J^T J` of the projected Jacobian,
//! built from a handful of length-30 vectors), which argmin's `GaussNewton` cannot use without
//! forming the full `(frames * dims) x p` Jacobian, and argmin's `TrustRegion` stops only on an
//! iteration limit. With this matrix LM converges in a few evaluations per window on real
//! windows (the counts are in `docs/results.md`).

use argmin::core::{
    Error, Executor, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};

/// The most nonlinear parameters a problem may have.
pub(crate) const MAX_NONLINEAR: usize = 32;

/// A least-squares problem `min_theta min_c |r(theta, c)|^2 / 2` whose inner minimum over the
/// linear parameters `c` is solved exactly.
pub(crate) trait Separable {
    /// Half the squared residual at `theta`, with the linear parameters solved exactly. The
    /// solve is remembered for [`derivatives`](Separable::derivatives).
    fn cost(&mut self, theta: &[f64]) -> f64;

    /// Gradient and Gauss-Newton matrix (`p x p`, row-major) of the cost at the `theta` of
    /// the last [`cost`](Separable::cost) call.
    fn derivatives(&mut self, gradient: &mut [f64], gauss_newton: &mut [f64]);
}

/// A small, copyable parameter vector (argmin clones parameters every iteration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Theta {
    len: usize,
    values: [f64; MAX_NONLINEAR],
}

impl Theta {
    pub(super) fn new(values: &[f64]) -> Self {
        let mut theta = Self {
            len: values.len(),
            values: [0.0; MAX_NONLINEAR],
        };
        theta.values[..values.len()].copy_from_slice(values);
        theta
    }

    pub(super) fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

type LmState = IterState<Theta, (), (), (), (), f64>;

/// Levenberg-Marquardt with Marquardt's diagonal scaling (kept monotone, as MINPACK does) and
/// Nielsen's damping update.
#[derive(Clone, Debug)]
pub(crate) struct LevenbergMarquardt {
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub ftol: f64,
    /// Stop when the step is this small relative to the parameters.
    pub xtol: f64,
    damping: f64,
    growth: f64,
    cost: f64,
    gradient: [f64; MAX_NONLINEAR],
    /// The damping's scale `D`: the largest diagonal of the Gauss-Newton matrix seen so far
    /// (MINPACK's rule). Scaling by the current diagonal instead lets a parameter whose
    /// curvature fades take ever longer steps: on real windows the solver then zig-zagged in
    /// narrow valleys and some fits ran to the iteration limit (`docs/results.md`).
    scale: [f64; MAX_NONLINEAR],
    gauss_newton: Vec<f64>,
    system: Vec<f64>,
    converged: bool,
    /// Whether the problem holds the solve at the current parameters (not at a rejected
    /// trial), so that the caller need not evaluate them again.
    at_current: bool,
    /// The last step's ratio of actual to predicted decrease (0 after a rejection).
    last_ratio: f64,
    /// Bounds of the parameters (infinite where free); a step is cut back to them and a
    /// parameter held at a bound by the gradient leaves the step's system (active set).
    lower: [f64; MAX_NONLINEAR],
    upper: [f64; MAX_NONLINEAR],
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            // On real windows tighter tolerances barely change the fitted MSE, at many more
            // evaluations (`docs/results.md`).
            ftol: 1e-5,
            xtol: 1e-6,
            damping: 0.0,
            growth: 2.0,
            cost: f64::INFINITY,
            gradient: [0.0; MAX_NONLINEAR],
            scale: [0.0; MAX_NONLINEAR],
            gauss_newton: Vec::new(),
            system: Vec::new(),
            converged: false,
            at_current: true,
            last_ratio: 0.0,
            lower: [f64::NEG_INFINITY; MAX_NONLINEAR],
            upper: [f64::INFINITY; MAX_NONLINEAR],
        }
    }
}

impl LevenbergMarquardt {
    /// The solver with bounds on the parameters (the start is moved inside them).
    #[must_use]
    pub(super) fn with_bounds(mut self, lower: &[f64], upper: &[f64]) -> Self {
        self.lower[..lower.len()].copy_from_slice(lower);
        self.upper[..upper.len()].copy_from_slice(upper);
        self
    }

    /// Minimises `problem` from `start` in at most `max_iters` trial steps; returns the best
    /// parameters and their cost, with `problem` left holding the solve at those parameters.
    pub(super) fn minimise<P: Separable>(
        self,
        problem: P,
        start: &[f64],
        max_iters: u64,
    ) -> Result<(P, Theta, f64), Error> {
        let mut start = Theta::new(start);
        for ((t, low), high) in start.values[..start.len]
            .iter_mut()
            .zip(&self.lower)
            .zip(&self.upper)
        {
            *t = t.max(*low).min(*high);
        }
        let result = Executor::new(problem, self)
            .configure(|state| state.param(start).max_iters(max_iters))
            .timer(false)
            .run()?;
        let state = result.state();
        let theta = *state
            .get_best_param()
            .ok_or_else(|| missing("no parameters"))?;
        let cost = state.get_best_cost();
        // The solver only ever moves to a better point, so the best is the current one.
        let at_best = result.solver.at_current && state.get_param() == Some(&theta);
        let mut problem = result
            .problem
            .problem
            .ok_or_else(|| missing("problem not returned"))?;
        if !at_best {
            problem.cost(theta.as_slice());
        }
        Ok((problem, theta, cost))
    }

    fn p(&self, state: &LmState) -> usize {
        state.get_param().map_or(0, |t| t.len)
    }
}

impl<P: Separable> Solver<P, LmState> for LevenbergMarquardt {
    fn name(&self) -> &str {
        "Levenberg-Marquardt (variable projection)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<P>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let theta = *state
            .get_param()
            .ok_or_else(|| missing("LevenbergMarquardt needs a start"))?;
        let p = theta.len;
        let inner = problem
            .problem
            .as_mut()
            .ok_or_else(|| missing("problem not present"))?;
        self.cost = inner.cost(theta.as_slice());
        self.gauss_newton.clear();
        self.gauss_newton.resize(p * p, 0.0);

        inner.derivatives(&mut self.gradient[..p], &mut self.gauss_newton);
        let largest = (0..p)
            .map(|i| self.gauss_newton[i * p + i])
            .fold(0.0, f64::max);
        // With the monotone scale, the textbook start of 1e-3 damps too long: on real
        // trajectories 1e-5 needs fewer evaluations for pinned sines, at the same fitted
        // error (`docs/results.md`).
        self.damping = 1e-5 * largest.max(f64::MIN_POSITIVE);
        self.scale = [0.0; MAX_NONLINEAR];
        self.converged = p == 0 || self.cost == 0.0;
        self.at_current = true;
        self.last_ratio = 0.0;
        Ok((state.cost(self.cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<P>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let p = self.p(&state);
        let theta = *state.get_param().ok_or_else(|| missing("no parameters"))?;
        let inner = problem
            .problem
            .as_mut()
            .ok_or_else(|| missing("problem not present"))?;

        // Solve (H + mu D) delta = -g, D the largest diag(H) so far, floored, by Cholesky;
        // parameters at their bound that the gradient pushes further out stay where they are.
        // A reused buffer: a fresh `MAX_NONLINEAR^2` array per step cost more to zero than
        // the step itself.
        let mut buffer = std::mem::take(&mut self.system);
        buffer.clear();
        buffer.extend_from_slice(&self.gauss_newton);
        let system = &mut buffer[..p * p];
        let floor = 1e-12 * (0..p).map(|i| system[i * p + i]).fold(0.0, f64::max);
        for i in 0..p {
            self.scale[i] = self.scale[i].max(system[i * p + i]).max(floor).max(1e-300);
            system[i * p + i] += self.damping * self.scale[i];
        }
        let mut step = [0.0; MAX_NONLINEAR];
        for i in 0..p {
            step[i] = -self.gradient[i];
        }
        for i in 0..p {
            let held_low = theta.values[i] <= self.lower[i] && self.gradient[i] > 0.0;
            let held_high = theta.values[i] >= self.upper[i] && self.gradient[i] < 0.0;
            if held_low || held_high {
                for j in 0..p {
                    system[i * p + j] = 0.0;
                    system[j * p + i] = 0.0;
                }
                system[i * p + i] = 1.0;
                step[i] = 0.0;
            }
        }
        let solved = cholesky_solve(system, &mut step[..p], p);
        self.system = buffer;
        if !solved {
            self.last_ratio = 0.0;
            self.damping *= self.growth;
            self.growth *= 2.0;
            return Ok((state, None));
        }
        let mut clamped = false;
        for i in 0..p {
            let to = theta.values[i] + step[i];
            clamped |= to < self.lower[i] || to > self.upper[i];
            step[i] = to.max(self.lower[i]).min(self.upper[i]) - theta.values[i];
        }
        let step = &step[..p];
        let mut trial = theta;
        for (t, s) in trial.values[..p].iter_mut().zip(step) {
            *t += s;
        }
        let step_norm = step.iter().map(|s| s * s).sum::<f64>().sqrt();
        let theta_norm = theta.as_slice().iter().map(|t| t * t).sum::<f64>().sqrt();
        let small_step = step_norm <= self.xtol * (theta_norm + self.xtol);

        // Predicted decrease of the quadratic model: -g.s - s^T H s / 2.
        let mut quad = 0.0;
        for i in 0..p {
            let hs: f64 = (0..p).map(|j| self.gauss_newton[i * p + j] * step[j]).sum();
            quad += step[i] * hs;
        }
        let predicted = -step
            .iter()
            .zip(&self.gradient[..p])
            .map(|(s, g)| s * g)
            .sum::<f64>()
            - 0.5 * quad;
        // Right after a step the model predicted well, a step it expects to gain less than
        // the tolerance is not worth an evaluation: stop here (one evaluation and one
        // derivative per fit saved, for a cost within the tolerance of the next one's). A step
        // cut back at a bound is tried: its model value says little.
        if !clamped
            && self.last_ratio > 0.5
            && predicted * self.last_ratio.max(1.0) <= self.ftol * self.cost
        {
            self.converged = true;
            return Ok((state, None));
        }
        let trial_cost = inner.cost(trial.as_slice());
        let actual = self.cost - trial_cost;
        if trial_cost.is_finite() && actual > 0.0 {
            let rho = if predicted > 0.0 {
                actual / predicted
            } else {
                1.0
            };
            self.converged = actual <= self.ftol * self.cost || small_step || trial_cost == 0.0;
            if !self.converged {
                inner.derivatives(&mut self.gradient[..p], &mut self.gauss_newton);
            }
            self.at_current = true;
            self.last_ratio = rho;
            self.cost = trial_cost;
            self.damping *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
            self.growth = 2.0;
            Ok((state.param(trial).cost(trial_cost), None))
        } else {
            self.converged = small_step;
            self.at_current = false;
            self.last_ratio = 0.0;
            self.damping *= self.growth;
            self.growth *= 2.0;
            let cost = self.cost;
            Ok((state.param(theta).cost(cost), None))
        }
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        if self.converged {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

/// The error for a broken invariant of the optimiser (never expected).
fn missing(what: &str) -> Error {
    argmin::core::ArgminError::PotentialBug {
        text: what.to_string(),
    }
    .into()
}

/// Solves `A x = b` in place for symmetric positive definite `A` (`p x p`, row-major,
/// overwritten by its Cholesky factor). Returns `false` if `A` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], p: usize) -> bool {
    for j in 0..p {
        let mut d = a[j * p + j];
        for k in 0..j {
            d -= a[j * p + k] * a[j * p + k];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * p + j] = d;
        for i in j + 1..p {
            let mut v = a[i * p + j];
            for k in 0..j {
                v -= a[i * p + k] * a[j * p + k];
            }
            a[i * p + j] = v / d;
        }
    }
    for i in 0..p {
        let mut v = b[i];
        for k in 0..i {
            v -= a[i * p + k] * b[k];
        }
        b[i] = v / a[i * p + i];
    }
    for i in (0..p).rev() {
        let mut v = b[i];
        for k in i + 1..p {
            v -= a[k * p + i] * b[k];
        }
        b[i] = v / a[i * p + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as a least-squares problem: r = (10 (y - x^2), 1 - x), no linear part.
    struct Rosenbrock {
        at: [f64; 2],
    }

    impl Separable for Rosenbrock {
        fn cost(&mut self, theta: &[f64]) -> f64 {
            self.at = [theta[0], theta[1]];
            let (x, y) = (theta[0], theta[1]);
            0.5 * ((10.0 * (y - x * x)).powi(2) + (1.0 - x).powi(2))
        }

        fn derivatives(&mut self, g: &mut [f64], h: &mut [f64]) {
            let [x, y] = self.at;
            let r = [10.0 * (y - x * x), 1.0 - x];
            let j = [[-20.0 * x, 10.0], [-1.0, 0.0]];
            for a in 0..2 {
                g[a] = r[0] * j[0][a] + r[1] * j[1][a];
                for b in 0..2 {
                    h[a * 2 + b] = j[0][a] * j[0][b] + j[1][a] * j[1][b];
                }
            }
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let (_, theta, cost) = LevenbergMarquardt::default()
            .minimise(Rosenbrock { at: [0.0; 2] }, &[-1.2, 1.0], 200)
            .unwrap();
        assert!(cost < 1e-16, "cost {cost}");
        assert!((theta.as_slice()[0] - 1.0).abs() < 1e-6);
        assert!((theta.as_slice()[1] - 1.0).abs() < 1e-6);
    }
}
