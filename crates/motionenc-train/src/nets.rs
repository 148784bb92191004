//! The networks in burn: the pose VAE and the curve generators, with their losses, and their
//! conversion to the framework-free layers of `motionenc_core::model`, named as in the model
//! file (`docs/model.md`).
//!
//! Both are the same shape as their core counterparts (two ELU hidden layers, then a mean and
//! a log-variance head), so exporting is copying each `Linear`'s weight (`[inputs, outputs]`)
//! and bias.

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::Distribution;
use motionenc_core::model::{Dense, GeneratorForm, GeneratorKind, PoseModel};

/// Reads a tensor's values (f32) back to the host.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .as_slice::<f32>()
        .map(<[f32]>::to_vec)
        .unwrap_or_default()
}

/// A host matrix as a tensor.
#[must_use]
pub fn matrix(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// A host vector as a tensor.
#[must_use]
pub fn vector(values: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// A burn `Linear` as a core `Dense` layer.
#[must_use]
pub fn dense(linear: &Linear) -> Dense {
    let [inputs, outputs] = linear.weight.val().dims();
    let weight = to_vec(linear.weight.val());
    let bias = linear
        .bias
        .as_ref()
        .map_or_else(|| vec![0.0; outputs], |b| to_vec(b.val()));
    Dense::new(inputs, outputs, weight, bias).expect("a Linear's weight and bias agree")
}

/// A core `Dense` layer as a burn `Linear` on `device`.
#[must_use]
pub fn linear(dense: &Dense, device: &Device) -> Linear {
    let mut l = LinearConfig::new(dense.inputs(), dense.outputs()).init(device);
    l.weight = Param::from_tensor(matrix(
        dense.weight().to_vec(),
        dense.inputs(),
        dense.outputs(),
        device,
    ));
    l.bias = Some(Param::from_tensor(vector(dense.bias().to_vec(), device)));
    l
}

/// ELU (alpha 1) as `relu(x) + exp(-relu(-x)) - 1`: the same values as burn's `elu`, from
/// single-pass operations whose gradients are single passes too (burn's `elu` builds on
/// `mask_where`, which, with its input kept for the backward pass, takes a slow general path
/// forward and backward).
fn elu1<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    let negative = relu(t.clone().neg()).neg().exp().sub_scalar(1.0);
    relu(t) + negative
}

/// A layer whose initial weights are scaled to a hundredth: a head that starts near zero.
///
/// Scaled initial values are detached into fresh leaves: a parameter that is itself a
/// computation would have its graph consumed by the first backward pass.
fn near_zero(mut l: Linear) -> Linear {
    l.weight = l.weight.map(|w| w.mul_scalar(0.01).detach().require_grad());
    l
}

/// A layer whose bias starts at `value` everywhere (a fresh leaf, as in [`near_zero`]).
fn with_bias(mut l: Linear, value: f64) -> Linear {
    l.bias = l
        .bias
        .map(|b| b.map(|b| b.zeros_like().add_scalar(value).detach().require_grad()));
    l
}

/// The pose VAE: `x -> 2 x (Linear, ELU) -> (mu, logvar)`, `z -> 2 x (Linear, ELU) -> x`,
/// with linear paths beside both networks when built from principal axes (see `docs/model.md`).
#[derive(Module, Debug)]
pub struct VaeNet {
    pub enc1: Linear,
    pub enc2: Linear,
    pub mu: Linear,
    pub logvar: Linear,
    pub dec1: Linear,
    pub dec2: Linear,
    pub out: Linear,
    pub enc_linear: Option<Linear>,
    pub dec_linear: Option<Linear>,
}

/// The linear maps of a VAE that starts as principal component analysis: features ->
/// whitened coordinates on the leading principal axes, and back.
#[derive(Clone, Debug, PartialEq)]
pub struct PrincipalAxes {
    /// `[dims, latent]`: column `k` is axis `k` over the square root of its variance.
    pub encode: Vec<f32>,
    /// `[latent, dims]`: row `k` is axis `k` times the square root of its variance.
    pub decode: Vec<f32>,
}

impl PrincipalAxes {
    /// The leading `latent` principal axes of `rows` rows of `x` (`dims` values each, already
    /// centred: normalised features have mean zero). Axes beyond `dims`, or of no variance,
    /// are zero.
    #[must_use]
    pub fn of(x: &[f32], dims: usize, latent: usize) -> PrincipalAxes {
        let rows = x.len() / dims.max(1);
        let mut covariance = nalgebra::DMatrix::<f64>::zeros(dims, dims);
        // X^T X a block of rows at a time (a matrix product each, not one update per row).
        for block in x.chunks(4096 * dims.max(1)) {
            let b = nalgebra::DMatrix::from_row_iterator(
                block.len() / dims,
                dims,
                block.iter().map(|&v| f64::from(v)),
            );
            covariance += b.transpose() * &b;
        }
        covariance /= rows.max(1) as f64;
        let eigen = nalgebra::SymmetricEigen::new(covariance);
        let mut order: Vec<usize> = (0..dims).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let (mut encode, mut decode) = (vec![0.0; dims * latent], vec![0.0; latent * dims]);
        for (k, &axis) in order.iter().take(latent).enumerate() {
            let variance = eigen.eigenvalues[axis];
            if variance <= 1e-12 {
                continue;
            }
            let sd = variance.sqrt();
            for d in 0..dims {
                let v = eigen.eigenvectors[(d, axis)];
                encode[d * latent + k] = (v / sd) as f32;
                decode[k * dims + d] = (v * sd) as f32;
            }
        }
        PrincipalAxes { encode, decode }
    }
}

impl VaeNet {
    /// A VAE for `dims` features, `hidden` units and `latent` codes, initialised from the
    /// device's seed. With `axes`, it has linear paths that start as those axes, and the
    /// networks' output layers start near zero, so training starts from the principal
    /// component reconstruction and learns what it leaves over.
    #[must_use]
    pub fn new(
        dims: usize,
        hidden: usize,
        latent: usize,
        axes: Option<&PrincipalAxes>,
        device: &Device,
    ) -> VaeNet {
        let lin = |i, o| LinearConfig::new(i, o).init(device);
        let fixed = |weight: &[f32], inputs: usize, outputs: usize| {
            let mut l = lin(inputs, outputs);
            l.weight = Param::from_tensor(matrix(weight.to_vec(), inputs, outputs, device));
            l.bias = Some(Param::from_tensor(vector(vec![0.0; outputs], device)));
            l
        };
        let (mu, logvar, out) = (lin(hidden, latent), lin(hidden, latent), lin(hidden, dims));
        let (mu, logvar, out, enc_linear, dec_linear) = match axes {
            Some(a) => {
                // Codes start as whitened principal coordinates (unit variance), so the
                // posterior starts narrow: a standard deviation of 0.05, not about 1.
                (
                    near_zero(mu),
                    with_bias(near_zero(logvar), -6.0),
                    near_zero(out),
                    Some(fixed(&a.encode, dims, latent)),
                    Some(fixed(&a.decode, latent, dims)),
                )
            }
            None => (mu, logvar, out, None, None),
        };
        VaeNet {
            enc1: lin(dims, hidden),
            enc2: lin(hidden, hidden),
            mu,
            logvar,
            dec1: lin(latent, hidden),
            dec2: lin(hidden, hidden),
            out,
            enc_linear,
            dec_linear,
        }
    }

    /// Posterior mean and log-variance of normalised features `[batch, dims]`.
    pub fn encode(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let h = elu1(self.enc2.forward(elu1(self.enc1.forward(x.clone()))));
        let mu = self.mu.forward(h.clone());
        let mu = match &self.enc_linear {
            Some(l) => mu + l.forward(x),
            None => mu,
        };
        (mu, self.logvar.forward(h))
    }

    /// Normalised features of codes `[batch, latent]`.
    pub fn decode(&self, z: Tensor<2>) -> Tensor<2> {
        let x = self
            .out
            .forward(elu1(self.dec2.forward(elu1(self.dec1.forward(z.clone())))));
        match &self.dec_linear {
            Some(l) => x + l.forward(z),
            None => x,
        }
    }

    /// The VAE loss of a batch: mean squared reconstruction error plus `kl_weight` times the
    /// KL divergence to N(0, I) (summed over latent dimensions, averaged over the batch),
    /// the loss of `../shared/tools/torch_vae.py`. Returns (loss, reconstruction).
    pub fn loss(&self, x: Tensor<2>, kl_weight: f64) -> (Tensor<1>, Tensor<1>) {
        let (mu, logvar) = self.encode(x.clone());
        let std = logvar.clone().mul_scalar(0.5).exp();
        let eps = Tensor::random(mu.dims(), Distribution::Normal(0.0, 1.0), &mu.device());
        let z = mu.clone() + eps * std;
        let recon = (self.decode(z) - x).powi_scalar(2).mean();
        let kl = kl_to_standard_normal(mu, logvar);
        (recon.clone() + kl.mul_scalar(kl_weight), recon)
    }

    /// A VAE with the weights of a core model's.
    #[must_use]
    pub fn from_model(model: &PoseModel, device: &Device) -> VaeNet {
        let layers = model.layers();
        VaeNet::from_named(
            |name| layers.iter().find(|(n, _)| n == name).map(|(_, l)| *l),
            device,
        )
    }

    /// A VAE with the weights of core layers by their names in the model file (as
    /// [`to_core`](Self::to_core) gives them).
    #[must_use]
    pub fn from_core(layers: &[(String, Dense)], device: &Device) -> VaeNet {
        VaeNet::from_named(
            |name| layers.iter().find(|(n, _)| n == name).map(|(_, l)| l),
            device,
        )
    }

    fn from_named<'a>(layer: impl Fn(&str) -> Option<&'a Dense>, device: &Device) -> VaeNet {
        let layer = |name: &str| layer(&format!("vae.{name}")).map(|l| linear(l, device));
        let expect = |name: &str| layer(name).expect("every model has the VAE's layers");
        VaeNet {
            enc1: expect("enc1"),
            enc2: expect("enc2"),
            mu: expect("mu"),
            logvar: expect("logvar"),
            dec1: expect("dec1"),
            dec2: expect("dec2"),
            out: expect("out"),
            enc_linear: layer("enc_linear"),
            dec_linear: layer("dec_linear"),
        }
    }

    /// The VAE as core layers, by their names in the model file.
    #[must_use]
    pub fn to_core(&self) -> Vec<(String, Dense)> {
        let required = [
            ("enc1", &self.enc1),
            ("enc2", &self.enc2),
            ("mu", &self.mu),
            ("logvar", &self.logvar),
            ("dec1", &self.dec1),
            ("dec2", &self.dec2),
            ("out", &self.out),
        ];
        let optional = [
            ("enc_linear", &self.enc_linear),
            ("dec_linear", &self.dec_linear),
        ];
        required
            .into_iter()
            .chain(
                optional
                    .into_iter()
                    .filter_map(|(n, l)| l.as_ref().map(|l| (n, l))),
            )
            .map(|(n, l)| (format!("vae.{n}"), dense(l)))
            .collect()
    }
}

/// `KL(N(mu, exp(logvar)) || N(0, I))`, summed over dimensions and averaged over the batch.
pub fn kl_to_standard_normal(mu: Tensor<2>, logvar: Tensor<2>) -> Tensor<1> {
    let terms = logvar.clone().add_scalar(1.0) - mu.powi_scalar(2) - logvar.exp();
    terms.sum_dim(1).mean().mul_scalar(-0.5)
}

/// A generator: `[z_0, z_M, gap seconds, m_0, m_M] -> 2 x (Linear, ELU) -> (mean, logvar)`
/// of curve parameters, its curves drawn about the line between the keys (core's
/// `GeneratorForm::KeysAndTangents`: `m` are the keys' latent tangents).
#[derive(Module, Debug)]
pub struct GeneratorNet {
    pub l1: Linear,
    pub l2: Linear,
    pub mean: Linear,
    pub logvar: Linear,
}

impl GeneratorNet {
    /// A generator of `kind` curves in a latent of `latent` dimensions. The mean head starts
    /// near zero, so an untrained generator gives the straight line between the keys.
    #[must_use]
    pub fn new(kind: GeneratorKind, latent: usize, hidden: usize, device: &Device) -> Self {
        let lin = |i, o| LinearConfig::new(i, o).init(device);
        let p = kind.param_count(latent);
        let mean = near_zero(lin(hidden, p));
        let logvar = with_bias(near_zero(lin(hidden, p)), -4.0);
        GeneratorNet {
            l1: lin(GeneratorForm::KeysAndTangents.inputs(latent), hidden),
            l2: lin(hidden, hidden),
            mean,
            logvar,
        }
    }

    /// Mean and log-variance of the curve parameters for inputs `[batch, 4 latent + 1]` (the
    /// key codes, the gap in seconds, the keys' tangents).
    pub fn forward(&self, inputs: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let h = elu1(self.l2.forward(elu1(self.l1.forward(inputs))));
        (self.mean.forward(h.clone()), self.logvar.forward(h))
    }

    /// The generator of `kind` curves as core layers, by their names in the model file.
    #[must_use]
    pub fn to_core(&self, kind: GeneratorKind) -> Vec<(String, Dense)> {
        [
            ("l1", &self.l1),
            ("l2", &self.l2),
            ("mean", &self.mean),
            ("logvar", &self.logvar),
        ]
        .into_iter()
        .map(|(n, l)| (format!("generator.{kind}.{n}"), dense(l)))
        .collect()
    }
}

/// The straight line between `z0` and `z1` (`[batch, L]`) at the normalised times `s`:
/// `[batch, frames, L]` (what every generator's curve is drawn about, and latent LERP).
pub fn straight_line(z0: Tensor<2>, z1: Tensor<2>, s: &[f32]) -> Tensor<3> {
    let time = vector(s.to_vec(), &z0.device()).reshape([1, s.len(), 1]);
    z0.clone().unsqueeze_dim::<3>(1) + (z1 - z0).unsqueeze_dim::<3>(1) * time
}

/// Evaluates curves of `kind` (parameters `[batch, P]`) between `z0`, `z1` (`[batch, L]`) at
/// the normalised times `s`: `[batch, frames, L]`. The same formulas as
/// `GeneratorKind::sample` of `GeneratorForm::KeysAndTangents` (and `KeysAndGap`) in core,
/// written with tensors so gradients flow to the parameters.
pub fn eval_curves(
    kind: GeneratorKind,
    params: Tensor<2>,
    z0: Tensor<2>,
    z1: Tensor<2>,
    s: &[f32],
) -> Tensor<3> {
    let device = params.device();
    let [batch, latent] = z0.dims();
    let frames = s.len();
    match kind {
        GeneratorKind::Bezier4 => {
            // Control points [batch, 6, L]: z0, lerp + offsets, z1.
            let offsets = params.reshape([batch, 4, latent]);
            let u: Vec<f32> = (1..=4).map(|k| k as f32 / 5.0).collect();
            let u = vector(u, &device).reshape([1, 4, 1]);
            let delta: Tensor<3> = (z1.clone() - z0.clone()).unsqueeze_dim(1);
            let inner = z0.clone().unsqueeze_dim::<3>(1) + delta * u + offsets;
            let points = Tensor::cat(vec![z0.unsqueeze_dim(1), inner, z1.unsqueeze_dim(1)], 1);
            let basis: Vec<f32> = s
                .iter()
                .flat_map(|&t| GeneratorKind::bernstein5(t))
                .collect();
            let basis = matrix(basis, frames, 6, &device)
                .unsqueeze_dim::<3>(0)
                .expand([batch, frames, 6]);
            basis.matmul(points)
        }
        _ => {
            let n = kind.sines();
            let c = params.clone().narrow(1, 0, latent);
            let a = params
                .clone()
                .narrow(1, latent, n * latent)
                .reshape([batch, 1, n, latent]);
            let w = params.clone().narrow(1, latent + n * latent, n * latent);
            let phi = params
                .narrow(1, latent + 2 * n * latent, n * latent)
                .reshape([batch, 1, n, latent]);
            let base: Vec<f32> = (0..n)
                .flat_map(|k| std::iter::repeat_n(GeneratorKind::base_frequency(k), latent))
                .collect();
            let base = vector(base, &device).reshape([1, n * latent]);
            let freq = (w + base).reshape([batch, 1, n, latent]);
            let time = vector(s.to_vec(), &device).reshape([1, frames, 1, 1]);
            let waves = (freq * time + phi).sin() * a; // [batch, frames, n, L]
            waves.sum_dim(2).reshape([batch, frames, latent])
                + straight_line(z0, z1, s)
                + c.unsqueeze_dim(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};
    use motionenc_core::model::{BodyLayout, GapKeys, ModelInfo};
    use motionenc_core::Axis;
    use motionenc_core::{Joint, Skeleton};

    /// A chain skeleton whose every joint is a body joint: `6 * joints` features.
    fn layout(joints: usize) -> BodyLayout {
        let skeleton = Skeleton::new(
            (0..joints)
                .map(|j| Joint {
                    name: format!("j{j}"),
                    parent: j.checked_sub(1),
                    offset: DVec3::Y,
                    channels: Vec::new(),
                    end_site: None,
                })
                .collect(),
        )
        .unwrap();
        BodyLayout {
            skeleton,
            root: 0,
            up: Axis::Y,
            body_joints: (0..joints).collect(),
            rest_rotations: vec![DQuat::IDENTITY; joints],
        }
    }

    fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    /// burn and the framework-free core model give the same encoder, decoder and generator
    /// outputs (and the same curves) on the same weights, to 1e-5.
    #[test]
    fn burn_and_core_agree_on_vae_and_generators() {
        let _seeded = crate::SEEDED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let device = Device::flex().autodiff();
        device.seed(7);
        let (joints, hidden, latent, rows) = (5, 64, 8, 300);
        let dims = 6 * joints;
        let x: Vec<f32> = (0..rows * dims).map(|i| (i as f32 * 0.013).sin()).collect();
        let axes = PrincipalAxes::of(&x, dims, latent);
        // Weights as core holds them (f16 values), so both sides compute with the same ones.
        let round = |l: &Linear| linear(&dense(l), &device);
        let vae = VaeNet::new(dims, hidden, latent, Some(&axes), &device);
        let generators: Vec<(GeneratorKind, GeneratorNet)> = GeneratorKind::ALL
            .into_iter()
            .map(|k| {
                let g = GeneratorNet::new(k, latent, hidden, &device);
                let g = GeneratorNet {
                    l1: round(&g.l1),
                    l2: round(&g.l2),
                    mean: round(&g.mean),
                    logvar: round(&g.logvar),
                };
                (k, g)
            })
            .collect();
        let mean: Vec<f32> = (0..dims).map(|i| 0.1 * (i as f32).sin()).collect();
        let std: Vec<f32> = (0..dims).map(|i| 0.5 + 0.01 * i as f32).collect();
        let info = ModelInfo {
            latent,
            hidden,
            kl_weight: 1e-3,
            window: 30,
            training: Default::default(),
        };
        let layers = vae
            .to_core()
            .into_iter()
            .chain(generators.iter().flat_map(|(k, g)| g.to_core(*k)))
            .collect();
        let core = PoseModel::new(layout(joints), info, mean.clone(), std.clone(), layers).unwrap();
        let vae = VaeNet::from_model(&core, &device);
        // The file round trip is exact.
        let core = PoseModel::from_bytes(&core.to_bytes().unwrap()).unwrap();

        let normalised: Vec<f32> = x
            .chunks(dims)
            .flat_map(|r| r.iter().zip(&mean).zip(&std).map(|((v, m), s)| (v - m) / s))
            .collect();
        let (mu, logvar) = vae.encode(matrix(normalised, rows, dims, &device));
        let (core_mu, core_logvar) = core.encode_full(&x, rows);
        assert!(max_abs_diff(&to_vec(mu.clone()), &core_mu) <= 1e-5);
        assert!(max_abs_diff(&to_vec(logvar), &core_logvar) <= 1e-5);

        let decoded = to_vec(vae.decode(mu));
        assert!(max_abs_diff(&decoded, &core.decode_normalised(&core_mu, rows)) <= 1e-5);

        // Pairs of rows as keys, the gap and tangents made up.
        let pairs = rows / 2;
        let code = |r: usize| &core_mu[r * latent..(r + 1) * latent];
        let tangents: Vec<Vec<f32>> = (0..rows)
            .map(|r| code(r).iter().map(|v| 0.5 * v - 0.1).collect())
            .collect();
        let keys: Vec<GapKeys> = (0..pairs)
            .map(|i| GapKeys {
                codes: [code(2 * i), code(2 * i + 1)],
                seconds: 0.3 + 0.01 * i as f32,
                tangents: [&tangents[2 * i], &tangents[2 * i + 1]],
            })
            .collect();
        let form = GeneratorForm::KeysAndTangents;
        let mut inputs = Vec::new();
        keys.iter().for_each(|k| k.push_input(form, &mut inputs));
        let s: Vec<f32> = (0..30).map(|i| i as f32 / 29.0).collect();
        for (kind, g) in &generators {
            let (m, lv) = g.forward(matrix(inputs.clone(), pairs, form.inputs(latent), &device));
            let (core_m, core_lv, core_form) = core.generate(*kind, &keys).unwrap();
            assert_eq!(core_form, form);
            assert!(max_abs_diff(&to_vec(m.clone()), &core_m) <= 1e-5, "{kind}");
            assert!(max_abs_diff(&to_vec(lv), &core_lv) <= 1e-5, "{kind}");
            // Curves evaluated in burn and in core at the same times.
            let z0: Vec<f32> = keys.iter().flat_map(|k| k.codes[0].to_vec()).collect();
            let z1: Vec<f32> = keys.iter().flat_map(|k| k.codes[1].to_vec()).collect();
            let curves = to_vec(eval_curves(
                *kind,
                m,
                matrix(z0.clone(), pairs, latent, &device),
                matrix(z1.clone(), pairs, latent, &device),
                &s,
            ));
            let p = kind.param_count(latent);
            let mut out = vec![0.0; latent];
            let mut core_curves = Vec::new();
            for b in 0..pairs {
                for &t in &s {
                    kind.sample(
                        form,
                        &core_m[b * p..(b + 1) * p],
                        &z0[b * latent..(b + 1) * latent],
                        &z1[b * latent..(b + 1) * latent],
                        t,
                        &mut out,
                    );
                    core_curves.extend_from_slice(&out);
                }
            }
            assert!(max_abs_diff(&curves, &core_curves) <= 1e-5, "{kind} curves");
        }
    }
}
