//! Fitting curves to per-frame vectors `z_m` at their own times `t_m`:
//! `min_F sum_m |F(t_m) - z_m|^2`, window by window.
//!
//! Every family is fitted by variable projection: its parameters split into a few nonlinear
//! ones (sine frequencies, Bezier time control points) and many linear ones (amplitudes,
//! phases and constants, or data control points). For fixed nonlinear parameters the linear
//! ones are solved exactly by least squares inside the objective (`lsq.rs`); the nonlinear
//! ones are refined by Levenberg-Marquardt run by argmin (`lm.rs`) with analytic gradients
//! and Gauss-Newton matrices of the projected objective. Starts: the spectrum's largest peaks
//! for sines, uniformly spaced time control points for Bezier. Sine frequencies are kept
//! between an eighth of a cycle over the window and the Nyquist frequency of its mean sample
//! spacing (outside that band a fit buys a tiny gain with huge cancelling amplitudes or with
//! aliasing that rings between the samples).
//!
//! Speed comes from never touching the data's dims inside the solver loop where it can be
//! avoided: the sine objective reads the data through its `rows x rows` Gram matrix only, and
//! the Bezier derivatives through the Gram matrix of the few vectors every slope is made of.
//!
//! A long clip is cut into windows that share their boundary frame (frames `0..=29`,
//! `29..=58`, ... for 30-frame windows); in a [`Piecewise`] fit every window passes through
//! its boundary samples, so the curve is continuous.
//!
//! ```
//! use motionenc_core::curve::{Curve, Encoding};
//! use motionenc_core::fit::{fit_piecewise, Ends};
//!
//! // 100 frames at 30 fps of a 2-dim trajectory.
//! let times: Vec<f64> = (0..100).map(|i| i as f64 / 30.0).collect();
//! let z: Vec<f64> = times.iter().flat_map(|t| [(3.0 * t).sin(), (5.0 * t).cos()]).collect();
//! let curve = fit_piecewise(Encoding::DEFAULT_SINE, &times, &z, 2, 30, Ends::Pinned).unwrap();
//! assert_eq!(curve.window_count(), 4); // 0..=29, 29..=58, 58..=87, 87..=99
//! assert!(curve.mse(&times, &z, 2) < 1e-12);
//! let mut out = [0.0; 2];
//! curve.sample_unchecked(1.0, &mut out);
//! assert!((out[0] - 3f64.sin()).abs() < 1e-6 && (out[1] - 5f64.cos()).abs() < 1e-6);
//! ```

// Dense numerical kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod bezier;
mod dense;
mod lm;
mod lsq;
mod sine;

use std::ops::Range;

use rayon::prelude::*;

use crate::curve::{Curve, Encoding, Interval, Lerp, ParamsError, Piecewise, WindowCurve};

/// Frames per window unless told otherwise (the paper's setting).
pub(crate) const DEFAULT_WINDOW: usize = 30;

/// Whether a window's curve must pass through its first and last samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Ends {
    /// Exactly through both: neighbouring windows meet, the piecewise curve is continuous.
    /// (Bezier and lerp curves always do; sines are fitted with equality constraints.)
    #[default]
    Pinned,
    /// The best fit of the window alone (sines may miss their boundary samples).
    Free,
}

/// Why a trajectory cannot be fitted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    #[error("a trajectory needs at least one dimension")]
    NoDims,
    #[error("{values} values do not make whole frames of {dims} dims")]
    Shape { values: usize, dims: usize },
    #[error("{times} timestamps for {frames} frames")]
    TimesLength { times: usize, frames: usize },
    #[error("a window needs at least 2 frames, got {frames}")]
    TooFewFrames { frames: usize },
    #[error("timestamp {index} ({time}) is not after the previous one ({previous})")]
    NotIncreasing {
        index: usize,
        previous: f64,
        time: f64,
    },
    #[error("timestamp {index} is not finite ({time})")]
    TimeNotFinite { index: usize, time: f64 },
    #[error("value of frame {frame}, dim {dim} is not finite ({value})")]
    NotFinite {
        frame: usize,
        dim: usize,
        value: f64,
    },
    #[error("window of {window} frames: windows need at least 2 frames")]
    WindowTooShort { window: usize },
    #[error(transparent)]
    Params(#[from] ParamsError),
    #[error("the fitted windows do not join: {0}")]
    Windows(#[source] ParamsError),
    /// The optimiser broke one of its own invariants (never expected).
    #[error("optimiser failed: {0}")]
    Solver(#[from] argmin::core::Error),
}

/// One window's data as the fitters see it: window-local times `tau` (from 0), values.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Window<'a> {
    domain: Interval,
    tau: &'a [f64],
    z: &'a [f64],
    rows: usize,
    dims: usize,
}

impl<'a> Window<'a> {
    /// The first and last samples.
    fn ends(&self) -> (&'a [f64], &'a [f64]) {
        (&self.z[..self.dims], &self.z[(self.rows - 1) * self.dims..])
    }
}

/// Fits one window (the best fit of the window alone, [`Ends::Free`]); `z` holds
/// `times.len()` frames of `dims` values, row-major.
#[cfg(test)]
pub(crate) fn fit_window(
    encoding: Encoding,
    times: &[f64],
    z: &[f64],
    dims: usize,
) -> Result<WindowCurve, FitError> {
    fit_window_with(encoding, times, z, dims, Ends::Free)
}

/// Fits one window with the given treatment of its ends.
#[cfg(test)]
pub(crate) fn fit_window_with(
    encoding: Encoding,
    times: &[f64],
    z: &[f64],
    dims: usize,
    ends: Ends,
) -> Result<WindowCurve, FitError> {
    check(times, z, dims)?;
    Ok(fit_checked(encoding, times, z, dims, ends)?.0)
}

/// Fits a trajectory (`z`: `times.len()` frames of `dims` values, row-major) window by
/// window into a continuous piecewise curve; windows have `window` frames and share their
/// boundary frame; the last may be shorter. Long inputs are fitted in parallel (rayon); the
/// result does not depend on the number of threads. [`Ends::Pinned`] makes the curve
/// continuous; [`Ends::Free`] gives the best fit of every window, at the price of jumps at the
/// boundaries for sines.
pub fn fit_piecewise(
    encoding: Encoding,
    times: &[f64],
    z: &[f64],
    dims: usize,
    window: usize,
    ends: Ends,
) -> Result<Piecewise, FitError> {
    check(times, z, dims)?;
    if window < 2 {
        return Err(FitError::WindowTooShort { window });
    }
    let ranges = window_ranges(times.len(), window);
    let fit_one = |range: &Range<usize>| {
        fit_checked(
            encoding,
            &times[range.clone()],
            &z[range.start * dims..range.end * dims],
            dims,
            ends,
        )
        .map(|(curve, _)| curve)
    };
    let windows: Vec<WindowCurve> = if ranges.len() >= 8 {
        ranges.par_iter().map(fit_one).collect::<Result<_, _>>()?
    } else {
        ranges.iter().map(fit_one).collect::<Result<_, _>>()?
    };
    Piecewise::new(windows).map_err(FitError::Windows)
}

/// The frame ranges of the windows of a clip of `frames` frames: `window` frames each,
/// neighbours sharing their boundary frame, the last one possibly shorter (at least 2).
#[must_use]
pub(crate) fn window_ranges(frames: usize, window: usize) -> Vec<Range<usize>> {
    let step = window.max(2) - 1;
    (0..frames.saturating_sub(1))
        .step_by(step)
        .map(|start| start..(start + step + 1).min(frames))
        .collect()
}

/// Mean squared error of `curve` at the samples (`z`: `times.len()` frames of `dims`).
#[must_use]
pub(crate) fn mse(curve: &impl Curve, times: &[f64], z: &[f64], dims: usize) -> f64 {
    let mut out = vec![0.0; dims];
    let mut sum = 0.0;
    for (t, row) in times.iter().zip(z.chunks_exact(dims)) {
        curve.sample_clamped(*t, &mut out);
        sum += out
            .iter()
            .zip(row)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
    }
    sum / z.len().max(1) as f64
}

impl Piecewise {
    /// Mean squared error of the curve at the samples (`z`: `times.len()` frames of `dims`).
    #[must_use]
    pub fn mse(&self, times: &[f64], z: &[f64], dims: usize) -> f64 {
        mse(self, times, z, dims)
    }

    /// Mean over windows of each window's MSE at its own samples, for a curve fitted with
    /// windows of `window` frames (the Python reference's figure; boundary frames count in
    /// both windows that share them).
    #[must_use]
    pub fn mean_window_mse(&self, times: &[f64], z: &[f64], dims: usize, window: usize) -> f64 {
        let ranges = window_ranges(times.len(), window);
        let total: f64 = ranges
            .iter()
            .zip(self.windows())
            .map(|(r, w)| mse(w, &times[r.clone()], &z[r.start * dims..r.end * dims], dims))
            .sum();
        total / ranges.len().max(1) as f64
    }
}

/// Checks a trajectory: shape, finite values, strictly increasing finite times.
fn check(times: &[f64], z: &[f64], dims: usize) -> Result<(), FitError> {
    if dims == 0 {
        return Err(FitError::NoDims);
    }
    if !z.len().is_multiple_of(dims) {
        return Err(FitError::Shape {
            values: z.len(),
            dims,
        });
    }
    let frames = z.len() / dims;
    if times.len() != frames {
        return Err(FitError::TimesLength {
            times: times.len(),
            frames,
        });
    }
    if frames < 2 {
        return Err(FitError::TooFewFrames { frames });
    }
    for (index, pair) in times.windows(2).enumerate() {
        if !pair[1].is_finite() || !pair[0].is_finite() {
            let index = if pair[0].is_finite() {
                index + 1
            } else {
                index
            };
            return Err(FitError::TimeNotFinite {
                index,
                time: times[index],
            });
        }
        if pair[1] <= pair[0] {
            return Err(FitError::NotIncreasing {
                index: index + 1,
                previous: pair[0],
                time: pair[1],
            });
        }
    }
    if let Some(i) = z.iter().position(|v| !v.is_finite()) {
        return Err(FitError::NotFinite {
            frame: i / dims,
            dim: i % dims,
            value: z[i],
        });
    }
    Ok(())
}

/// The 3-dim trajectory (times from 0 at 30 fps, values row-major) on which the sine and
/// Bezier tests check their analytic gradients against finite differences.
#[cfg(test)]
fn gradient_test_trajectory(rows: usize) -> (Vec<f64>, Vec<f64>) {
    let tau: Vec<f64> = (0..rows).map(|i| i as f64 / 30.0).collect();
    let z = tau
        .iter()
        .flat_map(|t| {
            [
                (3.0 * t).sin() + t,
                (5.0 * t).cos(),
                (9.0 * t + 1.0).sin() * t,
            ]
        })
        .collect();
    (tau, z)
}

/// Fits a checked window; returns the curve and half its squared residual.
fn fit_checked(
    encoding: Encoding,
    times: &[f64],
    z: &[f64],
    dims: usize,
    ends: Ends,
) -> Result<(WindowCurve, f64), FitError> {
    let rows = times.len();
    let domain = Interval::new(times[0], times[rows - 1]);
    let tau: Vec<f64> = times.iter().map(|t| t - times[0]).collect();
    let window = Window {
        domain,
        tau: &tau,
        z,
        rows,
        dims,
    };
    Ok(match encoding {
        Encoding::Bezier { control_points } => {
            let (curve, cost) = bezier::fit(window, control_points)?;
            (curve.into(), cost)
        }
        Encoding::Sine {
            curves,
            local_curves,
        } => {
            let (curve, cost) = sine::fit(window, curves, local_curves, ends == Ends::Pinned)?;
            (curve.into(), cost)
        }
        Encoding::Lerp => {
            let (first, last) = window.ends();
            let curve = Lerp::new(domain, first.to_vec(), last.to_vec())?;
            (curve.into(), f64::NAN)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::bezier::TimeInverse;
    use crate::curve::{Bezier, Sine};

    fn frames(n: usize, fps: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 / fps).collect()
    }

    fn sample_all(curve: &impl Curve, times: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; curve.dims()];
        let mut z = Vec::new();
        for &t in times {
            curve.sample_unchecked(t, &mut out);
            z.extend_from_slice(&out);
        }
        z
    }

    #[test]
    fn recovers_known_sine_frequencies() {
        let times = frames(30, 30.0);
        let dims = 4;
        let freqs = [7.0, 15.5, 26.0];
        let mut params = freqs.to_vec();
        params.extend((0..dims).map(|i| 0.3 * i as f64 - 0.5));
        params.extend((0..3 * dims).map(|i| 1.0 + 0.1 * i as f64));
        params.extend((0..3 * dims).map(|i| 0.7 * i as f64 - 2.0));
        let truth = Sine::from_params(3, 0, dims, Interval::new(0.0, times[29]), &params).unwrap();
        let z = sample_all(&truth, &times);
        let WindowCurve::Sine(fit) = fit_window(Encoding::DEFAULT_SINE, &times, &z, dims).unwrap()
        else {
            panic!("not a sine")
        };
        let mut got = fit.frequencies().to_vec();
        got.sort_by(f64::total_cmp);
        for (g, w) in got.iter().zip(freqs) {
            assert!((g - w).abs() < 1e-4, "frequencies {got:?}");
        }
        assert!(mse(&fit, &times, &z, dims) < 1e-12);
    }

    #[test]
    fn recovers_a_known_bezier_curve() {
        let times = frames(30, 30.0);
        let dims = 3;
        let domain = Interval::new(0.0, times[29]);
        let points: Vec<f64> = (0..6 * dims)
            .map(|i| ((i * 7) % 11) as f64 * 0.2 - 1.0)
            .collect();
        let truth = Bezier::new(domain, dims, &[0.1, 0.3, 0.55, 0.9], points).unwrap();
        let z = sample_all(&truth, &times);
        let WindowCurve::Bezier(fit) =
            fit_window(Encoding::DEFAULT_BEZIER, &times, &z, dims).unwrap()
        else {
            panic!("not a Bezier curve")
        };
        assert!(
            mse(&fit, &times, &z, dims) < 1e-14,
            "mse {}",
            mse(&fit, &times, &z, dims)
        );
        for (a, b) in fit.time_controls().iter().zip(truth.time_controls()) {
            assert!((a - b).abs() < 1e-4, "{:?}", fit.time_controls());
        }
        for (a, b) in fit.points().iter().zip(truth.points()) {
            assert!((a - b).abs() < 1e-3);
        }
        // Between the samples too.
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        for i in 0..=100 {
            let t = domain.end * i as f64 / 100.0;
            fit.sample_unchecked(t, &mut a);
            truth.sample_unchecked(t, &mut b);
            assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5));
            assert!((fit.time_at(fit.parameter_at(t)) - t).abs() < 1e-9);
        }
    }

    #[test]
    fn piecewise_sines_meet_at_boundaries_and_handle_a_short_last_window() {
        let times = frames(70, 30.0);
        let dims = 2;
        let z: Vec<f64> = times
            .iter()
            .flat_map(|t| [(4.0 * t).sin() + t * t, (11.0 * t).cos() * 0.5])
            .collect();
        for encoding in [
            Encoding::DEFAULT_SINE,
            Encoding::Sine {
                curves: 3,
                local_curves: 3,
            },
            Encoding::DEFAULT_BEZIER,
            Encoding::Lerp,
        ] {
            let curve = fit_piecewise(encoding, &times, &z, dims, 30, Ends::Pinned).unwrap();
            assert_eq!(curve.windows().len(), 3, "0..30, 29..59, 58..70");
            assert_eq!(
                curve.windows()[2].domain(),
                Interval::new(times[58], times[69])
            );
            for (w, frame) in curve.windows().iter().zip([0, 29, 58]) {
                let mut out = [0.0; 2];
                w.sample_unchecked(times[frame], &mut out);
                for d in 0..dims {
                    assert!((out[d] - z[frame * dims + d]).abs() < 1e-9, "{encoding:?}");
                }
            }
            let error = curve.mean_window_mse(&times, &z, dims, 30);
            let limit = if encoding == Encoding::Lerp {
                1.0
            } else {
                1e-3
            };
            assert!(error < limit, "{encoding:?}: {error}");
        }
    }

    /// A trend that a near-zero frequency would chase (sin(w t) ~ w t) and a window too short
    /// for six sines: frequencies stay between an eighth of a cycle over the window and the
    /// Nyquist frequency, parameters stay of the data's size (so float16 can hold them), and
    /// the curve does not ring between the samples.
    #[test]
    fn sine_frequencies_stay_in_band_on_trends_and_short_windows() {
        for (count, local_curves) in [(30, 0), (12, 3), (21, 3)] {
            let times = frames(count, 30.0);
            let z: Vec<f64> = times
                .iter()
                .flat_map(|t| [2.0 * t + 0.5 * t * t, (1.7 * t).cos() - t])
                .collect();
            let encoding = Encoding::Sine {
                curves: 3,
                local_curves,
            };
            let WindowCurve::Sine(fit) = fit_window(encoding, &times, &z, 2).unwrap() else {
                panic!("not a sine")
            };
            let length = times[count - 1];
            for &w in fit.frequencies() {
                assert!(w * length >= std::f64::consts::PI / 4.0 - 1e-9, "{w}");
                assert!(
                    w <= std::f64::consts::PI * (count - 1) as f64 / length + 1e-9,
                    "{w}"
                );
            }
            let largest = fit.params().iter().fold(0.0f64, |a, p| a.max(p.abs()));
            assert!(largest < 1e3, "{count} frames: parameter {largest}");
            let mut out = [0.0; 2];
            for i in 0..=300 {
                fit.sample_unchecked(length * i as f64 / 300.0, &mut out);
                assert!(out.iter().all(|v| v.abs() < 5.0), "{count} frames: {out:?}");
            }
        }
    }

    #[test]
    fn free_sine_ends_fit_no_worse_than_pinned() {
        let times = frames(30, 30.0);
        let z: Vec<f64> = times
            .iter()
            .map(|t| (5.0 * t).sin() + 0.3 * (17.0 * t).cos() + t)
            .collect();
        let free = fit_window_with(Encoding::DEFAULT_SINE, &times, &z, 1, Ends::Free).unwrap();
        let pinned = fit_window_with(Encoding::DEFAULT_SINE, &times, &z, 1, Ends::Pinned).unwrap();
        assert!(mse(&free, &times, &z, 1) <= mse(&pinned, &times, &z, 1) + 1e-15);
    }

    #[test]
    fn parallel_fits_do_not_depend_on_the_thread_count() {
        let times = frames(300, 30.0);
        let z: Vec<f64> = times
            .iter()
            .flat_map(|t| [(4.0 * t).sin() + (1.3 * t).cos(), (7.0 * t).sin() * t])
            .collect();
        let fit_on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    fit_piecewise(Encoding::DEFAULT_SINE, &times, &z, 2, 30, Ends::Pinned).unwrap()
                })
        };
        let one = fit_on(1);
        assert!(one.windows().len() >= 8, "long enough to run in parallel");
        assert_eq!(one, fit_on(2));
    }

    #[test]
    fn window_ranges_share_boundaries() {
        assert_eq!(window_ranges(59, 30), vec![0..30, 29..59]);
        assert_eq!(window_ranges(60, 30), vec![0..30, 29..59, 58..60]);
        assert_eq!(window_ranges(2, 30), vec![0..2]);
    }

    #[test]
    fn rejects_bad_input() {
        let t = [0.0, 1.0, 1.0];
        assert!(matches!(
            fit_piecewise(Encoding::Lerp, &t, &[0.0; 3], 1, 30, Ends::Pinned),
            Err(FitError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            fit_piecewise(
                Encoding::Lerp,
                &[0.0, 1.0],
                &[0.0, f64::NAN],
                1,
                30,
                Ends::Pinned
            ),
            Err(FitError::NotFinite {
                frame: 1,
                dim: 0,
                ..
            })
        ));
        assert!(matches!(
            fit_piecewise(Encoding::Lerp, &[0.0, 1.0], &[0.0; 3], 2, 30, Ends::Pinned),
            Err(FitError::Shape { .. })
        ));
        assert!(matches!(
            fit_piecewise(Encoding::Lerp, &[0.0], &[0.0], 1, 30, Ends::Pinned),
            Err(FitError::TooFewFrames { .. })
        ));
    }
}
