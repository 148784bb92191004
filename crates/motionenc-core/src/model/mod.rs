//! The learnt pose model, run without a deep-learning framework: a pose VAE (body features
//! <-> latent codes) and the curve generators, read from a safetensors file (layout in
//! `docs/model.md`).
//!
//! Training happens in `motionenc-train` (burn); this module only reads the weights (`file.rs`:
//! the safetensors file and the model's identifier) and runs them (here, with [`Dense`] layers
//! on `gemm`). The default model, trained on the Bandai-Namco dataset, is embedded in the crate
//! ([`PoseModel::embedded`]).
//!
//! ```
//! use motionenc_core::model::PoseModel;
//! let model = PoseModel::embedded().unwrap();
//! let d = model.layout.body_dims();
//! let rest = model.mean().to_vec(); // the mean pose, one frame
//! let z = model.encode(&rest, 1);
//! assert_eq!(z.len(), model.info.latent);
//! assert_eq!(model.decode(&z, 1).len(), d);
//! ```

mod choose;
mod dense;
mod eval;
mod file;
mod generator;
mod inbetween;
mod pose;

use std::collections::HashMap;

use crate::clip::{Clip, ClipError};
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;
use serde::{Deserialize, Serialize};

pub use choose::{Choice, Rate};
pub(crate) use dense::elu_in_place;
pub use dense::Dense;
#[cfg(feature = "encode")]
pub use eval::protocol::{EvalError, Protocol, Row, Table, Table1};
pub(crate) use file::embedded_id;
pub(crate) use file::id_of;
pub use file::ModelError;
pub use generator::{GapKeys, GeneratorForm, GeneratorKind};
pub use inbetween::{inbetween, InbetweenError, Method};
pub use pose::BodyLayout;
pub(crate) use pose::GLOBAL_DIMS;

/// [`PoseModel::OUT_OF_DEPTH_CM`].
pub(crate) const OUT_OF_DEPTH_CM: f64 = 2.0;

/// Sizes and training settings of a model, stored as JSON in the `info` metadata entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// Latent dimensions.
    pub latent: usize,
    /// Hidden width of the VAE's layers (a generator's is its tensors' shape; the training
    /// default is the same).
    pub hidden: usize,
    /// Weight of the VAE's KL term.
    pub kl_weight: f64,
    /// Frames per generator window.
    pub window: usize,
    /// Free-form training record: data, epochs, seed, metrics, time (see MODEL.md).
    #[serde(default)]
    pub training: serde_json::Map<String, serde_json::Value>,
}

/// Encoder, decoder and the heads of one VAE, and its linear paths when it has them.
///
/// With linear paths the posterior mean is `mu(h) + enc_linear(x)` and the decoded features
/// `out(h) + dec_linear(z)`: the networks learn what the linear maps (principal axes when
/// training starts) leave over. A linear map extrapolates to poses unlike the training ones
/// where the networks alone saturate.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Vae {
    pub(crate) enc1: Dense,
    pub(crate) enc2: Dense,
    pub(crate) mu: Dense,
    pub(crate) logvar: Dense,
    pub(crate) dec1: Dense,
    pub(crate) dec2: Dense,
    pub(crate) out: Dense,
    /// Features -> latent, added to the posterior mean.
    pub(crate) enc_linear: Option<Dense>,
    /// Latent -> features, added to the decoded features.
    pub(crate) dec_linear: Option<Dense>,
}

/// A generator: `(z_0, z_M)`, and the gap and the keys' tangents by its form, -> mean and
/// log-variance of the curve parameters.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Generator {
    pub(crate) l1: Dense,
    pub(crate) l2: Dense,
    pub(crate) mean: Dense,
    pub(crate) logvar: Dense,
}

impl Generator {
    /// What this generator takes, by its first layer's width, in a latent of `latent`
    /// dimensions (`None` if that fits no form).
    #[must_use]
    pub(crate) fn form(&self, latent: usize) -> Option<GeneratorForm> {
        GeneratorForm::of_inputs(self.l1.inputs(), latent)
    }
}

/// The hidden activations of [`PoseModel::decode_into`], kept between calls.
#[derive(Clone, Debug, Default)]
pub struct DecodeScratch {
    h1: Vec<f32>,
    h2: Vec<f32>,
}

/// The rows of a latent curve `z(t) = sum_j w_j(t) c_j` (a window curve's weights times its
/// rows) through the decoder's parts that
/// are linear in the code, computed once per curve: the first layer's product `c_j W_dec1`
/// and the linear path's `c_j B`. A pose on the curve then costs the weighted sums of these
/// rows and the decoder's later layers ([`PoseModel::decode_rows_into`]), not the first
/// layer and the linear path again.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DecoderRows {
    rows: usize,
    /// `rows * hidden`.
    first: Vec<f32>,
    /// `rows * features`, empty without a linear path.
    linear: Vec<f32>,
}

/// `out += w * row` for each weight and row.
fn add_weighted(out: &mut [f32], weights: &[f32], rows: &[f32]) {
    for (&w, row) in weights.iter().zip(rows.chunks_exact(out.len().max(1))) {
        for (o, r) in out.iter_mut().zip(row) {
            *o += w * r;
        }
    }
}

/// The whole model: body layout, feature normalisation, VAE and generators.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseModel {
    pub layout: BodyLayout,
    pub info: ModelInfo,
    mean: Vec<f32>,
    std: Vec<f32>,
    pub(crate) vae: Vae,
    pub(crate) generators: Vec<(GeneratorKind, Generator)>,
}

/// Runs `x -> elu(l1) -> elu(l2)` for `rows` rows, returning the hidden activations.
fn hidden_pass(l1: &Dense, l2: &Dense, x: &[f32], rows: usize) -> Vec<f32> {
    let (mut h1, mut h2) = (Vec::new(), Vec::new());
    l1.forward_elu(x, rows, &mut h1);
    l2.forward_elu(&h1, rows, &mut h2);
    h2
}

impl PoseModel {
    /// A pose whose VAE reconstruction error (see [`PoseModel::reconstruction_error`]) is beyond
    /// this many cm is out of the model's depth: `inbetween` and latent `encode` say so, and
    /// `encode` keeps such a clip in joint space. Poses of the training data's validation takes
    /// stay well below it.
    pub const OUT_OF_DEPTH_CM: f64 = OUT_OF_DEPTH_CM;

    /// Assembles a model from its layers by their names in the file (`vae.enc1`, ...,
    /// `generator.bezier4.l1`, ...; `docs/model.md`), the generators in the order their layers
    /// come: what a trainer exports. `None` when a layer is missing or unknown, or the parts'
    /// sizes disagree with each other.
    #[must_use]
    pub fn new(
        layout: BodyLayout,
        info: ModelInfo,
        mean: Vec<f32>,
        std: Vec<f32>,
        layers: Vec<(String, Dense)>,
    ) -> Option<PoseModel> {
        let mut kinds: Vec<GeneratorKind> = Vec::new();
        for (name, _) in &layers {
            let kind = name
                .strip_prefix("generator.")
                .and_then(|n| n.split('.').next());
            if let Some(kind) = kind.map(str::parse).transpose().ok()? {
                if !kinds.contains(&kind) {
                    kinds.push(kind);
                }
            }
        }
        let mut layers: HashMap<String, Dense> = layers.into_iter().collect();
        let mut take = |name: String| layers.remove(&name);
        let vae = Vae {
            enc1: take("vae.enc1".into())?,
            enc2: take("vae.enc2".into())?,
            mu: take("vae.mu".into())?,
            logvar: take("vae.logvar".into())?,
            dec1: take("vae.dec1".into())?,
            dec2: take("vae.dec2".into())?,
            out: take("vae.out".into())?,
            enc_linear: take("vae.enc_linear".into()),
            dec_linear: take("vae.dec_linear".into()),
        };
        let generators = kinds
            .into_iter()
            .map(|kind| {
                let mut layer = |n: &str| take(format!("generator.{kind}.{n}"));
                let (l1, l2, mean, logvar) =
                    (layer("l1")?, layer("l2")?, layer("mean")?, layer("logvar")?);
                Some((
                    kind,
                    Generator {
                        l1,
                        l2,
                        mean,
                        logvar,
                    },
                ))
            })
            .collect::<Option<Vec<_>>>()?;
        if !layers.is_empty() {
            return None;
        }
        PoseModel::assemble(layout, info, mean, std, vae, generators)
    }

    /// The model of these parts; `None` when their sizes disagree with each other.
    fn assemble(
        layout: BodyLayout,
        info: ModelInfo,
        mean: Vec<f32>,
        std: Vec<f32>,
        vae: Vae,
        generators: Vec<(GeneratorKind, Generator)>,
    ) -> Option<PoseModel> {
        let d = layout.body_dims();
        let ok = mean.len() == d
            && std.len() == d
            && vae.enc1.inputs() == d
            && vae.out.outputs() == d
            && vae.mu.outputs() == info.latent
            && vae.dec1.inputs() == info.latent
            && vae
                .enc_linear
                .as_ref()
                .is_none_or(|l| l.inputs() == d && l.outputs() == info.latent)
            && vae
                .dec_linear
                .as_ref()
                .is_none_or(|l| l.inputs() == info.latent && l.outputs() == d)
            && generators.iter().all(|(k, g)| {
                g.form(info.latent).is_some() && g.mean.outputs() == k.param_count(info.latent)
            });
        ok.then_some(PoseModel {
            layout,
            info,
            mean,
            std,
            vae,
            generators,
        })
    }

    /// Checks that a clip's skeleton has the names and parents the model was trained on.
    pub fn check_skeleton(&self, skeleton: &Skeleton) -> Result<(), ModelError> {
        if self.layout.matches(skeleton) {
            Ok(())
        } else {
            Err(ModelError::SkeletonMismatch {
                clip: skeleton.describe(),
                model: self.layout.skeleton.describe(),
            })
        }
    }

    /// Latent codes (posterior means) of every frame of a clip, frame-major, with its global
    /// features (`frames * GLOBAL_DIMS`, see [`BodyLayout::split_clip`]).
    pub fn encode_clip(&self, clip: &Clip) -> Result<(Vec<f64>, Vec<f32>), ModelError> {
        self.check_skeleton(clip.skeleton())?;
        let (global, body) = self.layout.split_clip(clip);
        let body: Vec<f32> = body.into_iter().map(|v| v as f32).collect();
        Ok((global, self.encode(&body, clip.frames())))
    }

    /// A clip on `skeleton` from frame-major global features and latent codes.
    ///
    /// # Panics
    /// If the lengths do not match the timeline.
    pub fn decode_clip(
        &self,
        global: &[f64],
        z: &[f32],
        skeleton: &Skeleton,
        timeline: Timeline,
    ) -> Result<Clip, ClipError> {
        let body: Vec<f64> = self
            .decode(z, timeline.len())
            .into_iter()
            .map(f64::from)
            .collect();
        self.layout.compose_clip(global, &body, skeleton, timeline)
    }

    /// How far each pose of a clip is from what the VAE reproduces of it: the mean distance
    /// in cm of its joints from those of the pose decoded from its own code. Both poses are
    /// built from the clip's global part and the joints the model leaves out at rest, so
    /// only what the VAE gets wrong counts.
    pub fn reconstruction_error(&self, clip: &Clip) -> Result<Vec<f64>, ModelError> {
        let (global, z) = self.encode_clip(clip)?;
        let (_, truth) = self.layout.split_clip(clip);
        let decoded = self.decode(&z, clip.frames());
        let skeleton = clip.skeleton();
        let cm = crate::units::cm_per_unit(skeleton);
        let (d, n) = (self.layout.body_dims(), skeleton.len());
        let (mut r, mut t) = (vec![glam::DQuat::IDENTITY; n], vec![glam::DVec3::ZERO; n]);
        let (mut tr, mut tt) = (r.clone(), t.clone());
        let errors = (0..clip.frames())
            .map(|f| {
                let g = &global[f * GLOBAL_DIMS..(f + 1) * GLOBAL_DIMS];
                let made: Vec<f64> = decoded[f * d..(f + 1) * d]
                    .iter()
                    .map(|&v| f64::from(v))
                    .collect();
                self.layout.compose_pose(g, &made, skeleton, &mut r, &mut t);
                self.layout
                    .compose_pose(g, &truth[f * d..(f + 1) * d], skeleton, &mut tr, &mut tt);
                let a = crate::fk::world_positions(skeleton, &r, &t);
                let b = crate::fk::world_positions(skeleton, &tr, &tt);
                let (mean, _) = crate::fk::position_error(&a, &b);
                mean * cm
            })
            .collect();
        Ok(errors)
    }

    /// The mean over the poses of `clip` of their [`reconstruction_error`](Self::reconstruction_error)
    /// (cm): how far the clip is from what the model can represent. Beyond
    /// [`PoseModel::OUT_OF_DEPTH_CM`] it is out of the model's depth, and latent curves through the
    /// model would carry the VAE's error on top of the curves'.
    pub fn depth_error_cm(&self, clip: &Clip) -> Result<f64, ModelError> {
        let errors = self.reconstruction_error(clip)?;
        Ok(errors.iter().sum::<f64>() / errors.len().max(1) as f64)
    }

    /// Feature means (body features are normalised as `(x - mean) / std`).
    #[must_use]
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// Feature standard deviations.
    #[must_use]
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// Whether the model has a generator of a curve family.
    #[must_use]
    pub fn has_generator(&self, kind: GeneratorKind) -> bool {
        self.generator(kind).is_some()
    }

    /// The generator of a curve family, if the model has one.
    #[must_use]
    pub(crate) fn generator(&self, kind: GeneratorKind) -> Option<&Generator> {
        self.generators
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, g)| g)
    }

    /// The latent codes (posterior means) of `rows` frames of body features.
    #[must_use]
    pub fn encode(&self, body: &[f32], rows: usize) -> Vec<f32> {
        self.encode_full(body, rows).0
    }

    /// Posterior means and log-variances of `rows` frames of body features.
    #[must_use]
    pub fn encode_full(&self, body: &[f32], rows: usize) -> (Vec<f32>, Vec<f32>) {
        let d = self.layout.body_dims();
        let mut x = body.to_vec();
        for row in x.chunks_exact_mut(d) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
        let h = hidden_pass(&self.vae.enc1, &self.vae.enc2, &x, rows);
        let (mut mu, mut logvar) = (Vec::new(), Vec::new());
        self.vae.mu.forward(&h, rows, &mut mu);
        if let Some(linear) = &self.vae.enc_linear {
            linear.forward_add(&x, rows, &mut mu);
        }
        self.vae.logvar.forward(&h, rows, &mut logvar);
        (mu, logvar)
    }

    /// The same model without its generators: what decoding latent codes needs (a sampler
    /// keeps this copy, not the generators' weights).
    #[must_use]
    pub fn vae_only(&self) -> PoseModel {
        PoseModel {
            layout: self.layout.clone(),
            info: self.info.clone(),
            mean: self.mean.clone(),
            std: self.std.clone(),
            vae: self.vae.clone(),
            generators: Vec::new(),
        }
    }

    /// Body features of `rows` latent codes.
    #[must_use]
    pub fn decode(&self, z: &[f32], rows: usize) -> Vec<f32> {
        let mut x = Vec::new();
        self.decode_into(z, rows, &mut DecodeScratch::default(), &mut x);
        x
    }

    /// Body features of `rows` latent codes into `out` (resized to `rows * body_dims`),
    /// through the caller's buffers: with the same `scratch` and `out` from call to call
    /// nothing is allocated once they are large enough.
    ///
    /// # Panics
    /// If `z` does not hold `rows * latent` values.
    pub fn decode_into(
        &self,
        z: &[f32],
        rows: usize,
        scratch: &mut DecodeScratch,
        out: &mut Vec<f32>,
    ) {
        self.decode_normalised_into(z, rows, scratch, out);
        self.denormalise(out);
    }

    /// Normalised features (rows of them) back in feature units: `x std + mean`.
    fn denormalise(&self, features: &mut [f32]) {
        for row in features.chunks_exact_mut(self.layout.body_dims().max(1)) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = *v * s + m;
            }
        }
    }

    /// The [`DecoderRows`] of a latent curve's coefficient rows `codes` (`rows * latent`).
    #[must_use]
    pub(crate) fn decoder_rows(&self, codes: &[f32], rows: usize) -> DecoderRows {
        let (mut first, mut linear) = (Vec::new(), Vec::new());
        self.vae.dec1.multiply(codes, rows, &mut first);
        if let Some(path) = &self.vae.dec_linear {
            path.multiply(codes, rows, &mut linear);
        }
        DecoderRows {
            rows,
            first,
            linear,
        }
    }

    /// Decodes the code `sum_j weights[j] c_j` of a curve's `rows` into `out` (features, as
    /// [`PoseModel::decode_into`] gives them): the same pose as decoding that code, up to
    /// float rounding, without its first layer's product. Allocates nothing once `scratch`
    /// and `out` have been used.
    ///
    /// # Panics
    /// If `weights` does not hold one value per row.
    pub(crate) fn decode_rows_into(
        &self,
        rows: &DecoderRows,
        weights: &[f32],
        scratch: &mut DecodeScratch,
        out: &mut Vec<f32>,
    ) {
        assert_eq!(weights.len(), rows.rows, "one weight per row");
        let vae = &self.vae;
        scratch.h1.clear();
        scratch.h1.extend_from_slice(vae.dec1.bias());
        add_weighted(&mut scratch.h1, weights, &rows.first);
        elu_in_place(&mut scratch.h1);
        vae.dec2.forward_elu(&scratch.h1, 1, &mut scratch.h2);
        vae.out.forward(&scratch.h2, 1, out);
        if let Some(path) = &vae.dec_linear {
            for (o, b) in out.iter_mut().zip(path.bias()) {
                *o += b;
            }
            add_weighted(out, weights, &rows.linear);
        }
        self.denormalise(out);
    }

    /// The decoder's raw (normalised) output for `rows` latent codes.
    #[must_use]
    pub fn decode_normalised(&self, z: &[f32], rows: usize) -> Vec<f32> {
        let mut x = Vec::new();
        self.decode_normalised_into(z, rows, &mut DecodeScratch::default(), &mut x);
        x
    }

    /// [`PoseModel::decode_normalised`] into the caller's buffers (see
    /// [`PoseModel::decode_into`]).
    pub fn decode_normalised_into(
        &self,
        z: &[f32],
        rows: usize,
        scratch: &mut DecodeScratch,
        out: &mut Vec<f32>,
    ) {
        self.vae.dec1.forward_elu(z, rows, &mut scratch.h1);
        self.vae
            .dec2
            .forward_elu(&scratch.h1, rows, &mut scratch.h2);
        self.vae.out.forward(&scratch.h2, rows, out);
        if let Some(linear) = &self.vae.dec_linear {
            linear.forward_add(z, rows, out);
        }
    }

    /// Mean and log-variance of the curve parameters for each of `keys` (one row each, the
    /// parts of it the generator's form takes), with the generator's form, or `None` when the
    /// model has no such generator.
    #[must_use]
    pub fn generate(
        &self,
        kind: GeneratorKind,
        keys: &[GapKeys],
    ) -> Option<(Vec<f32>, Vec<f32>, GeneratorForm)> {
        let g = self.generator(kind)?;
        let form = g.form(self.info.latent)?;
        let rows = keys.len();
        let mut input = Vec::with_capacity(rows * g.l1.inputs());
        for k in keys {
            k.push_input(form, &mut input);
        }
        let h = hidden_pass(&g.l1, &g.l2, &input, rows);
        let (mut mean, mut logvar) = (Vec::new(), Vec::new());
        g.mean.forward(&h, rows, &mut mean);
        g.logvar.forward(&h, rows, &mut logvar);
        Some((mean, logvar, form))
    }
}
