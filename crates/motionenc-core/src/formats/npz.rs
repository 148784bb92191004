//! AMASS-style SMPL motion in NumPy `.npz` archives, read and written in the same layout:
//!
//! | array | shape | meaning |
//! | --- | --- | --- |
//! | `poses` | `[frames, 156]` (SMPL-H), `[frames, 72]` (SMPL) or `[frames, 66]` (body) | per-joint axis-angle, radians, parent frame |
//! | `trans` | `[frames, 3]` | root translation, metres |
//! | `mocap_framerate` (or `mocap_frame_rate`) | scalar | frames per second |
//! | `betas` | `[n]`, optional | body shape, kept but not used |
//! | `gender` | string scalar, optional | kept |
//! | `times` | `[frames]`, optional | motionenc's own: explicit timestamps of a variable-rate clip |
//!
//! Float arrays may be float32 or float64. The pelvis of an SMPL body sits at `trans` plus its
//! rest location, so the clip's root translation is `trans + rest offset of the pelvis` (and
//! back when writing). Joint offsets come from [`SmplLayout::rest_skeleton`] or a user's rest
//! skeleton. The whole file is read into memory first, and every array is checked against the
//! bytes it really has ([`npy`]), so a lying header costs nothing.
//!
//! ```
//! use glam::DVec3;
//! use motionenc_core::formats::npz::AmassMotion;
//! use motionenc_core::formats::smpl::SmplLayout;
//! use motionenc_core::Timeline;
//!
//! // Two frames of a 22-joint body, the second with the left knee bent.
//! let mut poses = vec![DVec3::ZERO; 2 * 22];
//! poses[22 + 4] = DVec3::new(1.0, 0.0, 0.0);
//! let motion = AmassMotion {
//!     layout: SmplLayout::Body,
//!     poses,
//!     trans: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 0.1)],
//!     timeline: Timeline::uniform(0.0, 1.0 / 30.0, 2).unwrap(),
//!     betas: None,
//!     gender: Some("neutral".into()),
//! };
//! let bytes = motion.to_bytes().unwrap();
//! let back = AmassMotion::parse(&bytes, "walk.npz").unwrap();
//! assert_eq!(back, motion);
//! let clip = back.to_clip(None).unwrap();
//! assert_eq!((clip.frames(), clip.skeleton().len()), (2, 22));
//! ```

use std::io::{Cursor, Read, Write};
use std::path::Path;

use glam::DVec3;
use thiserror::Error;
use zip::result::ZipError;
use zip::write::SimpleFileOptions;

use crate::clip::{Clip, ClipError};
use crate::formats::npy::{self, FloatArray, NpyError};
use crate::formats::smpl::SmplLayout;
use crate::rotation::{quat_from_axis_angle, quat_to_axis_angle};
use crate::skeleton::Skeleton;
use crate::timeline::{Timeline, TimelineError};

/// The largest array member accepted, decompressed (a day of SMPL-H at 120 fps is 8 GB; an
/// hour at 60 fps, 270 MB): bounds what a small, highly compressed archive can expand to.
pub(crate) const MAX_ARRAY_BYTES: u64 = 1 << 30;

/// What went wrong with an `.npz`: reading the archive (errors name the file and the array),
/// making its motion a clip, a rest skeleton for it, or writing one. One type, as no caller
/// handles these apart.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum NpzError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not a .npz (zip) archive: {source}")]
    NotZip { file: String, source: ZipError },
    #[error("{file}: not a .npz (zip) archive: array `{array}`: {source}")]
    ArrayUnreadable {
        file: String,
        array: &'static str,
        source: std::io::Error,
    },
    #[error(
        "{file}: no array `{array}` (an AMASS file has `poses`, `trans` and `mocap_framerate`)"
    )]
    MissingArray { file: String, array: &'static str },
    #[error("{file}: array `{array}` decompresses to more than {MAX_ARRAY_BYTES} bytes")]
    TooLarge { file: String, array: &'static str },
    #[error("{file}: array `{array}`: {source}")]
    Array {
        file: String,
        array: &'static str,
        source: NpyError,
    },
    #[error("{file}: array `{array}` has shape {got:?}, expected {expected}")]
    WrongShape {
        file: String,
        array: &'static str,
        got: Vec<usize>,
        expected: String,
    },
    #[error("{file}: array `{array}`, frame {frame}: value is not finite")]
    NotFinite {
        file: String,
        array: &'static str,
        frame: usize,
    },
    #[error("{file}: frame rate {rate} is not a positive number of frames per second")]
    BadFrameRate { file: String, rate: f64 },
    #[error("{file}: array `times`: {source}")]
    BadTimes { file: String, source: TimelineError },
    /// The motion of `file` could not become a clip (the error of [`AmassMotion::to_clip`]).
    #[error("{file}: {source}")]
    Motion { file: String, source: Box<NpzError> },
    #[error("the rest skeleton ({got} joints) does not have the tree of the {expected} SMPL joints of `poses`")]
    WrongSkeleton { expected: usize, got: usize },
    #[error(transparent)]
    Clip(#[from] ClipError),
    /// A user's rest skeleton lacks an SMPL joint ([`SmplLayout::skeleton_from`]).
    #[error("the rest skeleton has no joint `{0}` (an SMPL skeleton names its joints pelvis, left_hip, ..., as the SMPL model does)")]
    MissingJoint(String),
    #[error("in the rest skeleton, joint `{joint}` hangs below `{got}`, but SMPL puts it below `{expected}`")]
    WrongParent {
        joint: String,
        expected: String,
        got: String,
    },
    #[error("only SMPL skeletons (22, 24 or 52 joints named pelvis, left_hip, ...) can be written as .npz; this one has {joints} joints starting with `{first}`")]
    NotSmpl { joints: usize, first: String },
    #[error("could not write the archive: {0}")]
    Zip(#[from] ZipError),
    #[error("could not write the archive: {0}")]
    Write(#[from] std::io::Error),
    #[error("could not encode an array: {0}")]
    Encode(#[from] NpyError),
}

/// The arrays of an AMASS `.npz`, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct AmassMotion {
    /// Which joints `poses` holds.
    pub layout: SmplLayout,
    /// Axis-angle of every joint, frame-major (`frames * layout.joints()`).
    pub poses: Vec<DVec3>,
    /// Root translation per frame, metres.
    pub trans: Vec<DVec3>,
    /// From `mocap_framerate`, or `times` when present.
    pub timeline: Timeline,
    pub betas: Option<Vec<f64>>,
    pub gender: Option<String>,
}

/// An open archive and the file name to report with its errors.
struct Archive<'a> {
    zip: zip::ZipArchive<Cursor<&'a [u8]>>,
    file: &'a str,
}

impl Archive<'_> {
    /// The raw `.npy` bytes of `array`, if the archive has it, read with memory growing with
    /// the data really present (never preallocated from a size the archive claims).
    fn member(&mut self, array: &'static str) -> Result<Option<Vec<u8>>, NpzError> {
        let file = self.file;
        let not_zip = |source: ZipError| NpzError::NotZip {
            file: file.to_string(),
            source,
        };
        let mut entry = match self.zip.by_name(&format!("{array}.npy")) {
            Ok(entry) => entry,
            Err(ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(not_zip(e)),
        };
        let mut bytes = Vec::new();
        (&mut entry)
            .take(MAX_ARRAY_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|source| NpzError::ArrayUnreadable {
                file: file.to_string(),
                array,
                source,
            })?;
        if bytes.len() as u64 > MAX_ARRAY_BYTES {
            return Err(NpzError::TooLarge {
                file: file.to_string(),
                array,
            });
        }
        Ok(Some(bytes))
    }

    fn array_error(&self, array: &'static str, source: NpyError) -> NpzError {
        NpzError::Array {
            file: self.file.to_string(),
            array,
            source,
        }
    }

    /// The numeric array `array`, if present.
    fn floats(&mut self, array: &'static str) -> Result<Option<FloatArray>, NpzError> {
        match self.member(array)? {
            None => Ok(None),
            Some(bytes) => npy::read_floats(&bytes)
                .map(Some)
                .map_err(|e| self.array_error(array, e)),
        }
    }

    fn required(&mut self, array: &'static str) -> Result<FloatArray, NpzError> {
        self.floats(array)?.ok_or_else(|| self.missing(array))
    }

    fn missing(&self, array: &'static str) -> NpzError {
        NpzError::MissingArray {
            file: self.file.to_string(),
            array,
        }
    }

    fn wrong_shape(&self, array: &'static str, got: &[usize], expected: String) -> NpzError {
        NpzError::WrongShape {
            file: self.file.to_string(),
            array,
            got: got.to_vec(),
            expected,
        }
    }

    /// `array` as `frames` rows of 3-vectors, all finite.
    fn vectors(
        &self,
        array: &'static str,
        values: &FloatArray,
        width: usize,
    ) -> Result<Vec<DVec3>, NpzError> {
        if let Some(i) = values.data.iter().position(|v| !v.is_finite()) {
            return Err(NpzError::NotFinite {
                file: self.file.to_string(),
                array,
                frame: i / width,
            });
        }
        Ok(values
            .data
            .chunks_exact(3)
            .map(|v| DVec3::new(v[0], v[1], v[2]))
            .collect())
    }
}

impl AmassMotion {
    /// Reads an `.npz` file.
    pub fn read(path: &Path) -> Result<AmassMotion, NpzError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| NpzError::Io {
            file: file.clone(),
            source,
        })?;
        AmassMotion::parse(&bytes, &file)
    }

    /// Decodes the bytes of an `.npz` file; `file` names it in errors.
    pub fn parse(bytes: &[u8], file: &str) -> Result<AmassMotion, NpzError> {
        let zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|source| NpzError::NotZip {
            file: file.to_string(),
            source,
        })?;
        let mut archive = Archive { zip, file };

        let poses = archive.required("poses")?;
        let (frames, layout) = match poses.shape[..] {
            [frames, width] if frames > 0 => match SmplLayout::from_pose_width(width) {
                Some(layout) => (frames, layout),
                None => return Err(archive.wrong_shape("poses", &poses.shape, pose_shapes())),
            },
            _ => return Err(archive.wrong_shape("poses", &poses.shape, pose_shapes())),
        };
        let poses = archive.vectors("poses", &poses, layout.pose_width())?;

        let trans = archive.required("trans")?;
        if trans.shape != [frames, 3] {
            let expected = format!("[{frames}, 3] (one translation per frame of `poses`)");
            return Err(archive.wrong_shape("trans", &trans.shape, expected));
        }
        let trans = archive.vectors("trans", &trans, 3)?;

        let (rate_name, rate) = match archive.floats("mocap_framerate")? {
            Some(rate) => ("mocap_framerate", rate),
            None => match archive.floats("mocap_frame_rate")? {
                Some(rate) => ("mocap_frame_rate", rate),
                None => return Err(archive.missing("mocap_framerate")),
            },
        };
        let rate = match rate.data[..] {
            [rate] => rate,
            _ => return Err(archive.wrong_shape(rate_name, &rate.shape, "a scalar".into())),
        };
        if !(rate.is_finite() && rate > 0.0) {
            return Err(NpzError::BadFrameRate {
                file: file.to_string(),
                rate,
            });
        }
        let timeline = match archive.floats("times")? {
            Some(times) if times.shape != [frames] => {
                let expected = format!("[{frames}] (one timestamp per frame)");
                return Err(archive.wrong_shape("times", &times.shape, expected));
            }
            Some(times) => Timeline::variable(times.data),
            None => Timeline::uniform(0.0, 1.0 / rate, frames),
        }
        .map_err(|source| NpzError::BadTimes {
            file: file.to_string(),
            source,
        })?;

        let betas = archive.floats("betas")?.map(|b| b.data);
        let gender = match archive.member("gender")? {
            Some(bytes) => {
                Some(npy::read_text(&bytes).map_err(|e| archive.array_error("gender", e))?)
            }
            None => None,
        };
        Ok(AmassMotion {
            layout,
            poses,
            trans,
            timeline,
            betas,
            gender,
        })
    }

    /// Number of frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.trans.len()
    }

    /// The motion as a clip on `rest` (a skeleton of this layout's tree, e.g. from
    /// [`SmplLayout::skeleton_from`]) or on the built-in neutral skeleton.
    pub fn to_clip(&self, rest: Option<&Skeleton>) -> Result<Clip, NpzError> {
        let built_in = self.layout.rest_skeleton();
        let skeleton = match rest {
            Some(rest) if !rest.same_topology(&built_in) => {
                return Err(NpzError::WrongSkeleton {
                    expected: built_in.len(),
                    got: rest.len(),
                })
            }
            Some(rest) => rest.clone(),
            None => built_in,
        };
        let offsets: Vec<DVec3> = skeleton.joints().iter().map(|j| j.offset).collect();
        let rotations = self
            .poses
            .iter()
            .map(|&v| quat_from_axis_angle(v))
            .collect();
        let translations = self
            .trans
            .iter()
            .flat_map(|&t| {
                let mut pose = offsets.clone();
                pose[0] += t;
                pose
            })
            .collect();
        Ok(Clip::new(
            skeleton,
            self.timeline.clone(),
            rotations,
            translations,
        )?)
    }

    /// The motion of a clip on an SMPL skeleton (as read from an `.npz`, or decoded from a
    /// curve file of one). A variable-rate clip keeps its timestamps in `times`.
    pub fn from_clip(clip: &Clip) -> Result<AmassMotion, NpzError> {
        let skeleton = clip.skeleton();
        let layout = SmplLayout::of_skeleton(skeleton).ok_or_else(|| NpzError::NotSmpl {
            joints: skeleton.len(),
            first: skeleton.joints()[0].name.clone(),
        })?;
        let pelvis = skeleton.joints()[0].offset;
        Ok(AmassMotion {
            layout,
            poses: clip
                .all_rotations()
                .iter()
                .map(|&q| quat_to_axis_angle(q))
                .collect(),
            trans: (0..clip.frames())
                .map(|f| clip.translations(f)[0] - pelvis)
                .collect(),
            timeline: clip.timeline().clone(),
            betas: None,
            gender: None,
        })
    }

    /// The archive's bytes, uncompressed members like `numpy.savez` writes; float64 arrays.
    pub fn to_bytes(&self) -> Result<Vec<u8>, NpzError> {
        let frames = self.frames();
        let flat = |v: &[DVec3]| -> Vec<f64> { v.iter().flat_map(|p| p.to_array()).collect() };
        let rate = self
            .timeline
            .fps()
            .unwrap_or_else(|| 1.0 / self.timeline.nominal_step());
        let mut members = vec![
            (
                "poses",
                npy::float_bytes(&[frames, self.layout.pose_width()], &flat(&self.poses))?,
            ),
            ("trans", npy::float_bytes(&[frames, 3], &flat(&self.trans))?),
            ("mocap_framerate", npy::float_bytes(&[], &[rate])?),
        ];
        if let Timeline::Variable(times) = &self.timeline {
            members.push(("times", npy::float_bytes(&[frames], times)?));
        }
        if let Some(betas) = &self.betas {
            members.push(("betas", npy::float_bytes(&[betas.len()], betas)?));
        }
        if let Some(gender) = &self.gender {
            members.push(("gender", npy::text_bytes(gender)?));
        }
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        // A fixed timestamp keeps the bytes identical from run to run.
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .last_modified_time(zip::DateTime::default());
        for (name, bytes) in members {
            zip.start_file(format!("{name}.npy"), options)?;
            zip.write_all(&bytes)?;
        }
        Ok(zip.finish()?.into_inner())
    }
}

/// The accepted shapes of `poses`, for errors.
fn pose_shapes() -> String {
    "[frames, 156] (SMPL-H), [frames, 72] (SMPL) or [frames, 66] (body joints), frames > 0".into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fk::world_positions;
    use ndarray_npy::npy::header::{Header, Layout};
    use py_literal::Value;
    use std::f64::consts::FRAC_PI_2;

    /// An archive of `members` (name without `.npy`, bytes), deflated if `compressed`, as
    /// `numpy.savez_compressed` would write it.
    fn archive(members: &[(&str, Vec<u8>)], compressed: bool) -> Vec<u8> {
        let method = if compressed {
            zip::CompressionMethod::Deflated
        } else {
            zip::CompressionMethod::Stored
        };
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        for (name, bytes) in members {
            let options = SimpleFileOptions::default().compression_method(method);
            zip.start_file(format!("{name}.npy"), options).unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap().into_inner()
    }

    /// A float32 `.npy`, or any dtype string with raw data.
    fn raw_npy(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        Header {
            type_descriptor: Value::String(descr.into()),
            layout: Layout::Standard,
            shape: shape.to_vec(),
        }
        .write(&mut out)
        .unwrap();
        out.extend(data);
        out
    }

    fn f32_npy(shape: &[usize], data: &[f64]) -> Vec<u8> {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect();
        raw_npy("<f4", shape, &bytes)
    }

    /// 10 frames of SMPL-H at 60 fps: the right knee bends 0..90 degrees about +X, the root
    /// turns about +Y and walks forward, a left finger curls.
    fn knee_bend() -> AmassMotion {
        let layout = SmplLayout::SmplH;
        let frames = 10;
        let mut poses = vec![DVec3::ZERO; frames * layout.joints()];
        for f in 0..frames {
            let s = f as f64 / (frames - 1) as f64;
            let row = &mut poses[f * 52..(f + 1) * 52];
            row[0] = DVec3::new(0.0, 0.3 * s, 0.0);
            row[5] = DVec3::new(FRAC_PI_2 * s, 0.0, 0.0);
            row[23] = DVec3::new(0.0, 0.0, -0.5 * s);
        }
        AmassMotion {
            layout,
            poses,
            trans: (0..frames)
                .map(|f| DVec3::new(0.0, 0.9, 0.02 * f as f64))
                .collect(),
            timeline: Timeline::uniform(0.0, 1.0 / 60.0, frames).unwrap(),
            betas: Some((0..16).map(|i| f64::from(i) * 0.1).collect()),
            gender: Some("female".into()),
        }
    }

    fn parse(bytes: &[u8]) -> Result<AmassMotion, NpzError> {
        AmassMotion::parse(bytes, "test.npz")
    }

    #[test]
    fn round_trips_smplh_and_puts_joints_where_the_rotations_say() {
        let motion = knee_bend();
        let bytes = motion.to_bytes().unwrap();
        assert_eq!(bytes, motion.to_bytes().unwrap(), "bytes are deterministic");
        let back = parse(&bytes).unwrap();
        assert_eq!(back, motion);

        let clip = back.to_clip(None).unwrap();
        assert_eq!(clip.timeline().fps(), Some(60.0));
        let s = clip.skeleton();
        let last = clip.frames() - 1;
        let world = world_positions(s, clip.rotations(last), clip.translations(last));
        let (knee, ankle) = (
            s.find("right_knee").unwrap(),
            s.find("right_ankle").unwrap(),
        );
        // The pelvis sits at trans + its rest location.
        let pelvis = DVec3::new(0.0, 0.9, 0.18) + s.joints()[0].offset;
        assert!(world[0].distance(pelvis) < 1e-12);
        // The shin, rest offset (0.016, -0.398, -0.042), bent 90 degrees about +X in the
        // thigh's frame, which the root's turn about +Y then turns: Rx(90) maps (x, y, z)
        // to (x, -z, y).
        let root = quat_from_axis_angle(DVec3::new(0.0, 0.3, 0.0));
        let shin = root * DVec3::new(0.016, 0.042, -0.398);
        assert!((world[ankle] - world[knee]).distance(shin) < 1e-12);
        // Back to AMASS arrays: same axis-angle and translations.
        let again = AmassMotion::from_clip(&clip).unwrap();
        assert_eq!(again.layout, SmplLayout::SmplH);
        for (a, b) in again.poses.iter().zip(&motion.poses) {
            assert!(a.distance(*b) < 1e-12, "{a} vs {b}");
        }
        for (a, b) in again.trans.iter().zip(&motion.trans) {
            assert!(a.distance(*b) < 1e-12);
        }
    }

    #[test]
    fn reads_float32_compressed_with_the_other_rate_name_and_byte_gender() {
        let motion = knee_bend();
        let flat = |v: &[DVec3]| -> Vec<f64> { v.iter().flat_map(|p| p.to_array()).collect() };
        // SMPL layout (72 wide): the first 24 joints of each frame.
        let poses: Vec<f64> = flat(&motion.poses)
            .chunks(156)
            .flat_map(|row| row[..72].to_vec())
            .collect();
        let bytes = archive(
            &[
                ("trans", f32_npy(&[10, 3], &flat(&motion.trans))),
                ("poses", f32_npy(&[10, 72], &poses)),
                (
                    "mocap_frame_rate",
                    raw_npy("<i8", &[], &120i64.to_le_bytes()),
                ),
                ("gender", raw_npy("|S4", &[], b"male")),
            ],
            true,
        );
        let back = parse(&bytes).unwrap();
        assert_eq!(back.layout, SmplLayout::Smpl);
        assert_eq!(back.timeline.fps(), Some(120.0));
        assert_eq!(back.gender.as_deref(), Some("male"));
        assert_eq!(back.betas, None);
        assert!((back.poses[24 * 9 + 5].x - FRAC_PI_2).abs() < 1e-6);
        assert_eq!(back.to_clip(None).unwrap().skeleton().len(), 24);
    }

    #[test]
    fn variable_rate_clips_keep_their_times() {
        let mut motion = knee_bend();
        let times: Vec<f64> = (0..10).map(|i| f64::from(i * i) / 100.0).collect();
        motion.timeline = Timeline::variable(times.clone()).unwrap();
        let back = parse(&motion.to_bytes().unwrap()).unwrap();
        assert_eq!(back.timeline, Timeline::Variable(times));
    }

    #[test]
    fn a_user_rest_skeleton_moves_the_joints() {
        let motion = knee_bend();
        let built_in = SmplLayout::SmplH.rest_skeleton();
        let long = Skeleton::new(
            built_in
                .joints()
                .iter()
                .map(|j| crate::Joint {
                    offset: j.offset * 2.0,
                    ..j.clone()
                })
                .collect(),
        )
        .unwrap();
        let clip = motion.to_clip(Some(&long)).unwrap();
        assert_eq!(clip.translations(0)[4], built_in.joints()[4].offset * 2.0);
        let err = motion
            .to_clip(Some(&SmplLayout::Body.rest_skeleton()))
            .unwrap_err();
        assert!(matches!(
            err,
            NpzError::WrongSkeleton {
                expected: 52,
                got: 22
            }
        ));
    }

    #[test]
    fn errors_name_the_file_and_the_array() {
        let motion = knee_bend();
        let good = |name: &str| -> Vec<u8> {
            match name {
                "poses" => npy::float_bytes(&[10, 156], &vec![0.1; 1560]).unwrap(),
                "trans" => npy::float_bytes(&[10, 3], &[0.0; 30]).unwrap(),
                _ => npy::float_bytes(&[], &[30.0]).unwrap(),
            }
        };
        let with = |replace: &str, bytes: Vec<u8>| -> String {
            let members: Vec<(&str, Vec<u8>)> = ["poses", "trans", "mocap_framerate"]
                .into_iter()
                .filter(|n| *n != replace)
                .map(|n| (n, good(n)))
                .chain((!bytes.is_empty()).then_some((replace, bytes)))
                .collect();
            parse(&archive(&members, false)).unwrap_err().to_string()
        };
        let cases = [
            (with("poses", vec![]), "test.npz: no array `poses`"),
            (with("mocap_framerate", vec![]), "no array `mocap_framerate`"),
            (
                with("poses", npy::float_bytes(&[10, 70], &vec![0.0; 700]).unwrap()),
                "array `poses` has shape [10, 70], expected [frames, 156]",
            ),
            (
                with("trans", npy::float_bytes(&[9, 3], &[0.0; 27]).unwrap()),
                "array `trans` has shape [9, 3], expected [10, 3]",
            ),
            (
                with("poses", raw_npy("<U3", &[], &[0; 12])),
                "array `poses`: dtype `<U3` where a float or integer dtype was expected",
            ),
            (
                with("mocap_framerate", npy::float_bytes(&[], &[0.0]).unwrap()),
                "test.npz: frame rate 0 is not a positive",
            ),
            (
                with("mocap_framerate", npy::float_bytes(&[], &[-30.0]).unwrap()),
                "frame rate -30 is not",
            ),
            (
                with("mocap_framerate", npy::float_bytes(&[2], &[30.0, 30.0]).unwrap()),
                "`mocap_framerate` has shape [2], expected a scalar",
            ),
            (
                with("poses", raw_npy("<f8", &[1_000_000_000_000, 156], &[0; 64])),
                "array `poses`: shape [1000000000000, 156] of `<f8` needs 1248000000000000 data bytes, the array has 64",
            ),
            (
                with("poses", npy::float_bytes(&[0, 156], &[]).unwrap()),
                "has shape [0, 156]",
            ),
        ];
        for (got, expected) in &cases {
            assert!(got.contains(expected), "{got:?} lacks {expected:?}");
        }

        let mut nan = motion.clone();
        nan.poses[3 * 52 + 7].y = f64::NAN;
        let err = parse(&nan.to_bytes().unwrap()).unwrap_err().to_string();
        assert_eq!(err, "test.npz: array `poses`, frame 3: value is not finite");
        let mut backwards = motion.clone();
        backwards.timeline = Timeline::Variable((0..10).map(|i| f64::from(i % 5)).collect());
        let err = parse(&backwards.to_bytes().unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("array `times`: timestamps must increase strictly: frame 5"),
            "{err}"
        );
        let err = parse(b"\x89PNG\r\n\x1a\n not an archive")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("test.npz: not a .npz (zip) archive"),
            "{err}"
        );
        let err = AmassMotion::read(Path::new("/nonexistent/walk.npz")).unwrap_err();
        assert!(
            err.to_string().starts_with("/nonexistent/walk.npz: "),
            "{err}"
        );
    }

    #[test]
    fn only_smpl_clips_can_be_written() {
        let clip = knee_bend().to_clip(None).unwrap();
        let renamed = Skeleton::new(
            clip.skeleton()
                .joints()
                .iter()
                .enumerate()
                .map(|(i, j)| crate::Joint {
                    name: format!("j{i}"),
                    ..j.clone()
                })
                .collect(),
        )
        .unwrap();
        let other = Clip::new(
            renamed,
            clip.timeline().clone(),
            clip.all_rotations().to_vec(),
            clip.all_translations().to_vec(),
        )
        .unwrap();
        let err = AmassMotion::from_clip(&other).unwrap_err();
        assert!(
            err.to_string().contains("52 joints starting with `j0`"),
            "{err}"
        );
    }
}

/// Archives written by NumPy itself (`fuzz/seeds/npz`, made by `numpy.savez` and
/// `numpy.savez_compressed` from synthetic arrays, see docs/fuzzing.md).
#[cfg(test)]
mod numpy_files {
    use super::*;

    fn seed(name: &str) -> AmassMotion {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fuzz/seeds/npz")
            .join(name);
        AmassMotion::read(&path).unwrap()
    }

    #[test]
    fn reads_what_numpy_writes() {
        let smplh = seed("smplh.npz");
        assert_eq!((smplh.layout, smplh.frames()), (SmplLayout::SmplH, 3));
        assert_eq!(smplh.timeline.fps(), Some(120.0));
        assert_eq!(smplh.gender.as_deref(), Some("female"));
        assert_eq!(smplh.betas, Some(vec![0.0; 16]));
        let smpl = seed("smpl_f32_compressed.npz");
        assert_eq!(
            (smpl.layout, smpl.timeline.fps()),
            (SmplLayout::Smpl, Some(60.0))
        );
        let body = seed("body_times.npz");
        assert_eq!(body.timeline.times(), [0.0, 0.03, 0.07, 0.1]);
        // Written back and read again, the same motion.
        assert_eq!(
            AmassMotion::parse(&smplh.to_bytes().unwrap(), "x").unwrap(),
            smplh
        );
    }
}
