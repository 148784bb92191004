//! The model's safetensors file (layout in `docs/model.md`): reading, writing, the embedded
//! default model, and the identifier a latent `.mcurve` file names its model by.

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

use safetensors::{Dtype, SafeTensors};
use thiserror::Error;

use super::{
    BodyLayout, Dense, Generator, GeneratorForm, GeneratorKind, ModelInfo, PoseModel, Vae,
};

/// The value of the `format` metadata entry of a model file.
pub(crate) const FORMAT: &str = "motionenc-model";
/// The version of the file layout this crate reads and writes.
pub(crate) const VERSION: &str = "1";

/// The default model (trained on Bandai-Namco's dataset-2 and its dataset-1 subset; see
/// `models/MODEL.md`).
static EMBEDDED: &[u8] = include_bytes!("../../models/default.safetensors");

/// The identifier a `.mcurve` file stores for the model its latent curves belong to: the
/// CRC-32 of all that turning a code into a pose depends on (the skeleton and body layout,
/// the feature normalisation and the VAE's decoder), so a file is only ever decoded with a
/// model that decodes its codes as the one that made it did; retrained generators keep it.
#[must_use]
pub(crate) fn model_id(model: &PoseModel) -> String {
    let mut h = crc32fast::Hasher::new();
    let layout = &model.layout;
    for joint in layout.skeleton.joints() {
        h.update(joint.name.as_bytes());
        h.update(&joint.parent.map_or(u64::MAX, |p| p as u64).to_le_bytes());
        for v in joint.offset.to_array() {
            h.update(&v.to_le_bytes());
        }
    }
    h.update(&(layout.root as u64).to_le_bytes());
    h.update(format!("{:?}", layout.up).as_bytes());
    for &j in &layout.body_joints {
        h.update(&(j as u64).to_le_bytes());
    }
    for q in &layout.rest_rotations {
        for v in q.to_array() {
            h.update(&v.to_le_bytes());
        }
    }
    let vae = &model.vae;
    let decoder = [
        Some(&vae.dec1),
        Some(&vae.dec2),
        Some(&vae.out),
        vae.dec_linear.as_ref(),
    ];
    let floats = [&model.mean[..], &model.std[..]].into_iter().chain(
        decoder
            .into_iter()
            .flatten()
            .flat_map(|d| [d.weight(), d.bias()]),
    );
    for values in floats {
        for v in values {
            h.update(&v.to_le_bytes());
        }
    }
    format!("crc32:{:08x}", h.finalize())
}

/// The identifier of the embedded default model (see [`model_id`]), hashed once: every
/// latent file opened checks it. Were the embedded model unreadable, it would match no file.
#[must_use]
pub(crate) fn embedded_id() -> String {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| PoseModel::embedded().map_or_else(|_| "unreadable".into(), model_id))
        .clone()
}

/// [`model_id`] of `model`, hashed only once for the embedded model (which every latent
/// file of the default model is checked against).
pub(crate) fn id_of(model: &PoseModel) -> String {
    match PoseModel::embedded() {
        Ok(embedded) if std::ptr::eq(embedded, model) => embedded_id(),
        _ => model_id(model),
    }
}

/// Why a model cannot be read, built from clips, or applied to a clip.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("not a safetensors file: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    #[error("not a motionenc model (metadata `format` is {0:?})")]
    NotAModel(Option<String>),
    #[error("model file version {found}, this build reads version {VERSION}")]
    Version { found: String },
    #[error("metadata `{key}`: {message}")]
    Metadata { key: &'static str, message: String },
    /// A generator name that is none of `bezier4`, `sine3`, `sine6`.
    #[error("unknown generator `{0}` (expected bezier4, sine3 or sine6)")]
    UnknownGenerator(String),
    #[error("tensor `{name}` is missing")]
    MissingTensor { name: String },
    #[error(
        "tensor `{name}` has dtype {dtype:?} and shape {shape:?}, expected F16 or F32 {expected:?}"
    )]
    BadTensor {
        name: String,
        dtype: Dtype,
        shape: Vec<usize>,
        expected: Vec<usize>,
    },
    /// A clip whose skeleton is not the one the model was trained on.
    #[error("the clip's skeleton ({clip}) is not the model's ({model})")]
    SkeletonMismatch { clip: String, model: String },
    /// A body layout asked of no clips ([`BodyLayout::for_clips`](super::BodyLayout::for_clips)).
    #[error("no clips to build a body layout from")]
    NoClips,
    /// A body layout asked of clips of different skeletons.
    #[error("clip {index} has skeleton `{found}`, the others `{expected}`")]
    MixedSkeletons {
        index: usize,
        expected: String,
        found: String,
    },
}

impl PoseModel {
    /// The embedded default model, read once.
    pub fn embedded() -> Result<&'static PoseModel, &'static ModelError> {
        static MODEL: OnceLock<Result<PoseModel, ModelError>> = OnceLock::new();
        MODEL
            .get_or_init(|| PoseModel::from_bytes(EMBEDDED))
            .as_ref()
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<PoseModel, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: path.display().to_string(),
            source,
        })?;
        PoseModel::from_bytes(&bytes)
    }

    /// Every layer with its name in the file, its tensors' prefix (`vae.enc1`, ...,
    /// `generator.bezier4.l1`, ...; `docs/model.md`), in file order: what [`PoseModel::new`]
    /// takes, and what a trainer starts from.
    #[must_use]
    pub fn layers(&self) -> Vec<(String, &Dense)> {
        let v = &self.vae;
        let mut out: Vec<(String, &Dense)> = [
            ("enc1", &v.enc1),
            ("enc2", &v.enc2),
            ("mu", &v.mu),
            ("logvar", &v.logvar),
            ("dec1", &v.dec1),
            ("dec2", &v.dec2),
            ("out", &v.out),
        ]
        .into_iter()
        .chain(
            [("enc_linear", &v.enc_linear), ("dec_linear", &v.dec_linear)]
                .into_iter()
                .filter_map(|(n, l)| l.as_ref().map(|l| (n, l))),
        )
        .map(|(n, l)| (format!("vae.{n}"), l))
        .collect();
        for (kind, g) in &self.generators {
            for (n, l) in [
                ("l1", &g.l1),
                ("l2", &g.l2),
                ("mean", &g.mean),
                ("logvar", &g.logvar),
            ] {
                out.push((format!("generator.{kind}.{n}"), l));
            }
        }
        out
    }

    /// The model as a safetensors file (layout in `docs/model.md`): weights as F16 (the values
    /// a [`Dense`] layer holds), biases and the normalisation as F32.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let f32_bytes = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let f16_bytes = |v: &[f32]| -> Vec<u8> {
            v.iter()
                .flat_map(|&x| half::f16::from_f32(x).to_le_bytes())
                .collect()
        };
        let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![
            (
                "norm.mean".into(),
                Dtype::F32,
                vec![self.mean.len()],
                f32_bytes(&self.mean),
            ),
            (
                "norm.std".into(),
                Dtype::F32,
                vec![self.std.len()],
                f32_bytes(&self.std),
            ),
        ];
        for (name, layer) in self.layers() {
            owned.push((
                format!("{name}.weight"),
                Dtype::F16,
                vec![layer.inputs(), layer.outputs()],
                f16_bytes(layer.weight()),
            ));
            owned.push((
                format!("{name}.bias"),
                Dtype::F32,
                vec![layer.outputs()],
                f32_bytes(layer.bias()),
            ));
        }
        let views = owned
            .iter()
            .map(|(n, dtype, shape, data)| {
                safetensors::tensor::TensorView::new(*dtype, shape.clone(), data)
                    .map(|v| (n.clone(), v))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let json = |key: &'static str, v: serde_json::Result<String>| {
            v.map_err(|e| ModelError::Metadata {
                key,
                message: e.to_string(),
            })
        };
        let generators: Vec<&str> = self.generators.iter().map(|(k, _)| k.name()).collect();
        let metadata = HashMap::from([
            ("format".to_string(), FORMAT.to_string()),
            ("version".to_string(), VERSION.to_string()),
            (
                "layout".to_string(),
                json("layout", serde_json::to_string(&self.layout))?,
            ),
            (
                "info".to_string(),
                json("info", serde_json::to_string(&self.info))?,
            ),
            ("generators".to_string(), generators.join(",")),
        ]);
        Ok(safetensors::serialize(views, Some(metadata))?)
    }

    /// Reads a model from the bytes of a safetensors file.
    pub fn from_bytes(bytes: &[u8]) -> Result<PoseModel, ModelError> {
        let (_, header) = SafeTensors::read_metadata(bytes)?;
        let meta = header.metadata().clone().unwrap_or_default();
        let format = meta.get("format").cloned();
        if format.as_deref() != Some(FORMAT) {
            return Err(ModelError::NotAModel(format));
        }
        let version = meta.get("version").cloned().unwrap_or_default();
        if version != VERSION {
            return Err(ModelError::Version { found: version });
        }
        fn parse<T: serde::de::DeserializeOwned>(
            meta: &HashMap<String, String>,
            key: &'static str,
        ) -> Result<T, ModelError> {
            let text = meta.get(key).ok_or(ModelError::Metadata {
                key,
                message: "missing".into(),
            })?;
            serde_json::from_str(text).map_err(|e| ModelError::Metadata {
                key,
                message: e.to_string(),
            })
        }
        let layout: BodyLayout = parse(&meta, "layout")?;
        let info: ModelInfo = parse(&meta, "info")?;
        let generators: Vec<GeneratorKind> = meta
            .get("generators")
            .map(String::as_str)
            .unwrap_or("")
            .split(',')
            .filter(|s| !s.is_empty())
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e: ModelError| ModelError::Metadata {
                key: "generators",
                message: e.to_string(),
            })?;
        let tensors = SafeTensors::deserialize(bytes)?;
        let read = |name: &str, expected: &[usize]| -> Result<Vec<f32>, ModelError> {
            let t = tensors
                .tensor(name)
                .map_err(|_| ModelError::MissingTensor { name: name.into() })?;
            match (t.dtype(), t.shape() == expected) {
                (Dtype::F32, true) => Ok(t
                    .data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect()),
                (Dtype::F16, true) => Ok(t
                    .data()
                    .chunks_exact(2)
                    .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                    .collect()),
                _ => Err(ModelError::BadTensor {
                    name: name.into(),
                    dtype: t.dtype(),
                    shape: t.shape().to_vec(),
                    expected: expected.to_vec(),
                }),
            }
        };
        let dense = |name: &str, inputs: usize, outputs: usize| -> Result<Dense, ModelError> {
            let weight = read(&format!("{name}.weight"), &[inputs, outputs])?;
            let bias = read(&format!("{name}.bias"), &[outputs])?;
            Ok(Dense::new(inputs, outputs, weight, bias).expect("lengths checked by `read`"))
        };
        let (d, h, l) = (layout.body_dims(), info.hidden, info.latent);
        // A linear path is there when its weight is (models before them have none).
        let optional = |name: &str, inputs: usize, outputs: usize| {
            let present = tensors.tensor(&format!("{name}.weight")).is_ok();
            present.then(|| dense(name, inputs, outputs)).transpose()
        };
        let vae = Vae {
            enc1: dense("vae.enc1", d, h)?,
            enc2: dense("vae.enc2", h, h)?,
            mu: dense("vae.mu", h, l)?,
            logvar: dense("vae.logvar", h, l)?,
            dec1: dense("vae.dec1", l, h)?,
            dec2: dense("vae.dec2", h, h)?,
            out: dense("vae.out", h, d)?,
            enc_linear: optional("vae.enc_linear", d, l)?,
            dec_linear: optional("vae.dec_linear", l, d)?,
        };
        let generators = generators
            .into_iter()
            .map(|kind| {
                let name = |n: &str| format!("generator.{kind}.{n}");
                // Its form and width are the first layer's shape.
                let first = name("l1.weight");
                let shape = tensors
                    .tensor(&first)
                    .map_err(|_| ModelError::MissingTensor {
                        name: first.clone(),
                    })?
                    .shape()
                    .to_vec();
                let (form, width) = match shape[..] {
                    [i, w] => (GeneratorForm::of_inputs(i, l), w),
                    _ => (None, h),
                };
                // A width of no form is reported against the current one.
                let form = form.unwrap_or(GeneratorForm::KeysAndTangents);
                let (inputs, p) = (form.inputs(l), kind.param_count(l));
                Ok((
                    kind,
                    Generator {
                        l1: dense(&name("l1"), inputs, width)?,
                        l2: dense(&name("l2"), width, width)?,
                        mean: dense(&name("mean"), width, p)?,
                        logvar: dense(&name("logvar"), width, p)?,
                    },
                ))
            })
            .collect::<Result<Vec<_>, ModelError>>()?;
        let mean = read("norm.mean", &[d])?;
        let std = read("norm.std", &[d])?;
        Ok(PoseModel {
            layout,
            info,
            mean,
            std,
            vae,
            generators,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::GapKeys;

    /// Latent files name the model by what decodes their codes: other generators (or none)
    /// keep the identifier, another normalisation or decoder does not.
    #[test]
    fn a_models_identifier_is_that_of_its_decoding() {
        let model = PoseModel::embedded().unwrap();
        let id = model_id(model);
        assert_eq!(id, embedded_id());
        let mut other = model.vae_only();
        assert_eq!(model_id(&other), id);
        other.mean[0] += 1e-3;
        assert_ne!(model_id(&other), id);
        let mut other = model.vae_only();
        other.vae.dec_linear = None;
        assert_ne!(model_id(&other), id);
        let mut other = model.vae_only();
        other.vae.enc_linear = None;
        assert_eq!(model_id(&other), id, "the encoder does not decode");
    }

    /// The embedded model has linear paths and they change its codes; a model without them
    /// (the layout of files written before them) round-trips through its file without them.
    #[test]
    fn linear_paths_are_optional_in_the_file() {
        let model = PoseModel::embedded().unwrap();
        assert!(model.vae.enc_linear.is_some() && model.vae.dec_linear.is_some());
        let mut plain = model.vae_only();
        plain.vae.enc_linear = None;
        plain.vae.dec_linear = None;
        let back = PoseModel::from_bytes(&plain.to_bytes().unwrap()).unwrap();
        assert!(back.vae.enc_linear.is_none() && back.vae.dec_linear.is_none());
        assert_eq!(back, plain);
        let pose = model.mean().to_vec();
        assert_ne!(back.encode(&pose, 1), model.encode(&pose, 1));
        // Reading F16 weights gives the values the layers hold.
        let again = PoseModel::from_bytes(&model.to_bytes().unwrap()).unwrap();
        assert_eq!(&again, model);
    }

    /// A generator of each form, of its own width, survives the file, and its form is read
    /// from its first layer; a first layer that fits no form is an error.
    #[test]
    fn generators_of_either_form_round_trip_through_the_file() {
        let base = PoseModel::embedded().unwrap().vae_only();
        let l = base.info.latent;
        let layer = |inputs: usize, outputs: usize| {
            let weight = (0..inputs * outputs)
                .map(|i| (i as f32 * 0.1).sin() * 0.01)
                .collect();
            Dense::new(inputs, outputs, weight, vec![0.01; outputs]).unwrap()
        };
        let generator = |form: GeneratorForm, width: usize, kind: GeneratorKind| Generator {
            l1: layer(form.inputs(l), width),
            l2: layer(width, width),
            mean: layer(width, kind.param_count(l)),
            logvar: layer(width, kind.param_count(l)),
        };
        let mut model = base.clone();
        model.generators = vec![
            (
                GeneratorKind::Bezier4,
                generator(GeneratorForm::Keys, 24, GeneratorKind::Bezier4),
            ),
            (
                GeneratorKind::Sine3,
                generator(GeneratorForm::KeysAndGap, 16, GeneratorKind::Sine3),
            ),
            (
                GeneratorKind::Sine6,
                generator(GeneratorForm::KeysAndTangents, 16, GeneratorKind::Sine6),
            ),
        ];
        let back = PoseModel::from_bytes(&model.to_bytes().unwrap()).unwrap();
        assert_eq!(back, model);
        let (code, tangent) = (vec![0.5; l], vec![0.1; l]);
        let keys = |seconds| GapKeys {
            codes: [&code, &code],
            seconds,
            tangents: [&tangent, &tangent],
        };
        let (_, _, form) = back.generate(GeneratorKind::Bezier4, &[keys(1.0)]).unwrap();
        assert_eq!(form, GeneratorForm::Keys);
        // The gap is an input of the other: another gap, another curve.
        let (short, _, form) = back.generate(GeneratorKind::Sine3, &[keys(0.3)]).unwrap();
        let (long, _, _) = back.generate(GeneratorKind::Sine3, &[keys(2.0)]).unwrap();
        assert_eq!(form, GeneratorForm::KeysAndGap);
        assert_ne!(short, long);
        // The third is told the keys' tangents too.
        let (moving, _, form) = back.generate(GeneratorKind::Sine6, &[keys(1.0)]).unwrap();
        let still = GapKeys {
            tangents: [&code, &code],
            ..keys(1.0)
        };
        let (other, _, _) = back.generate(GeneratorKind::Sine6, &[still]).unwrap();
        assert_eq!(form, GeneratorForm::KeysAndTangents);
        assert_ne!(moving, other);

        let mut wrong = base;
        wrong.generators = vec![(
            GeneratorKind::Sine6,
            generator(GeneratorForm::Keys, 16, GeneratorKind::Sine6),
        )];
        wrong.generators[0].1.l1 = layer(2 * l + 3, 16);
        assert!(PoseModel::from_bytes(&wrong.to_bytes().unwrap()).is_err());
    }
}
