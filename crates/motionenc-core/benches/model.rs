//! Inference speed of the pose model without a framework: encode and decode 4096 frames.
//!
//! Two shapes: the shape of `../shared/tools/torch_vae.py 72 256 32` (random weights), to
//! compare frames/s with PyTorch, and the embedded default model. Each decodes 4096 frames at
//! once and one frame at a time (what a sampler does per pose, through reused buffers).
//!
//! `cargo bench -p motionenc-core --bench model`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::model::{DecodeScratch, Dense, PoseModel};

const FRAMES: usize = 4096;

fn layer(inputs: usize, outputs: usize, seed: usize) -> Dense {
    let k = (1.0 / inputs as f32).sqrt();
    let weight = (0..inputs * outputs)
        .map(|i| k * ((i * 7919 + seed) as f32 * 0.618).sin())
        .collect();
    Dense::new(inputs, outputs, weight, vec![0.01; outputs]).expect("sizes agree")
}

/// The decoder of torch_vae.py's shape: latent -> hidden -> hidden -> inputs, ELU.
fn torch_shape_decode(c: &mut Criterion) {
    let (inputs, hidden, latent) = (72, 256, 32);
    let (l1, l2, out) = (
        layer(latent, hidden, 1),
        layer(hidden, hidden, 2),
        layer(hidden, inputs, 3),
    );
    let z: Vec<f32> = (0..FRAMES * latent)
        .map(|i| (i as f32 * 0.01).sin())
        .collect();
    let mut group = c.benchmark_group("decode_72_256_32");
    group.throughput(Throughput::Elements(FRAMES as u64));
    let (mut h1, mut h2, mut x) = (Vec::new(), Vec::new(), Vec::new());
    group.bench_function("4096_frames", |b| {
        b.iter(|| {
            l1.forward_elu(black_box(&z), FRAMES, &mut h1);
            l2.forward_elu(&h1, FRAMES, &mut h2);
            out.forward(&h2, FRAMES, &mut x);
            black_box(&x);
        });
    });
    group.throughput(Throughput::Elements(1));
    group.bench_function("1_frame", |b| {
        b.iter(|| {
            l1.forward_elu(black_box(&z[..latent]), 1, &mut h1);
            l2.forward_elu(&h1, 1, &mut h2);
            out.forward(&h2, 1, &mut x);
            black_box(&x);
        });
    });
    group.finish();
}

fn default_model(c: &mut Criterion) {
    let Ok(model) = PoseModel::embedded() else {
        eprintln!("no embedded model; skipping");
        return;
    };
    let d = model.layout.body_dims();
    let body: Vec<f32> = (0..FRAMES)
        .flat_map(|f| {
            model
                .mean()
                .iter()
                .map(move |m| m + 0.01 * (f as f32).sin())
        })
        .collect();
    let z = model.encode(&body, FRAMES);
    assert_eq!(body.len(), FRAMES * d);
    let mut group = c.benchmark_group("default_model");
    group.throughput(Throughput::Elements(FRAMES as u64));
    group.bench_function("encode_4096_frames", |b| {
        b.iter(|| black_box(model.encode(black_box(&body), FRAMES)));
    });
    group.bench_function("decode_4096_frames", |b| {
        b.iter(|| black_box(model.decode(black_box(&z), FRAMES)));
    });
    let (mut scratch, mut one) = (DecodeScratch::default(), Vec::new());
    group.throughput(Throughput::Elements(1));
    group.bench_function("decode_1_frame", |b| {
        b.iter(|| {
            model.decode_into(
                black_box(&z[..model.info.latent]),
                1,
                &mut scratch,
                &mut one,
            );
            black_box(&one);
        });
    });
    group.finish();
}

criterion_group!(benches, torch_shape_decode, default_model);
criterion_main!(benches);
