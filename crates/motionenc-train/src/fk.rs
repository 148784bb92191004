//! Forward kinematics on tensors: the joint positions that normalised body features put the
//! skeleton in, so a generator can be trained on the error MPJPE scores (limbs count by how
//! far they reach) beside the error of the features (every joint alike).
//!
//! Positions are relative to the root, in its heading-free frame: the global part (root
//! translation and heading) is the same for a prediction and its truth, and moves both alike.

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
                    let t = Tensor::<2>::from_data(TensorData::new(m.to_vec(), [3, 3]), &device)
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
/// `motionenc_core::rotation::quat_from_6d`: the first three values normalised are the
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::to_vec;
    use motionenc_core::fk::world_positions;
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
        let fk = TensorFk::new(layout, model.mean(), model.std());
        let device = crate::backend::device().unwrap();
        let got = to_vec(fk.positions(matrix(x, frames.len(), d, &device)));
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
            let world = world_positions(skeleton, &rotations, &translations);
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
}
