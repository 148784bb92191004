//! The joint hierarchy of a clip: names, parents, rest offsets and the channel layout each
//! joint had in its source file (so a written file keeps it).
//!
//! Joints are stored parents-first (every parent index is smaller than its child's), which
//! lets forward kinematics run as one pass over the joints.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::rotation::Axis;
#[cfg(test)]
use crate::rotation::EulerOrder;

/// One animated value of a joint, as BVH names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// Parses a BVH channel name (`Xrotation`, ...), case-sensitively as files write them.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Channel> {
        Some(match name {
            "Xposition" => Channel::Xposition,
            "Yposition" => Channel::Yposition,
            "Zposition" => Channel::Zposition,
            "Xrotation" => Channel::Xrotation,
            "Yrotation" => Channel::Yrotation,
            "Zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    /// The BVH name of this channel.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// The axis this channel moves or turns about.
    #[must_use]
    pub fn axis(self) -> Axis {
        match self {
            Channel::Xposition | Channel::Xrotation => Axis::X,
            Channel::Yposition | Channel::Yrotation => Axis::Y,
            Channel::Zposition | Channel::Zrotation => Axis::Z,
        }
    }

    /// Whether this is a rotation channel.
    #[must_use]
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }
}

/// One joint of a [`Skeleton`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Unique within the skeleton.
    pub name: String,
    /// Index of the parent joint; `None` for a root. Always smaller than this joint's index.
    pub parent: Option<usize>,
    /// Rest translation relative to the parent, in file units.
    pub offset: DVec3,
    /// The animated channels in file order (0 to 6 of them).
    pub channels: Vec<Channel>,
    /// Offset of the BVH `End Site` below this joint, if it has one.
    pub end_site: Option<DVec3>,
}

impl Joint {
    /// Whether the joint has position channels (which replace its offset when animated).
    #[must_use]
    pub fn has_position(&self) -> bool {
        self.channels.iter().any(|c| !c.is_rotation())
    }

    /// The axes of the rotation channels in file order.
    #[must_use]
    pub fn rotation_axes(&self) -> Vec<Axis> {
        self.channels
            .iter()
            .filter(|c| c.is_rotation())
            .map(|c| c.axis())
            .collect()
    }

    /// The Euler order of the joint's rotation channels, when it has all three.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn euler_order(&self) -> Option<EulerOrder> {
        match self.rotation_axes()[..] {
            [a, b, c] => EulerOrder::from_axes([a, b, c]),
            _ => None,
        }
    }
}

/// What is wrong with a set of joints.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SkeletonError {
    #[error("skeleton has no joints")]
    Empty,
    #[error("duplicate joint name `{0}`")]
    DuplicateName(String),
    #[error("joint `{name}` has parent index {parent}, which is not an earlier joint")]
    BadParent { name: String, parent: usize },
    #[error("joint `{0}` repeats a channel")]
    RepeatedChannel(String),
}

/// A joint hierarchy, parents first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    joints: Vec<Joint>,
}

impl Skeleton {
    /// A short, readable description for error messages: the joint count and the first
    /// joint names.
    #[must_use]
    pub fn describe(&self) -> String {
        let names: Vec<&str> = self
            .joints
            .iter()
            .take(4)
            .map(|j| j.name.as_str())
            .collect();
        let more = if self.len() > 4 { ", ..." } else { "" };
        format!("{} joints: {}{more}", self.len(), names.join(", "))
    }

    /// Checks the joints (unique names, parents before children, no repeated channel).
    pub fn new(joints: Vec<Joint>) -> Result<Skeleton, SkeletonError> {
        if joints.is_empty() {
            return Err(SkeletonError::Empty);
        }
        let mut names = std::collections::HashSet::with_capacity(joints.len());
        for (i, joint) in joints.iter().enumerate() {
            if !names.insert(joint.name.as_str()) {
                return Err(SkeletonError::DuplicateName(joint.name.clone()));
            }
            if let Some(p) = joint.parent {
                if p >= i {
                    return Err(SkeletonError::BadParent {
                        name: joint.name.clone(),
                        parent: p,
                    });
                }
            }
            for (k, c) in joint.channels.iter().enumerate() {
                if joint.channels[..k].contains(c) {
                    return Err(SkeletonError::RepeatedChannel(joint.name.clone()));
                }
            }
        }
        Ok(Skeleton { joints })
    }

    /// The joints, parents first.
    #[must_use]
    #[inline]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of joints.
    #[must_use]
    #[inline]
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: a skeleton has at least one joint.
    #[must_use]
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Index of the joint called `name`.
    #[must_use]
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Total number of animated channels (the width of a BVH motion row).
    #[must_use]
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Whether two skeletons have the same joint names and parents (the topology a model
    /// was trained on), whatever their offsets and channel layouts.
    #[must_use]
    pub fn same_topology(&self, other: &Skeleton) -> bool {
        self.len() == other.len()
            && self
                .joints
                .iter()
                .zip(&other.joints)
                .all(|(a, b)| a.name == b.name && a.parent == b.parent)
    }

    /// The first joint that moves: the root, or the joint below a static root above the hips.
    ///
    /// Exporters often put a fixed `Root` node above the hips; what carries the motion's global
    /// translation and heading is the first joint with position channels.
    #[must_use]
    pub fn motion_root(&self) -> usize {
        self.joints
            .iter()
            .position(|j| j.has_position())
            .unwrap_or(0)
    }

    /// The largest distance of any rest joint from the origin, a scale for tolerances.
    #[must_use]
    pub fn rest_extent(&self) -> f64 {
        let mut world = vec![DVec3::ZERO; self.len()];
        let mut extent: f64 = 0.0;
        for (i, j) in self.joints.iter().enumerate() {
            world[i] = j.parent.map_or(DVec3::ZERO, |p| world[p]) + j.offset;
            extent = extent.max(world[i].length());
        }
        extent
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(name: &str, parent: Option<usize>) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset: DVec3::X,
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: None,
        }
    }

    #[test]
    fn rejects_duplicates_and_bad_parents() {
        assert_eq!(Skeleton::new(vec![]), Err(SkeletonError::Empty));
        let dup = Skeleton::new(vec![joint("a", None), joint("a", Some(0))]);
        assert_eq!(dup, Err(SkeletonError::DuplicateName("a".into())));
        let bad = Skeleton::new(vec![joint("a", Some(0))]);
        assert!(matches!(bad, Err(SkeletonError::BadParent { .. })));
        let s = Skeleton::new(vec![joint("a", None), joint("b", Some(0))]).unwrap();
        assert_eq!(s.find("b"), Some(1));
        assert_eq!(s.joints()[0].euler_order(), Some(EulerOrder::ZXY));
        assert_eq!(s.channel_count(), 6);
    }
}
