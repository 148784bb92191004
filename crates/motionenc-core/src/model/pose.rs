//! A pose split into its global part and its body: what the pose VAE sees and what it leaves
//! to joint-space curves.
//!
//! The global part of a pose is where the body is and which way it faces: the motion root's
//! translation and its heading (the twist of its rotation about the up axis). Those are not
//! what a pose prior should learn (a walk is the same walk facing north or east), and a
//! linear latent of every joint's rotation reconstructs worse with the root's heading in than
//! out (`docs/results.md`). So the VAE sees the 6D rotation of every animated joint, the root's with its
//! heading removed; the global part becomes four joint-space channels per frame
//! `[tx, ty, tz, heading_radians]` (heading unwrapped over time so curves through it are
//! smooth).
//!
//! ```
//! # use motionenc_core::{Clip, Joint, Skeleton, Timeline, Channel, model::BodyLayout, Axis};
//! # use glam::{DQuat, DVec3};
//! # let ch = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition,
//! #              Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
//! # let skeleton = Skeleton::new(vec![
//! #     Joint { name: "Hips".into(), parent: None, offset: DVec3::ZERO, channels: ch.clone(), end_site: None },
//! #     Joint { name: "Spine".into(), parent: Some(0), offset: DVec3::Y, channels: ch[3..].to_vec(), end_site: Some(DVec3::Y) },
//! # ]).unwrap();
//! # let frames = 3;
//! # let rotations: Vec<DQuat> = (0..frames * 2).map(|i| DQuat::from_rotation_y(0.5 * i as f64) * DQuat::from_rotation_x(0.1 * i as f64)).collect();
//! # let translations: Vec<DVec3> = (0..frames * 2).map(|i| if i % 2 == 0 { DVec3::new(i as f64, 1.0, 0.0) } else { DVec3::Y }).collect();
//! # let clip = Clip::new(skeleton, Timeline::uniform(0.0, 1.0 / 30.0, frames).unwrap(), rotations, translations).unwrap();
//! let layout = BodyLayout::for_clips(&[&clip], Axis::Y).unwrap();
//! let (global, body) = layout.split_clip(&clip);
//! let back = layout.compose_clip(&global, &body, clip.skeleton(), clip.timeline().clone()).unwrap();
//! let (a, b) = (clip.world_positions(), back.world_positions());
//! let worst = a.iter().zip(&b).map(|(p, q)| p.distance(*q)).fold(0.0, f64::max);
//! assert!(worst < 1e-9);
//! ```

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::ModelError;
use crate::clip::{Clip, ClipError};
use crate::rotation::{quat_from_6d, quat_to_6d, rotation_angle_deg, Axis};
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

/// Values per frame of the global part: root translation (3) and heading (1).
pub(crate) const GLOBAL_DIMS: usize = 4;

/// Rotations closer than this to their first value over all clips (degrees) are static.
const STATIC_ROTATION_DEG: f64 = 1e-3;

/// Which joints make up the body features, and the rest of the pose that is not learnt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyLayout {
    /// The skeleton the model was trained on (names and parents are what must match).
    pub skeleton: Skeleton,
    /// The joint whose translation and heading are the global part: the first joint whose
    /// translation moves in the most clips (a `Root` node above the hips is skipped).
    pub root: usize,
    /// The world up axis about which the heading turns.
    pub up: Axis,
    /// Joints whose rotation is a body feature (6 values each), root first.
    pub body_joints: Vec<usize>,
    /// Rotation of every joint that is not a body joint (entries of body joints unused).
    pub rest_rotations: Vec<DQuat>,
}

impl BodyLayout {
    /// The layout of clips that share one skeleton: the root is the first of the joints whose
    /// translation moves in the most clips, the body joints every later joint whose rotation
    /// moves.
    pub fn for_clips(clips: &[&Clip], up: Axis) -> Result<BodyLayout, ModelError> {
        let first = clips.first().ok_or(ModelError::NoClips)?;
        let skeleton = first.skeleton().clone();
        for (index, clip) in clips.iter().enumerate() {
            if !clip.skeleton().same_topology(&skeleton) {
                return Err(ModelError::MixedSkeletons {
                    index,
                    expected: skeleton.describe(),
                    found: clip.skeleton().describe(),
                });
            }
        }
        let n = skeleton.len();
        let rest = first.pose(0);
        let turns = |j: usize| {
            clips.iter().any(|c| {
                (0..c.frames()).any(|f| {
                    rotation_angle_deg(c.rotations(f)[j], rest.rotations[j]) > STATIC_ROTATION_DEG
                })
            })
        };
        // The root moves in the most clips: a node above the hips that carries the body in a
        // few clips only (Bandai dataset-1's `joint_Root`) is not it.
        let travels = |j: usize| {
            clips
                .iter()
                .filter(|c| {
                    (0..c.frames()).any(|f| {
                        c.translations(f)[j].distance(rest.translations[j])
                            > 1e-3 * skeleton.rest_extent().max(1e-9)
                    })
                })
                .count()
        };
        let counts: Vec<usize> = (0..n).map(travels).collect();
        let most = counts.iter().copied().max().unwrap_or(0);
        let root = (0..n).find(|&j| most > 0 && counts[j] == most).unwrap_or(0);
        let body_joints = std::iter::once(root)
            .chain((root + 1..n).filter(|&j| turns(j)))
            .collect();
        Ok(BodyLayout {
            skeleton,
            root,
            up,
            body_joints,
            rest_rotations: rest.rotations,
        })
    }

    /// Values per frame of the body features.
    #[must_use]
    pub fn body_dims(&self) -> usize {
        6 * self.body_joints.len()
    }

    /// Whether a clip's skeleton is the one of the layout (same names and parents).
    #[must_use]
    pub fn matches(&self, skeleton: &Skeleton) -> bool {
        self.skeleton.same_topology(skeleton)
    }

    /// The heading (radians about the up axis) of a root rotation and the rotation without it:
    /// `q = R_up(heading) * rest`.
    #[must_use]
    pub fn split_heading(&self, q: DQuat) -> (f64, DQuat) {
        let axis = self.up.unit();
        let along = DVec3::new(q.x, q.y, q.z).dot(axis);
        let heading = 2.0 * along.atan2(q.w);
        let rest = DQuat::from_axis_angle(axis, -heading) * q;
        (heading, rest)
    }

    /// Global (`frames * GLOBAL_DIMS`) and body (`frames * body_dims`) features of a clip with
    /// the layout's skeleton, frame-major; the heading is unwrapped from frame to frame.
    #[must_use]
    pub fn split_clip(&self, clip: &Clip) -> (Vec<f64>, Vec<f64>) {
        let d = self.body_dims();
        let mut global = vec![0.0; clip.frames() * GLOBAL_DIMS];
        let mut body = vec![0.0; clip.frames() * d];
        let mut previous = 0.0;
        for f in 0..clip.frames() {
            let g = &mut global[f * GLOBAL_DIMS..(f + 1) * GLOBAL_DIMS];
            let heading = self.split_pose(
                clip.rotations(f),
                clip.translations(f),
                g,
                &mut body[f * d..(f + 1) * d],
            );
            // Whole turns are the same heading: keep the one nearest the previous frame's.
            let heading = if f == 0 {
                heading
            } else {
                heading - TAU * ((heading - previous) / TAU).round()
            };
            g[3] = heading;
            previous = heading;
        }
        (global, body)
    }

    /// Writes one pose's global and body features; returns the heading (not unwrapped).
    pub fn split_pose(
        &self,
        rotations: &[DQuat],
        translations: &[DVec3],
        global: &mut [f64],
        body: &mut [f64],
    ) -> f64 {
        let (heading, root_rest) = self.split_heading(rotations[self.root]);
        global[..3].copy_from_slice(&translations[self.root].to_array());
        global[3] = heading;
        for (k, &j) in self.body_joints.iter().enumerate() {
            let q = if j == self.root {
                root_rest
            } else {
                rotations[j]
            };
            body[6 * k..6 * k + 6].copy_from_slice(&quat_to_6d(q));
        }
        heading
    }

    /// Rebuilds one pose on `skeleton` (the layout's topology; its offsets give the bones).
    /// Joints above the root keep their rest rotation and offset.
    pub fn compose_pose(
        &self,
        global: &[f64],
        body: &[f64],
        skeleton: &Skeleton,
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) {
        rotations.copy_from_slice(&self.rest_rotations);
        for (t, joint) in translations.iter_mut().zip(skeleton.joints()) {
            *t = joint.offset;
        }
        for (k, &j) in self.body_joints.iter().enumerate() {
            let v: [f64; 6] = std::array::from_fn(|i| body[6 * k + i]);
            rotations[j] = quat_from_6d(v);
        }
        let heading = DQuat::from_axis_angle(self.up.unit(), global[3]);
        rotations[self.root] = (heading * rotations[self.root]).normalize();
        translations[self.root] = DVec3::new(global[0], global[1], global[2]);
    }

    /// A clip from frame-major global and body features; fails only on non-finite values.
    ///
    /// # Panics
    /// If the feature lengths do not match the timeline.
    pub fn compose_clip(
        &self,
        global: &[f64],
        body: &[f64],
        skeleton: &Skeleton,
        timeline: Timeline,
    ) -> Result<Clip, ClipError> {
        let (frames, n, d) = (timeline.len(), skeleton.len(), self.body_dims());
        assert_eq!(global.len(), frames * GLOBAL_DIMS, "global feature count");
        assert_eq!(body.len(), frames * d, "body feature count");
        let mut rotations = vec![DQuat::IDENTITY; frames * n];
        let mut translations = vec![DVec3::ZERO; frames * n];
        for f in 0..frames {
            self.compose_pose(
                &global[f * GLOBAL_DIMS..(f + 1) * GLOBAL_DIMS],
                &body[f * d..(f + 1) * d],
                skeleton,
                &mut rotations[f * n..(f + 1) * n],
                &mut translations[f * n..(f + 1) * n],
            );
        }
        Clip::new(skeleton.clone(), timeline, rotations, translations)
    }
}
