//! Clip <-> per-frame feature vectors: the trajectory `z(t)` that curves are fitted to in
//! joint space.
//!
//! Each animated joint contributes its rotation as 6D (continuous, so curves through it are
//! smooth) and each joint whose translation moves contributes that translation divided by the
//! skeleton's size (so centimetre and metre files weigh rotations and translations alike).
//! Joints that do not move in the clip are not fitted at all: their rotation and translation
//! are kept once, in a static [`Pose`]. Decoding renormalises each 6D rotation (Gram-Schmidt).
//!
//! ```
//! # #[cfg(feature = "bvh")] { // the example reads its clip from BVH text
//! # use motionenc_core::{features::FeatureLayout, formats::bvh};
//! let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
//!     JOINT Knee\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\n\
//!     MOTION\nFrames: 3\nFrame Time: 0.0333333\n0 90 0 0 0 0 10 0 0\n1 90 0 5 0 0 20 0 0\n2 91 0 10 0 0 30 0 0\n";
//! let clip = bvh::parse(text, None).unwrap();
//! let layout = FeatureLayout::for_clip(&clip);
//! let z = layout.encode_clip(&clip);                 // [frames * dims]
//! let back = layout.decode_clip(&z, clip.timeline().clone()).unwrap();
//! let (a, b) = (clip.world_positions(), back.world_positions());
//! let worst = a.iter().zip(&b).map(|(p, q)| p.distance(*q)).fold(0.0, f64::max);
//! assert!(worst < 1e-9);
//! # }
//! ```

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::clip::{Clip, ClipError, Pose};
use crate::rotation::{quat_from_6d, quat_to_6d, rotation_angle_deg};
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

/// Rotations closer than this to the first frame's (degrees) count as static.
const STATIC_ROTATION_DEG: f64 = 1e-6;
/// Translations closer than this to the first frame's (fraction of skeleton size) count as
/// static.
const STATIC_TRANSLATION: f64 = 1e-9;

/// Which joints' rotations and translations make up a feature vector, and what the others are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureLayout {
    /// The skeleton the layout belongs to.
    pub skeleton: Skeleton,
    /// Joints whose rotation is a feature (6 dims each), in order.
    pub rotation_joints: Vec<usize>,
    /// Joints whose translation is a feature (3 dims each, divided by `scale`), in order.
    pub translation_joints: Vec<usize>,
    /// File units per feature unit of translation.
    pub scale: f64,
    /// The pose of the joints that are not features (entries of feature joints are ignored).
    pub static_pose: Pose,
}

impl FeatureLayout {
    /// The layout of a clip: every joint that moves in it, and its first frame as the static
    /// pose of the rest.
    #[must_use]
    pub fn for_clip(clip: &Clip) -> FeatureLayout {
        let skeleton = clip.skeleton();
        let scale = skeleton.rest_extent().max(1e-12);
        let first = clip.pose(0);
        let mut rotation_joints = Vec::new();
        let mut translation_joints = Vec::new();
        for j in 0..skeleton.len() {
            let rot_moves = (1..clip.frames()).any(|f| {
                rotation_angle_deg(clip.rotations(f)[j], first.rotations[j]) > STATIC_ROTATION_DEG
            });
            let tr_moves = (1..clip.frames()).any(|f| {
                clip.translations(f)[j].distance(first.translations[j]) > STATIC_TRANSLATION * scale
            });
            if rot_moves {
                rotation_joints.push(j);
            }
            if tr_moves {
                translation_joints.push(j);
            }
        }
        FeatureLayout {
            skeleton: skeleton.clone(),
            rotation_joints,
            translation_joints,
            scale,
            static_pose: first,
        }
    }

    /// Number of values per frame.
    #[must_use]
    pub fn dims(&self) -> usize {
        6 * self.rotation_joints.len() + 3 * self.translation_joints.len()
    }

    /// Writes the features of one pose into `out` (of length [`dims`](Self::dims)).
    pub fn encode_pose(&self, rotations: &[DQuat], translations: &[DVec3], out: &mut [f64]) {
        let mut k = 0;
        for &j in &self.rotation_joints {
            out[k..k + 6].copy_from_slice(&quat_to_6d(rotations[j]));
            k += 6;
        }
        for &j in &self.translation_joints {
            let t = translations[j] / self.scale;
            out[k..k + 3].copy_from_slice(&t.to_array());
            k += 3;
        }
    }

    /// Rebuilds a pose from its features.
    #[must_use]
    pub fn decode_pose(&self, features: &[f64]) -> Pose {
        let mut pose = self.static_pose.clone();
        self.decode_features_into(features, &mut pose.rotations, &mut pose.translations);
        pose
    }

    /// Writes the pose of `features` into `rotations` and `translations` (one per joint of
    /// the skeleton), without allocating.
    pub fn decode_pose_into(
        &self,
        features: &[f64],
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) {
        rotations.copy_from_slice(&self.static_pose.rotations);
        translations.copy_from_slice(&self.static_pose.translations);
        self.decode_features_into(features, rotations, translations);
    }

    /// Writes the joints that are features (only those) from `features`.
    pub fn decode_features_into(
        &self,
        features: &[f64],
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) {
        let mut k = 0;
        for &j in &self.rotation_joints {
            let v: [f64; 6] = std::array::from_fn(|i| features[k + i]);
            rotations[j] = quat_from_6d(v);
            k += 6;
        }
        for &j in &self.translation_joints {
            translations[j] =
                DVec3::new(features[k], features[k + 1], features[k + 2]) * self.scale;
            k += 3;
        }
    }

    /// The features of every frame, frame-major (`frames * dims` values).
    #[must_use]
    pub fn encode_clip(&self, clip: &Clip) -> Vec<f64> {
        let d = self.dims();
        let mut z = vec![0.0; clip.frames() * d];
        for f in 0..clip.frames() {
            self.encode_pose(
                clip.rotations(f),
                clip.translations(f),
                &mut z[f * d..(f + 1) * d],
            );
        }
        z
    }

    /// A clip from frame-major features at the times of `timeline`; fails only on
    /// non-finite features.
    ///
    /// # Panics
    /// If `features` does not hold `timeline.len() * dims` values.
    pub fn decode_clip(&self, features: &[f64], timeline: Timeline) -> Result<Clip, ClipError> {
        let d = self.dims();
        assert_eq!(features.len(), timeline.len() * d, "feature count");
        let mut rotations = Vec::with_capacity(timeline.len() * self.skeleton.len());
        let mut translations = Vec::with_capacity(rotations.capacity());
        for f in 0..timeline.len() {
            let pose = if d == 0 {
                self.decode_pose(&[])
            } else {
                self.decode_pose(&features[f * d..(f + 1) * d])
            };
            rotations.extend(pose.rotations);
            translations.extend(pose.translations);
        }
        Clip::new(self.skeleton.clone(), timeline, rotations, translations)
    }
}
