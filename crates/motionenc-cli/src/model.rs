//! The model a command runs: the embedded default one, or a file given with `--model`.

use std::borrow::Cow;
use std::path::Path;

use anyhow::Context;
use motionenc_core::model::{self, PoseModel, OUT_OF_DEPTH_CM};
use motionenc_core::Clip;

/// The model at `path`, or the embedded default model.
pub fn load(path: Option<&Path>) -> anyhow::Result<Cow<'static, PoseModel>> {
    match path {
        Some(p) => {
            Ok(Cow::Owned(PoseModel::load(p).with_context(|| {
                format!("cannot read model {}", p.display())
            })?))
        }
        None => PoseModel::embedded()
            .map(Cow::Borrowed)
            .map_err(|e| anyhow::anyhow!("the embedded model is unreadable: {e}")),
    }
}

/// The model at `path` (or the embedded one) with the identifier `.mcurve` files store for it.
pub fn load_with_id(path: Option<&Path>) -> anyhow::Result<(Cow<'static, PoseModel>, String)> {
    match path {
        Some(p) => {
            let bytes =
                std::fs::read(p).with_context(|| format!("cannot read model {}", p.display()))?;
            let loaded = PoseModel::from_bytes(&bytes)
                .with_context(|| format!("cannot read model {}", p.display()))?;
            let id = model::model_id(&loaded);
            Ok((Cow::Owned(loaded), id))
        }
        None => Ok((load(None)?, model::embedded_id())),
    }
}

/// The mean over the poses of `clip` of how far each is from what the model's VAE reproduces
/// of it (cm), and whether that is beyond [`OUT_OF_DEPTH_CM`].
pub fn depth(model: &PoseModel, clip: &Clip) -> anyhow::Result<(f64, bool)> {
    let errors = model.reconstruction_error(clip)?;
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    Ok((mean, mean > OUT_OF_DEPTH_CM))
}
