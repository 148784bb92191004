//! Least-squares fits of a window's latent trajectory, for `eval`'s reconstruction rows.
//!
//! Both families are linear in their coefficients once the shape is fixed, so each is one
//! small normal-equation solve per window, shared by all latent dimensions:
//! - Bezier with 4 control points: the degree-5 Bezier through the window's end codes (as
//!   `Encoding::Bezier` keeps them), its 4 inner points fitted, time channel linear (s = the
//!   frame's normalised time, as the generators use);
//! - sine-K: `c + sum_k (a_k sin(w_k s) + b_k cos(w_k s))` at the fixed frequencies
//!   `w_k = pi (k + 1)` (amplitude and phase of each sine in closed form).
//
// TODO(lead): switch to the curves branch's fitters (`fit_piecewise`, frequencies fitted too)
// once they land; these fits are an upper bound on their error.

use motionenc_core::curve::Encoding;
use motionenc_core::model::{base_frequency, bernstein5};

/// Solves the symmetric positive system `a x = b` (n x n, row-major) for several right-hand
/// sides (`b` is n x m) by Gaussian elimination with partial pivoting; `None` if singular.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, n: usize, m: usize) -> Option<Vec<f64>> {
    for col in 0..n {
        let pivot =
            (col..n).max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))?;
        if a[pivot * n + col].abs() < 1e-12 {
            return None;
        }
        for k in 0..n {
            a.swap(col * n + k, pivot * n + k);
        }
        for k in 0..m {
            b.swap(col * m + k, pivot * m + k);
        }
        for row in 0..n {
            if row != col {
                let f = a[row * n + col] / a[col * n + col];
                for k in 0..n {
                    a[row * n + k] -= f * a[col * n + k];
                }
                for k in 0..m {
                    b[row * m + k] -= f * b[col * m + k];
                }
            }
        }
    }
    for row in 0..n {
        let d = a[row * n + row];
        for k in 0..m {
            b[row * m + k] /= d;
        }
    }
    Some(b)
}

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
    let (t0, t1) = (times[0], times[n - 1]);
    let s: Vec<f64> = times.iter().map(|t| (t - t0) / (t1 - t0)).collect();
    let zf = |f: usize, d: usize| f64::from(z[f * l + d]);
    // Per frame: the basis values and the part of the curve that is fixed (not fitted).
    let (k, basis, fixed): (usize, Vec<f64>, Vec<f64>) = match encoding {
        Encoding::Bezier { control_points: 4 } => {
            let mut basis = Vec::with_capacity(n * 4);
            let mut fixed = Vec::with_capacity(n * l);
            for (f, &u) in s.iter().enumerate() {
                let b = bernstein5(u as f32).map(f64::from);
                basis.extend_from_slice(&b[1..5]);
                fixed.extend((0..l).map(|d| b[0] * zf(0, d) + b[5] * zf(n - 1, d)));
                let _ = f;
            }
            (4, basis, fixed)
        }
        Encoding::Sine {
            curves,
            local_curves: 0,
        } => {
            let k = 1 + 2 * curves;
            let mut basis = Vec::with_capacity(n * k);
            for &u in &s {
                basis.push(1.0);
                for c in 0..curves {
                    let w = f64::from(base_frequency(c)) * u;
                    basis.push(w.sin());
                    basis.push(w.cos());
                }
            }
            (k, basis, vec![0.0; n * l])
        }
        other => anyhow::bail!("no latent fit for {other:?}"),
    };
    let k = k.min(n);
    let mut ata = vec![0.0; k * k];
    let mut atb = vec![0.0; k * l];
    let stride = basis.len() / n;
    for f in 0..n {
        let row = &basis[f * stride..f * stride + k];
        for i in 0..k {
            for j in 0..k {
                ata[i * k + j] += row[i] * row[j];
            }
            for d in 0..l {
                atb[i * l + d] += row[i] * (zf(f, d) - fixed[f * l + d]);
            }
        }
    }
    let coef = solve(ata, atb, k, l).ok_or_else(|| anyhow::anyhow!("singular latent fit"))?;
    let mut out = Vec::with_capacity(n * l);
    for f in 0..n {
        let row = &basis[f * stride..f * stride + k];
        for d in 0..l {
            let v: f64 = (0..k).map(|i| row[i] * coef[i * l + d]).sum::<f64>() + fixed[f * l + d];
            out.push(v as f32);
        }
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
        // A sine-3 curve at the fixed frequencies is fitted exactly by sine-3.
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
            assert!((a - b).abs() < 1e-5);
        }
        // A cubic is a degree-5 Bezier: fitted exactly, ends kept.
        let z: Vec<f32> = s.iter().map(|u| (u * u * u - 0.5 * u) as f32).collect();
        let fit = fit_and_sample(Encoding::Bezier { control_points: 4 }, &times, &z, 1).unwrap();
        for (a, b) in fit.iter().zip(&z) {
            assert!((a - b).abs() < 1e-5);
        }
    }
}
