//! The generators' joint-position term: forward kinematics of a batch of decoded poses, with
//! its backward pass, as every training step runs it (64 windows of a 30-frame gap).
//!
//! `cargo bench -p motionenc-train --bench fk`

use burn::prelude::*;
use burn::tensor::Distribution;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::model::PoseModel;
use motionenc_train::backend;
use motionenc_train::fk::TensorFk;

fn positions(c: &mut Criterion) {
    let model = PoseModel::embedded().expect("the embedded model reads");
    let fk = TensorFk::new(&model.layout, model.mean(), model.std());
    let device = backend::device().expect("the CPU backend").autodiff();
    let (rows, dims) = (64 * 31, model.layout.body_dims());
    let x: Tensor<2> = Tensor::random([rows, dims], Distribution::Normal(0.0, 1.0), &device);
    let mut group = c.benchmark_group("fk");
    group.throughput(Throughput::Elements(rows as u64));
    group.bench_function("forward_1984_poses", |b| {
        b.iter(|| fk.positions(x.clone()).into_data())
    });
    group.bench_function("forward_backward_1984_poses", |b| {
        b.iter(|| {
            let loss = fk.positions(x.clone().require_grad()).powi_scalar(2).mean();
            loss.backward()
        })
    });
    group.finish();
}

criterion_group!(benches, positions);
criterion_main!(benches);
