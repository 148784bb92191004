//! What a fixed-shape encoding cost: the size of the file and the error of the clip it
//! decodes to, against the original (`measure` into a [`WindowsReport`], the `fixed`
//! section of [`crate::encode::Report`]).

use serde::Serialize;

use crate::clip::Clip;
use crate::formats::windows::WindowFile;
use crate::metric;

/// Size and accuracy of a fixed-shape encoding, measured on the clip decoded from the file's
/// bytes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct WindowsReport {
    /// Encoding label, e.g. `bezier-4`, `sine-3+3`, `lerp`.
    pub(crate) encoding: String,
    /// `f32` or `f16`.
    pub(crate) precision: &'static str,
    pub(crate) window_frames: u32,
    pub(crate) frames: usize,
    pub(crate) joints: usize,
    pub(crate) windows: usize,
    /// Values per feature vector.
    pub(crate) dims: usize,
    /// Animated channels of the skeleton.
    pub(crate) channels: usize,
    /// Size of the `.mcurve` file.
    pub(crate) encoded_bytes: usize,
    /// Size of the motion as float32 channels: `4 * channels * frames`.
    pub(crate) raw_bytes: usize,
    /// `raw_bytes / encoded_bytes`.
    pub(crate) ratio: f64,
    /// Centimetres per file unit used for the errors.
    pub(crate) cm_per_unit: f64,
    /// Mean and maximum world-position error over all joints (root included) and frames.
    pub(crate) mean_joint_error_cm: f64,
    pub(crate) max_joint_error_cm: f64,
    /// Mean and maximum angle between original and decoded local joint rotations over all
    /// joints and frames.
    pub(crate) mean_rotation_error_deg: f64,
    pub(crate) max_rotation_error_deg: f64,
}

/// Size and error of `decoded` against `original`; the errors are
/// [`metric::joint_errors`], in centimetres at `cm` per file unit (the unit the caller
/// measures everything else in, so that the report's figures agree).
#[must_use]
pub(crate) fn measure(
    original: &Clip,
    decoded: &Clip,
    file: &WindowFile,
    encoded_bytes: usize,
    cm: f64,
) -> WindowsReport {
    let skeleton = original.skeleton();
    let errors = metric::joint_errors(original, decoded);
    let raw_bytes = 4 * skeleton.channel_count() * original.frames();
    WindowsReport {
        encoding: file.encoding.label(),
        precision: file.precision().name(),
        window_frames: file.window_frames,
        frames: original.frames(),
        joints: skeleton.len(),
        windows: file.windows.len(),
        dims: file.dims(),
        channels: skeleton.channel_count(),
        encoded_bytes,
        raw_bytes,
        ratio: raw_bytes as f64 / encoded_bytes as f64,
        cm_per_unit: cm,
        mean_joint_error_cm: errors.mean_position * cm,
        max_joint_error_cm: errors.max_position * cm,
        mean_rotation_error_deg: errors.mean_rotation_deg,
        max_rotation_error_deg: errors.max_rotation_deg,
    }
}

#[cfg(all(test, feature = "bvh"))]
mod tests {
    use glam::DVec3;
    use motionenc_testdata::workspace_root;

    use super::*;
    use crate::encode::windows::encode;
    use crate::encode::WindowsSpec;
    use crate::formats::bvh;

    /// A clip whose root is moved one file unit along x in every frame is off by exactly one
    /// unit at every joint, with no rotation error, in centimetres at the unit given (not the
    /// one the skeleton suggests); sizes come from the arguments.
    #[test]
    fn measures_a_known_offset_in_centimetres() {
        let path = workspace_root().join("examples/data/m21-walk.bvh");
        let clip = bvh::read(&path).unwrap();
        let file = encode(&clip, &WindowsSpec::default()).unwrap().file;
        let mut translations = clip.all_translations().to_vec();
        // Joint 0 is the root (parents come first); each frame starts with it.
        for pose in translations.chunks_exact_mut(clip.skeleton().len()) {
            pose[0] += DVec3::X;
        }
        let moved = Clip::new(
            clip.skeleton().clone(),
            clip.timeline().clone(),
            clip.all_rotations().to_vec(),
            translations,
        )
        .unwrap();

        let cm = 2.5;
        assert_ne!(crate::units::cm_per_unit(clip.skeleton()), cm);
        let report = measure(&clip, &moved, &file, 1000, cm);
        assert_eq!(report.cm_per_unit, cm);
        assert!((report.mean_joint_error_cm - cm).abs() < 1e-9, "{report:?}");
        assert!((report.max_joint_error_cm - cm).abs() < 1e-9, "{report:?}");
        assert!(report.max_rotation_error_deg < 1e-9, "{report:?}");
        assert_eq!(report.encoding, "bezier-4");
        assert_eq!(report.frames, clip.frames());
        assert_eq!(report.encoded_bytes, 1000);
        assert_eq!(
            report.raw_bytes,
            4 * clip.skeleton().channel_count() * clip.frames()
        );
        assert_eq!(report.ratio, report.raw_bytes as f64 / 1000.0);
        assert_eq!(report.windows, file.windows.len());
    }
}
