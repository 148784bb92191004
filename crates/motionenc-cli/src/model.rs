//! The model a command runs: the embedded default one, or a file given with `--model`.

use std::borrow::Cow;
use std::path::Path;

use anyhow::Context;
use motionenc_core::model::PoseModel;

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
