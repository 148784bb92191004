//! Training speed of a curve generator in burn: one step (forward, backward, Adam) of the
//! shapes the default model trains with (the embedded model's frozen decoder and 22-joint
//! skeleton, 104 latent dimensions, a generator 256 wide, 64 windows a batch, the
//! joint-position term), on random inputs, as `tools/torch_generator_step.py` runs the same
//! step in PyTorch. That script runs this one first and prints both, side by side:
//!
//! ```text
//! cargo build --release -p motionenc-train --example generator_step
//! python3 tools/torch_generator_step.py --burn target/release/examples/generator_step
//! ```
//!
//! Arguments: `KIND GAP STEPS` (default `bezier4 30 100`). With `--features gpu` it runs on
//! the GPU that training would use.
//!
//! It also runs the same steps with the loss as it was before the kinematics moved to the
//! host (`train::reference_generator_loss`: tensor kinematics, the truth's and the straight
//! line's joint positions recomputed every step), in alternating rounds in the same process,
//! and prints both and their ratio (`RESULT burn-flex-tensor-fk ...`, `RATIO old/new`).

use std::time::Instant;

use burn::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use motionenc_core::model::{GeneratorForm, GeneratorKind, PoseModel};
use motionenc_train::fk::tensor_reference::TensorFk;
use motionenc_train::fk::Kinematics;
use motionenc_train::nets::{to_vec, GeneratorNet, VaeNet};
use motionenc_train::train::{generator_loss, reference_generator_loss, window_times, WindowBatch};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).map(String::as_str);
    let kind: GeneratorKind = match arg(1).unwrap_or("bezier4").parse() {
        Ok(kind) => kind,
        Err(e) => fail(&e.to_string()),
    };
    let number = |i: usize, default: usize| arg(i).and_then(|s| s.parse().ok()).unwrap_or(default);
    let (gap, steps) = (number(2, 30), number(3, 100));
    let (windows, hidden, warm) = (64, 256, 10);
    let model = PoseModel::embedded().unwrap_or_else(|e| fail(&e.to_string()));
    let device = match motionenc_train::backend::device() {
        Ok(device) => device.autodiff(),
        Err(e) => fail(&e.to_string()),
    };
    device.seed(42);
    let (latent, dims, frames) = (model.info.latent, model.layout.body_dims(), gap + 1);
    let fk = Kinematics::new(&model.layout, model.mean(), model.std());
    let decoder = VaeNet::from_model(model, &device).no_grad();
    let net = GeneratorNet::new(kind, latent, hidden, &device);
    let optim = AdamConfig::new()
        .with_epsilon(1e-5)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(1.0)))
        .init();
    let s = window_times(frames);
    let random = |shape: Vec<usize>| -> Vec<f32> {
        to_vec(Tensor::<1>::random(
            [shape.iter().product::<usize>()],
            Distribution::Normal(0.0, 1.0),
            &device,
        ))
    };
    // Eight batches of random codes and features, drawn once, as the data would be.
    let batches: Vec<_> = (0..8)
        .map(|_| {
            let features = random(vec![windows * frames, dims]);
            let positions = fk.positions(&features);
            (
                random(vec![windows, GeneratorForm::KeysAndTangents.inputs(latent)]),
                random(vec![windows, latent]),
                random(vec![windows, latent]),
                random(vec![windows, frames, latent]),
                features,
                positions,
            )
        })
        .collect();
    let batch = |i: usize| {
        let (inputs, z0, z1, zs, xs, positions) = batches[i % batches.len()].clone();
        let matrix = |v: Vec<f32>, rows: usize, cols: usize| {
            Tensor::<2>::from_data(TensorData::new(v, [rows, cols]), &device)
        };
        WindowBatch {
            inputs: matrix(
                inputs,
                windows,
                GeneratorForm::KeysAndTangents.inputs(latent),
            ),
            z0: matrix(z0, windows, latent),
            z1: matrix(z1, windows, latent),
            latents: Tensor::from_data(TensorData::new(zs, [windows, frames, latent]), &device),
            features: matrix(xs, windows * frames, dims),
            positions,
            line_error: [1.0, 100.0],
        }
    };
    let reference = TensorFk::new(&model.layout, model.mean(), model.std());
    // Both losses train the same net from the same start, in alternating rounds, so the
    // machine's load (shared, noisy) falls on both alike.
    let mut nets = [net.clone(), net];
    let mut optims = [optim.clone(), optim];
    let mut elapsed = [0.0f64; 2];
    let mut last = [0.0f32; 2];
    let rounds = 5;
    let per_round = steps.div_ceil(rounds).max(1);
    for round in 0..=rounds {
        for which in [0, 1] {
            let count = if round == 0 { warm } else { per_round };
            let start = Instant::now();
            for step in 0..count {
                let b = batch(round * per_round + step);
                let [loss, ..] = if which == 0 {
                    generator_loss(&nets[0], &decoder, &fk, kind, b, &s, (1e-4, 1.0), true)
                } else {
                    reference_generator_loss(
                        &nets[1],
                        &decoder,
                        &reference,
                        kind,
                        b,
                        &s,
                        (1e-4, 1.0),
                        true,
                    )
                };
                last[which] = loss.clone().into_scalar::<f32>();
                let grads = GradientsParams::from_grads(loss.backward(), &nets[which]);
                nets[which] = optims[which].step(1e-3, nets[which].clone(), grads);
            }
            if round > 0 {
                elapsed[which] += start.elapsed().as_secs_f64();
            }
        }
    }
    let ms = elapsed.map(|e| e * 1e3 / (rounds * per_round) as f64);
    for (which, name) in [(0, "burn-flex"), (1, "burn-flex-tensor-fk")] {
        println!(
            "RESULT {name} kind={kind} gap={gap} windows={windows} latent={latent} \
             hidden={hidden} joints={} train_ms_per_step={:.3} loss={:.5}",
            fk.joints(),
            ms[which],
            last[which]
        );
    }
    println!("RATIO old/new {:.2}", ms[1] / ms[0]);
}

fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1);
}
