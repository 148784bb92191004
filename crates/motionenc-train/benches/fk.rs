//! The generators' joint-position term: forward kinematics of a batch of decoded poses, with
//! its backward pass, as every training step runs it (64 windows of a 30-frame gap): on the
//! host ([`Kinematics`], what training uses) beside the tensor operations training used
//! before ([`TensorFk`]), in one run.
//!
//! `cargo bench -p motionenc-train --bench fk`

use burn::prelude::*;
use burn::tensor::Distribution;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::model::PoseModel;
use motionenc_train::backend;
use motionenc_train::fk::tensor_reference::TensorFk;
use motionenc_train::fk::Kinematics;
use motionenc_train::nets::to_vec;

fn positions(c: &mut Criterion) {
    let model = PoseModel::embedded().expect("the embedded model reads");
    let reference = TensorFk::new(&model.layout, model.mean(), model.std());
    let fk = Kinematics::new(&model.layout, model.mean(), model.std());
    let device = backend::device().expect("the CPU backend").autodiff();
    let (rows, dims) = (64 * 31, model.layout.body_dims());
    let x: Tensor<2> = Tensor::random([rows, dims], Distribution::Normal(0.0, 1.0), &device);
    let host = to_vec(x.clone());
    let truth = fk.positions(&host);
    let mut group = c.benchmark_group("fk");
    group.throughput(Throughput::Elements(rows as u64));
    group.bench_function("tensor_forward_1984_poses", |b| {
        b.iter(|| reference.positions(x.clone()).into_data())
    });
    group.bench_function("tensor_forward_backward_1984_poses", |b| {
        b.iter(|| {
            let loss = reference
                .positions(x.clone().require_grad())
                .powi_scalar(2)
                .mean();
            loss.backward()
        })
    });
    group.bench_function("host_forward_1984_poses", |b| {
        b.iter(|| fk.positions(&host))
    });
    group.bench_function("host_error_and_gradient_1984_poses", |b| {
        let mut grad = vec![0.0; host.len()];
        b.iter(|| fk.squared_error(&host, &truth, Some(&mut grad)))
    });
    group.finish();
}

criterion_group!(benches, positions);
criterion_main!(benches);
