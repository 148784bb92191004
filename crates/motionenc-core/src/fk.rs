//! Forward kinematics: world positions (and orientations) of every joint from local
//! rotations and translations, in one parents-first pass ([`Skeleton::world_positions`],
//! [`Skeleton::world_transforms`], [`Clip::world_positions`]), and the distance between two
//! such poses ([`position_error`]).
//!
//! `world[j] = world[parent] * (translation[j], rotation[j])`: a joint's translation is in its
//! parent's frame, and its rotation turns its children.

use glam::{DQuat, DVec3};

use crate::clip::Clip;
use crate::skeleton::Skeleton;

/// World orientation and position of every joint of one pose, written into `orient` and `pos`
/// (each of the skeleton's length). No allocation.
pub(crate) fn world_transforms(
    skeleton: &Skeleton,
    rotations: &[DQuat],
    translations: &[DVec3],
    orient: &mut [DQuat],
    pos: &mut [DVec3],
) {
    for (j, joint) in skeleton.joints().iter().enumerate() {
        match joint.parent {
            None => {
                orient[j] = rotations[j];
                pos[j] = translations[j];
            }
            Some(p) => {
                pos[j] = pos[p] + orient[p] * translations[j];
                orient[j] = orient[p] * rotations[j];
            }
        }
    }
}

/// World positions of every joint of one pose.
#[must_use]
pub(crate) fn world_positions(
    skeleton: &Skeleton,
    rotations: &[DQuat],
    translations: &[DVec3],
) -> Vec<DVec3> {
    let mut orient = vec![DQuat::IDENTITY; skeleton.len()];
    let mut pos = vec![DVec3::ZERO; skeleton.len()];
    world_transforms(skeleton, rotations, translations, &mut orient, &mut pos);
    pos
}

/// World positions of every joint in every frame, frame-major.
#[must_use]
pub(crate) fn clip_world_positions(clip: &Clip) -> Vec<DVec3> {
    let skeleton = clip.skeleton();
    let n = skeleton.len();
    let mut orient = vec![DQuat::IDENTITY; n];
    let mut out = vec![DVec3::ZERO; n * clip.frames()];
    for f in 0..clip.frames() {
        world_transforms(
            skeleton,
            clip.rotations(f),
            clip.translations(f),
            &mut orient,
            &mut out[f * n..(f + 1) * n],
        );
    }
    out
}

impl Skeleton {
    /// World orientation and position of every joint of one pose, written into `orient` and
    /// `pos` (each of the skeleton's length). No allocation.
    pub fn world_transforms(
        &self,
        rotations: &[DQuat],
        translations: &[DVec3],
        orient: &mut [DQuat],
        pos: &mut [DVec3],
    ) {
        world_transforms(self, rotations, translations, orient, pos);
    }

    /// World positions of every joint of one pose.
    #[must_use]
    pub fn world_positions(&self, rotations: &[DQuat], translations: &[DVec3]) -> Vec<DVec3> {
        world_positions(self, rotations, translations)
    }
}

impl Clip {
    /// World positions of every joint in every frame, frame-major.
    #[must_use]
    pub fn world_positions(&self) -> Vec<DVec3> {
        clip_world_positions(self)
    }
}

/// Mean and maximum distance between corresponding joints of two equally long position lists.
#[must_use]
#[cfg_attr(not(feature = "model"), allow(dead_code))] // the model and the metric use it
pub(crate) fn position_error(a: &[DVec3], b: &[DVec3]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for (p, q) in a.iter().zip(b) {
        let d = p.distance(*q);
        sum += d;
        max = max.max(d);
    }
    (sum / a.len().max(1) as f64, max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Channel, Joint};

    #[test]
    fn two_bone_arm() {
        let joint = |name: &str, parent, offset| Joint {
            name: String::from(name),
            parent,
            offset,
            channels: vec![Channel::Zrotation],
            end_site: None,
        };
        let s = Skeleton::new(vec![
            joint("shoulder", None, DVec3::ZERO),
            joint("elbow", Some(0), DVec3::X),
            joint("hand", Some(1), DVec3::X),
        ])
        .unwrap();
        let quarter = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let rot = [quarter, quarter, DQuat::IDENTITY];
        let tr = [DVec3::ZERO, DVec3::X, DVec3::X];
        let p = world_positions(&s, &rot, &tr);
        assert!((p[1] - DVec3::Y).length() < 1e-12);
        assert!((p[2] - DVec3::new(-1.0, 1.0, 0.0)).length() < 1e-12);
    }
}
