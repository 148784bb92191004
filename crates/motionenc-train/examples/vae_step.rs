//! Training speed of the pose VAE in burn, on the shape and data of
//! `../shared/tools/torch_vae.py` (random features in [-1, 1], batch 256, Adam lr 1e-3,
//! MSE + 0.01 KL), to compare ms/step with PyTorch in the same run:
//!
//! ```text
//! cargo run --release -p motionenc-train --example vae_step -- 72 256 32 300
//! python3 ../shared/tools/torch_vae.py 72 256 32 300
//! ```
//!
//! With `--features gpu` it runs on the GPU that training would use.

use std::time::Instant;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use motionenc_train::nets::VaeNet;

fn main() {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let (inputs, hidden, latent, steps) = (arg(1, 72), arg(2, 256), arg(3, 32), arg(4, 300));
    let batch = 256;
    let device = match motionenc_train::backend::device() {
        Ok(device) => device.autodiff(),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    device.seed(42);
    let mut model = VaeNet::new(inputs, hidden, latent, None, &device);
    let mut optim = AdamConfig::new().with_epsilon(1e-5).init();
    let batches: Vec<Tensor<2>> = (0..16)
        .map(|_| Tensor::random([batch, inputs], Distribution::Uniform(-1.0, 1.0), &device))
        .collect();
    let warm = 10;
    let mut start = Instant::now();
    let mut last = 0.0;
    for step in 0..steps {
        if step == warm {
            start = Instant::now();
        }
        let (loss, _) = model.loss(batches[step % 16].clone(), 0.01);
        last = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-3, model, grads);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / (steps - warm) as f64;
    println!(
        "RESULT burn-flex in={inputs} hidden={hidden} latent={latent} train_ms_per_step={ms:.3} lossN={last:.5}"
    );
}
