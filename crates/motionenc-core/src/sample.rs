//! Poses from an error-bounded track file at any time: what an engine calls every frame.
//!
//! [`Sampler::new`] expands the file's quantised integers once into f32 control points;
//! [`Sampler::sample_into`] then writes every joint's local rotation and translation at a time
//! into the caller's [`LocalPose`], without allocating. The encoder checks its bound through
//! this same code, so what a reader samples is what was measured.
//!
//! ```no_run
//! use motionenc_core::formats::mcurve::{self, Mcurve};
//! use motionenc_core::sample::{LocalPose, Sampler};
//! let Mcurve::Tracks(file) = mcurve::read("walk.mcurve".as_ref()).unwrap() else { panic!() };
//! let sampler = Sampler::new(&file);
//! let mut pose = LocalPose::new(sampler.skeleton().len());
//! sampler.sample_into(0.5 * sampler.duration(), &mut pose);
//! ```

use glam::{DVec3, Quat, Vec3, Vec4};

use crate::clip::{Clip, ClipError};
use crate::curve::bspline::{cubic_weights, Spline};
use crate::formats::tracks::{Basis, Body, RotationTrack, TrackFile, TranslationTrack};
use crate::skeleton::Skeleton;
use crate::timeline::Timeline;

/// Every joint's local rotation and translation, f32 for engines (with the sampler's
/// scratch space, so that sampling never allocates after the first call).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalPose {
    pub rotations: Vec<Quat>,
    pub translations: Vec<Vec3>,
    scratch: Vec<f32>,
}

impl LocalPose {
    /// A pose of `joints` identity rotations and zero translations.
    #[must_use]
    pub fn new(joints: usize) -> LocalPose {
        LocalPose {
            rotations: vec![Quat::IDENTITY; joints],
            translations: vec![Vec3::ZERO; joints],
            scratch: Vec::new(),
        }
    }
}

/// Samples a [`TrackFile`] at any time.
#[derive(Clone, Debug)]
pub struct Sampler {
    skeleton: Skeleton,
    timeline: Timeline,
    /// The pose of the tracks that do not move (the others are overwritten).
    fixed: LocalPose,
    groups: Vec<Group>,
    /// The widest group's row.
    width: usize,
}

/// Where a time falls: the neighbouring frames and the clip's span.
#[derive(Clone, Copy, Debug)]
pub(crate) struct At {
    frame: usize,
    frac: f32,
    /// Position in the span `[0, 1]`.
    u: f64,
}

impl At {
    /// Position in the clip's span, from 0 at the first frame to 1 at the last.
    #[must_use]
    #[inline]
    pub(crate) fn u(&self) -> f64 {
        self.u
    }

    /// Where file time `t` falls on `timeline` (clamped to its span).
    #[must_use]
    #[inline]
    pub(crate) fn new(timeline: &Timeline, t: f64) -> At {
        let (start, end) = timeline.span();
        let (frame, frac) = timeline.locate(t);
        let span = end - start;
        let u = if span > 0.0 {
            ((t - start) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        At {
            frame,
            frac: frac as f32,
            u,
        }
    }
}

/// The f32 control points of an animated track.
#[derive(Clone, Debug)]
pub(crate) struct Controls {
    basis: Basis,
    channels: usize,
    values: Vec<f32>,
}

impl Controls {
    pub(crate) fn new(body: &Body, channels: usize) -> Controls {
        let step = body.step();
        Controls {
            basis: body.basis,
            channels,
            values: body.values.iter().map(|&n| n as f32 * step).collect(),
        }
    }

    /// The curve's `channels` values at `at`, written into `out`.
    #[inline]
    pub(crate) fn eval(&self, at: &At, out: &mut [f32; 4]) {
        let c = self.channels;
        let terms = Terms::new(self.basis, self.values.len() / c, at);
        for (k, o) in out.iter_mut().enumerate().take(c) {
            let mut sum = terms.w[0] * self.values[terms.rows[0] * c + k];
            for r in 1..terms.count {
                sum += terms.w[r] * self.values[terms.rows[r] * c + k];
            }
            *o = sum;
        }
    }
}

/// The control points acting at a time and their weights: what every track of one basis
/// shares, so the sampler computes it once per basis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Terms {
    rows: [usize; 4],
    w: [f32; 4],
    count: usize,
}

impl Terms {
    /// The terms of `basis` with `controls` control points at `at`.
    #[inline]
    pub(crate) fn new(basis: Basis, controls: usize, at: &At) -> Terms {
        match basis {
            Basis::Samples | Basis::SmoothSamples if at.frame + 1 >= controls => Terms {
                rows: [at.frame.min(controls - 1), 0, 0, 0],
                w: [1.0, 0.0, 0.0, 0.0],
                count: 1,
            },
            Basis::Samples => Terms {
                rows: [at.frame, at.frame + 1, 0, 0],
                w: [1.0 - at.frac, at.frac, 0.0, 0.0],
                count: 2,
            },
            Basis::SmoothSamples => {
                let (i, f) = (at.frame, at.frac);
                let (f2, f3) = (f * f, f * f * f);
                Terms {
                    rows: [i.saturating_sub(1), i, i + 1, (i + 2).min(controls - 1)],
                    w: [
                        0.5 * (-f3 + 2.0 * f2 - f),
                        0.5 * (3.0 * f3 - 5.0 * f2 + 2.0),
                        0.5 * (-3.0 * f3 + 4.0 * f2 + f),
                        0.5 * (f3 - f2),
                    ],
                    count: 4,
                }
            }
            Basis::Spline(Spline { degree, segments }) => {
                // `u` is in [0, 1]: truncation is the floor.
                let x = at.u * f64::from(segments);
                let i = (x as usize).min(segments as usize - 1);
                let f = (x - i as f64) as f32;
                if degree == 1 {
                    Terms {
                        rows: [i, i + 1, 0, 0],
                        w: [1.0 - f, f, 0.0, 0.0],
                        count: 2,
                    }
                } else {
                    Terms {
                        rows: [i, i + 1, i + 2, i + 3],
                        w: cubic_weights(f),
                        count: 4,
                    }
                }
            }
        }
    }
}

/// The tracks of one basis, their control points interleaved row by row (one row per control
/// point, every track's channels side by side), so one pose reads a few contiguous rows.
#[derive(Clone, Debug)]
struct Group {
    basis: Basis,
    controls: usize,
    /// Channels per row.
    width: usize,
    values: Vec<f32>,
    /// The tracks by kind, so that each kind is one loop without branches.
    vectors: Vec<Lane>,
    quaternions: Vec<Lane>,
    translations: Vec<Lane>,
}

/// One track of a group: which joint it drives, where its channels start in a row, and its
/// reference rotation (identity for translations).
#[derive(Clone, Copy, Debug)]
struct Lane {
    reference: Quat,
    joint: usize,
    offset: usize,
}

#[derive(Clone, Copy, Debug)]
enum LaneKind {
    Rotation { reference: Quat, full: bool },
    Translation,
}

/// A joint's rotation, ready to sample.
#[derive(Clone, Debug)]
pub(crate) enum RotationCurve {
    Fixed(Quat),
    Relative {
        reference: Quat,
        full: bool,
        controls: Controls,
    },
}

/// A joint's translation, ready to sample.
#[derive(Clone, Debug)]
pub(crate) enum TranslationCurve {
    Fixed(Vec3),
    Curve(Controls),
}

/// The reference rotation stored as `x, y, z` times 32767 with `w >= 0`.
#[must_use]
pub(crate) fn reference_rotation(stored: [i16; 3]) -> Quat {
    let v = Vec3::new(
        f32::from(stored[0]),
        f32::from(stored[1]),
        f32::from(stored[2]),
    ) / 32767.0;
    let w = (1.0 - v.length_squared()).max(0.0).sqrt();
    Quat::from_xyzw(v.x, v.y, v.z, w).normalize()
}

impl RotationCurve {
    pub(crate) fn new(track: &RotationTrack) -> RotationCurve {
        match track {
            RotationTrack::Rest => RotationCurve::Fixed(Quat::IDENTITY),
            RotationTrack::Constant(q) => RotationCurve::Fixed(Quat::from_array(*q).normalize()),
            RotationTrack::Animated {
                reference,
                full,
                body,
            } => RotationCurve::Relative {
                reference: reference_rotation(*reference),
                full: *full,
                controls: Controls::new(body, if *full { 4 } else { 3 }),
            },
        }
    }

    #[inline]
    pub(crate) fn eval(&self, at: &At) -> Quat {
        match self {
            RotationCurve::Fixed(q) => *q,
            RotationCurve::Relative {
                reference,
                full,
                controls,
            } => {
                let mut out = [0.0; 4];
                controls.eval(at, &mut out);
                let relative = if *full {
                    Quat::from_array(out).normalize()
                } else {
                    relative_from_vector(Vec3::new(out[0], out[1], out[2]))
                };
                *reference * relative
            }
        }
    }
}

/// The unit quaternion `(v, sqrt(1 - |v|^2))`, or `v` normalised with `w = 0` when
/// `|v| > 1`.
#[must_use]
#[inline]
pub(crate) fn relative_from_vector(v: Vec3) -> Quat {
    let n2 = v.length_squared();
    if n2 > 1.0 {
        let v = v / n2.sqrt();
        Quat::from_xyzw(v.x, v.y, v.z, 0.0)
    } else {
        Quat::from_xyzw(v.x, v.y, v.z, (1.0 - n2).sqrt())
    }
}

impl TranslationCurve {
    pub(crate) fn new(track: &TranslationTrack, offset: DVec3) -> TranslationCurve {
        match track {
            TranslationTrack::Rest => TranslationCurve::Fixed(offset.as_vec3()),
            TranslationTrack::Constant(t) => TranslationCurve::Fixed(Vec3::from_array(*t)),
            TranslationTrack::Animated(body) => TranslationCurve::Curve(Controls::new(body, 3)),
        }
    }

    #[inline]
    pub(crate) fn eval(&self, at: &At) -> Vec3 {
        match self {
            TranslationCurve::Fixed(t) => *t,
            TranslationCurve::Curve(controls) => {
                let mut out = [0.0; 4];
                controls.eval(at, &mut out);
                Vec3::new(out[0], out[1], out[2])
            }
        }
    }
}

impl Sampler {
    /// Expands the file's tracks (once) for sampling.
    #[must_use]
    pub fn new(file: &TrackFile) -> Sampler {
        let joints = file.skeleton.joints();
        let frames = file.timeline.len();
        let mut fixed = LocalPose::new(joints.len());
        let mut groups: Vec<Group> = Vec::new();
        let mut add = |joint: usize, kind: LaneKind, controls: Controls| {
            let at = match groups.iter().position(|g| g.basis == controls.basis) {
                Some(at) => at,
                None => {
                    groups.push(Group {
                        basis: controls.basis,
                        controls: controls.basis.controls(frames),
                        width: 0,
                        values: Vec::new(),
                        vectors: Vec::new(),
                        quaternions: Vec::new(),
                        translations: Vec::new(),
                    });
                    groups.len() - 1
                }
            };
            let group = &mut groups[at];
            let (lanes, reference) = match kind {
                LaneKind::Rotation {
                    reference,
                    full: false,
                } => (&mut group.vectors, reference),
                LaneKind::Rotation {
                    reference,
                    full: true,
                } => (&mut group.quaternions, reference),
                LaneKind::Translation => (&mut group.translations, Quat::IDENTITY),
            };
            lanes.push(Lane {
                reference,
                joint,
                offset: group.width,
            });
            // Re-interleave: rows grow by this track's channels.
            let (old, c) = (group.width, controls.channels);
            let mut values = Vec::with_capacity(group.controls * (old + c));
            for row in 0..group.controls {
                values.extend_from_slice(&group.values[row * old..row * old + old]);
                values.extend_from_slice(&controls.values[row * c..row * c + c]);
            }
            group.values = values;
            group.width += c;
        };
        for (j, (tracks, joint)) in file.joints.iter().zip(joints).enumerate() {
            match RotationCurve::new(&tracks.rotation) {
                RotationCurve::Fixed(q) => fixed.rotations[j] = q,
                RotationCurve::Relative {
                    reference,
                    full,
                    controls,
                } => add(j, LaneKind::Rotation { reference, full }, controls),
            }
            match TranslationCurve::new(&tracks.translation, joint.offset) {
                TranslationCurve::Fixed(t) => fixed.translations[j] = t,
                TranslationCurve::Curve(controls) => add(j, LaneKind::Translation, controls),
            }
        }
        // Rows padded to a multiple of four channels, for sampling four at a time.
        for group in &mut groups {
            let (old, padded) = (group.width, group.width.div_ceil(4) * 4);
            let mut values = Vec::with_capacity(group.controls * padded);
            for row in group.values.chunks_exact(old.max(1)).take(group.controls) {
                values.extend_from_slice(row);
                values.extend(std::iter::repeat_n(0.0, padded - old));
            }
            group.values = values;
            group.width = padded;
        }
        let width = groups.iter().map(|g| g.width).max().unwrap_or(0);
        Sampler {
            skeleton: file.skeleton.clone(),
            timeline: file.timeline.clone(),
            fixed,
            groups,
            width,
        }
    }

    /// The joint hierarchy the poses are for.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The timestamps of the clip that was encoded.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// Seconds from the first frame to the last.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.timeline.duration()
    }

    /// The pose at `t` seconds from the first frame (clamped to the clip), written into
    /// `pose` (which must have one entry per joint).
    ///
    /// # Panics
    /// If `pose` was not made for this skeleton (`LocalPose::new(sampler.skeleton().len())`).
    #[inline]
    pub fn sample_into(&self, t: f64, pose: &mut LocalPose) {
        self.sample_at_file_time(self.timeline.time(0) + t, pose);
    }

    /// The pose at file time `t` (the timeline's own clock, which may not start at 0).
    pub fn sample_at_file_time(&self, t: f64, pose: &mut LocalPose) {
        let at = At::new(&self.timeline, t);
        pose.rotations.copy_from_slice(&self.fixed.rotations);
        pose.translations.copy_from_slice(&self.fixed.translations);
        if pose.scratch.len() < self.width {
            pose.scratch.resize(self.width, 0.0);
        }
        for group in &self.groups {
            let terms = Terms::new(group.basis, group.controls, &at);
            let w = group.width;
            let sum = &mut pose.scratch[..w];
            let row = |r: usize| &group.values[terms.rows[r] * w..terms.rows[r] * w + w];
            // Four channels at a time (rows are padded to a multiple of four).
            let rows: [&[f32]; 4] = std::array::from_fn(|r| row(r.min(terms.count - 1)));
            let tw = terms.w;
            let at4 = |r: usize, i: usize| Vec4::from_slice(&rows[r][i..i + 4]);
            for (k, out) in sum.chunks_exact_mut(4).enumerate() {
                let i = 4 * k;
                let acc = match terms.count {
                    1 => at4(0, i) * tw[0],
                    2 => at4(0, i) * tw[0] + at4(1, i) * tw[1],
                    _ => {
                        at4(0, i) * tw[0]
                            + at4(1, i) * tw[1]
                            + at4(2, i) * tw[2]
                            + at4(3, i) * tw[3]
                    }
                };
                acc.write_to_slice(out);
            }
            for lane in &group.vectors {
                let v = &sum[lane.offset..lane.offset + 3];
                pose.rotations[lane.joint] =
                    lane.reference * relative_from_vector(Vec3::new(v[0], v[1], v[2]));
            }
            for lane in &group.quaternions {
                let v = &sum[lane.offset..lane.offset + 4];
                pose.rotations[lane.joint] =
                    lane.reference * Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize();
            }
            for lane in &group.translations {
                let v = &sum[lane.offset..lane.offset + 3];
                pose.translations[lane.joint] = Vec3::new(v[0], v[1], v[2]);
            }
        }
    }

    /// The clip sampled at the (file) times of `timeline`, in f64.
    pub fn clip(&self, timeline: &Timeline) -> Result<Clip, ClipError> {
        let joints = self.skeleton.len();
        let mut pose = LocalPose::new(joints);
        let mut rotations = Vec::with_capacity(timeline.len() * joints);
        let mut translations = Vec::with_capacity(timeline.len() * joints);
        for i in 0..timeline.len() {
            self.sample_at_file_time(timeline.time(i), &mut pose);
            rotations.extend(pose.rotations.iter().map(|q| q.as_dquat()));
            translations.extend(pose.translations.iter().map(|t| t.as_dvec3()));
        }
        Clip::new(
            self.skeleton.clone(),
            timeline.clone(),
            rotations,
            translations,
        )
    }
}
