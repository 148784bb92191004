//! The shell error: how far a decoded clip is from its original, as ACL measures it.
//!
//! For every frame and joint, forward kinematics gives the joint's world transform (position
//! channels replace the offset); two virtual vertices sit at the shell distance along the
//! joint's local X and Y axes. The error is the largest distance between a vertex (or the
//! joint itself) of the original and the same point of the decoded clip, over every frame
//! and joint. It catches position errors and rotation errors about every axis, also at end
//! joints, which a joint-position error misses.
//!
//! ```
//! use motionenc_core::metric::compare;
//! use motionenc_core::{Channel, Clip, Joint, Skeleton, Timeline};
//! use glam::{DQuat, DVec3};
//!
//! let joint = Joint { name: "Hips".into(), parent: None, offset: DVec3::ZERO,
//!                     channels: vec![Channel::Zrotation], end_site: None };
//! let skeleton = Skeleton::new(vec![joint]).unwrap();
//! let clip = |angle: f64| Clip::new(skeleton.clone(), Timeline::uniform(0.0, 1.0, 1).unwrap(),
//!                                   vec![DQuat::from_rotation_z(angle)], vec![DVec3::ZERO]).unwrap();
//! // A turn of 0.01 rad moves the vertex 3 units (here cm) from the joint by about 0.03.
//! let error = compare(&clip(0.0), &clip(0.01), 3.0, Some(1.0)).unwrap().errors;
//! assert!((error.max_shell_error_cm - 0.03).abs() < 1e-4);
//! ```

use glam::{DQuat, DVec3};
use serde::Serialize;
use thiserror::Error;

use crate::clip::Clip;
use crate::fk;
use crate::rotation::rotation_angle_deg;

/// Joint-position and local-rotation errors of a decoding, over every joint (root included)
/// and frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct JointErrors {
    /// Mean and largest world-position distance, in file units.
    pub mean_position: f64,
    pub max_position: f64,
    /// Mean and largest angle between the original and decoded local rotations, in degrees.
    pub mean_rotation_deg: f64,
    pub max_rotation_deg: f64,
}

/// The [`JointErrors`] of `decoded` against `original` (the same skeleton and frames).
#[must_use]
pub(crate) fn joint_errors(original: &Clip, decoded: &Clip) -> JointErrors {
    let (mean_position, max_position) = fk::position_error(
        &fk::clip_world_positions(original),
        &fk::clip_world_positions(decoded),
    );
    let (mut sum, mut max_rotation_deg) = (0.0, 0.0_f64);
    for (a, b) in original.all_rotations().iter().zip(decoded.all_rotations()) {
        let angle = rotation_angle_deg(*a, *b);
        sum += angle;
        max_rotation_deg = max_rotation_deg.max(angle);
    }
    JointErrors {
        mean_position,
        max_position,
        mean_rotation_deg: sum / original.all_rotations().len().max(1) as f64,
        max_rotation_deg,
    }
}

/// The original clip's joints and shell vertices, computed once and compared with any number
/// of decodings.
#[derive(Clone, Debug)]
pub(crate) struct ShellReference {
    joints: usize,
    shell: f64,
    /// Per frame and joint: the joint, its X vertex, its Y vertex.
    points: Vec<[DVec3; 3]>,
}

/// The errors of one decoding, in file units.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ShellErrors {
    /// The largest shell-vertex (or joint) distance over frames and joints.
    pub max_shell: f64,
    /// The same per joint.
    pub joint_max_shell: Vec<f64>,
    /// Mean and largest joint-position distance.
    pub mean_joint: f64,
    pub max_joint: f64,
}

impl ShellErrors {
    /// The errors in centimetres, at `cm` centimetres per file unit.
    #[must_use]
    pub(crate) fn in_cm(&self, cm: f64) -> ErrorsCm {
        ErrorsCm {
            max_shell_error_cm: self.max_shell * cm,
            mean_joint_error_cm: self.mean_joint * cm,
            max_joint_error_cm: self.max_joint * cm,
        }
    }
}

/// The errors of one decoding in centimetres, as every report states them: an encoding's
/// (`encode::Report`) and a comparison's ([`Comparison`]) alike.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorsCm {
    /// The largest shell-vertex (or joint) distance over every frame and joint.
    pub max_shell_error_cm: f64,
    /// Mean and largest joint-position distance over every frame and joint.
    pub mean_joint_error_cm: f64,
    pub max_joint_error_cm: f64,
}

/// One clip measured against another of the same skeleton and frames (`motionenc compare`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Comparison {
    pub frames: usize,
    pub joints: usize,
    /// Centimetres per file unit the errors were converted with.
    pub cm_per_unit: f64,
    /// Distance of the shell's virtual vertices from each joint.
    pub shell_cm: f64,
    #[serde(flatten)]
    pub errors: ErrorsCm,
}

/// Why two clips cannot be compared.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CompareError {
    #[error("different skeletons")]
    Skeletons,
    #[error(transparent)]
    Timeline(#[from] crate::timeline::TimelineError),
}

/// `decoded` measured against `original` with shell vertices `shell_cm` from each joint, at
/// `cm_per_unit` centimetres per file unit (guessed from the skeleton when `None`, see
/// [`Skeleton::cm_per_unit`](crate::Skeleton::cm_per_unit)). The clips must share their skeleton's hierarchy. Frame for
/// frame when both have as many; a clip with other frames (a file resampled by a tool such as
/// gltfpack) is measured where the original has frames, from its own start, by slerp between
/// its frames as a player interpolates it.
pub fn compare(
    original: &Clip,
    decoded: &Clip,
    shell_cm: f64,
    cm_per_unit: Option<f64>,
) -> Result<Comparison, CompareError> {
    if !original.skeleton().same_topology(decoded.skeleton()) {
        return Err(CompareError::Skeletons);
    }
    let resampled;
    let decoded = if decoded.frames() == original.frames() {
        decoded
    } else {
        let shift = decoded.timeline().time(0) - original.timeline().time(0);
        let times = original
            .timeline()
            .times()
            .iter()
            .map(|t| t + shift)
            .collect();
        resampled = decoded.resample_slerp(crate::timeline::Timeline::variable(times)?);
        &resampled
    };
    let cm = cm_per_unit.unwrap_or_else(|| crate::units::cm_per_unit(original.skeleton()));
    let errors = ShellReference::new(original, shell_cm / cm).measure(decoded);
    Ok(Comparison {
        frames: original.frames(),
        joints: original.skeleton().len(),
        cm_per_unit: cm,
        shell_cm,
        errors: errors.in_cm(cm),
    })
}

/// The joint and its two shell vertices of every joint of one pose.
fn shell_points(
    clip: &Clip,
    frame: usize,
    shell: f64,
    orient: &mut [DQuat],
    pos: &mut [DVec3],
    out: &mut [[DVec3; 3]],
) {
    fk::world_transforms(
        clip.skeleton(),
        clip.rotations(frame),
        clip.translations(frame),
        orient,
        pos,
    );
    for ((o, q), p) in out.iter_mut().zip(orient.iter()).zip(pos.iter()) {
        *o = [
            *p,
            *p + *q * DVec3::new(shell, 0.0, 0.0),
            *p + *q * DVec3::new(0.0, shell, 0.0),
        ];
    }
}

impl ShellReference {
    /// The reference of `original` with vertices at `shell` file units from each joint.
    #[must_use]
    pub(crate) fn new(original: &Clip, shell: f64) -> ShellReference {
        let joints = original.skeleton().len();
        let mut orient = vec![DQuat::IDENTITY; joints];
        let mut pos = vec![DVec3::ZERO; joints];
        let mut points = vec![[DVec3::ZERO; 3]; joints * original.frames()];
        for (f, out) in points.chunks_exact_mut(joints).enumerate() {
            shell_points(original, f, shell, &mut orient, &mut pos, out);
        }
        ShellReference {
            joints,
            shell,
            points,
        }
    }

    /// The errors of `decoded`, which must have the original's joints and frames.
    ///
    /// # Panics
    /// If `decoded` has another number of joints or frames.
    #[must_use]
    pub(crate) fn measure(&self, decoded: &Clip) -> ShellErrors {
        let joints = self.joints;
        assert_eq!(decoded.skeleton().len(), joints);
        assert_eq!(decoded.frames() * joints, self.points.len());
        let mut orient = vec![DQuat::IDENTITY; joints];
        let mut pos = vec![DVec3::ZERO; joints];
        let mut mine = vec![[DVec3::ZERO; 3]; joints];
        let mut joint_max_shell = vec![0.0f64; joints];
        let (mut sum, mut max_joint) = (0.0, 0.0f64);
        for (f, original) in self.points.chunks_exact(joints).enumerate() {
            shell_points(decoded, f, self.shell, &mut orient, &mut pos, &mut mine);
            for (j, (a, b)) in original.iter().zip(&mine).enumerate() {
                let d = a[0].distance(b[0]);
                sum += d;
                max_joint = max_joint.max(d);
                let shell = d.max(a[1].distance(b[1])).max(a[2].distance(b[2]));
                joint_max_shell[j] = joint_max_shell[j].max(shell);
            }
        }
        ShellErrors {
            max_shell: joint_max_shell.iter().copied().fold(0.0, f64::max),
            joint_max_shell,
            mean_joint: sum / self.points.len().max(1) as f64,
            max_joint,
        }
    }
}
