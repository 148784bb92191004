//! Least-squares fits of a window's latent trajectory, for `eval`'s reconstruction rows: the
//! same fitters `encode` uses (variable projection, frequencies and time control points
//! fitted), one window through its end codes, sampled back at the frames' own times.

use motionenc_core::curve::{Curve, Encoding};
use motionenc_core::fit::fit_piecewise;

/// Fits `z` (`frames x l`, frame-major) at the frames' `times` and samples the fit back at
/// the same times.
pub fn fit_and_sample(
    encoding: Encoding,
    times: &[f64],
    z: &[f32],
    l: usize,
) -> anyhow::Result<Vec<f32>> {
    let n = times.len();
    anyhow::ensure!(
        n >= 2 && z.len() == n * l,
        "a window needs two frames or more"
    );
    let z64: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let curve = fit_piecewise(encoding, times, &z64, l, n)?;
    let mut out = Vec::with_capacity(n * l);
    let mut row = vec![0.0; l];
    for &t in times {
        curve.sample_clamped(t, &mut row);
        out.extend(row.iter().map(|&v| v as f32));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_reproduce_curves_of_their_own_family() {
        let n = 30;
        let times: Vec<f64> = (0..n).map(|i| i as f64 / 30.0).collect();
        let s: Vec<f64> = times.iter().map(|t| t / times[n - 1]).collect();
        // A sine curve is fitted (nearly) exactly by sine-3.
        let z: Vec<f32> = s
            .iter()
            .map(|u| (0.3 + 0.7 * (std::f64::consts::PI * 2.0 * u + 0.4).sin()) as f32)
            .collect();
        let enc = Encoding::Sine {
            curves: 3,
            local_curves: 0,
        };
        let fit = fit_and_sample(enc, &times, &z, 1).unwrap();
        for (a, b) in fit.iter().zip(&z) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        // A cubic is a degree-5 Bezier: fitted exactly, ends kept.
        let z: Vec<f32> = s.iter().map(|u| (u * u * u - 0.5 * u) as f32).collect();
        let fit = fit_and_sample(Encoding::Bezier { control_points: 4 }, &times, &z, 1).unwrap();
        for (a, b) in fit.iter().zip(&z) {
            assert!((a - b).abs() < 1e-5);
        }
    }
}
