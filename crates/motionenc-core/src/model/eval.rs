//! Scores of predicted body motion against the truth, and the protocol of the paper's Table 1
//! that produces them on any clips.
//!
//! A prediction is body features (see [`BodyLayout`]) for every frame of a window; the global
//! part (root translation and heading) is the truth's for every method, so the scores measure
//! only what the latent (or the interpolation) gets wrong.
//!
//! - **Joint-angle MSE per sequence**: for each window (sequence), the sum over its frames and
//!   over every body joint of the squared geodesic angle, in radians, between the predicted
//!   and the true local rotation (the root's without its heading); the mean over windows.
//!   This is the sum-over-sequence squared error the paper's figures read as (a window of 30
//!   frames and 21 joints with a 3 degree error everywhere scores 30 * 21 * 0.052^2 = 1.7).
//! - **Mean joint position error**: the mean over frames and joints of the distance between
//!   predicted and true world positions (forward kinematics), in file units (cm for Bandai);
//!   also its maximum, the worst joint of the worst frame.
//! - **Mean rotation error**: the mean geodesic angle in degrees over frames and body joints.

use glam::{DQuat, DVec3};
use serde::Serialize;

use super::{BodyLayout, GLOBAL_DIMS};
use crate::clip::Clip;
use crate::fk::world_positions;
use crate::rotation::{quat_from_6d, rotation_angle_deg};

#[cfg(feature = "encode")]
pub(super) mod protocol;

/// Running sums of the scores over windows (the protocol's, feature `encode`).
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub(crate) struct Scores {
    sequences: usize,
    frames: usize,
    angle_sq_sum: f64,
    position_sum: f64,
    position_max: f64,
    positions: usize,
    rotation_sum: f64,
    rotations: usize,
}

#[cfg_attr(not(feature = "encode"), allow(dead_code))]
impl Scores {
    /// Adds one window: the true clip (its every frame) and the predicted body features.
    ///
    /// # Panics
    /// If `body` does not hold `window.frames() * layout.body_dims()` values.
    pub(super) fn add_window(&mut self, layout: &BodyLayout, window: &Clip, body: &[f64]) {
        let d = layout.body_dims();
        assert_eq!(body.len(), window.frames() * d, "predicted feature count");
        let (global, truth) = layout.split_clip(window);
        let skeleton = window.skeleton();
        let n = skeleton.len();
        let mut rotations = vec![DQuat::IDENTITY; n];
        let mut translations = vec![DVec3::ZERO; n];
        let mut true_rotations = vec![DQuat::IDENTITY; n];
        let mut true_translations = vec![DVec3::ZERO; n];
        for f in 0..window.frames() {
            let g = &global[f * GLOBAL_DIMS..(f + 1) * GLOBAL_DIMS];
            let (p, t) = (&body[f * d..(f + 1) * d], &truth[f * d..(f + 1) * d]);
            for k in 0..layout.body_joints.len() {
                let a = quat_from_6d(std::array::from_fn(|i| p[6 * k + i]));
                let b = quat_from_6d(std::array::from_fn(|i| t[6 * k + i]));
                let deg = rotation_angle_deg(a, b);
                self.angle_sq_sum += deg.to_radians().powi(2);
                self.rotation_sum += deg;
                self.rotations += 1;
            }
            layout.compose_pose(g, p, skeleton, &mut rotations, &mut translations);
            layout.compose_pose(g, t, skeleton, &mut true_rotations, &mut true_translations);
            let a = world_positions(skeleton, &rotations, &translations);
            let b = world_positions(skeleton, &true_rotations, &true_translations);
            for (p, q) in a.iter().zip(&b) {
                let distance = p.distance(*q);
                self.position_sum += distance;
                self.position_max = self.position_max.max(distance);
            }
            self.positions += n;
            self.frames += 1;
        }
        self.sequences += 1;
    }

    /// Windows scored.
    #[must_use]
    pub(super) fn sequences(&self) -> usize {
        self.sequences
    }

    /// Mean over windows of the summed squared joint angle error (radians squared).
    #[must_use]
    pub(super) fn angle_mse_per_sequence(&self) -> f64 {
        self.angle_sq_sum / self.sequences.max(1) as f64
    }

    /// Mean joint position error (file units).
    #[must_use]
    pub(super) fn mean_position_error(&self) -> f64 {
        self.position_sum / self.positions.max(1) as f64
    }

    /// Largest joint position error of any frame (file units).
    #[must_use]
    pub(super) fn max_position_error(&self) -> f64 {
        self.position_max
    }

    /// Mean joint rotation error (degrees).
    #[must_use]
    pub(super) fn mean_rotation_error_deg(&self) -> f64 {
        self.rotation_sum / self.rotations.max(1) as f64
    }

    /// Adds another set of sums into this one.
    pub(super) fn merge(&mut self, other: &Scores) {
        self.sequences += other.sequences;
        self.frames += other.frames;
        self.angle_sq_sum += other.angle_sq_sum;
        self.position_sum += other.position_sum;
        self.position_max = self.position_max.max(other.position_max);
        self.positions += other.positions;
        self.rotation_sum += other.rotation_sum;
        self.rotations += other.rotations;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clip scored against its own body features scores nothing.
    #[test]
    fn the_truth_scores_zero() {
        use crate::model::PoseModel;
        use crate::timeline::Timeline;
        let model = PoseModel::embedded().unwrap();
        let skeleton = model.layout.skeleton.clone();
        let n = skeleton.len();
        let rotations = vec![glam::DQuat::IDENTITY; 3 * n];
        let translations: Vec<glam::DVec3> = (0..3 * n)
            .map(|i| skeleton.joints()[i % n].offset)
            .collect();
        let clip = Clip::new(
            skeleton,
            Timeline::uniform(0.0, 1.0, 3).unwrap(),
            rotations,
            translations,
        )
        .unwrap();
        let (_, body) = model.layout.split_clip(&clip);
        let mut scores = Scores::default();
        scores.add_window(&model.layout, &clip, &body);
        assert_eq!(scores.angle_mse_per_sequence(), 0.0);
    }
}
