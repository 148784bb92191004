//! Checkpoints: a run's weights and optimiser state after each epoch, and what it has done,
//! so that a run started again continues where the last one stopped.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{ModuleOptimizer, OptimizerRecord};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{TrainConfig, TrainError, TrainStats};
use crate::data::Windowing;

/// Why a checkpoint could not be read or written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CheckpointError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    State(#[from] serde_json::Error),
    #[error(transparent)]
    Record(#[from] burn::store::RecordError),
    #[error("was written with other settings; remove it or use the same settings")]
    OtherSettings,
}

/// Where a run's checkpoint lives and what it has done.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct CheckpointState {
    config: TrainConfig,
    /// How the clips were cut (absent in checkpoints written before it was stored).
    #[serde(default)]
    windowing: Option<Windowing>,
    epochs_done: usize,
    stats: TrainStats,
}

fn checkpoint_error(path: &Path, source: impl Into<CheckpointError>) -> TrainError {
    TrainError::Checkpoint {
        path: path.to_path_buf(),
        source: source.into(),
    }
}

/// Writes `bytes` to a temporary file beside `path` and renames it over `path`, so a run
/// killed while writing leaves the earlier file whole (as the CLI writes its outputs).
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let mut temp = path.as_os_str().to_owned();
    temp.push(".tmp");
    let temp = PathBuf::from(temp);
    std::fs::write(&temp, bytes)
        .and_then(|()| std::fs::rename(&temp, path))
        .map_err(|e| checkpoint_error(path, e))
}

/// A checkpoint folder: `<name>.json` says how many epochs are done (`n`); the weights and
/// the optimiser state after them are `<name>.<n>.model.bpk` and `<name>.<n>.optim.bpk`.
/// The JSON is written last and each epoch's files under new names, so whenever a run
/// stops, the JSON names files that exist and belong together.
pub(super) struct Checkpoint {
    pub(super) dir: PathBuf,
    pub(super) name: String,
    pub(super) windowing: Windowing,
}

impl Checkpoint {
    fn path(&self, suffix: &str) -> PathBuf {
        self.dir.join(format!("{}{suffix}", self.name))
    }

    fn model_path(&self, epochs_done: usize) -> PathBuf {
        self.path(&format!(".{epochs_done}.model.bpk"))
    }

    fn optim_path(&self, epochs_done: usize) -> PathBuf {
        self.path(&format!(".{epochs_done}.optim.bpk"))
    }

    pub(super) fn load<M: Module>(
        &self,
        config: &TrainConfig,
        model: M,
        optim: ModuleOptimizer,
    ) -> Result<(M, ModuleOptimizer, usize, TrainStats), TrainError> {
        let state_path = self.path(".json");
        let Ok(text) = std::fs::read_to_string(&state_path) else {
            return Ok((model, optim, 0, TrainStats::default()));
        };
        let state: CheckpointState =
            serde_json::from_str(&text).map_err(|e| checkpoint_error(&state_path, e))?;
        // Only the epoch count may change between runs: a run can be extended or cut short.
        let same = TrainConfig {
            epochs: config.epochs,
            ..state.config.clone()
        };
        let cut_alike = state
            .windowing
            .as_ref()
            .is_none_or(|w| *w == self.windowing);
        if &same != config || !cut_alike {
            return Err(checkpoint_error(
                &state_path,
                CheckpointError::OtherSettings,
            ));
        }
        let (model_path, optim_path) = (
            self.model_path(state.epochs_done),
            self.optim_path(state.epochs_done),
        );
        let model = model
            .try_load_file(&model_path)
            .map_err(|e| checkpoint_error(&model_path, e))?;
        let record =
            OptimizerRecord::load(&optim_path).map_err(|e| checkpoint_error(&optim_path, e))?;
        Ok((
            model,
            optim.load_record(record),
            state.epochs_done,
            state.stats,
        ))
    }

    pub(super) fn save<M: Module + Clone>(
        &self,
        config: &TrainConfig,
        model: &M,
        optim: &ModuleOptimizer,
        epochs_done: usize,
        stats: &TrainStats,
    ) -> Result<(), TrainError> {
        std::fs::create_dir_all(&self.dir).map_err(|e| checkpoint_error(&self.dir, e))?;
        let (model_path, optim_path) = (self.model_path(epochs_done), self.optim_path(epochs_done));
        let bytes = model
            .clone()
            .into_record()
            .into_bytes()
            .map_err(|e| checkpoint_error(&model_path, e))?;
        write_atomically(&model_path, &bytes)?;
        let bytes = optim
            .to_record()
            .into_bytes()
            .map_err(|e| checkpoint_error(&optim_path, e))?;
        write_atomically(&optim_path, &bytes)?;
        let state = CheckpointState {
            config: config.clone(),
            windowing: Some(self.windowing.clone()),
            epochs_done,
            stats: stats.clone(),
        };
        let text =
            serde_json::to_string_pretty(&state).map_err(|e| checkpoint_error(&self.dir, e))?;
        write_atomically(&self.path(".json"), text.as_bytes())?;
        // The previous epoch's files are no longer named by the JSON; one left behind by a
        // failed removal is only disk space.
        if let Some(previous) = epochs_done.checked_sub(1) {
            let _ = std::fs::remove_file(self.model_path(previous));
            let _ = std::fs::remove_file(self.optim_path(previous));
        }
        Ok(())
    }
}
