//! Forward kinematics of normalised body features, and its gradient: the joint positions that
//! the features put the skeleton in, so a generator can be trained on the error MPJPE scores
//! (limbs count by how far they reach) beside the error of the features (every joint alike).
//!
//! Positions are relative to the root, in its heading-free frame: the global part (root
//! translation and heading) is the same for a prediction and its truth, and moves both alike.
//!
//! The kinematics run on the host, a row at a time, not as tensor operations: each joint is a
//! few 3 x 3 products, and as tensor operations (one per joint and step, forward and
//! backward) a training step spent its time in the operations' fixed cost, not in the
//! arithmetic. [`Kinematics::squared_error`] gives the joint-position error and its gradient
//! with respect to the features in one pass; the training loss adds it to the graph as a
//! product with that gradient (`train::generator_loss`).

use motionenc_core::model::BodyLayout;
use rayon::prelude::*;

/// A row-major 3 x 3 matrix.
type Mat3 = [f32; 9];

/// Rows a task of the parallel passes takes: enough to outweigh a task's cost.
const ROWS_PER_TASK: usize = 64;

/// Where a joint's local rotation comes from.
#[derive(Clone, Debug)]
enum Local {
    /// The 6D block of this index in the body features.
    Body(usize),
    /// The rest rotation, a constant.
    Rest(Mat3),
}

/// Forward kinematics of one body layout, from normalised features.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Per joint at or below the root, parents first: its parent's index in this list (`None`
    /// for the root) and its local rotation.
    joints: Vec<(Option<usize>, Local)>,
    /// Each joint's offset from its parent (zero for the root).
    offsets: Vec<[f32; 3]>,
    mean: Vec<f32>,
    std: Vec<f32>,
}

/// One row's intermediate values, reused from row to row.
#[derive(Clone, Default)]
struct Scratch {
    raw: Vec<f32>,
    locals: Vec<Mat3>,
    frames: Vec<Mat3>,
    positions: Vec<[f32; 3]>,
    d_frames: Vec<Mat3>,
    d_positions: Vec<[f32; 3]>,
}

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|e| {
        let (i, j) = (e / 3, e % 3);
        a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
    })
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scaled(a: [f32; 3], s: f32) -> [f32; 3] {
    a.map(|v| v * s)
}

fn minus(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn plus(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// The parts of the Gram-Schmidt of a 6D vector that its gradient needs.
struct GramSchmidt {
    a: [f32; 3],
    b: [f32; 3],
    norm_a: f32,
    x: [f32; 3],
    along: f32,
    u: [f32; 3],
    norm_u: f32,
    y: [f32; 3],
}

/// The rotation (row, column) of a 6D vector, as core's `rotation::quat_from_6d` (private): the
/// first three values normalised are the first column, the last three made orthogonal to it
/// and normalised the second, their cross product the third. Norms have 1e-12 added under
/// the root, so a zero vector gives zeros rather than NaN.
fn gram_schmidt(v: &[f32]) -> (Mat3, GramSchmidt) {
    let a = [v[0], v[1], v[2]];
    let b = [v[3], v[4], v[5]];
    let norm_a = (dot(a, a) + 1e-12).sqrt();
    let x = scaled(a, 1.0 / norm_a);
    let along = dot(x, b);
    let u = minus(b, scaled(x, along));
    let norm_u = (dot(u, u) + 1e-12).sqrt();
    let y = scaled(u, 1.0 / norm_u);
    let z = cross(x, y);
    let m = [x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]];
    let parts = GramSchmidt {
        a,
        b,
        norm_a,
        x,
        along,
        u,
        norm_u,
        y,
    };
    (m, parts)
}

impl GramSchmidt {
    /// The gradient with respect to the 6D vector of a loss whose gradient with respect to
    /// the rotation is `d` (row, column).
    fn backward(&self, d: &Mat3) -> [f32; 6] {
        let column = |c: usize| [d[c], d[3 + c], d[6 + c]];
        let (dx, dy, dz) = (column(0), column(1), column(2));
        // z = x cross y.
        let dx = plus(dx, cross(self.y, dz));
        let dy = plus(dy, cross(dz, self.x));
        // y = u / |u|.
        let n = self.norm_u;
        let du = minus(
            scaled(dy, 1.0 / n),
            scaled(self.u, dot(self.u, dy) / (n * n * n)),
        );
        // u = b - x (x . b).
        let x_du = dot(self.x, du);
        let db = minus(du, scaled(self.x, x_du));
        let dx = minus(dx, plus(scaled(du, self.along), scaled(self.b, x_du)));
        // x = a / |a|.
        let n = self.norm_a;
        let da = minus(
            scaled(dx, 1.0 / n),
            scaled(self.a, dot(self.a, dx) / (n * n * n)),
        );
        [da[0], da[1], da[2], db[0], db[1], db[2]]
    }
}

impl Kinematics {
    /// The kinematics of `layout`'s skeleton, for features normalised by `mean` and `std`.
    #[must_use]
    pub fn new(layout: &BodyLayout, mean: &[f32], std: &[f32]) -> Kinematics {
        let skeleton = &layout.skeleton;
        // Index in `joints` of each skeleton joint at or below the root.
        let mut index: Vec<Option<usize>> = vec![None; skeleton.len()];
        let (mut joints, mut offsets) = (Vec::new(), Vec::new());
        for (j, joint) in skeleton.joints().iter().enumerate() {
            let parent = if j == layout.root {
                None
            } else {
                match joint.parent.and_then(|p| index[p]) {
                    Some(p) => Some(p),
                    None => continue,
                }
            };
            let local = match layout.body_joints.iter().position(|&b| b == j) {
                Some(k) => Local::Body(k),
                None => {
                    let m = glam::DMat3::from_quat(layout.rest_rotations[j]).transpose();
                    Local::Rest(m.to_cols_array().map(|v| v as f32))
                }
            };
            let o = if parent.is_some() {
                joint.offset
            } else {
                glam::DVec3::ZERO
            };
            offsets.push([o.x as f32, o.y as f32, o.z as f32]);
            index[j] = Some(joints.len());
            joints.push((parent, local));
        }
        Kinematics {
            joints,
            offsets,
            mean: mean.to_vec(),
            std: std.to_vec(),
        }
    }

    /// Number of joints whose positions [`positions`](Self::positions) gives.
    #[must_use]
    pub fn joints(&self) -> usize {
        self.joints.len()
    }

    /// Values per row of features.
    fn dims(&self) -> usize {
        self.mean.len()
    }

    /// One row forward: each joint's local rotation, frame (its rotation in the root's) and
    /// position, into `s`; the Gram-Schmidt parts of its body joints into `parts`.
    fn forward(&self, x: &[f32], s: &mut Scratch, parts: &mut Vec<GramSchmidt>) {
        s.raw.clear();
        s.raw.extend(
            x.iter()
                .zip(&self.std)
                .zip(&self.mean)
                .map(|((v, sd), m)| v * sd + m),
        );
        parts.clear();
        s.locals.clear();
        s.frames.clear();
        s.positions.clear();
        for (j, (parent, local)) in self.joints.iter().enumerate() {
            let r = match local {
                Local::Body(k) => {
                    let (m, p) = gram_schmidt(&s.raw[6 * k..6 * k + 6]);
                    parts.push(p);
                    m
                }
                Local::Rest(m) => *m,
            };
            let (frame, position) = match parent {
                None => (r, [0.0; 3]),
                Some(p) => {
                    let f = &s.frames[*p];
                    let o = self.offsets[j];
                    let reach = std::array::from_fn(|i| {
                        f[3 * i] * o[0] + f[3 * i + 1] * o[1] + f[3 * i + 2] * o[2]
                    });
                    (mul(f, &r), plus(s.positions[*p], reach))
                }
            };
            s.locals.push(r);
            s.frames.push(frame);
            s.positions.push(position);
        }
    }

    /// One row backward: the gradient with respect to the normalised features `grad` of a
    /// loss whose gradient with respect to the positions is in `s.d_positions` (consumed).
    fn backward(&self, s: &mut Scratch, parts: &[GramSchmidt], grad: &mut [f32]) {
        s.d_frames.clear();
        s.d_frames.resize(self.joints.len(), [0.0; 9]);
        let mut body = parts.len();
        for (j, (parent, local)) in self.joints.iter().enumerate().rev() {
            let (dp, df) = (s.d_positions[j], s.d_frames[j]);
            let d_local = match parent {
                None => df,
                Some(p) => {
                    let (f, r, o) = (s.frames[*p], s.locals[j], self.offsets[j]);
                    // position = parent's position + parent's frame * offset
                    s.d_positions[*p] = plus(s.d_positions[*p], dp);
                    let d_parent = &mut s.d_frames[*p];
                    for i in 0..3 {
                        for c in 0..3 {
                            // frame = parent's frame * local
                            d_parent[3 * i + c] += dp[i] * o[c]
                                + df[3 * i] * r[3 * c]
                                + df[3 * i + 1] * r[3 * c + 1]
                                + df[3 * i + 2] * r[3 * c + 2];
                        }
                    }
                    std::array::from_fn(|e| {
                        let (k, c) = (e / 3, e % 3);
                        f[k] * df[c] + f[3 + k] * df[3 + c] + f[6 + k] * df[6 + c]
                    })
                }
            };
            if let Local::Body(k) = local {
                body -= 1;
                let d6 = parts[body].backward(&d_local);
                for (i, d) in d6.iter().enumerate() {
                    grad[6 * k + i] += d * self.std[6 * k + i];
                }
            }
        }
    }

    /// The positions `[rows, J, 3]` of every joint at or below the root for normalised body
    /// features `x` (`[rows, D]`, row-major).
    #[must_use]
    pub fn positions(&self, x: &[f32]) -> Vec<f32> {
        let (d, j) = (self.dims(), self.joints());
        let mut out = vec![0.0; x.len() / d.max(1) * j * 3];
        x.par_chunks(ROWS_PER_TASK * d)
            .zip(out.par_chunks_mut(ROWS_PER_TASK * j * 3))
            .for_each(|(x, out)| {
                let (mut s, mut parts) = (Scratch::default(), Vec::new());
                for (row, out) in x.chunks_exact(d).zip(out.chunks_exact_mut(j * 3)) {
                    self.forward(row, &mut s, &mut parts);
                    for (o, p) in out.chunks_exact_mut(3).zip(&s.positions) {
                        o.copy_from_slice(p);
                    }
                }
            });
        out
    }

    /// The summed squared distance of the joint positions of `x` (`[rows, D]`) from `truth`
    /// (`[rows, J, 3]`, as [`positions`](Self::positions) gives them), and, when `grad` is
    /// given (`[rows, D]`), its gradient with respect to `x` written there.
    pub fn squared_error(&self, x: &[f32], truth: &[f32], grad: Option<&mut [f32]>) -> f64 {
        let (d, j) = (self.dims(), self.joints());
        assert_eq!(
            x.len() / d.max(1) * j * 3,
            truth.len(),
            "one truth per joint"
        );
        let rows = |x: &[f32], truth: &[f32], mut grad: Option<&mut [f32]>| -> f64 {
            let (mut s, mut parts) = (Scratch::default(), Vec::new());
            let mut sum = 0.0f64;
            for (r, (row, t)) in x.chunks_exact(d).zip(truth.chunks_exact(j * 3)).enumerate() {
                self.forward(row, &mut s, &mut parts);
                s.d_positions.clear();
                for (p, t) in s.positions.iter().zip(t.chunks_exact(3)) {
                    let e = minus(*p, [t[0], t[1], t[2]]);
                    sum += f64::from(dot(e, e));
                    s.d_positions.push(scaled(e, 2.0));
                }
                if let Some(g) = grad.as_deref_mut() {
                    let g = &mut g[r * d..(r + 1) * d];
                    g.fill(0.0);
                    self.backward(&mut s, &parts, g);
                }
            }
            sum
        };
        let (xs, ts) = (
            x.par_chunks(ROWS_PER_TASK * d),
            truth.par_chunks(ROWS_PER_TASK * j * 3),
        );
        match grad {
            Some(g) => xs
                .zip(ts)
                .zip(g.par_chunks_mut(ROWS_PER_TASK * d))
                .map(|((x, t), g)| rows(x, t, Some(g)))
                .sum(),
            None => xs.zip(ts).map(|(x, t)| rows(x, t, None)).sum(),
        }
    }
}

/// The kinematics as burn tensor operations, as training computed them before
/// [`Kinematics`]: the reference its values and gradients are tested against, and its speed
/// measured against (`examples/generator_step.rs`, `benches/fk.rs`). Not for training.
#[doc(hidden)]
pub mod tensor_reference {
    use burn::prelude::*;
    use motionenc_core::model::BodyLayout;

    use crate::nets::matrix;

    /// Where a joint's local rotation comes from.
    #[derive(Clone, Debug)]
    enum Local {
        /// The 6D block of this index in the body features.
        Body(usize),
        /// The rest rotation, a constant (column-major 3 x 3).
        Rest([f32; 9]),
    }

    /// Forward kinematics of one body layout, from normalised features.
    #[derive(Clone, Debug)]
    pub struct TensorFk {
        /// Per joint at or below the root, parents first: its parent's index in this list (`None`
        /// for the root) and its local rotation.
        joints: Vec<(Option<usize>, Local)>,
        /// Each joint's offset from its parent (zero for the root), `[J, 3]` row-major.
        offsets: Vec<f32>,
        /// `[J, J]` row-major: 1 where the column's joint is the row's or one of its ancestors.
        ancestry: Vec<f32>,
        mean: Vec<f32>,
        std: Vec<f32>,
    }

    impl TensorFk {
        /// The kinematics of `layout`'s skeleton, for features normalised by `mean` and `std`.
        #[must_use]
        pub fn new(layout: &BodyLayout, mean: &[f32], std: &[f32]) -> TensorFk {
            let skeleton = &layout.skeleton;
            // Index in `joints` of each skeleton joint at or below the root.
            let mut index: Vec<Option<usize>> = vec![None; skeleton.len()];
            let (mut joints, mut offsets) = (Vec::new(), Vec::new());
            for (j, joint) in skeleton.joints().iter().enumerate() {
                let parent = if j == layout.root {
                    None
                } else {
                    match joint.parent.and_then(|p| index[p]) {
                        Some(p) => Some(p),
                        None => continue,
                    }
                };
                let local = match layout.body_joints.iter().position(|&b| b == j) {
                    Some(k) => Local::Body(k),
                    None => {
                        let m = glam::DMat3::from_quat(layout.rest_rotations[j]).to_cols_array();
                        Local::Rest(m.map(|v| v as f32))
                    }
                };
                let o = if parent.is_some() {
                    joint.offset
                } else {
                    glam::DVec3::ZERO
                };
                offsets.extend([o.x as f32, o.y as f32, o.z as f32]);
                index[j] = Some(joints.len());
                joints.push((parent, local));
            }
            let n = joints.len();
            let mut ancestry = vec![0.0; n * n];
            for j in 0..n {
                let mut a = Some(j);
                while let Some(i) = a {
                    ancestry[j * n + i] = 1.0;
                    a = joints[i].0;
                }
            }
            TensorFk {
                joints,
                offsets,
                ancestry,
                mean: mean.to_vec(),
                std: std.to_vec(),
            }
        }

        /// Number of joints whose positions `positions` gives.
        #[must_use]
        pub fn joints(&self) -> usize {
            self.joints.len()
        }

        /// The positions `[N, J, 3]` of every joint at or below the root for normalised body
        /// features `x` (`[N, D]`): each joint's offset turned by its parent's frame, summed
        /// over the joint and its ancestors.
        pub fn positions(&self, x: Tensor<2>) -> Tensor<3> {
            let [n, d] = x.dims();
            let j = self.joints.len();
            let device = x.device();
            let mean = matrix(self.mean.clone(), 1, d, &device);
            let std = matrix(self.std.clone(), 1, d, &device);
            let raw = x * std + mean;
            let body = rotation_from_6d(raw.reshape([n * d / 6, 6])).reshape([n, d / 6, 9]);
            // Every joint's frame (its rotation in the root's), parents first.
            let mut frames: Vec<Tensor<3>> = Vec::with_capacity(j);
            for (parent, local) in &self.joints {
                let r = match local {
                    Local::Body(k) => body.clone().narrow(1, *k, 1).reshape([n, 3, 3]),
                    Local::Rest(m) => {
                        let t =
                            Tensor::<2>::from_data(TensorData::new(m.to_vec(), [3, 3]), &device)
                                .transpose();
                        t.reshape([1, 3, 3]).expand([n, 3, 3])
                    }
                };
                let frame = match parent {
                    None => r,
                    Some(p) => times(frames[*p].clone(), r),
                };
                frames.push(frame);
            }
            // The frame each joint's offset is turned by: its parent's (the root's own, whose
            // offset is zero).
            let turning: Vec<Tensor<3>> = self
                .joints
                .iter()
                .enumerate()
                .map(|(i, (parent, _))| frames[parent.unwrap_or(i)].clone())
                .collect();
            let turning = Tensor::stack::<4>(turning, 1);
            let offsets =
                Tensor::<2>::from_data(TensorData::new(self.offsets.clone(), [j, 3]), &device)
                    .reshape([1, j, 1, 3]);
            // `[J, N * 3]`: joints first, so the sum over ancestors is one matrix product.
            let reach = (turning * offsets).sum_dim(3).reshape([n, j * 3]);
            let reach = reach.reshape([n, j, 3]).swap_dims(0, 1).reshape([j, n * 3]);
            let ancestry =
                Tensor::<2>::from_data(TensorData::new(self.ancestry.clone(), [j, j]), &device);
            ancestry.matmul(reach).reshape([j, n, 3]).swap_dims(0, 1)
        }
    }

    /// The products `a b` of two stacks of 3 x 3 matrices `[N, 3, 3]`, elementwise: burn would
    /// make a matrix product of each pair a call of its own.
    fn times(a: Tensor<3>, b: Tensor<3>) -> Tensor<3> {
        let n = a.dims()[0];
        (a.reshape([n, 3, 3, 1]) * b.reshape([n, 1, 3, 3]))
            .sum_dim(2)
            .reshape([n, 3, 3])
    }

    /// Rotation matrices `[N, 3, 3]` (row, column) of 6D vectors `[N, 6]`, by Gram-Schmidt as
    /// core's `rotation::quat_from_6d`: the first three values normalised are the
    /// first column, the last three made orthogonal to it and normalised the second, their cross
    /// product the third.
    fn rotation_from_6d(v: Tensor<2>) -> Tensor<3> {
        let unit = |t: Tensor<2>| {
            let norm = t.clone().powi_scalar(2).sum_dim(1).add_scalar(1e-12).sqrt();
            t / norm
        };
        let x = unit(v.clone().narrow(1, 0, 3));
        let b = v.narrow(1, 3, 3);
        let along = (x.clone() * b.clone()).sum_dim(1);
        let y = unit(b - x.clone() * along);
        let c = |t: &Tensor<2>, i: usize| t.clone().narrow(1, i, 1);
        let z = Tensor::cat(
            vec![
                c(&x, 1) * c(&y, 2) - c(&x, 2) * c(&y, 1),
                c(&x, 2) * c(&y, 0) - c(&x, 0) * c(&y, 2),
                c(&x, 0) * c(&y, 1) - c(&x, 1) * c(&y, 0),
            ],
            1,
        );
        Tensor::stack(vec![x, y, z], 2)
    }
}

#[cfg(test)]
mod tests {
    use super::tensor_reference::TensorFk;
    use super::*;
    use crate::nets::{matrix, to_vec};
    use burn::prelude::*;
    use burn::tensor::Distribution;
    use motionenc_core::formats::bvh;
    use motionenc_core::model::PoseModel;

    #[test]
    fn positions_are_core_forward_kinematics_relative_to_the_root() {
        let model = PoseModel::embedded().unwrap();
        let layout = &model.layout;
        let clip = bvh::read(
            motionenc_testdata::workspace_root()
                .join("examples/data/bandai-raise-up-both-hands_active_033.bvh"),
        )
        .unwrap();
        let (global, body) = layout.split_clip(&clip);
        let d = layout.body_dims();
        let frames = [0, 25, 50];
        let (mean, std) = (model.mean(), model.std());
        let x: Vec<f32> = frames
            .iter()
            .flat_map(|&f| (0..d).map(move |i| (f * d + i, i)))
            .map(|(at, i)| (body[at] as f32 - mean[i]) / std[i])
            .collect();
        let fk = Kinematics::new(layout, model.mean(), model.std());
        let got = fk.positions(&x);
        let skeleton = clip.skeleton();
        let n = skeleton.len();
        let below: Vec<usize> = (0..n)
            .filter(|&j| {
                let mut k = Some(j);
                while let Some(i) = k {
                    if i == layout.root {
                        return true;
                    }
                    k = skeleton.joints()[i].parent;
                }
                false
            })
            .collect();
        assert_eq!(below.len(), fk.joints());
        let mut rotations = vec![glam::DQuat::IDENTITY; n];
        let mut translations = vec![glam::DVec3::ZERO; n];
        for (i, &f) in frames.iter().enumerate() {
            // Heading and root translation zero: the frame the tensors work in.
            let mut g = global[f * 4..f * 4 + 4].to_vec();
            g.iter_mut().for_each(|v| *v = 0.0);
            layout.compose_pose(
                &g,
                &body[f * d..(f + 1) * d],
                skeleton,
                &mut rotations,
                &mut translations,
            );
            let world = skeleton.world_positions(&rotations, &translations);
            let root = world[layout.root];
            let root_frame = {
                let mut q = glam::DQuat::IDENTITY;
                let mut k = skeleton.joints()[layout.root].parent;
                while let Some(p) = k {
                    q = rotations[p] * q;
                    k = skeleton.joints()[p].parent;
                }
                q
            };
            for (k, &j) in below.iter().enumerate() {
                let want = root_frame.inverse() * (world[j] - root);
                let at = (i * fk.joints() + k) * 3;
                let have = glam::DVec3::new(got[at].into(), got[at + 1].into(), got[at + 2].into());
                assert!(
                    (have - want).length() < 1e-3,
                    "frame {f}, joint {j}: {have} against {want}"
                );
            }
        }
    }

    /// Features near the embedded model's training poses: its mean, moved by noise.
    fn poses(rows: usize) -> (Kinematics, Vec<f32>, usize) {
        let model = PoseModel::embedded().unwrap();
        let fk = Kinematics::new(&model.layout, model.mean(), model.std());
        let d = model.layout.body_dims();
        let x = (0..rows * d)
            .map(|i| 0.7 * ((i as f32 * 0.37).sin() + (i as f32 * 0.011).cos()))
            .collect();
        (fk, x, d)
    }

    /// The host kinematics and the tensor operations training used before give the same
    /// positions and the same gradient of a squared error.
    #[test]
    fn the_host_kinematics_agree_with_the_tensor_ones_in_values_and_gradients() {
        let model = PoseModel::embedded().unwrap();
        let (fk, x, d) = poses(40);
        let rows = x.len() / d;
        let reference = TensorFk::new(&model.layout, model.mean(), model.std());
        let device = crate::backend::device().unwrap().autodiff();
        let truth: Vec<f32> = fk.positions(&x).iter().map(|p| p * 0.9 + 0.5).collect();
        let xt = matrix(x.clone(), rows, d, &device).require_grad();
        let positions = reference.positions(xt.clone());
        let j = fk.joints();
        let t = Tensor::<3>::from_data(TensorData::new(truth.clone(), [rows, j, 3]), &device);
        let loss = (positions.clone() - t).powi_scalar(2).sum();
        let grads = loss.backward();
        let want_grad = to_vec(xt.grad(&grads).unwrap());
        let want_positions = to_vec(positions);
        let mut grad = vec![0.0; x.len()];
        let sum = fk.squared_error(&x, &truth, Some(&mut grad));
        let close = |a: &[f32], b: &[f32], tol: f32| {
            let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let worst = a
                .iter()
                .zip(b)
                .fold(0.0f32, |m, (p, q)| m.max((p - q).abs()));
            assert!(worst <= tol * scale, "{worst} against {scale}");
        };
        close(&fk.positions(&x), &want_positions, 1e-5);
        close(&grad, &want_grad, 1e-4);
        let want_sum = f64::from(loss_value(&want_positions, &truth));
        assert!(
            (sum - want_sum).abs() <= 1e-5 * want_sum,
            "{sum} against {want_sum}"
        );
    }

    fn loss_value(p: &[f32], t: &[f32]) -> f32 {
        p.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum()
    }

    /// The gradient is the error's derivative: central differences in f64 of the f32 error
    /// agree with it.
    #[test]
    fn the_gradient_of_the_squared_error_is_its_derivative() {
        let (fk, x, d) = poses(3);
        let truth: Vec<f32> = fk.positions(&x).iter().map(|p| p + 1.0).collect();
        let mut grad = vec![0.0; x.len()];
        fk.squared_error(&x, &truth, Some(&mut grad));
        let h = 1e-2;
        for i in (0..x.len()).step_by(7) {
            let at = |delta: f32| {
                let mut y = x.clone();
                y[i] += delta;
                fk.squared_error(&y, &truth, None)
            };
            let numeric = (at(h) - at(-h)) / (2.0 * f64::from(h));
            let analytic = f64::from(grad[i]);
            assert!(
                (numeric - analytic).abs() <= 2e-2 * (1.0 + analytic.abs()),
                "feature {} of row {}: {analytic} against {numeric}",
                i % d,
                i / d
            );
        }
        // A random batch gives no NaN.
        let device = crate::backend::device().unwrap();
        let noise: Tensor<2> = Tensor::random([5, d], Distribution::Normal(0.0, 3.0), &device);
        let noise = to_vec(noise);
        let truth = fk.positions(&noise);
        assert!(truth.iter().all(|v| v.is_finite()));
    }
}
