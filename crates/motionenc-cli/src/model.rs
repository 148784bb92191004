//! The model a command runs: the embedded default one, or a file given with `--model`.

use std::borrow::Cow;
use std::path::Path;

use anyhow::Context;
use motionenc_core::model::{self, PoseModel};

/// The model at `path`, or the embedded default model.
pub fn load(path: Option<&Path>) -> anyhow::Result<Cow<'static, PoseModel>> {
    match path {
        Some(p) => {
            let cannot = || format!("cannot read model {}", p.display());
            let bytes = std::fs::read(p).with_context(cannot)?;
            Ok(Cow::Owned(
                PoseModel::from_bytes(&bytes).with_context(cannot)?,
            ))
        }
        None => PoseModel::embedded()
            .map(Cow::Borrowed)
            .map_err(|e| anyhow::anyhow!("the embedded model is unreadable: {e}")),
    }
}

/// The model at `path` (or the embedded one) with the identifier `.mcurve` files store for it.
pub fn load_with_id(path: Option<&Path>) -> anyhow::Result<(Cow<'static, PoseModel>, String)> {
    let loaded = load(path)?;
    let id = match path {
        Some(_) => model::model_id(&loaded),
        None => model::embedded_id(),
    };
    Ok((loaded, id))
}
