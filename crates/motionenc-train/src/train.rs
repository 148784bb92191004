//! The training loops (hand-written, without burn's `train` feature): the pose VAE on frames,
//! then one generator per curve family on windows through the frozen decoder.
//!
//! Runs are deterministic: the device is seeded with `seed` (and `seed + epoch` at each epoch,
//! so a resumed run draws the same noise as an uninterrupted one) and batches are shuffled by
//! a generator seeded the same way. After every epoch the model and optimiser state are
//! written to a checkpoint folder; a run started again with the same checkpoint folder
//! continues after the last finished epoch, and ends with the weights an uninterrupted run
//! would have (`checkpoint.rs`). What a run shows is `progress.rs`; the generators' windows
//! and batches are `batches.rs`.

mod batches;
mod checkpoint;
mod progress;

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use motionenc_core::model::GeneratorKind;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::backend;
use crate::data::{windows, ClipFeatures, Dataset};
use crate::fk::Kinematics;
use crate::nets::{
    eval_curves, kl_to_standard_normal, matrix, to_vec, GeneratorNet, PrincipalAxes, VaeNet,
};
use batches::WindowSource;
pub use batches::{window_times, Window, WindowBatch};
use checkpoint::Checkpoint;
pub use checkpoint::CheckpointError;
use progress::{epoch_line, log, progress_bar};

/// Why a training run stopped.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TrainError {
    #[error("checkpoint {}: {source}", path.display())]
    Checkpoint {
        path: PathBuf,
        source: CheckpointError,
    },
    #[error("no training windows of {window} frames (clips too short?)")]
    NoWindows { window: usize },
    #[error("{stage} training diverged at epoch {epoch}, step {step} (loss {loss}); try a lower learning rate")]
    Diverged {
        stage: String,
        epoch: usize,
        step: usize,
        loss: f64,
    },
    /// Only in builds with the `gpu` feature: no GPU adapter could be opened.
    #[error("cannot train on the GPU (this build has the `gpu` feature): {0}")]
    Gpu(String),
}

/// Settings of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub latent: usize,
    pub hidden: usize,
    /// Weight of the VAE's KL term.
    pub kl_weight: f64,
    /// Weight of the generators' KL term.
    pub generator_kl_weight: f64,
    /// Weight of the generators' joint-position term (0 in runs from before it existed).
    #[serde(default)]
    pub position_weight: f64,
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub seed: u64,
    /// Whether the VAE has linear paths beside its networks, starting from the training
    /// features' principal axes (see `nets::VaeNet::new`).
    #[serde(default)]
    pub linear_path: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            latent: 32,
            hidden: 256,
            kl_weight: 1e-4,
            generator_kl_weight: 1e-4,
            position_weight: 1.0,
            epochs: 20,
            batch: 256,
            learning_rate: 1e-3,
            seed: 0,
            linear_path: true,
        }
    }
}

/// What a training run measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainStats {
    pub steps: usize,
    pub seconds: f64,
    /// Mean training loss of the last epoch.
    pub train_loss: f64,
    /// Validation loss after the last epoch (reconstruction MSE of normalised features for
    /// the VAE, the generator loss for generators).
    pub valid_loss: f64,
}

/// Normalises frame-major rows in place.
fn normalise(rows: &mut [f32], mean: &[f32], std: &[f32]) {
    for row in rows.chunks_exact_mut(mean.len()) {
        for ((v, m), s) in row.iter_mut().zip(mean).zip(std) {
            *v = (*v - m) / s;
        }
    }
}

/// Training frames of a dataset, normalised.
#[must_use]
pub fn normalised_frames(frames: &[f32], mean: &[f32], std: &[f32]) -> Vec<f32> {
    let mut x = frames.to_vec();
    normalise(&mut x, mean, std);
    x
}

/// The base seed of an epoch (device noise and shuffling).
fn epoch_seed(seed: u64, epoch: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(epoch as u64)
}

/// Mean VAE reconstruction MSE (normalised features) of frames, in chunks, without autodiff.
#[must_use]
pub fn vae_reconstruction_mse(vae: &VaeNet, x: &[f32], dims: usize, device: &Device) -> f64 {
    let rows = x.len() / dims;
    let mut sum = 0.0;
    for chunk in x.chunks(4096 * dims) {
        let n = chunk.len() / dims;
        let t = matrix(chunk.to_vec(), n, dims, device);
        let (mu, _) = vae.encode(t.clone());
        let err = (vae.decode(mu) - t).powi_scalar(2).sum();
        sum += f64::from(err.into_scalar::<f32>());
    }
    sum / (rows.max(1) * dims) as f64
}

/// Nothing for a finite loss; otherwise why training stops (`epoch` counted from 0).
fn finite(loss: f64, stage: &str, epoch: usize, step: usize) -> Result<(), TrainError> {
    if loss.is_finite() {
        return Ok(());
    }
    Err(TrainError::Diverged {
        stage: stage.into(),
        epoch: epoch + 1,
        step,
        loss,
    })
}

/// Trains the pose VAE on every training frame. `checkpoint` is a folder for resumable
/// checkpoints. Returns the model (without autodiff) and its statistics.
pub fn train_vae(
    data: &Dataset,
    mean: &[f32],
    std: &[f32],
    config: &TrainConfig,
    checkpoint: Option<&Path>,
    progress: bool,
) -> Result<(VaeNet, TrainStats), TrainError> {
    let plain = backend::device()?;
    let device = plain.clone().autodiff();
    device.seed(config.seed);
    let dims = data.dims();
    let x = normalised_frames(&data.train_frames(), mean, std);
    let valid = normalised_frames(&data.valid_frames(), mean, std);
    let rows = x.len() / dims;
    let axes = config
        .linear_path
        .then(|| PrincipalAxes::of(&x, dims, config.latent));
    let mut model = VaeNet::new(dims, config.hidden, config.latent, axes.as_ref(), &device);
    let mut optim = AdamConfig::new().with_epsilon(1e-5).init();
    let ckpt = checkpoint.map(|dir| Checkpoint {
        dir: dir.to_path_buf(),
        name: "vae".into(),
        windowing: data.windowing.clone(),
    });
    let (mut start, mut stats) = (0, TrainStats::default());
    if let Some(c) = &ckpt {
        (model, optim, start, stats) = c.load(config, model, optim)?;
    }
    let steps_per_epoch = rows.div_ceil(config.batch);
    let bar = progress_bar(steps_per_epoch * config.epochs, "vae", progress);
    bar.set_position((steps_per_epoch * start) as u64);
    let (clock, earlier) = (Instant::now(), stats.seconds);
    let mut order: Vec<usize> = (0..rows).collect();
    let mut batch = Vec::with_capacity(config.batch * dims);
    for epoch in start..config.epochs {
        device.seed(epoch_seed(config.seed, epoch));
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(epoch_seed(config.seed, epoch));
        order.sort_unstable();
        order.shuffle(&mut rng);
        let mut epoch_loss = 0.0;
        for (step, idx) in order.chunks(config.batch).enumerate() {
            batch.clear();
            for &i in idx {
                batch.extend_from_slice(&x[i * dims..(i + 1) * dims]);
            }
            let xb = matrix(batch.clone(), idx.len(), dims, &device);
            let (loss, recon) = model.loss(xb, config.kl_weight);
            let recon = f64::from(recon.clone().into_scalar::<f32>());
            finite(recon, "vae", epoch, step)?;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(config.learning_rate, model, grads);
            epoch_loss += recon;
            stats.steps += 1;
            bar.inc(1);
            if step % 20 == 0 {
                bar.set_message(format!("epoch {}, recon {recon:.4}", epoch + 1));
            }
        }
        stats.train_loss = epoch_loss / steps_per_epoch as f64;
        stats.valid_loss = vae_reconstruction_mse(&model.valid(), &valid, dims, &plain);
        stats.seconds = earlier + clock.elapsed().as_secs_f64();
        log(
            &bar,
            epoch_line("vae", "recon", epoch, config.epochs, &stats, &clock, start),
        );
        if let Some(c) = &ckpt {
            c.save(config, &model, &optim, epoch + 1, &stats)?;
        }
    }
    bar.finish_and_clear();
    stats.seconds = earlier + clock.elapsed().as_secs_f64();
    Ok((model.valid(), stats))
}

/// The joint-position term: the mean squared distance of the joints of `decoded` (normalised
/// features `[rows, D]`) from `truth` (`[rows, J, 3]`), times `scale`. The kinematics run on
/// the host ([`Kinematics::squared_error`], which gives the gradient as well); the term enters
/// the graph as `(decoded - decoded.detach()) * gradient`, summed, plus its value: a zero
/// whose gradient with respect to `decoded` is the term's. Without `gradient` only the value
/// is reckoned (validation).
fn position_term(
    fk: &Kinematics,
    decoded: Tensor<2>,
    truth: &[f32],
    scale: f64,
    gradient: bool,
) -> Tensor<1> {
    let [rows, dims] = decoded.dims();
    let device = decoded.device();
    let x = to_vec(decoded.clone());
    let factor = scale / truth.len().max(1) as f64;
    if !gradient {
        let sum = fk.squared_error(&x, truth, None);
        return Tensor::from_data(TensorData::new(vec![(sum * factor) as f32], [1]), &device);
    }
    let mut grad = vec![0.0; x.len()];
    let sum = fk.squared_error(&x, truth, Some(&mut grad));
    grad.iter_mut().for_each(|g| *g *= factor as f32);
    let grad = matrix(grad, rows, dims, &device);
    ((decoded.clone() - decoded.detach()) * grad)
        .sum()
        .add_scalar(sum * factor)
}

/// The generator loss of a batch: latent curve reconstruction (MSE against the true codes),
/// pose reconstruction (MSE of the decoded curve against the true normalised features) and
/// `position_weight` times joint positions (MSE of the decoded curve's joints against the
/// true ones, relative to the straight line's), plus `kl_weight` times the KL of the
/// parameter Gaussian to N(0, I). The first two are relative to the latent MSE of the
/// straight line between the keys: a short gap's motion departs little from the line, and in
/// absolute terms its windows would hardly count (the generator would learn to add to short
/// gaps the motion of long ones). `training` samples the parameters (validation takes their
/// mean) and reckons the joint-position term's gradient. Returns (loss, latent, pose,
/// position), the latter three relative.
#[allow(clippy::too_many_arguments)]
pub fn generator_loss(
    net: &GeneratorNet,
    decoder: &VaeNet,
    fk: &Kinematics,
    kind: GeneratorKind,
    batch: WindowBatch,
    s: &[f32],
    weights: (f64, f64),
    training: bool,
) -> [Tensor<1>; 4] {
    let (kl_weight, position_weight) = weights;
    let (mean, logvar) = net.forward(batch.inputs);
    let params = if training {
        let eps = Tensor::random(mean.dims(), Distribution::Normal(0.0, 1.0), &mean.device());
        mean.clone() + eps * logvar.clone().mul_scalar(0.5).exp()
    } else {
        mean.clone()
    };
    let [b, l] = batch.z0.dims();
    let w = s.len();
    let scale = 1.0 / (batch.line_error[0] + 1e-6);
    let curves = eval_curves(kind, params, batch.z0, batch.z1, s);
    let latent = (curves.clone() - batch.latents)
        .powi_scalar(2)
        .mean()
        .mul_scalar(scale);
    let decoded = decoder.decode(curves.reshape([b * w, l]));
    let pose = (decoded.clone() - batch.features)
        .powi_scalar(2)
        .mean()
        .mul_scalar(scale);
    let kl = kl_to_standard_normal(mean, logvar);
    let mut loss = latent.clone() + pose.clone() + kl.mul_scalar(kl_weight);
    let mut position = Tensor::zeros([1], &decoded.device());
    if position_weight > 0.0 {
        let scale = 1.0 / (batch.line_error[1] + 1e-6);
        position = position_term(fk, decoded, &batch.positions, scale, training);
        loss = loss + position.clone().mul_scalar(position_weight);
    }
    [loss, latent, pose, position]
}

/// The generator loss as it was computed before the kinematics moved to the host: the
/// truth's joint positions and the straight line's decoded and both put through
/// tensor kinematics at every step: the reference [`generator_loss`] is tested against, and
/// its speed measured against (`examples/generator_step.rs`). Not for training.
#[doc(hidden)]
#[allow(clippy::too_many_arguments)]
pub fn reference_generator_loss(
    net: &GeneratorNet,
    decoder: &VaeNet,
    fk: &crate::fk::tensor_reference::TensorFk,
    kind: GeneratorKind,
    batch: WindowBatch,
    s: &[f32],
    weights: (f64, f64),
    sample: bool,
) -> [Tensor<1>; 4] {
    let (kl_weight, position_weight) = weights;
    let (mean, logvar) = net.forward(batch.inputs);
    let params = if sample {
        let eps = Tensor::random(mean.dims(), Distribution::Normal(0.0, 1.0), &mean.device());
        mean.clone() + eps * logvar.clone().mul_scalar(0.5).exp()
    } else {
        mean.clone()
    };
    let [b, l] = batch.z0.dims();
    let w = s.len();
    let line = crate::nets::straight_line(batch.z0.clone(), batch.z1.clone(), s);
    let scale = (line.clone() - batch.latents.clone())
        .powi_scalar(2)
        .mean()
        .detach()
        .add_scalar(1e-6)
        .recip();
    let curves = eval_curves(kind, params, batch.z0, batch.z1, s);
    let latent = (curves.clone() - batch.latents).powi_scalar(2).mean() * scale.clone();
    let decoded = decoder.decode(curves.reshape([b * w, l]));
    let pose = (decoded.clone() - batch.features.clone())
        .powi_scalar(2)
        .mean()
        * scale;
    let kl = kl_to_standard_normal(mean, logvar);
    let mut loss = latent.clone() + pose.clone() + kl.mul_scalar(kl_weight);
    let truth = fk.positions(batch.features).detach();
    let line = fk
        .positions(decoder.decode(line.reshape([b * w, l])))
        .detach();
    let line_error = (line - truth.clone())
        .powi_scalar(2)
        .mean()
        .add_scalar(1e-6)
        .recip();
    let position = (fk.positions(decoded) - truth).powi_scalar(2).mean() * line_error;
    loss = loss + position.clone().mul_scalar(position_weight);
    [loss, latent, pose, position]
}

/// Trains the generator of one curve family through the frozen decoder of `vae`.
#[allow(clippy::too_many_arguments)]
pub fn train_generator(
    data: &Dataset,
    vae: &VaeNet,
    mean: &[f32],
    std: &[f32],
    kind: GeneratorKind,
    config: &TrainConfig,
    checkpoint: Option<&Path>,
    progress: bool,
) -> Result<(GeneratorNet, TrainStats), TrainError> {
    let plain = backend::device()?;
    let device = plain.clone().autodiff();
    device.seed(config.seed);
    let fk = Kinematics::new(&data.layout, mean, std);
    let with_fk = (config.position_weight > 0.0).then_some(&fk);
    let train = WindowSource::new(&data.train, vae, mean, std, with_fk, &plain);
    let valid = WindowSource::new(&data.valid, vae, mean, std, with_fk, &plain);
    // The decoder takes part in the graph (gradients flow through it to the curve) but its
    // weights are not trained: only the generator's gradients are handed to the optimiser.
    let frozen = vae.to_core();
    let decoder = VaeNet::from_core(&frozen, &device).no_grad();
    let valid_decoder = VaeNet::from_core(&frozen, &plain);
    // One list of windows per gap; a batch holds windows of one length.
    let lengths: Vec<usize> = data.windowing.gaps.iter().map(|g| g + 1).collect();
    // Each window with a frame beside each key.
    let cut = |source: &WindowSource, clips: &[ClipFeatures]| -> Vec<Vec<Window>> {
        lengths
            .iter()
            .map(|&n| {
                let before = windows(clips, n + 2, data.windowing.stride);
                source.windows(&before, n, &valid_decoder, with_fk, &plain)
            })
            .collect()
    };
    let (train_w, valid_w) = (cut(&train, &data.train), cut(&valid, &data.valid));
    if train_w.iter().all(Vec::is_empty) {
        return Err(TrainError::NoWindows {
            window: lengths.iter().copied().min().unwrap_or(0),
        });
    }
    let times: Vec<Vec<f32>> = lengths.iter().map(|&n| window_times(n)).collect();
    let mut net = GeneratorNet::new(kind, config.latent, config.hidden, &device);
    // Gradients clipped by norm: a sine's frequency and phase can send one step far enough to
    // make the loss explode.
    let mut optim = AdamConfig::new()
        .with_epsilon(1e-5)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(1.0)))
        .init();
    let ckpt = checkpoint.map(|dir| Checkpoint {
        dir: dir.to_path_buf(),
        name: format!("generator-{kind}"),
        windowing: data.windowing.clone(),
    });
    let (mut start, mut stats) = (0, TrainStats::default());
    if let Some(c) = &ckpt {
        (net, optim, start, stats) = c.load(config, net, optim)?;
    }
    let batch_windows = (config.batch / 4).max(1);
    let steps_per_epoch: usize = train_w
        .iter()
        .map(|w| w.len().div_ceil(batch_windows))
        .sum();
    let bar = progress_bar(steps_per_epoch * config.epochs, kind.name(), progress);
    bar.set_position((steps_per_epoch * start) as u64);
    let (clock, earlier) = (Instant::now(), stats.seconds);
    for epoch in start..config.epochs {
        device.seed(epoch_seed(config.seed, epoch));
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(epoch_seed(config.seed, epoch));
        // Each gap's windows shuffled and batched, then the batches of every gap shuffled.
        let mut batches: Vec<(usize, Vec<Window>)> = Vec::with_capacity(steps_per_epoch);
        for (g, w) in train_w.iter().enumerate() {
            let mut order = w.clone();
            order.shuffle(&mut rng);
            batches.extend(order.chunks(batch_windows).map(|c| (g, c.to_vec())));
        }
        batches.shuffle(&mut rng);
        let mut epoch_loss = 0.0;
        for (step, (g, idx)) in batches.iter().enumerate() {
            let batch = train.batch(idx, lengths[*g], &device);
            let [loss, lat, pose, position] = generator_loss(
                &net,
                &decoder,
                &fk,
                kind,
                batch,
                &times[*g],
                (config.generator_kl_weight, config.position_weight),
                true,
            );
            let value = f64::from(loss.clone().into_scalar::<f32>());
            finite(value, kind.name(), epoch, step)?;
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(config.learning_rate, net, grads);
            epoch_loss += value;
            stats.steps += 1;
            bar.inc(1);
            if step % 20 == 0 {
                let lat = lat.into_scalar::<f32>();
                let pose = pose.into_scalar::<f32>();
                let position = position.into_scalar::<f32>();
                bar.set_message(format!(
                    "epoch {}, latent {lat:.4}, pose {pose:.4}, positions {position:.4}",
                    epoch + 1
                ));
            }
        }
        stats.train_loss = epoch_loss / steps_per_epoch as f64;
        let valid_net = net.valid();
        let mut sum = 0.0;
        let mut n = 0;
        for (g, w) in valid_w.iter().enumerate() {
            for idx in w.chunks(256) {
                let batch = valid.batch(idx, lengths[g], &plain);
                let [loss, ..] = generator_loss(
                    &valid_net,
                    &valid_decoder,
                    &fk,
                    kind,
                    batch,
                    &times[g],
                    (0.0, config.position_weight),
                    false,
                );
                sum += f64::from(loss.into_scalar::<f32>()) * idx.len() as f64;
                n += idx.len();
            }
        }
        stats.valid_loss = sum / n.max(1) as f64;
        stats.seconds = earlier + clock.elapsed().as_secs_f64();
        log(
            &bar,
            epoch_line(
                kind.name(),
                "loss",
                epoch,
                config.epochs,
                &stats,
                &clock,
                start,
            ),
        );
        if let Some(c) = &ckpt {
            c.save(config, &net, &optim, epoch + 1, &stats)?;
        }
    }
    bar.finish_and_clear();
    stats.seconds = earlier + clock.elapsed().as_secs_f64();
    Ok((net.valid(), stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::Windowing;
    use crate::fk::tensor_reference::TensorFk;
    use motionenc_core::formats::bvh;
    use motionenc_core::model::BodyLayout;
    use motionenc_core::Axis;

    fn tiny_dataset() -> Dataset {
        let path = motionenc_testdata::workspace_root()
            .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
        let clip = bvh::read(&path).unwrap();
        let layout = BodyLayout::for_clips(&[&clip], Axis::Y).unwrap();
        let named = vec![(path, clip)];
        Dataset::with_layout(layout, Windowing::default(), named.clone(), named).unwrap()
    }

    /// A small VAE's settings for the tiny dataset.
    fn tiny_config(epochs: usize) -> TrainConfig {
        TrainConfig {
            latent: 4,
            hidden: 16,
            epochs,
            batch: 16,
            ..TrainConfig::default()
        }
    }

    /// Two epochs in one run, and one epoch, stopped, then resumed to two, give the same
    /// weights; the checkpoint then holds only the last epoch's files.
    #[test]
    fn a_resumed_run_ends_with_the_weights_of_an_uninterrupted_one() {
        let _seeded = crate::SEEDED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let data = tiny_dataset();
        let (mean, std) = data.normalisation();
        let config = TrainConfig {
            seed: 5,
            ..tiny_config(2)
        };
        let whole = tempfile::tempdir().unwrap();
        let (straight, _) =
            train_vae(&data, &mean, &std, &config, Some(whole.path()), false).unwrap();
        let parts = tempfile::tempdir().unwrap();
        let first = TrainConfig {
            epochs: 1,
            ..config.clone()
        };
        train_vae(&data, &mean, &std, &first, Some(parts.path()), false).unwrap();
        assert!(parts.path().join("vae.1.model.bpk").exists());
        let (resumed, stats) =
            train_vae(&data, &mean, &std, &config, Some(parts.path()), false).unwrap();
        assert_eq!(straight.to_core(), resumed.to_core());
        assert_eq!(stats.steps, 2 * data.train[0].clip.frames().div_ceil(16));
        let mut names: Vec<String> = std::fs::read_dir(parts.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["vae.2.model.bpk", "vae.2.optim.bpk", "vae.json"]);
    }

    /// A checkpoint of other settings (training or windowing) is refused, not silently
    /// mixed in.
    #[test]
    fn a_checkpoint_of_other_settings_is_an_error() {
        let _seeded = crate::SEEDED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let data = tiny_dataset();
        let (mean, std) = data.normalisation();
        let config = tiny_config(1);
        let dir = tempfile::tempdir().unwrap();
        train_vae(&data, &mean, &std, &config, Some(dir.path()), false).unwrap();
        let other = TrainConfig {
            hidden: 32,
            ..config
        };
        let err = train_vae(&data, &mean, &std, &other, Some(dir.path()), false).unwrap_err();
        assert!(err.to_string().contains("other settings"), "{err}");
        // Clips cut otherwise are other settings too.
        let mut recut = data.clone();
        recut.windowing.gaps = vec![10];
        let err = train_vae(&recut, &mean, &std, &config, Some(dir.path()), false).unwrap_err();
        assert!(err.to_string().contains("other settings"), "{err}");
        train_vae(&data, &mean, &std, &config, Some(dir.path()), false).unwrap();
    }

    /// The same batch of a real clip gives the same four losses with the host kinematics and
    /// cached truths as it did with tensor kinematics recomputed every step, for every curve
    /// family, with sampled (training) and mean (validation) parameters, and the same
    /// gradients in training.
    #[test]
    fn a_generator_step_has_the_loss_and_gradients_it_had_before() {
        let _seeded = crate::SEEDED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let data = tiny_dataset();
        let (mean, std) = data.normalisation();
        let plain = crate::backend::device().unwrap();
        let device = plain.clone().autodiff();
        device.seed(11);
        let vae = VaeNet::new(data.dims(), 16, 4, None, &plain);
        let core = vae.to_core();
        let (decoder, plain_decoder) = (
            VaeNet::from_core(&core, &device).no_grad(),
            VaeNet::from_core(&core, &plain),
        );
        let fk = Kinematics::new(&data.layout, &mean, &std);
        let reference = TensorFk::new(&data.layout, &mean, &std);
        let source = WindowSource::new(&data.train, &vae, &mean, &std, Some(&fk), &plain);
        let n = 21;
        let before = windows(&data.train, n + 2, 3);
        let cut = source.windows(&before[..8], n, &plain_decoder, Some(&fk), &plain);
        let s = window_times(n);
        let close = |a: &[f32], b: &[f32], what: &str| {
            let scale = b.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
            let worst = a
                .iter()
                .zip(b)
                .fold(0.0f32, |m, (p, q)| m.max((p - q).abs()));
            assert!(worst <= 2e-4 * scale, "{what}: {worst} against {scale}");
        };
        for kind in GeneratorKind::ALL {
            let net = GeneratorNet::new(kind, 4, 16, &device);
            for sample in [false, true] {
                let run = |new: bool| {
                    device.seed(5);
                    let batch = source.batch(&cut, n, &device);
                    let weights = (1e-4, 1.0);
                    let losses = if new {
                        generator_loss(&net, &decoder, &fk, kind, batch, &s, weights, sample)
                    } else {
                        reference_generator_loss(
                            &net, &decoder, &reference, kind, batch, &s, weights, sample,
                        )
                    };
                    let grads = losses[0].backward();
                    let grad = to_vec(net.l1.weight.val().grad(&grads).unwrap());
                    (losses.map(|l| l.into_scalar::<f32>()), grad)
                };
                let ((new, new_grad), (old, old_grad)) = (run(true), run(false));
                close(&new, &old, &format!("{kind} losses"));
                // Validation (mean parameters) never steps: its joint-position term is a
                // value without a gradient, as `position_term` says. Training's is the same.
                if sample {
                    close(&new_grad, &old_grad, &format!("{kind} gradient"));
                }
                assert!(new[3] > 0.0, "{kind}: the position term counts");
            }
        }
    }
}
