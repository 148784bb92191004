//! Generator windows: the clips' codes, normalised features and joint positions that windows
//! are cut from, the windows with their straight lines' errors, and their batches.

use burn::prelude::*;
use motionenc_core::model::{GapKeys, GeneratorForm};

use super::normalised_frames;
use crate::data::ClipFeatures;
use crate::fk::Kinematics;
use crate::nets::{matrix, to_vec, VaeNet};

/// Per-clip latent codes (posterior means) of normalised features, with the VAE.
fn clip_latents(vae: &VaeNet, clips: &[Vec<f32>], dims: usize, device: &Device) -> Vec<Vec<f32>> {
    clips
        .iter()
        .map(|x| {
            let n = x.len() / dims;
            let (mu, _) = vae.encode(matrix(x.clone(), n, dims, device));
            to_vec(mu)
        })
        .collect()
}

/// Clips with their normalised features, latent codes and joint positions: what generator
/// windows are cut from.
pub(super) struct WindowSource<'a> {
    clips: &'a [ClipFeatures],
    features: Vec<Vec<f32>>,
    latents: Vec<Vec<f32>>,
    /// Per clip, the joint positions of its every frame (`[frames, J, 3]`, see
    /// [`Kinematics::positions`]): the truth of the joint-position term, computed once.
    /// Empty without that term.
    positions: Vec<Vec<f32>>,
    dims: usize,
    latent: usize,
}

/// A generator window: its clip, the frame before its first key (its window of frames from
/// key to key has a frame beside each key, for the keys' tangents), and the squared error of
/// the straight line between its keys, summed over its frames, in latent codes and in joint
/// positions (what its loss is relative to; the same in every epoch, so reckoned once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub clip: usize,
    pub before: usize,
    pub line: [f64; 2],
}

/// Windows as batches: generator inputs `[B, 4L + 1]` (see `GeneratorNet`), key codes
/// `[B, L]`, latent targets `[B, W, L]` and feature targets `[B * W, D]` as tensors; the true
/// joint positions `[B * W, J, 3]` on the host, where the joint-position term is computed
/// (empty without it); and the mean squared error of the straight line between the keys, in
/// latent codes and in joint positions, over the batch.
pub struct WindowBatch {
    pub inputs: Tensor<2>,
    pub z0: Tensor<2>,
    pub z1: Tensor<2>,
    pub latents: Tensor<3>,
    pub features: Tensor<2>,
    pub positions: Vec<f32>,
    pub line_error: [f64; 2],
}

impl WindowSource<'_> {
    /// The clips' codes and normalised features (by `mean`, `std`) through `vae`, and with
    /// `fk` their joint positions.
    pub(super) fn new<'a>(
        clips: &'a [ClipFeatures],
        vae: &VaeNet,
        mean: &[f32],
        std: &[f32],
        fk: Option<&Kinematics>,
        device: &Device,
    ) -> WindowSource<'a> {
        let dims = mean.len();
        let features: Vec<Vec<f32>> = clips
            .iter()
            .map(|c| normalised_frames(&c.body, mean, std))
            .collect();
        let latents = clip_latents(vae, &features, dims, device);
        let positions = fk.map_or_else(Vec::new, |fk| {
            features.iter().map(|x| fk.positions(x)).collect()
        });
        let latent = vae.mu.weight.val().dims()[1];
        WindowSource {
            clips,
            features,
            latents,
            positions,
            dims,
            latent,
        }
    }

    /// The codes of a clip's frames `first..=last`.
    fn codes(&self, clip: usize, first: usize, last: usize) -> &[f32] {
        &self.latents[clip][first * self.latent..(last + 1) * self.latent]
    }

    /// The joint positions of a clip's frames `first..=last`.
    fn truth(&self, clip: usize, first: usize, last: usize) -> &[f32] {
        let per_frame = self.positions[clip].len() / self.clips[clip].frames().max(1);
        &self.positions[clip][first * per_frame..(last + 1) * per_frame]
    }

    /// The windows of `window` frames from key to key, one after each of `before`
    /// (`(clip, frame)`), with their straight lines' errors: in joint positions through
    /// `decoder` and `fk` (0 without `fk`).
    pub(super) fn windows(
        &self,
        before: &[(usize, usize)],
        window: usize,
        decoder: &VaeNet,
        fk: Option<&Kinematics>,
        device: &Device,
    ) -> Vec<Window> {
        let (latent, s) = (self.latent, window_times(window));
        let mut out = Vec::with_capacity(before.len());
        for chunk in before.chunks(256) {
            let mut lines = Vec::with_capacity(chunk.len() * window * latent);
            for &(c, b) in chunk {
                let (z0, z1) = (
                    self.codes(c, b + 1, b + 1),
                    self.codes(c, b + window, b + window),
                );
                for &t in &s {
                    // As `nets::straight_line` computes it.
                    lines.extend(z0.iter().zip(z1).map(|(a, b)| a + (b - a) * t));
                }
            }
            let decoded = fk.map(|_| {
                let rows = chunk.len() * window;
                to_vec(decoder.decode(matrix(lines.clone(), rows, latent, device)))
            });
            for (i, &(c, b)) in chunk.iter().enumerate() {
                let line = &lines[i * window * latent..(i + 1) * window * latent];
                let codes = self.codes(c, b + 1, b + window);
                let in_latent = line
                    .iter()
                    .zip(codes)
                    .map(|(a, b)| f64::from((a - b) * (a - b)))
                    .sum();
                let in_positions = match (fk, &decoded) {
                    (Some(fk), Some(x)) => fk.squared_error(
                        &x[i * window * self.dims..(i + 1) * window * self.dims],
                        self.truth(c, b + 1, b + window),
                        None,
                    ),
                    _ => 0.0,
                };
                out.push(Window {
                    clip: c,
                    before: b,
                    line: [in_latent, in_positions],
                });
            }
        }
        out
    }

    /// The batch of `windows`, each of `window` frames from key to key.
    pub(super) fn batch(&self, windows: &[Window], window: usize, device: &Device) -> WindowBatch {
        let (b, latent, dims) = (windows.len(), self.latent, self.dims);
        let (mut inputs, mut z0, mut z1, mut zs, mut xs) = (
            Vec::with_capacity(b * GeneratorForm::KeysAndTangents.inputs(latent)),
            Vec::with_capacity(b * latent),
            Vec::with_capacity(b * latent),
            Vec::with_capacity(b * window * latent),
            Vec::with_capacity(b * window * dims),
        );
        let mut positions = Vec::new();
        let mut line = [0.0; 2];
        for w in windows {
            let (c, before) = (w.clip, w.before);
            let z = &self.latents[c];
            let code = |f: usize| &z[f * latent..(f + 1) * latent];
            let (start, last) = (before + 1, before + window);
            let time = |f: usize| self.clips[c].clip.timeline().time(f);
            let gap = time(last) - time(start);
            // The latent velocity at a key times the gap, from the frame beside it.
            let tangent =
                |a: usize, b: usize| GapKeys::tangent(code(a), code(b), time(b) - time(a), gap);
            let (m0, m1) = (tangent(before, start), tangent(last, last + 1));
            let keys = GapKeys {
                codes: [code(start), code(last)],
                seconds: gap as f32,
                tangents: [&m0, &m1],
            };
            keys.push_input(GeneratorForm::KeysAndTangents, &mut inputs);
            z0.extend_from_slice(code(start));
            z1.extend_from_slice(code(last));
            zs.extend_from_slice(&z[start * latent..(last + 1) * latent]);
            xs.extend_from_slice(&self.features[c][start * dims..(last + 1) * dims]);
            if !self.positions.is_empty() {
                positions.extend_from_slice(self.truth(c, start, last));
            }
            line[0] += w.line[0];
            line[1] += w.line[1];
        }
        let width = GeneratorForm::KeysAndTangents.inputs(latent);
        let rows = (b * window).max(1) as f64;
        let joints = positions.len() as f64 / rows;
        WindowBatch {
            inputs: matrix(inputs, b, width, device),
            z0: matrix(z0, b, latent, device),
            z1: matrix(z1, b, latent, device),
            latents: Tensor::from_data(TensorData::new(zs, [b, window, latent]), device),
            features: matrix(xs, b * window, dims, device),
            positions,
            line_error: [
                line[0] / (rows * latent as f64),
                line[1] / (rows * joints).max(1.0),
            ],
        }
    }
}

/// The normalised times of a window's frames (frames are taken as evenly spaced).
#[must_use]
pub fn window_times(window: usize) -> Vec<f32> {
    (0..window)
        .map(|i| i as f32 / (window - 1).max(1) as f32)
        .collect()
}
