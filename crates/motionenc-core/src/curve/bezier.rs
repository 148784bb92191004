//! Bezier curves with a time channel: the paper's Bezier encoding.
//!
//! A curve of degree `n` has control points `(tau_i, P_i)` in `R^{1+dims}`; the time channel
//! `T(s) = sum_i tau_i B_i(s)` maps the curve parameter `s in [0, 1]` to time, and the data
//! channels give `F(t) = sum_i P_i B_i(s)` where `T(s) = t`. The time channel must be
//! monotone, so that `T(s) = t` has exactly one solution: `T'(s) >= 0` on `[0, 1]`, checked
//! exactly by subdividing `T'` in Bernstein form (non-decreasing time control points are
//! enough but not needed; the fitter may use any that keep `T` monotone).
//! That solution is found exactly (Newton with a bisection fallback, see [`TimeInverse`]); the
//! paper's nearest-of-1000-samples lookup is kept as [`Inversion::Lookup`] for comparison.

use super::{check_params, Curve, Interval, ParamsError};

/// The highest supported degree (so that per-sample work needs no allocation).
pub(crate) const MAX_DEGREE: usize = 16;

/// How [`Bezier`] finds the curve parameter `s` with `T(s) = t`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Inversion {
    /// Newton's method with a bisection fallback: `|T(s) - t|` to about 1e-13 of the window.
    #[default]
    Exact,
    /// The paper's method: the nearest of this many evenly spaced samples of `s`.
    Lookup(usize),
}

/// The ability to map time to the curve parameter and back, for curves whose parameter is
/// not time itself.
pub(crate) trait TimeInverse {
    /// The time channel `T(s)` at curve parameter `s in [0, 1]`.
    fn time_at(&self, s: f64) -> f64;

    /// The curve parameter `s in [0, 1]` with `T(s) = t` (`t` clamped into the domain).
    fn parameter_at(&self, t: f64) -> f64;
}

/// A time-channel Bezier curve over one window; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bezier {
    dims: usize,
    domain: Interval,
    /// Absolute time control points `tau_0 = start <= ... <= tau_n = end`.
    times: Vec<f64>,
    /// Data control points, point-major: `P_i` is `points[i * dims..(i + 1) * dims]`.
    points: Vec<f64>,
    inversion: Inversion,
    /// `T(i / (len - 1))`, only for [`Inversion::Lookup`].
    lookup: Vec<f64>,
}

impl Bezier {
    /// A curve over `domain` with `dims` data dims. `free_times` are the interior time control
    /// points as fractions of the window (they must keep `T` monotone), `points` all `n + 1`
    /// data control points, point-major, where `n = free_times.len() + 1`.
    pub(crate) fn new(
        domain: Interval,
        dims: usize,
        free_times: &[f64],
        points: Vec<f64>,
    ) -> Result<Self, ParamsError> {
        let mut params = free_times.to_vec();
        params.extend_from_slice(&points);
        Self::from_params(free_times.len(), dims, domain, &params)
    }

    /// Number of parameters of a curve with `control_points` free control points.
    #[must_use]
    pub(crate) fn param_count(control_points: usize, dims: usize) -> usize {
        control_points + (control_points + 2) * dims
    }

    /// Rebuilds a curve from [`params`](Bezier::params): the `control_points` interior time
    /// control points as fractions of the window, then all `control_points + 2` data control
    /// points (point-major, the endpoints included).
    pub(crate) fn from_params(
        control_points: usize,
        dims: usize,
        domain: Interval,
        params: &[f64],
    ) -> Result<Self, ParamsError> {
        if control_points + 1 > MAX_DEGREE {
            return Err(ParamsError::TooLarge {
                what: "control points",
                got: control_points,
                max: MAX_DEGREE - 1,
            });
        }
        check_params(
            "bezier",
            dims,
            domain,
            Self::param_count(control_points, dims),
            params,
        )?;
        let (fractions, points) = params.split_at(control_points);
        let mut times = Vec::with_capacity(control_points + 2);
        times.push(domain.start);
        times.extend(fractions.iter().map(|u| domain.start + u * domain.length()));
        times.push(domain.end);
        if !is_monotone(&times) {
            return Err(ParamsError::NonMonotoneTime {
                fractions: fractions.to_vec(),
            });
        }
        Ok(Self {
            dims,
            domain,
            times,
            points: points.to_vec(),
            inversion: Inversion::Exact,
            lookup: Vec::new(),
        })
    }

    /// The interior time control points as fractions of the window, then all data control
    /// points; see [`from_params`](Bezier::from_params).
    #[must_use]
    pub(crate) fn params(&self) -> Vec<f64> {
        let n = self.degree();
        let mut params: Vec<f64> = self.times[1..n]
            .iter()
            .map(|t| (t - self.domain.start) / self.domain.length())
            .collect();
        params.extend_from_slice(&self.points);
        params
    }

    /// The degree `n` (one less than the number of control points).
    #[must_use]
    pub(crate) fn degree(&self) -> usize {
        self.times.len() - 1
    }

    /// The absolute time control points `tau_0..=tau_n`.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn time_controls(&self) -> &[f64] {
        &self.times
    }

    /// The data control points, point-major.
    #[must_use]
    pub(crate) fn points(&self) -> &[f64] {
        &self.points
    }

    /// The same curve, sampled with the given inversion (`Lookup(len)` with `len >= 2`).
    #[must_use]
    pub(crate) fn with_inversion(mut self, inversion: Inversion) -> Self {
        self.inversion = inversion;
        self.lookup = match inversion {
            Inversion::Exact => Vec::new(),
            Inversion::Lookup(len) => {
                let len = len.max(2);
                (0..len)
                    .map(|i| self.time_at(i as f64 / (len - 1) as f64))
                    .collect()
            }
        };
        self
    }

    /// Writes the data channels `B(s)` at curve parameter `s` into `out`.
    #[inline]
    pub(crate) fn point_at(&self, s: f64, out: &mut [f64]) {
        let n = self.degree();
        let mut basis = [0.0; MAX_DEGREE + 1];
        bernstein(n, s, &mut basis[..=n]);
        out.fill(0.0);
        for (b, p) in basis[..=n].iter().zip(self.points.chunks_exact(self.dims)) {
            for (o, pi) in out.iter_mut().zip(p) {
                *o += b * pi;
            }
        }
    }
}

impl TimeInverse for Bezier {
    #[inline]
    fn time_at(&self, s: f64) -> f64 {
        time_and_slope(&self.times, s).0
    }

    fn parameter_at(&self, t: f64) -> f64 {
        match self.inversion {
            Inversion::Exact => invert_time(&self.times, t, None),
            Inversion::Lookup(_) => {
                let len = self.lookup.len();
                let i = self.lookup.partition_point(|&v| v < t).min(len - 1);
                let nearest = if i > 0 && (t - self.lookup[i - 1]) <= (self.lookup[i] - t) {
                    i - 1
                } else {
                    i
                };
                nearest as f64 / (len - 1) as f64
            }
        }
    }
}

impl Curve for Bezier {
    fn dims(&self) -> usize {
        self.dims
    }

    fn domain(&self) -> Interval {
        self.domain
    }

    #[inline]
    fn sample_unchecked(&self, t: f64, out: &mut [f64]) {
        self.point_at(self.parameter_at(t), out);
    }
}

/// Writes the `n + 1` Bernstein polynomials of degree `n` at `s` into `out` (the triangle of
/// Piegl and Tiller, stable for `s in [0, 1]`).
#[inline]
pub(crate) fn bernstein(n: usize, s: f64, out: &mut [f64]) {
    let u = 1.0 - s;
    out[0] = 1.0;
    for j in 1..=n {
        let mut saved = 0.0;
        for value in &mut out[..j] {
            let tmp = *value;
            *value = saved + u * tmp;
            saved = s * tmp;
        }
        out[j] = saved;
    }
}

/// Whether `T(s) = sum_i times_i B_i(s)` is non-decreasing on `[0, 1]`: `T'` in Bernstein
/// form has coefficients `n (times_{i+1} - times_i)`; if all are non-negative it is
/// non-negative, if an end one is negative it is not, and otherwise both halves of a de
/// Casteljau split are checked (the control polygon converges to the polynomial).
#[must_use]
pub(crate) fn is_monotone(times: &[f64]) -> bool {
    let n = times.len() - 1;
    let mut slope = [0.0; MAX_DEGREE];
    for i in 0..n {
        slope[i] = times[i + 1] - times[i];
    }
    let scale = slope[..n].iter().map(|v| v.abs()).fold(0.0, f64::max);
    times[n] > times[0] && nonnegative(&slope[..n], 1e-12 * scale, 24)
}

/// Whether `T(s) = sum_i times_i B_i(s)` rises at least at `slope` everywhere on `[0, 1]`
/// (`T'(s) >= slope`): as [`is_monotone`], on the coefficients `n (times_{i+1} - times_i) -
/// slope` (the Bernstein basis sums to one).
#[cfg(feature = "encode")]
#[must_use]
pub(crate) fn rises_at_least(times: &[f64], slope: f64) -> bool {
    let n = times.len() - 1;
    let mut coefficients = [0.0; MAX_DEGREE];
    for i in 0..n {
        coefficients[i] = n as f64 * (times[i + 1] - times[i]) - slope;
    }
    times[n] > times[0] && nonnegative(&coefficients[..n], 0.0, 24)
}

/// Whether the Bernstein polynomial with `coefficients` is `>= -tolerance` on `[0, 1]`.
fn nonnegative(coefficients: &[f64], tolerance: f64, depth: usize) -> bool {
    let n = coefficients.len();
    if coefficients.iter().all(|&c| c >= -tolerance) {
        return true;
    }
    if coefficients[0] < -tolerance || coefficients[n - 1] < -tolerance || depth == 0 {
        return false;
    }
    // de Casteljau at 1/2: the left half's coefficients are the triangle's first column,
    // the right half's its last diagonal.
    let mut work = [0.0; MAX_DEGREE];
    work[..n].copy_from_slice(coefficients);
    let mut left = [0.0; MAX_DEGREE];
    let mut right = [0.0; MAX_DEGREE];
    for r in 0..n {
        left[r] = work[0];
        right[n - 1 - r] = work[n - 1 - r];
        for k in 0..n - 1 - r {
            work[k] = 0.5 * (work[k] + work[k + 1]);
        }
    }
    nonnegative(&left[..n], tolerance, depth - 1) && nonnegative(&right[..n], tolerance, depth - 1)
}

/// `(T(s), T'(s))` for the time control points `times` (degree `times.len() - 1`).
#[inline]
pub(crate) fn time_and_slope(times: &[f64], s: f64) -> (f64, f64) {
    let n = times.len() - 1;
    let mut basis = [0.0; MAX_DEGREE + 1];
    // Degree n - 1 first: it gives the slope, one more step of the triangle gives T.
    bernstein(n - 1, s, &mut basis[..n]);
    let mut slope = 0.0;
    for i in 0..n {
        slope += (times[i + 1] - times[i]) * basis[i];
    }
    let u = 1.0 - s;
    let mut saved = 0.0;
    for value in &mut basis[..n] {
        let tmp = *value;
        *value = saved + u * tmp;
        saved = s * tmp;
    }
    basis[n] = saved;
    let value = times.iter().zip(&basis[..=n]).map(|(t, b)| t * b).sum();
    (value, n as f64 * slope)
}

/// The `s in [0, 1]` with `T(s) = t` for non-decreasing time control points: Newton's method
/// from `guess` (or the linear guess), kept inside a shrinking bracket, bisecting whenever a
/// Newton step would leave it.
#[must_use]
pub(crate) fn invert_time(times: &[f64], t: f64, guess: Option<f64>) -> f64 {
    let (start, end) = (times[0], times[times.len() - 1]);
    let mut s = [guess.unwrap_or((t - start) / (end - start))];
    invert_monotone(|s| time_and_slope(times, s), (start, end), &[t], &mut s);
    s[0]
}

/// For every `t_m`, the `s_m in [0, 1]` with `T(s_m) = t_m`, for a non-decreasing `T` given
/// as `time_and_slope(s) = (T(s), T'(s))` with `T(0), T(1) = span`, starting from the values
/// in `s`: safeguarded Newton, as [`invert_time`] describes. Eight samples run side by side,
/// so that their steps (each a chain of dependent multiplications and a division) overlap
/// instead of waiting on one another; every sample takes the same steps as it would alone.
pub(crate) fn invert_monotone(
    time_and_slope: impl Fn(f64) -> (f64, f64),
    (start, end): (f64, f64),
    t: &[f64],
    s: &mut [f64],
) {
    const LANES: usize = 8;
    let tolerance = 1e-13 * (end - start).max(start.abs().max(end.abs()) * 1e-3);
    for (t, s) in t.chunks(LANES).zip(s.chunks_mut(LANES)) {
        let (mut low, mut high) = ([0.0; LANES], [1.0; LANES]);
        let mut active = [false; LANES];
        for ((&t, s), active) in t.iter().zip(s.iter_mut()).zip(&mut active) {
            *s = if t <= start {
                0.0
            } else if t >= end {
                1.0
            } else {
                *active = true;
                s.clamp(0.0, 1.0)
            };
        }
        for _ in 0..200 {
            let mut running = false;
            for i in 0..t.len() {
                if !active[i] {
                    continue;
                }
                let (value, slope) = time_and_slope(s[i]);
                let error = value - t[i];
                if error.abs() <= tolerance {
                    active[i] = false;
                    continue;
                }
                if error < 0.0 {
                    low[i] = s[i];
                } else {
                    high[i] = s[i];
                }
                let newton = s[i] - error / slope;
                s[i] = if slope > 0.0 && newton > low[i] && newton < high[i] {
                    newton
                } else {
                    0.5 * (low[i] + high[i])
                };
                active[i] = high[i] - low[i] > f64::EPSILON;
                running |= active[i];
            }
            if !running {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module's example.
    #[test]
    fn a_quadratic_inverts_its_time_channel() {
        // A quadratic in one dim whose middle time control point sits at 30% of the window.
        let curve = Bezier::new(Interval::new(0.0, 2.0), 1, &[0.3], vec![0.0, 4.0, 1.0]).unwrap();
        let s = curve.parameter_at(0.7);
        assert!((curve.time_at(s) - 0.7).abs() < 1e-12);
        let mut out = [0.0];
        curve.sample_unchecked(2.0, &mut out);
        assert_eq!(out, [1.0]); // a Bezier curve ends at its last control point
    }

    fn skewed() -> Bezier {
        // Degree 5, time control points bunched at the start, then a plateau.
        Bezier::new(
            Interval::new(1.0, 2.0),
            2,
            &[0.0, 0.05, 0.9, 0.9],
            (0..12).map(|i| (i as f64 * 0.7).sin()).collect(),
        )
        .unwrap()
    }

    #[test]
    fn exact_inversion_solves_the_time_channel() {
        let curve = skewed();
        let mut worst: f64 = 0.0;
        for i in 0..=2000 {
            let t = 1.0 + i as f64 / 2000.0;
            let s = curve.parameter_at(t);
            assert!((0.0..=1.0).contains(&s));
            worst = worst.max((curve.time_at(s) - t).abs());
        }
        assert!(worst < 1e-9, "worst |T(s(t)) - t| = {worst}");
    }

    #[test]
    fn lookup_inversion_is_coarser_than_exact() {
        let exact = skewed();
        let lookup = exact.clone().with_inversion(Inversion::Lookup(1000));
        let (mut worst_exact, mut worst_lookup): (f64, f64) = (0.0, 0.0);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for i in 0..=997 {
            let t = 1.0 + i as f64 / 997.0;
            worst_exact = worst_exact.max((exact.time_at(exact.parameter_at(t)) - t).abs());
            worst_lookup = worst_lookup.max((lookup.time_at(lookup.parameter_at(t)) - t).abs());
            exact.sample_unchecked(t, &mut a);
            lookup.sample_unchecked(t, &mut b);
            assert!((a[0] - b[0]).abs() < 0.05, "lookup far from exact at {t}");
        }
        assert!(worst_lookup > 1e-5 && worst_lookup < 1e-2, "{worst_lookup}");
        assert!(worst_exact < 1e-9);
    }

    #[test]
    fn interpolates_its_endpoints_and_round_trips_params() {
        let curve = skewed();
        let mut out = [0.0; 2];
        curve.sample_unchecked(1.0, &mut out);
        assert_eq!(out, [curve.points()[0], curve.points()[1]]);
        curve.sample_unchecked(2.0, &mut out);
        assert_eq!(out, [curve.points()[10], curve.points()[11]]);
        let again = Bezier::from_params(4, 2, curve.domain(), &curve.params()).unwrap();
        for (a, b) in again.time_controls().iter().zip(curve.time_controls()) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(again.points(), curve.points());
    }

    #[test]
    fn monotonicity_check_agrees_with_dense_sampling() {
        let mut disagreements = 0;
        for a in -10..=20 {
            for b in -10..=20 {
                let times = [0.0, a as f64 * 0.1, b as f64 * 0.1, 1.0];
                let dense =
                    (0..=4000).all(|i| time_and_slope(&times, i as f64 / 4000.0).1 >= -1e-9);
                if dense != is_monotone(&times) {
                    disagreements += 1;
                }
            }
        }
        assert_eq!(disagreements, 0);
    }

    #[test]
    fn matches_de_casteljau() {
        let curve = skewed();
        let n = curve.degree();
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let mut pts: Vec<f64> = curve.time_controls().to_vec();
            for r in 1..=n {
                for k in 0..=n - r {
                    pts[k] = (1.0 - s) * pts[k] + s * pts[k + 1];
                }
            }
            assert!((pts[0] - curve.time_at(s)).abs() < 1e-14);
        }
    }

    #[test]
    fn rejects_non_monotone_time() {
        let d = Interval::new(0.0, 1.0);
        // Unordered time control points may still make a monotone time channel...
        assert!(Bezier::new(d, 1, &[0.6, 0.4], vec![0.0; 4]).is_ok());
        // ... but not these: T'(1/2) = 3 (1.2 / 4 - 1.4 / 2 + 1.2 / 4) < 0.
        let err = Bezier::new(d, 1, &[1.2, -0.2], vec![0.0; 4]).unwrap_err();
        assert!(matches!(err, ParamsError::NonMonotoneTime { .. }));
        let err = Bezier::new(d, 1, &[1.2], vec![0.0; 3]).unwrap_err();
        assert!(matches!(err, ParamsError::NonMonotoneTime { .. }));
        // Touching zero slope inside is still monotone.
        assert!(Bezier::new(d, 1, &[1.0, 0.0], vec![0.0; 4]).is_ok());
        let err = Bezier::from_params(2, 1, d, &[0.1; 3]).unwrap_err();
        assert!(matches!(err, ParamsError::WrongLength { expected: 6, .. }));
    }
}
