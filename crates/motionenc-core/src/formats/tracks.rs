//! The error-bounded track file (the body of a `.mcurve` file of version 2 or 3 made by
//! `encode --max-error`): one rotation and one translation track per joint, each either the
//! rest value, a constant, or quantised control points of a curve through the frames.
//!
//! A [`TrackFile`] is what the bits say, losslessly: quantised integers, steps, curve shapes.
//! [`crate::sample::Sampler`] turns it into poses at any time; `crate::encode::tracks` makes it.
//! The bit layout is specified in `docs/mcurve.md` (section "Tracks").
//!
//! Every animated track stores integers `n` whose values are `n * step` (f32), coded as
//! Rice codes of the zig-zagged residuals of a first- or second-order predictor, one Rice
//! parameter per channel. A rotation track stores the vector part of its rotation relative to
//! a reference (`q = reference * (v, sqrt(1 - |v|^2))`), or all four components when the
//! rotation strays more than a quarter turn from any one reference.

mod rice;

use bitstream_io::{BigEndian, BitRead, BitReader, BitWrite, BitWriter};
use serde::{Deserialize, Serialize};

use crate::curve::bspline::Spline;
use crate::formats::mcurve::McurveError;
use crate::skeleton::{Channel, Joint, Skeleton};
use crate::timeline::Timeline;
use glam::DVec3;
#[cfg(feature = "encode")]
pub(crate) use rice::coded_bits;
use rice::{best_rice_parameter, read_rice, residuals, unzigzag, write_rice};

/// The most spline segments a track may declare per frame of its clip (a bound that keeps a
/// corrupt file from declaring a huge allocation; the encoder uses at most one per frame).
pub(crate) const MAX_SEGMENTS_PER_FRAME: usize = 4;
/// The most frames a track file may claim (a clip of 2^32 frames is over a year at 120 fps).
pub(crate) const MAX_FRAMES: usize = 1 << 32;

/// A clip as error-bounded tracks. The skeleton's offsets are stored as f32
/// (`stored_skeleton`). Made by the encoder or read from a file, so always valid; its contents
/// are read through accessors.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackFile {
    pub(crate) skeleton: Skeleton,
    pub(crate) timeline: Timeline,
    /// One entry per joint of the skeleton.
    pub(crate) joints: Vec<JointTracks>,
}

/// How one track of a [`TrackFile`] (a joint's rotation or translation) is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackKind {
    /// The rest value: the identity rotation, the joint's rest offset.
    Rest,
    /// One value for the whole clip.
    Constant,
    /// A curve of `control_values` quantised values (control points times channels).
    Animated { control_values: usize },
}

impl TrackKind {
    fn animated(body: &Body) -> TrackKind {
        TrackKind::Animated {
            control_values: body.values.len(),
        }
    }
}

/// The two tracks of one joint.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct JointTracks {
    pub rotation: RotationTrack,
    pub translation: TranslationTrack,
}

/// A joint's local rotation over the clip.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RotationTrack {
    /// The identity.
    Rest,
    /// One rotation for the whole clip, `[x, y, z, w]` in binary32: what version 2 stores, and
    /// version 3 where no fixed-point precision keeps the bound.
    Constant([f32; 4]),
    /// One rotation for the whole clip, its `x, y, z` (with `w >= 0`) as fractions of
    /// `2^(bits - 1) - 1` ([`fixed_rotation`]): a constant in as few bits as the bound allows.
    FixedConstant { bits: u8, xyz: [i32; 3] },
    /// A curve of the vector part relative to `reference` (3 channels, `w` restored), or of
    /// the whole relative quaternion (4 channels, normalised after sampling).
    Animated {
        /// `x, y, z` of the reference rotation times 32767 (`w >= 0` restored).
        reference: [i16; 3],
        full: bool,
        body: Body,
    },
}

/// A joint's local translation over the clip.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum TranslationTrack {
    /// The joint's rest offset.
    Rest,
    /// One translation for the whole clip.
    Constant([f32; 3]),
    /// A curve of the translation (3 channels).
    Animated(Body),
}

/// The quantised control points of one animated track.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Body {
    /// What the control points are: the frames' own values, interpolated linearly between
    /// frames, or the control points of a uniform spline over the clip's span.
    pub basis: Basis,
    /// The quantisation step, an IEEE binary16 bit pattern (positive, finite).
    pub step: u16,
    /// Order of the predictor the residuals were coded against (1 or 2); it changes the size
    /// of the bits, not the values.
    pub order: u8,
    /// Control-major, `channels` integers per control point.
    pub values: Vec<i32>,
}

/// The curve an animated track's control points define.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Basis {
    /// One control point per frame of the timeline, linear in between.
    Samples,
    /// A uniform spline over `[first frame, last frame]`.
    Spline(Spline),
}

impl Basis {
    /// Control points of this basis for a clip of `frames` frames.
    #[must_use]
    pub(crate) fn controls(self, frames: usize) -> usize {
        match self {
            Basis::Samples => frames,
            Basis::Spline(s) => s.controls(),
        }
    }
}

impl Body {
    /// The step as an f32.
    #[must_use]
    pub(crate) fn step(&self) -> f32 {
        half::f16::from_bits(self.step).to_f32()
    }
}

/// The wire form: the skeleton (f32 offsets, deflated), the timeline, the tracks as one
/// bit string.
#[derive(Serialize, Deserialize)]
pub(crate) struct TrackWire {
    pub skeleton: Vec<u8>,
    pub timeline: Timeline,
    pub bits: Vec<u8>,
}

/// The skeleton as the track file stores it: offsets in f32 (what the samples are anyway).
#[derive(Serialize, Deserialize)]
struct WireJoint {
    name: String,
    parent: Option<u32>,
    offset: [f32; 3],
    channels: Vec<Channel>,
    end_site: Option<[f32; 3]>,
}

/// The bits per component a [`RotationTrack::FixedConstant`] may use.
pub(crate) const FIXED_CONSTANT_BITS: std::ops::RangeInclusive<u8> = 4..=24;

/// The unit rotation `normalise(x, y, z, sqrt(max(0, 1 - |v|^2)))` of
/// `v = xyz / (2^(bits - 1) - 1)`: a fixed-point rotation with `w >= 0` (the references of
/// animated tracks are these at 16 bits).
#[must_use]
pub(crate) fn fixed_rotation(bits: u8, xyz: [i32; 3]) -> glam::Quat {
    let scale = ((1i32 << (bits - 1)) - 1) as f32;
    let v = glam::Vec3::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32) / scale;
    let w = (1.0 - v.length_squared()).max(0.0).sqrt();
    glam::Quat::from_xyzw(v.x, v.y, v.z, w).normalize()
}

/// Whether `bits` is a precision a fixed-point constant may have and `xyz` fits in it.
fn fixed_fits(bits: u8, xyz: [i32; 3]) -> bool {
    FIXED_CONSTANT_BITS.contains(&bits) && {
        let largest = (1i64 << (bits - 1)) - 1;
        xyz.iter().all(|&c| i64::from(c).abs() <= largest)
    }
}

/// The fixed-point `x, y, z` of `bits` bits nearest the unit rotation `q` (taken with `w >= 0`).
#[cfg(feature = "encode")]
#[must_use]
pub(crate) fn to_fixed(q: glam::DQuat, bits: u8) -> [i32; 3] {
    let q = if q.w < 0.0 { -q } else { q };
    let scale = f64::from((1i32 << (bits - 1)) - 1);
    [q.x, q.y, q.z].map(|c| (c * scale).round().clamp(-scale, scale) as i32)
}

/// The most bytes a deflated skeleton may inflate to.
const MAX_SKELETON_BYTES: usize = 1 << 24;

/// `skeleton` with its offsets rounded to f32, as a track file stores it.
#[cfg_attr(not(feature = "encode"), allow(dead_code))]
#[must_use]
pub(crate) fn stored_skeleton(skeleton: &Skeleton) -> Skeleton {
    let round = |v: DVec3| v.as_vec3().as_dvec3();
    let joints = skeleton
        .joints()
        .iter()
        .map(|j| Joint {
            offset: round(j.offset),
            end_site: j.end_site.map(round),
            ..j.clone()
        })
        .collect();
    Skeleton::new(joints).expect("rounding offsets keeps a valid skeleton")
}

fn skeleton_to_wire(skeleton: &Skeleton) -> Vec<u8> {
    let joints: Vec<WireJoint> = skeleton
        .joints()
        .iter()
        .map(|j| WireJoint {
            name: j.name.clone(),
            parent: j.parent.map(|p| p as u32),
            offset: j.offset.as_vec3().to_array(),
            channels: j.channels.clone(),
            end_site: j.end_site.map(|e| e.as_vec3().to_array()),
        })
        .collect();
    let plain = postcard::to_allocvec(&joints).expect("a skeleton serialises");
    miniz_oxide::deflate::compress_to_vec(&plain, 10)
}

fn skeleton_from_wire(bytes: &[u8]) -> Result<Skeleton, McurveError> {
    let bad = |what: String| McurveError::TracksSkeleton(what);
    let plain = miniz_oxide::inflate::decompress_to_vec_with_limit(bytes, MAX_SKELETON_BYTES)
        .map_err(|e| bad(format!("cannot inflate: {:?}", e.status)))?;
    let (joints, rest): (Vec<WireJoint>, &[u8]) =
        postcard::take_from_bytes(&plain).map_err(McurveError::TracksSkeletonPayload)?;
    if !rest.is_empty() {
        return Err(bad(format!("{} bytes after the joints", rest.len())));
    }
    let joints = joints
        .into_iter()
        .map(|j| {
            let finite = j
                .offset
                .iter()
                .chain(j.end_site.iter().flatten())
                .all(|v| v.is_finite());
            if !finite {
                return Err(bad(format!("joint `{}` has a non-finite offset", j.name)));
            }
            Ok(Joint {
                name: j.name,
                parent: j.parent.map(|p| p as usize),
                offset: glam::Vec3::from_array(j.offset).as_dvec3(),
                channels: j.channels,
                end_site: j.end_site.map(|e| glam::Vec3::from_array(e).as_dvec3()),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Skeleton::new(joints).map_err(McurveError::TracksSkeletonInvalid)
}

impl TrackFile {
    /// The skeleton the tracks animate, offsets as stored (f32).
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The timestamps of the clip that was encoded.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// How each joint's rotation and translation are stored, in the skeleton's order.
    pub fn track_kinds(&self) -> impl Iterator<Item = [TrackKind; 2]> + '_ {
        self.joints.iter().map(|joint| {
            let rotation = match &joint.rotation {
                RotationTrack::Rest => TrackKind::Rest,
                RotationTrack::Constant(_) | RotationTrack::FixedConstant { .. } => {
                    TrackKind::Constant
                }
                RotationTrack::Animated { body, .. } => TrackKind::animated(body),
            };
            let translation = match &joint.translation {
                TranslationTrack::Rest => TrackKind::Rest,
                TranslationTrack::Constant(_) => TrackKind::Constant,
                TranslationTrack::Animated(body) => TrackKind::animated(body),
            };
            [rotation, translation]
        })
    }

    /// The wire form (tracks packed to bits).
    pub(crate) fn to_wire(&self) -> TrackWire {
        TrackWire {
            skeleton: skeleton_to_wire(&self.skeleton),
            timeline: self.timeline.clone(),
            bits: self.pack_tracks(),
        }
    }

    /// The tracks packed to bits (the wire form's `bits`).
    #[must_use]
    fn pack_tracks(&self) -> Vec<u8> {
        let mut w = BitWriter::endian(Vec::new(), BigEndian);
        for joint in &self.joints {
            write_rotation(&mut w, &joint.rotation);
            write_translation(&mut w, &joint.translation);
        }
        w.byte_align().expect("writing to memory");
        w.into_writer()
    }

    /// The file a wire form of format `version` (2 or 3) holds, checked (the skeleton and
    /// timeline are checked by the caller).
    pub(crate) fn from_wire(wire: TrackWire, version: u32) -> Result<TrackFile, McurveError> {
        let skeleton = skeleton_from_wire(&wire.skeleton)?;
        let frames = wire.timeline.len();
        if frames > MAX_FRAMES {
            return Err(McurveError::TooManyFrames(frames));
        }
        let total = wire.bits.len() as u64 * 8;
        let mut r = BitReader::endian(std::io::Cursor::new(&wire.bits[..]), BigEndian);
        let mut joints = Vec::with_capacity(skeleton.len());
        for (j, joint) in skeleton.joints().iter().enumerate() {
            let invalid = |what: String| McurveError::InvalidTrack {
                joint: j,
                name: joint.name.clone(),
                what,
            };
            let rotation = read_rotation(&mut r, total, frames, version)
                .map_err(|e| e.into_error(&invalid))?;
            let translation =
                read_translation(&mut r, total, frames).map_err(|e| e.into_error(&invalid))?;
            joints.push(JointTracks {
                rotation,
                translation,
            });
        }
        r.byte_align();
        let used = r
            .position_in_bits()
            .map_or(wire.bits.len(), |b| (b / 8) as usize);
        if used < wire.bits.len() {
            return Err(McurveError::TracksTrailing(wire.bits.len() - used));
        }
        Ok(TrackFile {
            skeleton,
            timeline: wire.timeline,
            joints,
        })
    }

    /// Checks what the bits cannot express wrongly but a caller can: one entry per joint,
    /// control points of the declared shape, valid steps and splines.
    pub(crate) fn validate(&self) -> Result<(), McurveError> {
        let frames = self.timeline.len();
        let joints = self.skeleton.joints();
        if self.joints.len() != joints.len() {
            return Err(McurveError::InvalidTrack {
                joint: self.joints.len().min(joints.len()),
                name: String::new(),
                what: format!(
                    "{} joint tracks for {} joints",
                    self.joints.len(),
                    joints.len()
                ),
            });
        }
        for (j, (tracks, joint)) in self.joints.iter().zip(joints).enumerate() {
            let invalid = |what: String| McurveError::InvalidTrack {
                joint: j,
                name: joint.name.clone(),
                what,
            };
            if let RotationTrack::FixedConstant { bits, xyz } = tracks.rotation {
                if !fixed_fits(bits, xyz) {
                    return Err(invalid(format!("constant rotation {xyz:?} in {bits} bits")));
                }
            }
            let bodies = [
                match &tracks.rotation {
                    RotationTrack::Animated { full, body, .. } => {
                        Some((body, if *full { 4 } else { 3 }))
                    }
                    _ => None,
                },
                match &tracks.translation {
                    TranslationTrack::Animated(body) => Some((body, 3)),
                    _ => None,
                },
            ];
            for (body, channels) in bodies.into_iter().flatten() {
                if let Basis::Spline(s) = body.basis {
                    if !(s.degree == 1 || s.degree == 3)
                        || s.segments == 0
                        || s.segments as usize > MAX_SEGMENTS_PER_FRAME * frames.max(1)
                    {
                        return Err(invalid(format!("spline {s:?} for {frames} frames")));
                    }
                }
                let expected = body.basis.controls(frames) * channels;
                if body.values.len() != expected {
                    return Err(invalid(format!(
                        "{} quantised values, expected {expected}",
                        body.values.len()
                    )));
                }
                let step = half::f16::from_bits(body.step);
                let valid =
                    step.is_finite() && step.to_f32() > 0.0 && (1..=2).contains(&body.order);
                if !valid {
                    return Err(invalid(format!("step {step}, order {}", body.order)));
                }
            }
        }
        Ok(())
    }

    /// Bytes of the file that hold the skeleton (deflated, with its length).
    #[must_use]
    pub(crate) fn skeleton_bytes(&self) -> usize {
        let deflated = skeleton_to_wire(&self.skeleton).len();
        deflated + varint_len(deflated)
    }

    /// Size of the packed tracks in bytes.
    #[must_use]
    pub fn track_bytes(&self) -> usize {
        self.pack_tracks().len()
    }
}

/// Bytes of postcard's varint of `n`.
pub(crate) fn varint_len(n: usize) -> usize {
    (usize::BITS - (n | 1).leading_zeros()).div_ceil(7) as usize
}

/// A reading failure before it is tied to a joint.
enum ReadFail {
    Truncated,
    Invalid(String),
}

impl ReadFail {
    fn into_error(self, invalid: &dyn Fn(String) -> McurveError) -> McurveError {
        match self {
            ReadFail::Truncated => McurveError::TracksTruncated,
            ReadFail::Invalid(what) => invalid(what),
        }
    }
}

impl From<std::io::Error> for ReadFail {
    fn from(_: std::io::Error) -> Self {
        ReadFail::Truncated
    }
}

type Writer = BitWriter<Vec<u8>, BigEndian>;
type Reader<'a> = BitReader<std::io::Cursor<&'a [u8]>, BigEndian>;

fn bits(w: &mut Writer, count: u32, value: u64) {
    w.write_var(count, value).expect("writing to memory");
}

fn write_rotation(w: &mut Writer, track: &RotationTrack) {
    match track {
        RotationTrack::Rest => bits(w, 2, 0),
        RotationTrack::Constant(q) => {
            bits(w, 2, 1);
            bits(w, 5, 0);
            for v in q {
                bits(w, 32, u64::from(v.to_bits()));
            }
        }
        &RotationTrack::FixedConstant { bits: b, xyz } => {
            bits(w, 2, 1);
            bits(w, 5, u64::from(b));
            let mask = (1u64 << b) - 1;
            for c in xyz {
                bits(w, u32::from(b), c as u64 & mask);
            }
        }
        RotationTrack::Animated {
            reference,
            full,
            body,
        } => {
            bits(w, 2, if *full { 3 } else { 2 });
            for &c in reference {
                bits(w, 16, u64::from(c as u16));
            }
            write_body(w, body, if *full { 4 } else { 3 });
        }
    }
}

fn write_translation(w: &mut Writer, track: &TranslationTrack) {
    match track {
        TranslationTrack::Rest => bits(w, 2, 0),
        TranslationTrack::Constant(t) => {
            bits(w, 2, 1);
            for v in t {
                bits(w, 32, u64::from(v.to_bits()));
            }
        }
        TranslationTrack::Animated(body) => {
            bits(w, 2, 2);
            write_body(w, body, 3);
        }
    }
}

fn write_body(w: &mut Writer, body: &Body, channels: usize) {
    match body.basis {
        Basis::Samples => bits(w, 2, 0),
        Basis::Spline(s) => {
            bits(w, 2, if s.degree == 1 { 1 } else { 2 });
            bits(w, 24, u64::from(s.segments));
        }
    }
    bits(w, 16, u64::from(body.step));
    bits(w, 1, u64::from(body.order == 2));
    for c in 0..channels {
        let residuals = residuals(&body.values, channels, c, body.order);
        let k = best_rice_parameter(&residuals);
        bits(w, 5, u64::from(k));
        for u in residuals {
            write_rice(w, u, k);
        }
    }
}

fn read_rotation(
    r: &mut Reader,
    total: u64,
    frames: usize,
    version: u32,
) -> Result<RotationTrack, ReadFail> {
    Ok(match r.read_var::<u8>(2)? {
        0 => RotationTrack::Rest,
        1 => {
            // Version 3 says first how many bits each component takes (0: binary32).
            let b: u8 = if version >= 3 { r.read_var(5)? } else { 0 };
            if b != 0 {
                if !FIXED_CONSTANT_BITS.contains(&b) {
                    return Err(ReadFail::Invalid(format!("constant rotation in {b} bits")));
                }
                let mut xyz = [0i32; 3];
                for c in &mut xyz {
                    let u: u32 = r.read_var(u32::from(b))?;
                    // Sign-extended from `b` bits.
                    *c = ((u << (32 - u32::from(b))) as i32) >> (32 - u32::from(b));
                }
                if !fixed_fits(b, xyz) {
                    return Err(ReadFail::Invalid(format!(
                        "constant rotation {xyz:?} in {b} bits"
                    )));
                }
                return Ok(RotationTrack::FixedConstant { bits: b, xyz });
            }
            let mut q = [0.0f32; 4];
            for v in &mut q {
                *v = f32::from_bits(r.read_var(32)?);
            }
            let norm = q.iter().map(|v| v * v).sum::<f32>();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(ReadFail::Invalid(format!("constant rotation {q:?}")));
            }
            RotationTrack::Constant(q)
        }
        kind => {
            let full = kind == 3;
            let mut reference = [0i16; 3];
            for c in &mut reference {
                *c = r.read_var::<u16>(16)? as i16;
            }
            let body = read_body(r, total, frames, if full { 4 } else { 3 })?;
            RotationTrack::Animated {
                reference,
                full,
                body,
            }
        }
    })
}

fn read_translation(
    r: &mut Reader,
    total: u64,
    frames: usize,
) -> Result<TranslationTrack, ReadFail> {
    Ok(match r.read_var::<u8>(2)? {
        0 => TranslationTrack::Rest,
        1 => {
            let mut t = [0.0f32; 3];
            for v in &mut t {
                *v = f32::from_bits(r.read_var(32)?);
            }
            if !t.iter().all(|v| v.is_finite()) {
                return Err(ReadFail::Invalid(format!("constant translation {t:?}")));
            }
            TranslationTrack::Constant(t)
        }
        2 => TranslationTrack::Animated(read_body(r, total, frames, 3)?),
        _ => return Err(ReadFail::Invalid("unknown translation track kind 3".into())),
    })
}

fn read_body(r: &mut Reader, total: u64, frames: usize, channels: usize) -> Result<Body, ReadFail> {
    let basis = match r.read_var::<u8>(2)? {
        0 => Basis::Samples,
        kind @ (1 | 2) => {
            let segments: u32 = r.read_var(24)?;
            let degree = if kind == 1 { 1 } else { 3 };
            if segments == 0 || segments as usize > MAX_SEGMENTS_PER_FRAME * frames.max(1) {
                return Err(ReadFail::Invalid(format!(
                    "{segments} spline segments for {frames} frames"
                )));
            }
            Basis::Spline(Spline { degree, segments })
        }
        _ => return Err(ReadFail::Invalid("unknown basis 3".into())),
    };
    let step: u16 = r.read_var(16)?;
    let s = half::f16::from_bits(step);
    if !(s.is_finite() && s.to_f32() > 0.0) {
        return Err(ReadFail::Invalid(format!("quantisation step {s}")));
    }
    let order = if r.read_bit()? { 2 } else { 1 };
    let controls = basis.controls(frames);
    // Every value takes at least one bit: a claim beyond the bits left is refused before
    // anything is allocated for it.
    let needed = controls
        .saturating_mul(channels)
        .saturating_add(5 * channels) as u64;
    let position = r.position_in_bits().map_err(|_| ReadFail::Truncated)?;
    if needed > total.saturating_sub(position) {
        return Err(ReadFail::Invalid(format!(
            "{controls} control points of {channels} channels claimed, more than the {} bits left hold",
            total.saturating_sub(position)
        )));
    }
    let mut values = vec![0i32; controls * channels];
    for c in 0..channels {
        let k: u32 = r.read_var(5)?;
        let (mut a, mut b) = (0i64, 0i64); // the two previous values
        for i in 0..controls {
            let u = read_rice(r, k)?;
            let residual = unzigzag(u);
            let prediction = if order == 2 && i >= 2 { 2 * a - b } else { a };
            let value = prediction
                .checked_add(residual)
                .and_then(|v| i32::try_from(v).ok())
                .ok_or_else(|| ReadFail::Invalid("a quantised value overflows".into()))?;
            values[i * channels + c] = value;
            b = a;
            a = i64::from(value);
        }
    }
    Ok(Body {
        basis,
        step,
        order,
        values,
    })
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::formats::mcurve::tests::{framed, framed_as, hex, unhex};
    use crate::formats::mcurve::{
        from_bytes, take_all, to_bytes, Mcurve, McurveError, PayloadIn, HEADER_LEN,
    };

    #[test]
    fn rice_codes_round_trip_with_escapes() {
        let values: Vec<i32> = vec![0, 3, -7, 1 << 20, -(1 << 30), 5, 5, 6, i32::MAX, i32::MIN];
        for order in [1, 2] {
            let body = Body {
                basis: Basis::Samples,
                step: half::f16::from_f32(0.5).to_bits(),
                order,
                values: values.iter().flat_map(|&v| [v, v / -2, 1]).collect(),
            };
            let mut w = BitWriter::endian(Vec::new(), BigEndian);
            write_body(&mut w, &body, 3);
            w.byte_align().unwrap();
            let bytes = w.into_writer();
            let mut r = BitReader::endian(std::io::Cursor::new(&bytes[..]), BigEndian);
            let back = read_body(&mut r, bytes.len() as u64 * 8, values.len(), 3)
                .ok()
                .unwrap();
            assert_eq!(back, body);
            // Every cut of the bits fails cleanly.
            for cut in 0..bytes.len() {
                let mut r = BitReader::endian(std::io::Cursor::new(&bytes[..cut]), BigEndian);
                assert!(read_body(&mut r, cut as u64 * 8, values.len(), 3).is_err());
            }
        }
    }

    #[cfg(feature = "encode")]
    #[test]
    fn the_counted_bits_are_the_written_bits() {
        let values: Vec<i32> = (0..200).map(|i| (i * i) % 37 - 18).collect();
        let residuals = residuals(&values, 1, 0, 2);
        let body = Body {
            basis: Basis::Samples,
            step: half::f16::from_f32(0.1).to_bits(),
            order: 2,
            values,
        };
        let mut w = BitWriter::endian(Vec::new(), BigEndian);
        write_body(&mut w, &body, 1);
        w.byte_align().unwrap();
        let written = w.into_writer().len() as u64 * 8;
        let _ = residuals;
        let counted = 2 + 16 + 1 + coded_bits(&body.values, 1, 0).1;
        assert!(
            written >= counted && written < counted + 8,
            "{written} {counted}"
        );
    }

    /// A two-joint, three-frame track file with every kind of track: the hips' rotation
    /// animated (vector part, samples), their translation a linear spline of one span, the
    /// head's rotation constant, its translation at rest. Offsets are exact in f32, as the
    /// file stores them.
    fn tiny_tracks() -> TrackFile {
        tiny_tracks_with(RotationTrack::FixedConstant {
            bits: 12,
            xyz: [0, 1228, 0],
        })
    }

    /// [`tiny_tracks`] with the head's rotation `head_rotation`.
    fn tiny_tracks_with(head_rotation: RotationTrack) -> TrackFile {
        use Channel::*;
        let hips = Joint {
            name: "Hips".into(),
            parent: None,
            offset: DVec3::new(0.0, 90.0, 0.0),
            channels: vec![
                Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation,
            ],
            end_site: None,
        };
        let head = Joint {
            name: "Head".into(),
            parent: Some(0),
            offset: DVec3::new(0.0, 10.0, 0.0),
            channels: vec![Zrotation, Xrotation, Yrotation],
            end_site: Some(DVec3::new(0.0, 5.0, 0.0)),
        };
        TrackFile {
            skeleton: Skeleton::new(vec![hips, head]).unwrap(),
            timeline: Timeline::uniform(0.0, 0.5, 3).unwrap(),
            joints: vec![
                JointTracks {
                    rotation: RotationTrack::Animated {
                        reference: [0, 0, 16384],
                        full: false,
                        body: Body {
                            basis: Basis::Samples,
                            step: half::f16::from_f32(1.0 / 1024.0).to_bits(),
                            order: 1,
                            values: vec![0, 0, 0, 1, 0, -1, 2, 0, -3],
                        },
                    },
                    translation: TranslationTrack::Animated(Body {
                        basis: Basis::Spline(Spline {
                            degree: 1,
                            segments: 1,
                        }),
                        step: half::f16::from_f32(0.5).to_bits(),
                        order: 2,
                        values: vec![0, 180, 0, 10, 180, -20],
                    }),
                },
                JointTracks {
                    rotation: head_rotation,
                    translation: TranslationTrack::Rest,
                },
            ],
        }
    }

    /// The payload of a track file: its skeleton (deflated), timeline and bits.
    fn track_wire(bytes: &[u8]) -> TrackWire {
        match take_all::<PayloadIn>(&bytes[HEADER_LEN..]).unwrap() {
            PayloadIn::Tracks(wire) => wire,
            PayloadIn::Windows(_) => panic!("windows, not tracks"),
        }
    }

    #[test]
    fn track_files_round_trip() {
        let file = tiny_tracks();
        let bytes = to_bytes(&file).unwrap();
        let back = from_bytes(&bytes).unwrap();
        assert_eq!(back.skeleton(), &file.skeleton);
        assert_eq!(back.timeline(), &file.timeline);
        assert_eq!(back, Mcurve::Tracks(file.clone()));
        assert_eq!(to_bytes(&back).unwrap(), bytes);
        assert_eq!(back.into_windows(), None);
        // A version-1 file cannot hold tracks: the same payload under version 1 is refused.
        assert!(from_bytes(&framed(&bytes[HEADER_LEN..])).is_err());
    }

    /// The payload of [`tiny_tracks`] up to its track bits: the kind, skeleton and timeline.
    macro_rules! tiny_tracks_head {
        () => {
            "
        01                                           # payload: Tracks
        36                                           # skeleton: 54 bytes, deflated
        2dc9b11100100c85e148c21c46419535             #   (TINY_TRACKS_SKELETON_HEX inflated)
        dc51e8dc59c810062427aff88aff21cb
        980bfe4e510338f4c4c0d26b7376c5ac
        d2eb5676522f
        00 0000000000000000 000000000000e03f 03      # timeline: Uniform, start 0, step 0.5, len 3
            "
        };
    }

    /// [`tiny_tracks`] as this crate writes it: hex bytes, `#` comments.
    const TINY_TRACKS_HEX: &str = concat!(
        "894d43555256450a 03000000 6a000000 98c44c67  # magic, version 3, length 106, CRC-32",
        tiny_tracks_head!(),
        "1f                                           # tracks: 31 bytes
         8000000010000140001b0001748000009c00461a1f68 #   (TINY_TRACKS_BITS)
         00187bac0004cc0000"
    );

    /// [`tiny_tracks`] with an f32 constant as version 2 wrote it (its constants take no
    /// precision field): still read.
    const TINY_TRACKS_V2_HEX: &str = concat!(
        "894d43555256450a 02000000 75000000 d172c5fa  # magic, version 2, length 117, CRC-32",
        tiny_tracks_head!(),
        "2a                                           # tracks: 42 bytes
         8000000010000140001b0001748000009c00461a1f68 #   (the bits of version 2)
         00187ba000000007e333334000000007e99999a0"
    );

    /// The skeleton of [`tiny_tracks`] before deflating: postcard, offsets in f32.
    const TINY_TRACKS_SKELETON_HEX: &str = "
        02                                           # 2 joints
        04 48697073 00                               #   name \"Hips\", parent None
        00000000 0000b442 00000000                   #   offset (0, 90, 0)
        06 00 01 02 05 03 04                         #   6 channels: Xp Yp Zp Zr Xr Yr
        00                                           #   end site None
        04 48656164 01 00                            #   name \"Head\", parent Some(0)
        00000000 00002041 00000000                   #   offset (0, 10, 0)
        03 05 03 04                                  #   3 channels: Zr Xr Yr
        01 00000000 0000a040 00000000                #   end site Some((0, 5, 0))
    ";

    /// The track bits of [`tiny_tracks`], most significant first, then zeros to a byte:
    /// binary digits, `#` comments. Rice codes: `k` (5 bits), then per residual its quotient
    /// in unary (ones ended by a zero) and its `k` low bits.
    const TINY_TRACKS_BITS: &str = "
        10                                           # Hips rotation: animated, vector part
        0000000000000000 0000000000000000            #   reference x 0, y 0,
        0100000000000000                             #   z 16384 (of 32767)
        00 0001010000000000 0                        #   samples, step 0x1400 (2^-10), order 1
        00000 0 110 110                              #   x: k 0, residuals 0 +1 +1 (zig-zag 0 2 2)
        00000 0 0 0                                  #   y: k 0, 0 0 0
        00000 0 10 1110                              #   z: k 0, 0 -1 -2 (zig-zag 0 1 3)
        10                                           # Hips translation: animated
        01 000000000000000000000001                  #   linear spline of 1 segment (2 controls)
        0011100000000000 1                           #   step 0x3800 (0.5), order 2
        00011 0 000 110 100                          #   x: k 3, 0 +10 (zig-zag 0 20)
        00111 110 1101000 0 0000000                  #   y: k 7, +180 0 (zig-zag 360 0)
        00011 0 000 11110 111                        #   z: k 3, 0 -20 (zig-zag 0 39)
        01 01100                                     # Head rotation: constant in 12 bits a value
        000000000000 010011001100 000000000000       #   x 0, y 1228, z 0 (of 2047; w restored)
        00                                           # Head translation: rest
        00                                           # to a byte
    ";

    /// Pins the track wire format: the file, its skeleton and its bits. Any change shows
    /// here and must bump `FORMAT_VERSION` (and update section 9 of `docs/mcurve.md`).
    #[test]
    fn track_bytes_are_pinned() {
        let bytes = to_bytes(&tiny_tracks()).unwrap();
        assert_eq!(hex(&bytes), hex(&unhex(TINY_TRACKS_HEX)));
        let wire = track_wire(&bytes);
        let skeleton = miniz_oxide::inflate::decompress_to_vec(&wire.skeleton).unwrap();
        assert_eq!(hex(&skeleton), hex(&unhex(TINY_TRACKS_SKELETON_HEX)));
        let bits: String = wire.bits.iter().map(|b| format!("{b:08b}")).collect();
        let expected: String = TINY_TRACKS_BITS
            .lines()
            .flat_map(|line| line.split('#').next())
            .flat_map(str::split_whitespace)
            .collect();
        assert_eq!(bits, expected);
        // The pinned bytes read back as the file.
        let back = from_bytes(&unhex(TINY_TRACKS_HEX)).unwrap();
        assert_eq!(back, Mcurve::Tracks(tiny_tracks()));
    }

    /// Version-2 track files (constants in f32 with no precision field) still read, and are
    /// written again as version 3 with the f32 constant kept.
    #[test]
    fn version_2_track_files_still_read() {
        let v2 = tiny_tracks_with(RotationTrack::Constant([0.0, 0.6, 0.0, 0.8]));
        let back = from_bytes(&unhex(TINY_TRACKS_V2_HEX)).unwrap();
        assert_eq!(back, Mcurve::Tracks(v2.clone()));
        let again = from_bytes(&to_bytes(&v2).unwrap()).unwrap();
        assert_eq!(again, Mcurve::Tracks(v2));
        // The same payload read as version 3 takes the f32's first bits for a precision.
        let payload = &unhex(TINY_TRACKS_V2_HEX)[HEADER_LEN..];
        assert_ne!(from_bytes(&framed_as(3, payload)).ok(), Some(back));
    }

    /// A fixed-point constant decodes to the unit rotation nearest its integers, and the
    /// encoder's rounding finds the integers of a rotation back.
    #[test]
    #[cfg(feature = "encode")]
    fn fixed_constants_round_trip() {
        let q = glam::DQuat::from_euler(glam::EulerRot::ZXY, 0.3, -1.2, 2.5);
        for bits in FIXED_CONSTANT_BITS {
            let xyz = to_fixed(q, bits);
            let back = fixed_rotation(bits, xyz).as_dquat();
            // Twice the sine of half the angle between them (as the encoder measures).
            let error = 2.0 * (q.conjugate() * back).xyz().length();
            // Half a step per component; restoring `w` multiplies it by up to `1 / w`.
            let step = 1.0 / f64::from((1 << (bits - 1)) - 1);
            assert!(error < 2.0 * step / q.w.abs(), "{bits} bits: {error}");
            assert_eq!(to_fixed(back, bits), xyz, "{bits} bits");
        }
        // The animated tracks' references are the same fixed point at 16 bits, to the bit as
        // version 2 decoded them.
        let stored = [1200i16, -300, 16000];
        let v = glam::Vec3::new(1200.0, -300.0, 16000.0) / 32767.0;
        let w = (1.0 - v.length_squared()).max(0.0).sqrt();
        assert_eq!(
            glam::Quat::from_xyzw(v.x, v.y, v.z, w).normalize(),
            fixed_rotation(16, stored.map(i32::from))
        );
    }

    /// Every cut and every flipped byte of a track file is an error; past the checksum (its
    /// length and CRC recomputed), every cut of the payload and every flipped bit of the
    /// skeleton, timeline or tracks is an error or another valid file, never a panic.
    #[test]
    fn damaged_track_files_are_errors() {
        let bytes = to_bytes(&tiny_tracks()).unwrap();
        for len in 1..bytes.len() {
            match from_bytes(&bytes[..len]) {
                Err(McurveError::Truncated { got, .. }) => assert_eq!(got, len as u64),
                other => panic!("{len} bytes: {other:?}"),
            }
        }
        for i in HEADER_LEN..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            assert!(
                matches!(from_bytes(&bad), Err(McurveError::Checksum { .. })),
                "byte {i}"
            );
        }
        let payload = &bytes[HEADER_LEN..];
        for len in 0..payload.len() {
            assert!(
                from_bytes(&framed_as(3, &payload[..len])).is_err(),
                "payload cut to {len} bytes"
            );
        }
        let mut rejected = 0;
        for i in 0..payload.len() {
            for bit in 0..8 {
                let mut bad = payload.to_vec();
                bad[i] ^= 1 << bit;
                match from_bytes(&framed_as(3, &bad)) {
                    Err(_) => rejected += 1,
                    Ok(file) => {
                        let written = to_bytes(&file).unwrap();
                        assert_eq!(from_bytes(&written).unwrap(), file, "byte {i} bit {bit}");
                    }
                }
            }
        }
        // The kind tag, the deflated skeleton and the lengths leave little that still reads.
        assert!(rejected > 8 * payload.len() / 2, "{rejected} rejected");
    }
}
