//! Latent curves for point-to-point generation: the curve families the generators predict
//! and how their parameters are laid out.
//!
//! A generator maps the two endpoint codes `(z_0, z_M)` of a window, and the gap's duration
//! and the keys' latent tangents (see [`GeneratorForm`]), to a Gaussian over the parameters
//! of one latent curve. Curves are written in the window's normalised time
//! `s = (t - t_0) / (t_M - t_0)` in `[0, 1]`: the Bezier's time channel is taken as linear
//! (evenly spaced control-point times), so `s` is the frame's own time and no inversion of the
//! time channel is needed, at training or at sampling time. Any frame rate samples the same
//! curve.
//!
//! - `bezier4`: degree-5 Bezier through `z_0` and `z_M` whose 4 inner control points are
//!   `lerp(z_0, z_M, k/5) + d_k` (the generator predicts the offsets `d_k`).
//! - `sine3` / `sine6`: `c + sum_k a_k sin(w_k s + phi_k)` with `c = base(s) + d_c` and
//!   `w_k = pi (k + 1) + d_w` (the generator predicts `d_c`, `a`, `d_w`, `phi`); the base is
//!   the straight line between the keys or their midpoint, by the generator's form.
//!
//! ```
//! use motionenc_core::model::{GeneratorForm, GeneratorKind};
//! let kind = GeneratorKind::Bezier4;
//! let (z0, z1) = ([0.0f32, 1.0], [2.0f32, 1.0]);
//! let params = vec![0.0f32; kind.param_count(2)];
//! let mut out = [0.0f32; 2];
//! kind.sample(GeneratorForm::KeysAndTangents, &params, &z0, &z1, 0.5, &mut out);
//! assert!((out[0] - 1.0).abs() < 1e-6 && (out[1] - 1.0).abs() < 1e-6);
//! ```

use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

use super::ModelError;

/// What a generator is given, and what its curves are drawn about.
///
/// A model file tells them apart by the generator's first layer: `2L` inputs for
/// [`Keys`](GeneratorForm::Keys), `2L + 1` for [`KeysAndGap`](GeneratorForm::KeysAndGap),
/// `4L + 1` for [`KeysAndTangents`](GeneratorForm::KeysAndTangents).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GeneratorForm {
    /// The two key codes `[z_0, z_M]`; sines about the keys' midpoint (the paper's form, and
    /// the models written before the gap was an input).
    Keys,
    /// The key codes and the gap's duration in seconds, `[z_0, z_M, t_M - t_0]`; every curve
    /// drawn about the straight line between the keys. A generator that predicts zeros gives
    /// latent LERP, and one that knows the gap can predict less motion for a short one.
    KeysAndGap,
    /// As [`KeysAndGap`](GeneratorForm::KeysAndGap), then the keys' latent tangents
    /// `[m_0, m_M]` (see [`GapKeys::tangents`]): the direction and speed the motion has at
    /// each key, which two poses alone cannot tell (a pose of a swing forward and of a swing
    /// back look alike). Curves as for `KeysAndGap`.
    KeysAndTangents,
}

impl GeneratorForm {
    /// The form of a generator whose first layer takes `inputs` values in a latent of
    /// `latent` dimensions, or `None` if it is neither.
    #[must_use]
    pub fn of_inputs(inputs: usize, latent: usize) -> Option<GeneratorForm> {
        [
            GeneratorForm::Keys,
            GeneratorForm::KeysAndGap,
            GeneratorForm::KeysAndTangents,
        ]
        .into_iter()
        .find(|form| form.inputs(latent) == inputs)
    }

    /// Values a generator of this form takes in a latent of `latent` dimensions.
    #[must_use]
    pub fn inputs(self, latent: usize) -> usize {
        match self {
            GeneratorForm::Keys => 2 * latent,
            GeneratorForm::KeysAndGap => 2 * latent + 1,
            GeneratorForm::KeysAndTangents => 4 * latent + 1,
        }
    }
}

/// What a generator is told about one gap.
#[derive(Clone, Copy, Debug)]
pub struct GapKeys<'a> {
    /// The codes of the first and the last key.
    pub codes: [&'a [f32]; 2],
    /// Seconds from the first key to the last.
    pub seconds: f32,
    /// Each key's latent velocity times the gap's duration: the curve's derivative in the
    /// window's normalised time that carries the motion on at the speed it has at the key.
    /// Measured from the frame before the first key and the frame after the last; zero where
    /// the clip has none.
    pub tangents: [&'a [f32]; 2],
}

impl GapKeys<'_> {
    /// A key's latent tangent (see [`GapKeys::tangents`]): the change from the code `earlier`
    /// to the code `later`, `step` seconds apart, times the gap's `seconds`.
    #[must_use]
    pub fn tangent(earlier: &[f32], later: &[f32], step: f64, seconds: f64) -> Vec<f32> {
        let scale = (seconds / step) as f32;
        earlier
            .iter()
            .zip(later)
            .map(|(a, b)| (b - a) * scale)
            .collect()
    }

    /// Appends the generator input of `form` for these keys to `out`.
    pub fn push_input(&self, form: GeneratorForm, out: &mut Vec<f32>) {
        out.extend_from_slice(self.codes[0]);
        out.extend_from_slice(self.codes[1]);
        if form == GeneratorForm::Keys {
            return;
        }
        out.push(self.seconds);
        if form == GeneratorForm::KeysAndTangents {
            out.extend_from_slice(self.tangents[0]);
            out.extend_from_slice(self.tangents[1]);
        }
    }
}

/// The curve family a generator predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GeneratorKind {
    /// Degree-5 Bezier, 4 free inner control points.
    Bezier4,
    /// 3 sines per latent dimension.
    Sine3,
    /// 6 sines per latent dimension.
    Sine6,
}

impl GeneratorKind {
    /// Every kind, in the order of the paper's table.
    pub const ALL: [GeneratorKind; 3] = [
        GeneratorKind::Bezier4,
        GeneratorKind::Sine3,
        GeneratorKind::Sine6,
    ];

    /// The name used in model files and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GeneratorKind::Bezier4 => "bezier4",
            GeneratorKind::Sine3 => "sine3",
            GeneratorKind::Sine6 => "sine6",
        }
    }

    /// Sines per dimension (0 for the Bezier).
    #[must_use]
    pub fn sines(self) -> usize {
        match self {
            GeneratorKind::Bezier4 => 0,
            GeneratorKind::Sine3 => 3,
            GeneratorKind::Sine6 => 6,
        }
    }

    /// Number of curve parameters for a latent of `latent` dimensions.
    #[must_use]
    pub fn param_count(self, latent: usize) -> usize {
        match self {
            GeneratorKind::Bezier4 => 4 * latent,
            _ => latent + 3 * self.sines() * latent,
        }
    }

    /// Writes the curve at normalised time `s` into `out` (of the latent's length).
    pub fn sample(
        self,
        form: GeneratorForm,
        params: &[f32],
        z0: &[f32],
        z1: &[f32],
        s: f32,
        out: &mut [f32],
    ) {
        let l = out.len();
        match self {
            GeneratorKind::Bezier4 => {
                let basis = GeneratorKind::bernstein5(s);
                for d in 0..l {
                    let mut v = basis[0] * z0[d] + basis[5] * z1[d];
                    for k in 0..4 {
                        let u = (k + 1) as f32 / 5.0;
                        let p = z0[d] + (z1[d] - z0[d]) * u + params[k * l + d];
                        v += basis[k + 1] * p;
                    }
                    out[d] = v;
                }
            }
            _ => {
                let n = self.sines();
                let (c, rest) = params.split_at(l);
                let (a, rest) = rest.split_at(n * l);
                let (w, phi) = rest.split_at(n * l);
                let u = match form {
                    GeneratorForm::Keys => 0.5,
                    GeneratorForm::KeysAndGap | GeneratorForm::KeysAndTangents => s,
                };
                for d in 0..l {
                    let mut v = z0[d] + (z1[d] - z0[d]) * u + c[d];
                    for k in 0..n {
                        let i = k * l + d;
                        let freq = GeneratorKind::base_frequency(k) + w[i];
                        v += a[i] * (freq * s + phi[i]).sin();
                    }
                    out[d] = v;
                }
            }
        }
    }
}

impl GeneratorKind {
    /// The frequency (radians per window) sine `k` of a sine generator starts from: `k + 1`
    /// half turns.
    #[must_use]
    #[inline]
    pub fn base_frequency(k: usize) -> f32 {
        PI * (k + 1) as f32
    }

    /// The six Bernstein polynomials of degree 5 at `s`: the basis of the Bezier generator's
    /// curves.
    #[must_use]
    #[inline]
    pub fn bernstein5(s: f32) -> [f32; 6] {
        const BINOMIAL: [f32; 6] = [1.0, 5.0, 10.0, 10.0, 5.0, 1.0];
        std::array::from_fn(|k| BINOMIAL[k] * s.powi(k as i32) * (1.0 - s).powi(5 - k as i32))
    }
}

impl fmt::Display for GeneratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GeneratorKind {
    /// [`ModelError::UnknownGenerator`], the same as a model file naming it.
    type Err = ModelError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        GeneratorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ModelError::UnknownGenerator(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bernstein_basis_sums_to_one_and_interpolates_the_ends() {
        for s in [0.0, 0.3, 0.77, 1.0] {
            let b = GeneratorKind::bernstein5(s);
            assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        assert_eq!(GeneratorKind::bernstein5(0.0)[0], 1.0);
        assert_eq!(GeneratorKind::bernstein5(1.0)[5], 1.0);
    }

    #[test]
    fn zero_bezier_offsets_give_the_straight_line() {
        let (z0, z1) = ([1.0f32, -2.0, 0.5], [3.0f32, 0.0, 0.5]);
        let params = vec![0.0; GeneratorKind::Bezier4.param_count(3)];
        let mut out = [0.0; 3];
        for s in [0.0f32, 0.25, 0.6, 1.0] {
            GeneratorKind::Bezier4.sample(GeneratorForm::Keys, &params, &z0, &z1, s, &mut out);
            for d in 0..3 {
                assert!((out[d] - (z0[d] + (z1[d] - z0[d]) * s)).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn sine_curve_adds_its_waves_to_the_midpoint_or_the_line() {
        let kind = GeneratorKind::Sine3;
        let mut params = vec![0.0; kind.param_count(1)];
        params[1] = 2.0; // a_0
        let at = |form: GeneratorForm, s: f32| {
            let mut out = [0.0];
            kind.sample(form, &params, &[0.0], &[2.0], s, &mut out);
            out[0]
        };
        // 1 + 2 sin(pi * 0.5), about the midpoint and about the line alike.
        assert!((at(GeneratorForm::Keys, 0.5) - 3.0).abs() < 1e-6);
        assert!((at(GeneratorForm::KeysAndGap, 0.5) - 3.0).abs() < 1e-6);
        assert!((at(GeneratorForm::KeysAndTangents, 0.5) - 3.0).abs() < 1e-6);
        // At s = 0.25: 1 + 2 sin(pi / 4) about the midpoint, 0.5 + 2 sin(pi / 4) about the line.
        let wave = 2.0 * (PI / 4.0).sin();
        assert!((at(GeneratorForm::Keys, 0.25) - (1.0 + wave)).abs() < 1e-6);
        assert!((at(GeneratorForm::KeysAndGap, 0.25) - (0.5 + wave)).abs() < 1e-6);
        assert_eq!(
            "sine6".parse::<GeneratorKind>().ok(),
            Some(GeneratorKind::Sine6)
        );
        assert!("sine4".parse::<GeneratorKind>().is_err());
    }

    #[test]
    fn the_form_is_read_from_the_input_count() {
        for form in [
            GeneratorForm::Keys,
            GeneratorForm::KeysAndGap,
            GeneratorForm::KeysAndTangents,
        ] {
            assert_eq!(GeneratorForm::of_inputs(form.inputs(8), 8), Some(form));
        }
        assert_eq!(GeneratorForm::of_inputs(15, 8), None);
        assert_eq!(GeneratorForm::of_inputs(18, 8), None);
        assert_eq!(GeneratorForm::of_inputs(32, 8), None);
    }

    #[test]
    fn each_form_takes_its_part_of_the_keys() {
        let (a, b, ma, mb) = ([1.0f32, 2.0], [3.0f32, 4.0], [5.0f32, 6.0], [7.0f32, 8.0]);
        let keys = GapKeys {
            codes: [&a, &b],
            seconds: 0.5,
            tangents: [&ma, &mb],
        };
        let input = |form| {
            let mut out = Vec::new();
            keys.push_input(form, &mut out);
            assert_eq!(out.len(), form.inputs(2));
            out
        };
        assert_eq!(input(GeneratorForm::Keys), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(input(GeneratorForm::KeysAndGap), [1.0, 2.0, 3.0, 4.0, 0.5]);
        assert_eq!(
            input(GeneratorForm::KeysAndTangents),
            [1.0, 2.0, 3.0, 4.0, 0.5, 5.0, 6.0, 7.0, 8.0]
        );
    }
}
