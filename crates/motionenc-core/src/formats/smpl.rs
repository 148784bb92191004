//! The SMPL / SMPL-H kinematic tree with a built-in neutral rest skeleton, so that motion
//! stored as SMPL pose parameters (AMASS `.npz`) can be animated, fitted and exported without
//! the licensed body model.
//!
//! SMPL poses are per-joint axis-angle rotations in the parent's frame, applied about the
//! joint's rest location: exactly the convention of
//! [`Skeleton::world_positions`](crate::Skeleton::world_positions) with each joint's offset
//! being its rest location minus its parent's. The body model itself only adds the mesh and
//! the shape-dependent (`betas`) joint locations; without it, joint positions come from a
//! rest skeleton:
//!
//! - **Body (joints 0-23)**: the joint locations of the SMPL *neutral* template (the model's
//!   joint regressor applied to its mean shape, as widely published in open-source SMPL
//!   skeleton code), taken relative to the parent and rounded to 1 mm. Y is up, the body
//!   faces +Z, its left is +X, metres. Shape (`betas`) is ignored: every subject gets this
//!   body, which is what the motion is fitted on anyway.
//! - **Fingers (SMPL-H joints 22-51)**: a schematic adult hand (finger segment lengths of
//!   typical phalanges, knuckles spread across the palm, thumb forward), because the MANO
//!   hand template is licensed too. Good for visualising and fitting, not for hand contact.
//!
//! A user who has the true rest pose (e.g. exported from the body model) supplies it as a
//! BVH file whose joints carry the SMPL names; [`SmplLayout::skeleton_from`] takes its offsets.
//!
//! ```
//! use motionenc_core::formats::smpl::SmplLayout;
//!
//! let layout = SmplLayout::from_pose_width(156).unwrap();
//! assert_eq!(layout, SmplLayout::SmplH);
//! let skeleton = layout.rest_skeleton();
//! assert_eq!(skeleton.len(), 52);
//! assert_eq!(skeleton.joints()[20].name, "left_wrist");
//! assert_eq!(skeleton.joints()[20].parent, Some(18));
//! ```

use glam::DVec3;

use crate::formats::npz::NpzError;
use crate::skeleton::{Channel, Joint, Skeleton};

/// Which SMPL-family joint set a pose array holds, told by its width (3 numbers per joint).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SmplLayout {
    /// The 22 body joints (66 numbers), as many AMASS subsets and HumanML3D keep them.
    Body,
    /// SMPL: 24 joints (72 numbers), the body plus one joint per hand.
    Smpl,
    /// SMPL-H: 52 joints (156 numbers), the body plus 15 finger joints per hand (AMASS).
    SmplH,
}

/// One joint of the built-in tree: name, parent index, offset from the parent in metres.
struct RestJoint(&'static str, Option<usize>, [f64; 3]);

/// The 22 body joints shared by every layout.
const BODY: [RestJoint; 22] = [
    RestJoint("pelvis", None, [-0.002, -0.223, 0.028]),
    RestJoint("left_hip", Some(0), [0.070, -0.091, -0.007]),
    RestJoint("right_hip", Some(0), [-0.068, -0.091, -0.004]),
    RestJoint("spine1", Some(0), [-0.003, 0.109, -0.027]),
    RestJoint("left_knee", Some(1), [0.034, -0.375, -0.004]),
    RestJoint("right_knee", Some(2), [-0.038, -0.383, -0.009]),
    RestJoint("spine2", Some(3), [0.005, 0.135, 0.001]),
    RestJoint("left_ankle", Some(4), [-0.014, -0.398, -0.044]),
    RestJoint("right_ankle", Some(5), [0.016, -0.398, -0.042]),
    RestJoint("spine3", Some(6), [0.001, 0.053, 0.025]),
    RestJoint("left_foot", Some(7), [0.026, -0.056, 0.119]),
    RestJoint("right_foot", Some(8), [-0.025, -0.048, 0.123]),
    RestJoint("neck", Some(9), [-0.003, 0.214, -0.043]),
    RestJoint("left_collar", Some(9), [0.079, 0.122, -0.034]),
    RestJoint("right_collar", Some(9), [-0.082, 0.119, -0.039]),
    RestJoint("head", Some(12), [0.005, 0.065, 0.051]),
    RestJoint("left_shoulder", Some(13), [0.091, 0.030, -0.009]),
    RestJoint("right_shoulder", Some(14), [-0.096, 0.033, -0.009]),
    RestJoint("left_elbow", Some(16), [0.260, -0.013, -0.027]),
    RestJoint("right_elbow", Some(17), [-0.254, -0.013, -0.021]),
    RestJoint("left_wrist", Some(18), [0.249, 0.009, -0.001]),
    RestJoint("right_wrist", Some(19), [-0.255, 0.008, -0.006]),
];

/// SMPL's two hand joints (indices 22, 23).
const SMPL_HANDS: [RestJoint; 2] = [
    RestJoint("left_hand", Some(20), [0.084, -0.008, -0.015]),
    RestJoint("right_hand", Some(21), [-0.085, -0.006, -0.010]),
];

/// The fingers of the left hand in SMPL-H order (index, middle, pinky, ring, thumb; three
/// segments each), as offsets from the wrist (first segment) or the previous segment, for the
/// T-pose: fingers along +X, palm down, thumb forward (+Z). The right hand mirrors X.
const LEFT_FINGERS: [(&str, [[f64; 3]; 3]); 5] = [
    (
        "index",
        [
            [0.088, 0.004, 0.026],
            [0.035, -0.002, 0.0],
            [0.024, -0.002, 0.0],
        ],
    ),
    (
        "middle",
        [
            [0.094, 0.005, 0.004],
            [0.036, -0.002, 0.0],
            [0.026, -0.002, 0.0],
        ],
    ),
    (
        "pinky",
        [
            [0.076, -0.002, -0.038],
            [0.022, -0.002, -0.004],
            [0.018, -0.002, -0.002],
        ],
    ),
    (
        "ring",
        [
            [0.088, 0.002, -0.018],
            [0.033, -0.002, -0.002],
            [0.024, -0.002, 0.0],
        ],
    ),
    (
        "thumb",
        [
            [0.028, -0.012, 0.030],
            [0.030, -0.004, 0.020],
            [0.026, -0.004, 0.010],
        ],
    ),
];

impl SmplLayout {
    /// The layout of a pose array with `width` numbers per frame (66, 72 or 156).
    #[must_use]
    pub fn from_pose_width(width: usize) -> Option<SmplLayout> {
        match width {
            66 => Some(SmplLayout::Body),
            72 => Some(SmplLayout::Smpl),
            156 => Some(SmplLayout::SmplH),
            _ => None,
        }
    }

    /// The layout whose joint names and parents `skeleton` has, if any.
    #[must_use]
    pub fn of_skeleton(skeleton: &Skeleton) -> Option<SmplLayout> {
        [SmplLayout::Body, SmplLayout::Smpl, SmplLayout::SmplH]
            .into_iter()
            .find(|layout| layout.rest_skeleton().same_topology(skeleton))
    }

    /// Number of joints.
    #[must_use]
    pub fn joints(self) -> usize {
        match self {
            SmplLayout::Body => 22,
            SmplLayout::Smpl => 24,
            SmplLayout::SmplH => 52,
        }
    }

    /// Numbers per frame of the pose array (three per joint).
    #[must_use]
    pub fn pose_width(self) -> usize {
        3 * self.joints()
    }

    /// Joint names, parents and built-in rest offsets, in SMPL order.
    fn rest_joints(self) -> Vec<(String, Option<usize>, DVec3)> {
        let mut joints: Vec<(String, Option<usize>, DVec3)> = BODY
            .iter()
            .map(|RestJoint(name, parent, o)| (name.to_string(), *parent, DVec3::from(*o)))
            .collect();
        match self {
            SmplLayout::Body => {}
            SmplLayout::Smpl => joints.extend(
                SMPL_HANDS
                    .iter()
                    .map(|RestJoint(name, parent, o)| (name.to_string(), *parent, DVec3::from(*o))),
            ),
            SmplLayout::SmplH => {
                for (side, wrist, mirror) in [("left", 20, 1.0), ("right", 21, -1.0)] {
                    for (finger, segments) in LEFT_FINGERS {
                        for (k, o) in segments.iter().enumerate() {
                            let parent = if k == 0 { wrist } else { joints.len() - 1 };
                            let offset = DVec3::new(mirror * o[0], o[1], o[2]);
                            joints.push((
                                format!("{side}_{finger}{}", k + 1),
                                Some(parent),
                                offset,
                            ));
                        }
                    }
                }
            }
        }
        joints
    }

    /// The built-in neutral rest skeleton (see the module doc for where the numbers come from).
    /// The root (pelvis) has position channels, every joint three rotation channels.
    #[must_use]
    pub fn rest_skeleton(self) -> Skeleton {
        let joints = self.rest_joints();
        let has_child: Vec<bool> = (0..joints.len())
            .map(|i| joints.iter().any(|j| j.1 == Some(i)))
            .collect();
        let joints = joints
            .into_iter()
            .zip(has_child)
            .map(|((name, parent, offset), has_child)| smpl_joint(name, parent, offset, has_child))
            .collect();
        Skeleton::new(joints).expect("the built-in SMPL tree is a valid skeleton")
    }

    /// A skeleton in this layout's joint order whose offsets come from `rest`, a user's rest
    /// pose (e.g. read from a BVH file) whose joints carry SMPL names; joints `rest` has
    /// beyond these are ignored. Offsets are taken as they are, so `rest` should be in metres
    /// like AMASS translations.
    pub fn skeleton_from(self, rest: &Skeleton) -> Result<Skeleton, NpzError> {
        let built_in = self.rest_skeleton();
        let mut joints = Vec::with_capacity(built_in.len());
        for joint in built_in.joints() {
            let name = joint.name.as_str();
            let theirs = rest
                .find(name)
                .map(|i| &rest.joints()[i])
                .ok_or_else(|| NpzError::MissingJoint(name.to_string()))?;
            let expected = joint.parent.map(|p| built_in.joints()[p].name.as_str());
            let got = theirs.parent.map(|p| rest.joints()[p].name.as_str());
            // The root may sit below a static node in the user's file.
            if expected.is_some() && expected != got {
                return Err(NpzError::WrongParent {
                    joint: name.to_string(),
                    expected: expected.unwrap_or_default().to_string(),
                    got: got.unwrap_or("nothing (it is a root)").to_string(),
                });
            }
            joints.push(Joint {
                offset: theirs.offset,
                end_site: theirs.end_site.or(joint.end_site),
                ..joint.clone()
            });
        }
        Ok(Skeleton::new(joints).expect("same tree as the built-in skeleton"))
    }
}

/// A joint of the built-in skeleton: BVH-style channels (root: position + rotation, others:
/// rotation, ZXY as most BVH exporters write) and, for a leaf, an end site continuing the bone
/// by half its length so exported bones are visible.
fn smpl_joint(name: String, parent: Option<usize>, offset: DVec3, has_child: bool) -> Joint {
    let rotation = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let channels = if parent.is_none() {
        [Channel::Xposition, Channel::Yposition, Channel::Zposition]
            .into_iter()
            .chain(rotation)
            .collect()
    } else {
        rotation.to_vec()
    };
    Joint {
        name,
        parent,
        offset,
        channels,
        end_site: (!has_child).then_some(offset * 0.5),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fk::world_positions;
    use crate::rotation::quat_from_axis_angle;
    use glam::DQuat;

    fn rest_world(skeleton: &Skeleton, joint: &str) -> DVec3 {
        let n = skeleton.len();
        let translations: Vec<DVec3> = skeleton.joints().iter().map(|j| j.offset).collect();
        world_positions(skeleton, &vec![DQuat::IDENTITY; n], &translations)
            [skeleton.find(joint).unwrap()]
    }

    #[test]
    fn layouts_have_the_published_trees() {
        for layout in [SmplLayout::Body, SmplLayout::Smpl, SmplLayout::SmplH] {
            let s = layout.rest_skeleton();
            assert_eq!(s.len(), layout.joints());
            assert_eq!(
                SmplLayout::from_pose_width(layout.pose_width()),
                Some(layout)
            );
            assert_eq!(SmplLayout::of_skeleton(&s), Some(layout));
        }
        // The SMPL-H parent table (kintree) as the model ships it.
        let parents: Vec<i32> = SmplLayout::SmplH
            .rest_skeleton()
            .joints()
            .iter()
            .map(|j| j.parent.map_or(-1, |p| p as i32))
            .collect();
        let expected = [
            -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 22, 23,
            20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 21, 37, 38, 21, 40, 41, 21, 43, 44, 21,
            46, 47, 21, 49, 50,
        ];
        assert_eq!(parents, expected);
        let s = SmplLayout::SmplH.rest_skeleton();
        assert_eq!(s.joints()[37].name, "right_index1");
        assert_eq!(s.joints()[51].name, "right_thumb3");
    }

    #[test]
    fn rest_body_has_human_proportions() {
        let s = SmplLayout::Smpl.rest_skeleton();
        // Pelvis 0.22 m below the template origin, the head joint (at the base of the skull)
        // 0.58 m above the pelvis, wrists 1.37 m apart in the T-pose, ankles 0.86 m below
        // the pelvis.
        let head = rest_world(&s, "head");
        let left = rest_world(&s, "left_wrist");
        let right = rest_world(&s, "right_wrist");
        let foot = rest_world(&s, "left_ankle");
        assert!((head.y - 0.353).abs() < 0.005, "{head}");
        assert!((left.x - right.x - 1.366).abs() < 0.005, "{left} {right}");
        assert!((foot.y - -1.087).abs() < 0.005, "{foot}");
        // Mirror symmetry of the body within 1 cm.
        for (l, r) in [("left_knee", "right_knee"), ("left_wrist", "right_wrist")] {
            let (l, r) = (rest_world(&s, l), rest_world(&s, r));
            assert!(
                (l.x + r.x).abs() < 0.01 && (l.y - r.y).abs() < 0.01,
                "{l} {r}"
            );
        }
    }

    /// The axis-angle convention: bending the left elbow 90 degrees about -Y (a rotation
    /// vector (0, -pi/2, 0) in the upper arm's frame, which is the world frame in the T-pose)
    /// turns the forearm from pointing left (+X) to pointing forward (+Z). By hand: Ry(-90)
    /// maps (x, y, z) to (-z, y, x), so the wrist moves from elbow + (0.249, 0.009, -0.001) to
    /// elbow + (0.001, 0.009, 0.249).
    #[test]
    fn elbow_bend_puts_the_wrist_where_computed_by_hand() {
        let s = SmplLayout::SmplH.rest_skeleton();
        let n = s.len();
        let mut rotations = vec![DQuat::IDENTITY; n];
        let elbow = s.find("left_elbow").unwrap();
        rotations[elbow] = quat_from_axis_angle(DVec3::new(0.0, -std::f64::consts::FRAC_PI_2, 0.0));
        let translations: Vec<DVec3> = s.joints().iter().map(|j| j.offset).collect();
        let world = world_positions(&s, &rotations, &translations);
        // Elbow in the rest pose, the sum of offsets pelvis -> spine1 -> spine2 -> spine3 ->
        // left_collar -> left_shoulder -> left_elbow.
        let elbow_by_hand = DVec3::new(
            -0.002 - 0.003 + 0.005 + 0.001 + 0.079 + 0.091 + 0.260,
            -0.223 + 0.109 + 0.135 + 0.053 + 0.122 + 0.030 - 0.013,
            0.028 - 0.027 + 0.001 + 0.025 - 0.034 - 0.009 - 0.027,
        );
        assert!(world[elbow].distance(elbow_by_hand) < 1e-12);
        let wrist = world[s.find("left_wrist").unwrap()];
        let wrist_by_hand = elbow_by_hand + DVec3::new(0.001, 0.009, 0.249);
        assert!(
            wrist.distance(wrist_by_hand) < 1e-12,
            "{wrist} vs {wrist_by_hand}"
        );
        // The fingers follow the hand: the middle fingertip is now in front of the elbow.
        let tip = world[s.find("left_middle3").unwrap()];
        assert!(tip.z - world[elbow].z > 0.35, "{tip}");
        assert!((tip.x - world[elbow].x).abs() < 0.02, "{tip}");
    }

    #[test]
    fn user_skeleton_must_name_the_smpl_joints() {
        let built_in = SmplLayout::Body.rest_skeleton();
        // A scaled copy is accepted and its offsets used.
        let scaled: Vec<Joint> = built_in
            .joints()
            .iter()
            .map(|j| Joint {
                offset: j.offset * 1.1,
                ..j.clone()
            })
            .collect();
        let scaled = Skeleton::new(scaled).unwrap();
        let s = SmplLayout::Body.skeleton_from(&scaled).unwrap();
        assert_eq!(s.joints()[4].offset, built_in.joints()[4].offset * 1.1);
        // A Bandai-style skeleton is refused with the first missing name.
        let mut renamed = built_in.joints().to_vec();
        renamed[7].name = "LeftAnkle".into();
        let err = SmplLayout::Body
            .skeleton_from(&Skeleton::new(renamed).unwrap())
            .unwrap_err();
        assert!(matches!(err, NpzError::MissingJoint(j) if j == "left_ankle"));
        // A joint under the wrong parent is named.
        let mut moved = built_in.joints().to_vec();
        moved[15].parent = Some(9);
        let err = SmplLayout::Body
            .skeleton_from(&Skeleton::new(moved).unwrap())
            .unwrap_err();
        assert!(
            err.to_string().contains("`head` hangs below `spine3`"),
            "{err}"
        );
        // The SMPL hands are needed for the 24-joint layout.
        assert!(matches!(
            SmplLayout::Smpl.skeleton_from(&built_in),
            Err(NpzError::MissingJoint(j)) if j == "left_hand"
        ));
    }
}
