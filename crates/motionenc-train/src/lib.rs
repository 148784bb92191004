//! # motionenc-train
//!
//! Trains the pose VAE and the curve generators of motionenc with burn on the CPU (the flex
//! backend, autodiff, Adam; a hand-written loop, no `train` feature), or on a GPU with the
//! `gpu` feature (see [`backend`]), and exports them as the safetensors model file that
//! `motionenc_core::model` reads and runs without burn.
//!
//! ```text
//! BVH folders -> Dataset (body features, train/valid split, mirror images, windows)
//!             -> train_vae -> train_generator (bezier4, sine3, sine6) -> PoseModel file
//! ```
//!
//! ```no_run
//! use motionenc_train::{data::{Dataset, Selection, Windowing}, train::TrainConfig, train_model};
//! let data = Dataset::load(&["data/Bandai-Namco-Research-Motiondataset-2/data".into()],
//!                          Windowing::default(), &Selection::default()).unwrap();
//! let (model, report) = train_model(&data, &TrainConfig::default(), None, true).unwrap();
//! std::fs::write("model.safetensors", model.to_bytes().unwrap()).unwrap();
//! ```

pub mod augment;
pub mod backend;
pub mod data;
pub mod fk;
pub mod nets;
pub mod train;

use std::path::Path;

use motionenc_core::model::{GeneratorKind, ModelInfo, PoseModel};
use serde_json::json;

use crate::data::Dataset;
use crate::nets::{GeneratorNet, VaeNet};
use crate::train::{train_generator, train_vae, TrainConfig, TrainError, TrainStats};

/// What a full training run measured, per stage.
#[derive(Clone, Debug, Default)]
pub struct TrainReport {
    pub vae: TrainStats,
    pub generators: Vec<(GeneratorKind, TrainStats)>,
}

/// Held by every test that seeds burn's random numbers: the seed is global, and tests run in
/// parallel threads.
#[cfg(test)]
pub(crate) static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Assembles the core model from trained networks.
#[must_use]
pub fn assemble(
    data: &Dataset,
    mean: Vec<f32>,
    std: Vec<f32>,
    config: &TrainConfig,
    vae: &VaeNet,
    generators: &[(GeneratorKind, GeneratorNet)],
    training: serde_json::Map<String, serde_json::Value>,
) -> PoseModel {
    let info = ModelInfo {
        latent: config.latent,
        hidden: config.hidden,
        kl_weight: config.kl_weight,
        window: data.windowing.window,
        training,
    };
    let layers = vae
        .to_core()
        .into_iter()
        .chain(generators.iter().flat_map(|(k, g)| g.to_core(*k)))
        .collect();
    PoseModel::new(data.layout.clone(), info, mean, std, layers)
        .expect("networks built from the dataset's sizes")
}

/// `base` with `generators` trained anew: each replaces the base's generator of its kind
/// (coming after those kept), and the training record is `training`.
#[must_use]
pub fn with_generators(
    base: &PoseModel,
    generators: &[(GeneratorKind, GeneratorNet)],
    training: serde_json::Map<String, serde_json::Value>,
) -> PoseModel {
    let retrained = |name: &str| {
        generators
            .iter()
            .any(|(k, _)| name.starts_with(&format!("generator.{k}.")))
    };
    let layers = base
        .layers()
        .into_iter()
        .filter(|(name, _)| !retrained(name))
        .map(|(name, l)| (name, l.clone()))
        .chain(generators.iter().flat_map(|(k, g)| g.to_core(*k)))
        .collect();
    let info = ModelInfo {
        training,
        ..base.info.clone()
    };
    let (mean, std) = (base.mean().to_vec(), base.std().to_vec());
    PoseModel::new(base.layout.clone(), info, mean, std, layers)
        .expect("generators built from the base model's sizes")
}

/// The training record stored in the model file.
#[must_use]
pub fn training_record(
    data: &Dataset,
    config: &TrainConfig,
    report: &TrainReport,
) -> serde_json::Map<String, serde_json::Value> {
    let value = json!({
        "config": config,
        "windowing": {"window": data.windowing.window, "gaps": data.windowing.gaps,
                       "stride": data.windowing.stride, "subsample": data.windowing.subsample},
        "train_clips": data.train.len(),
        "valid_clips": data.valid.len(),
        "vae": report.vae,
        "generators": report.generators.iter()
            .map(|(k, s)| (k.name().to_string(), json!(s))).collect::<serde_json::Map<_, _>>(),
    });
    match value {
        serde_json::Value::Object(map) => map,
        _ => serde_json::Map::new(),
    }
}

/// Trains the VAE and then every generator, and assembles the model.
pub fn train_model(
    data: &Dataset,
    config: &TrainConfig,
    checkpoint: Option<&Path>,
    progress: bool,
) -> Result<(PoseModel, TrainReport), TrainError> {
    let (mean, std) = data.normalisation();
    let (vae, vae_stats) = train_vae(data, &mean, &std, config, checkpoint, progress)?;
    let mut report = TrainReport {
        vae: vae_stats,
        generators: Vec::new(),
    };
    let mut generators = Vec::new();
    for kind in GeneratorKind::ALL {
        let (g, stats) =
            train_generator(data, &vae, &mean, &std, kind, config, checkpoint, progress)?;
        generators.push((kind, g));
        report.generators.push((kind, stats));
    }
    let record = training_record(data, config, &report);
    let model = assemble(data, mean, std, config, &vae, &generators, record);
    Ok((model, report))
}
