//! Error-bounded track files, sampled: every animated track's control points expanded once
//! into f32 rows, then summed four channels at a time for each pose. The encoder checks its
//! bound through this same code, so what a reader samples is what was measured.

use glam::{DVec3, Mat4, Quat, Vec3, Vec4};

use super::LocalPose;
use crate::curve::bspline::{cubic_weights, Spline};
use crate::formats::tracks::{
    fixed_rotation, Basis, Body, RotationTrack, TrackFile, TranslationTrack,
};
use crate::timeline::Timeline;

/// A [`TrackFile`] ready to sample.
#[derive(Clone, Debug)]
pub(crate) struct Tracks {
    /// The pose of the tracks that do not move (the others are overwritten).
    fixed: LocalPose,
    groups: Vec<Group>,
    /// The animated tracks by kind, so that each kind is one loop without branches; their
    /// offsets are into the row of every group's sums side by side.
    vectors: Vec<VectorBlock>,
    quaternions: Vec<Lane>,
    translations: Vec<Lane>,
    /// The length of that row.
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
    #[cfg(feature = "encode")]
    #[must_use]
    #[inline]
    pub(crate) fn u(&self) -> f64 {
        self.u
    }

    /// Where file time `t` falls on `timeline` (clamped to its span).
    #[must_use]
    #[inline]
    pub(crate) fn new(timeline: &Timeline, t: f64) -> At {
        match *timeline {
            // One division instead of a search: what an engine calls every frame.
            Timeline::Uniform { start, step, len } if len > 1 => {
                let last = (len - 1) as f64;
                let x = ((t - start) / step).clamp(0.0, last);
                let frame = (x as usize).min(len - 2);
                At {
                    frame,
                    frac: (x - frame as f64) as f32,
                    u: x / last,
                }
            }
            _ => {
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
    }
}

/// The f32 control points of an animated track.
#[derive(Clone, Debug)]
pub(crate) struct Controls {
    basis: Basis,
    channels: usize,
    /// Rows of `channels` values, padded by [`padded_rows`].
    values: Vec<f32>,
}

/// Rows `rows` padded so that every time reads whole rows `first..first + count` of
/// [`Terms`] without a branch: the last row repeated once after them (linear samples at the
/// last frame read one row past it), which is what clamping the row index would read.
fn padded_rows(rows: &[f32], width: usize) -> Vec<f32> {
    let last = &rows[rows.len() - width..];
    let mut out = Vec::with_capacity(rows.len() + width);
    out.extend_from_slice(rows);
    out.extend_from_slice(last);
    out
}

impl Controls {
    pub(crate) fn new(body: &Body, channels: usize) -> Controls {
        let step = body.step();
        let rows: Vec<f32> = body.values.iter().map(|&n| n as f32 * step).collect();
        Controls {
            basis: body.basis,
            channels,
            values: padded_rows(&rows, channels),
        }
    }

    /// The curve's `channels` values at `at`, written into `out`.
    #[cfg(any(test, feature = "encode"))]
    #[inline]
    pub(crate) fn eval(&self, at: &At, out: &mut [f32; 4]) {
        let c = self.channels;
        let terms = Terms::new(self.basis, at);
        let rows = &self.values[terms.first * c..(terms.first + terms.count) * c];
        for (k, o) in out.iter_mut().enumerate().take(c) {
            let mut sum = terms.w[0] * rows[k];
            for r in 1..terms.count {
                sum += terms.w[r] * rows[r * c + k];
            }
            *o = sum;
        }
    }
}

/// The rows acting at a time (`first..first + count` of the padded rows) and their weights:
/// what every track of one basis shares, so the sampler computes it once per basis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Terms {
    first: usize,
    count: usize,
    w: [f32; 4],
}

impl Terms {
    /// The terms of `basis` at `at`.
    #[inline]
    pub(crate) fn new(basis: Basis, at: &At) -> Terms {
        let (i, f) = (at.frame, at.frac);
        match basis {
            Basis::Samples => Terms {
                first: i,
                count: 2,
                w: [1.0 - f, f, 0.0, 0.0],
            },
            Basis::Spline(Spline { degree, segments }) => {
                // `u` is in [0, 1]: truncation is the floor.
                let x = at.u * f64::from(segments);
                let i = (x as usize).min(segments as usize - 1);
                let f = (x - i as f64) as f32;
                if degree == 1 {
                    Terms {
                        first: i,
                        count: 2,
                        w: [1.0 - f, f, 0.0, 0.0],
                    }
                } else {
                    Terms {
                        first: i,
                        count: 4,
                        w: cubic_weights(f),
                    }
                }
            }
        }
    }
}

/// The tracks of one basis, their control points interleaved row by row (one row per control
/// point, every track's channels side by side, each track in four channels), so one pose
/// reads a few contiguous rows four channels at a time, and every track is read back from
/// the one aligned store that summed it.
#[derive(Clone, Debug)]
struct Group {
    basis: Basis,
    /// Channels per row.
    width: usize,
    /// Rows padded by [`padded_rows`].
    values: Vec<f32>,
    /// Where the group's row of sums starts in the pose's scratch row.
    start: usize,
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
    fixed_rotation(16, stored.map(i32::from))
}

impl RotationCurve {
    pub(crate) fn new(track: &RotationTrack) -> RotationCurve {
        match track {
            RotationTrack::Rest => RotationCurve::Fixed(Quat::IDENTITY),
            RotationTrack::Constant(q) => RotationCurve::Fixed(Quat::from_array(*q).normalize()),
            &RotationTrack::FixedConstant { bits, xyz } => {
                RotationCurve::Fixed(fixed_rotation(bits, xyz))
            }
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

    #[cfg(any(test, feature = "encode"))]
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
                product(*reference, relative)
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

/// `r * q`, with the operations in the order [`VectorBlock`] does them four at a time, so
/// that the encoder's check of one track and the sampler agree to the bit.
#[must_use]
#[inline]
pub(crate) fn product(r: Quat, q: Quat) -> Quat {
    let (r, q) = (r.to_array(), q.to_array());
    let [rx, ry, rz, rw] = r;
    let [qx, qy, qz, qw] = q;
    Quat::from_xyzw(
        rw * qx + rx * qw + ry * qz - rz * qy,
        rw * qy - rx * qz + ry * qw + rz * qx,
        rw * qz + rx * qy - ry * qx + rz * qw,
        rw * qw - rx * qx - ry * qy - rz * qz,
    )
}

/// Four rotation tracks stored as vector parts, sampled together: the vectors transposed
/// into one register per component, so that each step of completing and rotating them acts
/// on four tracks at once.
#[derive(Clone, Copy, Debug)]
struct VectorBlock {
    joints: [usize; 4],
    /// Where each track's `x, y, z` are in the row of sums.
    offsets: [usize; 4],
    /// The reference rotations, one component per register: `x, y, z, w`.
    reference: [Vec4; 4],
}

impl VectorBlock {
    /// Blocks of `lanes`, the last one filled up by repeating its last lane (which writes the
    /// same rotation twice).
    fn blocks(lanes: &[Lane]) -> Vec<VectorBlock> {
        lanes
            .chunks(4)
            .map(|chunk| {
                let lane = |k: usize| chunk[k.min(chunk.len() - 1)];
                let component = |c: usize| {
                    Vec4::from_array(std::array::from_fn(|k| lane(k).reference.to_array()[c]))
                };
                VectorBlock {
                    joints: std::array::from_fn(|k| lane(k).joint),
                    offsets: std::array::from_fn(|k| lane(k).offset),
                    reference: std::array::from_fn(component),
                }
            })
            .collect()
    }

    /// The four rotations from `sums`, written into `rotations`.
    #[inline]
    fn sample(&self, sums: &[f32], rotations: &mut [Quat]) {
        let load = |k: usize| Vec4::from_slice(&sums[self.offsets[k]..self.offsets[k] + 4]);
        let v = Mat4::from_cols(load(0), load(1), load(2), load(3)).transpose();
        let (x, y, z) = (v.x_axis, v.y_axis, v.z_axis);
        let n2 = x * x + y * y + z * z;
        if n2.cmpgt(Vec4::ONE).any() {
            // Quantisation pushed a vector past the unit ball: rare, one track at a time.
            for k in 0..4 {
                let relative = relative_from_vector(Vec3::new(x[k], y[k], z[k]));
                let r = Quat::from_vec4(Vec4::new(
                    self.reference[0][k],
                    self.reference[1][k],
                    self.reference[2][k],
                    self.reference[3][k],
                ));
                rotations[self.joints[k]] = product(r, relative);
            }
            return;
        }
        let c = Vec4::ONE - n2;
        let w = Vec4::new(c.x.sqrt(), c.y.sqrt(), c.z.sqrt(), c.w.sqrt());
        let [rx, ry, rz, rw] = self.reference;
        let q = Mat4::from_cols(
            rw * x + rx * w + ry * z - rz * y,
            rw * y - rx * z + ry * w + rz * x,
            rw * z + rx * y - ry * x + rz * w,
            rw * w - rx * x - ry * y - rz * z,
        )
        .transpose();
        for k in 0..4 {
            rotations[self.joints[k]] = Quat::from_vec4(q.col(k));
        }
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

    #[cfg(any(test, feature = "encode"))]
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

impl Tracks {
    /// Expands the file's tracks (once) for sampling.
    pub(crate) fn new(file: &TrackFile) -> Tracks {
        let joints = file.skeleton.joints();
        let mut fixed = LocalPose::new(joints.len());
        let mut animated: Vec<(usize, LaneKind, Controls)> = Vec::new();
        for (j, (tracks, joint)) in file.joints.iter().zip(joints).enumerate() {
            match RotationCurve::new(&tracks.rotation) {
                RotationCurve::Fixed(q) => fixed.rotations[j] = q,
                RotationCurve::Relative {
                    reference,
                    full,
                    controls,
                } => animated.push((j, LaneKind::Rotation { reference, full }, controls)),
            }
            match TranslationCurve::new(&tracks.translation, joint.offset) {
                TranslationCurve::Fixed(t) => fixed.translations[j] = t,
                TranslationCurve::Curve(controls) => {
                    animated.push((j, LaneKind::Translation, controls));
                }
            }
        }
        let mut vectors = Vec::new();
        let mut sampler = Tracks {
            fixed,
            groups: Vec::new(),
            vectors: Vec::new(),
            quaternions: Vec::new(),
            translations: Vec::new(),
            width: 0,
        };
        let mut bases: Vec<Basis> = Vec::new();
        for (_, _, c) in &animated {
            if !bases.contains(&c.basis) {
                bases.push(c.basis);
            }
        }
        for basis in bases {
            let members: Vec<&(usize, LaneKind, Controls)> = animated
                .iter()
                .filter(|(_, _, c)| c.basis == basis)
                .collect();
            let start = sampler.width;
            let mut offset = start;
            for (joint, kind, _) in &members {
                let (lanes, reference) = match *kind {
                    LaneKind::Rotation { reference, full } if full => {
                        (&mut sampler.quaternions, reference)
                    }
                    LaneKind::Rotation { reference, .. } => (&mut vectors, reference),
                    LaneKind::Translation => (&mut sampler.translations, Quat::IDENTITY),
                };
                lanes.push(Lane {
                    reference,
                    joint: *joint,
                    offset,
                });
                offset += 4;
            }
            let width = offset - start;
            let rows = members[0].2.values.len() / members[0].2.channels;
            let mut values = Vec::with_capacity(rows * width);
            for row in 0..rows {
                for (_, _, c) in &members {
                    let ch = c.channels;
                    values.extend_from_slice(&c.values[row * ch..row * ch + ch]);
                    values.resize(values.len() + 4 - ch, 0.0);
                }
            }
            sampler.groups.push(Group {
                basis,
                width,
                values,
                start,
            });
            sampler.width = start + width;
        }
        sampler.vectors = VectorBlock::blocks(&vectors);
        sampler
    }

    /// Writes the pose at file time `t` (clamped to `timeline`, the file's) into `pose`.
    pub(crate) fn sample(&self, timeline: &Timeline, t: f64, pose: &mut LocalPose) {
        let at = At::new(timeline, t);
        pose.rotations.copy_from_slice(&self.fixed.rotations);
        pose.translations.copy_from_slice(&self.fixed.translations);
        if pose.scratch.sums.len() < self.width {
            pose.scratch.sums.resize(self.width, 0.0);
        }
        for group in &self.groups {
            let terms = Terms::new(group.basis, &at);
            let w = group.width;
            let rows = &group.values[terms.first * w..(terms.first + terms.count) * w];
            let sums = pose.scratch.sums[group.start..group.start + w].chunks_exact_mut(4);
            let row = |r: usize| rows[r * w..r * w + w].chunks_exact(4).map(Vec4::from_slice);
            let tw = terms.w;
            if terms.count == 2 {
                for (out, (a, b)) in sums.zip(row(0).zip(row(1))) {
                    (a * tw[0] + b * tw[1]).write_to_slice(out);
                }
            } else {
                let (ab, cd) = (row(0).zip(row(1)), row(2).zip(row(3)));
                for (out, ((a, b), (c, d))) in sums.zip(ab.zip(cd)) {
                    (a * tw[0] + b * tw[1] + c * tw[2] + d * tw[3]).write_to_slice(out);
                }
            }
        }
        let sums = &pose.scratch.sums;
        for block in &self.vectors {
            block.sample(sums, &mut pose.rotations);
        }
        for lane in &self.quaternions {
            let v = &sums[lane.offset..lane.offset + 4];
            pose.rotations[lane.joint] = product(
                lane.reference,
                Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize(),
            );
        }
        for lane in &self.translations {
            let v = &sums[lane.offset..lane.offset + 3];
            pose.translations[lane.joint] = Vec3::new(v[0], v[1], v[2]);
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::formats::tracks::JointTracks;
    use crate::sample::Sampler;
    use crate::skeleton::{Channel, Joint, Skeleton};

    fn body(rng: &mut fastrand::Rng, basis: Basis, frames: usize, channels: usize) -> Body {
        let values = (0..basis.controls(frames) * channels)
            .map(|_| rng.i32(-900..=900))
            .collect();
        Body {
            basis,
            step: half::f16::from_f32(1.0 / 1024.0).to_bits(),
            order: 1,
            values,
        }
    }

    /// A chain of joints with every kind of track on every basis: vector parts (some beyond
    /// the unit ball), whole quaternions, translations, rest values and constants.
    fn every_track(timeline: Timeline) -> TrackFile {
        let frames = timeline.len();
        let mut rng = fastrand::Rng::with_seed(11);
        let cubic = Spline {
            degree: 3,
            segments: 3,
        };
        let linear = Spline {
            degree: 1,
            segments: 2,
        };
        let bases = [Basis::Samples, Basis::Spline(cubic), Basis::Spline(linear)];
        let mut joints = Vec::new();
        let mut tracks = Vec::new();
        for j in 0..13 {
            let basis = bases[j % bases.len()];
            let rotation = match j % 5 {
                0 => RotationTrack::Rest,
                1 => RotationTrack::Constant([0.0, 0.6, 0.0, 0.8]),
                2 => RotationTrack::Animated {
                    reference: [1200, -300, 16000],
                    full: true,
                    body: body(&mut rng, basis, frames, 4),
                },
                _ => {
                    let mut body = body(&mut rng, basis, frames, 3);
                    if j == 4 {
                        // A control point at 1.5: the vector leaves the unit ball.
                        body.values[0] = 1536;
                    }
                    RotationTrack::Animated {
                        reference: [-2000, 500, 300],
                        full: false,
                        body,
                    }
                }
            };
            let translation = match j % 3 {
                0 => TranslationTrack::Animated(body(&mut rng, basis, frames, 3)),
                1 => TranslationTrack::Constant([1.0, 2.0, 3.0]),
                _ => TranslationTrack::Rest,
            };
            tracks.push(JointTracks {
                rotation,
                translation,
            });
            joints.push(Joint {
                name: format!("j{j}"),
                parent: j.checked_sub(1),
                offset: DVec3::new(0.0, 10.0, 0.0),
                channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
                end_site: None,
            });
        }
        TrackFile {
            skeleton: Skeleton::new(joints).unwrap(),
            timeline,
            joints: tracks,
        }
    }

    /// The sampler's grouped, four-at-a-time path gives, to the bit, what the tracks give
    /// one by one (the path the encoder checks its budgets with), at random times, before
    /// and after the clip, and at the frames, on uniform, variable and one-frame timelines.
    #[test]
    fn grouped_sampling_equals_track_by_track() {
        let timelines = [
            Timeline::uniform(0.25, 0.1, 9).unwrap(),
            Timeline::variable(vec![0.0, 0.05, 0.3, 0.31, 0.7, 1.0]).unwrap(),
            Timeline::uniform(0.0, 0.1, 1).unwrap(),
        ];
        for timeline in timelines {
            let file = every_track(timeline.clone());
            let sampler = Sampler::of_tracks(&file);
            let mut pose = LocalPose::new(file.skeleton.len());
            let (start, end) = timeline.span();
            let mut rng = fastrand::Rng::with_seed(5);
            let mut times: Vec<f64> = (0..200)
                .map(|_| start - 0.1 + rng.f64() * (end - start + 0.2))
                .collect();
            times.extend(timeline.times());
            for t in times {
                sampler.sample_at_file_time(t, &mut pose);
                let at = At::new(&timeline, t);
                for (j, (tracks, joint)) in
                    file.joints.iter().zip(file.skeleton.joints()).enumerate()
                {
                    let rotation = RotationCurve::new(&tracks.rotation).eval(&at);
                    let translation =
                        TranslationCurve::new(&tracks.translation, joint.offset).eval(&at);
                    assert_eq!(
                        pose.rotations[j].to_array(),
                        rotation.to_array(),
                        "joint {j} at {t}"
                    );
                    assert_eq!(pose.translations[j], translation, "joint {j} at {t}");
                    assert!(pose.rotations[j].is_normalized(), "joint {j} at {t}");
                }
            }
        }
    }

    /// Sampling starts from 0 at the first frame, whatever the file's clock.
    #[test]
    fn sample_into_counts_from_the_first_frame() {
        let file = every_track(Timeline::uniform(2.0, 0.1, 9).unwrap());
        let sampler = Sampler::of_tracks(&file);
        assert!((sampler.duration() - 0.8).abs() < 1e-12);
        let (mut a, mut b) = (LocalPose::new(13), LocalPose::new(13));
        sampler.sample_into(0.35, &mut a);
        sampler.sample_at_file_time(2.35, &mut b);
        assert_eq!(a, b);
    }
}
