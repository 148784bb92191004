//! Point-to-point generation: the motion between two poses of a clip, from the generators'
//! latent curves, a straight line in latent space, or a joint-space SLERP or Hermite.
//!
//! The two key poses are used, and for the generators and the Hermite the frame before the
//! first key and the frame after the last, for the keys' velocities (as an animator's keys
//! carry their tangents; taken as zero where the clip has no such frame). The body comes from
//! the method; for the latent methods the global part (root translation and heading) is
//! interpolated linearly between the keys, so they differ only where the latent does. Every
//! method's motion meets both keys exactly; a generator's also leaves each key at the
//! velocity the clip has there (see `meet_velocities`), so it joins the clip without a jolt.
//! The result is sampled at any times in the span, which is how a 12 fps window is
//! re-generated at 24 fps.
//!
//! ```
//! use motionenc_core::model::{inbetween, Method, PoseModel};
//! # use motionenc_core::{Clip, Timeline};
//! let model = PoseModel::embedded().unwrap();
//! # let skeleton = model.layout.skeleton.clone();
//! # let n = skeleton.len();
//! # let rotations = vec![glam::DQuat::IDENTITY; 2 * n];
//! # let translations: Vec<glam::DVec3> = (0..2 * n).map(|i| skeleton.joints()[i % n].offset).collect();
//! # let clip = Clip::new(skeleton, Timeline::uniform(0.0, 1.0, 2).unwrap(), rotations, translations).unwrap();
//! let times = Timeline::uniform(0.0, 0.1, 11).unwrap();
//! let out = inbetween(model, &clip, 0, 1, Method::Bezier, times, None).unwrap();
//! assert_eq!(out.frames(), 11);
//! ```

use std::fmt;
use std::str::FromStr;

use glam::{DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use thiserror::Error;

use super::{GapKeys, GeneratorForm, GeneratorKind, ModelError, PoseModel, GLOBAL_DIMS};
use crate::clip::{Clip, ClipError, Pose};
use crate::rotation::quat_to_axis_angle;
use crate::timeline::Timeline;

/// How the in-between motion is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The Bezier generator's curve.
    Bezier,
    /// The sine-3 generator's curve.
    Sine,
    /// The sine-6 generator's curve.
    Sine6,
    /// A straight line between the endpoint codes.
    Lerp,
    /// Joint-space SLERP of every joint's rotation between the two poses (no model).
    Slerp,
    /// Joint-space cubic Hermite of every joint's rotation and translation, with each key's
    /// velocity from the frame beside it (no model).
    Hermite,
}

impl Method {
    /// Every method, in the order of the evaluation table.
    pub const ALL: [Method; 6] = [
        Method::Lerp,
        Method::Bezier,
        Method::Sine,
        Method::Sine6,
        Method::Slerp,
        Method::Hermite,
    ];

    /// The generator the method uses, if any.
    #[must_use]
    pub fn generator(self) -> Option<GeneratorKind> {
        match self {
            Method::Bezier => Some(GeneratorKind::Bezier4),
            Method::Sine => Some(GeneratorKind::Sine3),
            Method::Sine6 => Some(GeneratorKind::Sine6),
            Method::Lerp | Method::Slerp | Method::Hermite => None,
        }
    }

    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Bezier => "bezier",
            Method::Sine => "sine",
            Method::Sine6 => "sine6",
            Method::Lerp => "lerp",
            Method::Slerp => "slerp",
            Method::Hermite => "hermite",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = InbetweenError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| InbetweenError::UnknownMethod(s.to_string()))
    }
}

/// Why no in-between motion could be made.
#[derive(Debug, Error)]
pub enum InbetweenError {
    #[error("unknown method `{0}` (expected bezier, sine, sine6, lerp, slerp or hermite)")]
    UnknownMethod(String),
    #[error("frames {from}..{to} are not an increasing pair of frames of a {frames}-frame clip")]
    BadFrames {
        from: usize,
        to: usize,
        frames: usize,
    },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the model has no {0} generator")]
    NoGenerator(GeneratorKind),
    #[error("{0} frames over the span: need at least 2")]
    TooFewFrames(usize),
    #[error("a frame rate of {0}: must be positive")]
    BadRate(f64),
    #[error(transparent)]
    Timeline(#[from] crate::timeline::TimelineError),
    #[error(transparent)]
    Clip(#[from] ClipError),
}

/// Refuses keys that are not two increasing frames of `clip`.
pub(super) fn check_keys(clip: &Clip, from: usize, to: usize) -> Result<(), InbetweenError> {
    if from >= to || to >= clip.frames() {
        return Err(InbetweenError::BadFrames {
            from,
            to,
            frames: clip.frames(),
        });
    }
    Ok(())
}

/// Standard normal samples from a seeded generator (Box-Muller).
fn gaussians(seed: u64, n: usize) -> Vec<f32> {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u1: f32 = rng.random::<f32>().max(f32::MIN_POSITIVE);
            let u2: f32 = rng.random();
            (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
        })
        .collect()
}

/// The latent curve parameters a generator gives for `keys`: the mean, or with `seed` a
/// sample of the predicted Gaussian; and the generator's form.
pub(crate) fn curve_params(
    model: &PoseModel,
    kind: GeneratorKind,
    keys: GapKeys,
    seed: Option<u64>,
) -> Result<(Vec<f32>, GeneratorForm), InbetweenError> {
    let (mut mean, logvar, form) = model
        .generate(kind, &[keys])
        .ok_or(InbetweenError::NoGenerator(kind))?;
    if let Some(seed) = seed {
        for ((m, lv), e) in mean
            .iter_mut()
            .zip(&logvar)
            .zip(gaussians(seed, logvar.len()))
        {
            *m += (0.5 * lv).exp() * e;
        }
    }
    Ok((mean, form))
}

/// Latent codes at normalised times `s` (each in `[0, 1]`) between the codes of `keys`: the
/// generator's curve, or the straight line for `Method::Lerp`.
pub(crate) fn latent_path(
    model: &PoseModel,
    method: Method,
    keys: GapKeys,
    s: &[f32],
    seed: Option<u64>,
) -> Result<Vec<f32>, InbetweenError> {
    let [z0, z1] = keys.codes;
    let l = z0.len();
    let mut out = vec![0.0; s.len() * l];
    match method.generator() {
        Some(kind) => {
            let (params, form) = curve_params(model, kind, keys, seed)?;
            for (row, &t) in out.chunks_exact_mut(l).zip(s) {
                kind.sample(form, &params, z0, z1, t, row);
            }
        }
        None => {
            for (row, &t) in out.chunks_exact_mut(l).zip(s) {
                for ((v, a), b) in row.iter_mut().zip(z0).zip(z1) {
                    *v = a + (b - a) * t;
                }
            }
        }
    }
    Ok(out)
}

/// The motion between frames `from` and `to` of `clip`, sampled at the times of `times`
/// (seconds, usually within the two frames' times; times outside are clamped).
///
/// The motion passes through both key poses exactly, whatever the method: what the model
/// makes of each key (the VAE's error, and every joint it leaves out) is measured in joint
/// space and carried across the span (see `meet_keys`). A generator's motion is then bent
/// near each key whose neighbour frame the clip has, to leave the key at its velocity.
pub fn inbetween(
    model: &PoseModel,
    clip: &Clip,
    from: usize,
    to: usize,
    method: Method,
    times: Timeline,
    seed: Option<u64>,
) -> Result<Clip, InbetweenError> {
    check_keys(clip, from, to)?;
    let (t0, t1) = (clip.timeline().time(from), clip.timeline().time(to));
    let s: Vec<f64> = times
        .times()
        .iter()
        .map(|&t| ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
        .collect();
    let skeleton = clip.skeleton();
    let (a, b) = (clip.pose(from), clip.pose(to));
    if method == Method::Hermite {
        return Ok(hermite(clip, from, to, &s, times)?);
    }
    if method == Method::Slerp {
        let n = skeleton.len();
        let mut rotations = Vec::with_capacity(s.len() * n);
        let mut translations = Vec::with_capacity(s.len() * n);
        for &u in &s {
            rotations.extend(
                a.rotations
                    .iter()
                    .zip(&b.rotations)
                    .map(|(p, q)| slerp(*p, *q, u)),
            );
            translations.extend(
                a.translations
                    .iter()
                    .zip(&b.translations)
                    .map(|(p, q): (&DVec3, &DVec3)| p.lerp(*q, u)),
            );
        }
        return Ok(Clip::new(skeleton.clone(), times, rotations, translations)?);
    }
    model.check_skeleton(skeleton)?;
    // The keys and the frames beside them, where the clip has them.
    let first = from.saturating_sub(1);
    let last = (to + 1).min(clip.frames() - 1);
    let near = clip.slice(first..last + 1);
    let (global, z) = model.encode_clip(&near)?;
    let l = model.info.latent;
    let code = |f: usize| &z[(f - first) * l..(f - first + 1) * l];
    let (z0, z1) = (code(from), code(to));
    // Each key's tangent from the frames `a` before `b`; zero where `a == b` (no frame).
    let tangent = |a: usize, b: usize| -> Vec<f32> {
        if a == b {
            return vec![0.0; l];
        }
        let step = clip.timeline().time(b) - clip.timeline().time(a);
        GapKeys::tangent(code(a), code(b), step, t1 - t0)
    };
    let (m0, m1) = (tangent(first, from), tangent(to, last));
    let keys = GapKeys {
        codes: [z0, z1],
        seconds: (t1 - t0) as f32,
        tangents: [&m0, &m1],
    };
    let g = |f: usize| &global[(f - first) * GLOBAL_DIMS..(f - first + 1) * GLOBAL_DIMS];
    let (g0, g1) = (g(from), g(to));
    // The made motion at the keys' own times first, then a frame's step inside each (the
    // step to the clip's frame beside the key), then at the requested times. (Where a key
    // has no frame beside it, the point inside it is decoded but not used.)
    let velocities = key_velocities(clip, from, to);
    let inside = velocities
        .each_ref()
        .map(|v| v.as_ref().map_or(0.5, |v| v.step.min(0.5)));
    let mut s_all = vec![0.0, 1.0, inside[0], 1.0 - inside[1]];
    s_all.extend_from_slice(&s);
    let s32: Vec<f32> = s_all.iter().map(|&u| u as f32).collect();
    let path = latent_path(model, method, keys, &s32, seed)?;
    let global: Vec<f64> = s_all
        .iter()
        .flat_map(|&u| (0..GLOBAL_DIMS).map(move |k| g0[k] + (g1[k] - g0[k]) * u))
        .collect();
    let unit = Timeline::uniform(0.0, 1.0, s_all.len()).expect("a positive step");
    let made = model.decode_clip(&global, &path, skeleton, unit)?;
    let mut motion = meet_keys(&made, [&a, &b], &s_all[2..]);
    if method.generator().is_some() {
        let reach = (VELOCITY_REACH / (t1 - t0)).min(1.0);
        meet_velocities(&mut motion, [&a, &b], &velocities, reach);
    }
    let n = skeleton.len();
    motion.rotations.drain(..2 * n);
    motion.translations.drain(..2 * n);
    Ok(Clip::new(
        skeleton.clone(),
        times,
        motion.rotations,
        motion.translations,
    )?)
}

/// How far from a key (seconds) a generator's motion is bent to leave the key at its own
/// velocity; beyond it the motion is left as made. Chosen on dataset-2's validation takes
/// (MODEL.md): a key's velocity says little about the motion much further on.
const VELOCITY_REACH: f64 = 0.2;

/// Every joint's rotation and translation at normalised times `s`, frame-major.
struct Motion {
    rotations: Vec<DQuat>,
    translations: Vec<DVec3>,
    s: Vec<f64>,
}

/// A joint's velocity at a key, per unit of the gap's normalised time: the rotation vector
/// in the joint's own frame and the translation.
type JointVelocity = (DVec3, DVec3);

/// Every joint's velocity at a key, from the clip's step between the key and the frame
/// beside it.
struct KeyVelocity {
    /// That step, in the gap's normalised time.
    step: f64,
    joints: Vec<JointVelocity>,
}

/// The velocities at the two keys from the frame beside each (before the first, after the
/// last); `None` where the clip has no such frame.
fn key_velocities(clip: &Clip, from: usize, to: usize) -> [Option<KeyVelocity>; 2] {
    let tl = clip.timeline();
    let span = tl.time(to) - tl.time(from);
    let between = |a: usize, b: usize| {
        let step = (tl.time(b) - tl.time(a)) / span;
        let (qa, qb) = (clip.rotations(a), clip.rotations(b));
        let (pa, pb) = (clip.translations(a), clip.translations(b));
        let joints = (0..qa.len())
            .map(|j| {
                (
                    quat_to_axis_angle(qa[j].inverse() * qb[j]) / step,
                    (pb[j] - pa[j]) / step,
                )
            })
            .collect();
        KeyVelocity { step, joints }
    };
    [
        (from > 0).then(|| between(from - 1, from)),
        (to + 1 < clip.frames()).then(|| between(to, to + 1)),
    ]
}

/// Bends `motion` (its first two frames a step inside each key, which it meets) so that its
/// first step from each key whose velocity is known (`velocities`) moves as
/// the clip's step beside the key does, and leaves it unchanged beyond `reach` of the key
/// (normalised times): each joint's lack of velocity over the step, times a bump through 0
/// and the step with unit slope and of no value or slope at the reach, composed in the
/// joint's own frame. The keys stay met.
fn meet_velocities(
    motion: &mut Motion,
    keys: [&Pose; 2],
    velocities: &[Option<KeyVelocity>; 2],
    reach: f64,
) {
    let n = keys[0].rotations.len();
    let pose = |f: usize| {
        (
            &motion.rotations[f * n..(f + 1) * n],
            &motion.translations[f * n..(f + 1) * n],
        )
    };
    // Per key: what the made motion lacks of the key's velocity over the step (the turn and
    // shift, per unit of time, from the made pose there to the pose the key's velocity
    // reaches), and the bump's scale (so that it is the step at the step).
    let lacks: Vec<Option<(Vec<JointVelocity>, f64)>> = (0..2)
        .map(|k| {
            let KeyVelocity { step, joints: own } =
                velocities[k].as_ref().filter(|v| v.step < reach)?;
            let step = *step;
            // Onwards from the first key, back from the last.
            let toward = if k == 0 { step } else { -step };
            let (q, p) = pose(k);
            let lack = (0..n).map(|j| {
                let (key_q, key_p) = (keys[k].rotations[j], keys[k].translations[j]);
                let q_reached = key_q * DQuat::from_scaled_axis(own[j].0 * toward);
                let p_reached = key_p + own[j].1 * toward;
                (
                    quat_to_axis_angle(q[j].inverse() * q_reached) / toward,
                    (p_reached - p[j]) / toward,
                )
            });
            Some((lack.collect(), (1.0 - step / reach).powi(-2)))
        })
        .collect();
    let bump = |d: f64| {
        if d < reach {
            d * (1.0 - d / reach).powi(2)
        } else {
            0.0
        }
    };
    for (f, &u) in motion.s.iter().enumerate() {
        // Leaving the first key forwards; arriving at the last, so its bump counts backwards.
        let weights = [bump(u), -bump(1.0 - u)];
        for (lack, w) in lacks.iter().zip(weights) {
            let Some((lack, scale)) = lack.as_ref().filter(|_| w != 0.0) else {
                continue;
            };
            let w = w * scale;
            for (j, (dr, dp)) in lack.iter().enumerate() {
                let i = f * n + j;
                motion.rotations[i] =
                    (motion.rotations[i] * DQuat::from_scaled_axis(*dr * w)).normalize();
                motion.translations[i] += *dp * w;
            }
        }
    }
}

/// Joint-space cubic Hermite between frames `from` and `to` at normalised times `s`, with
/// each joint's velocity at a key from the frame beside it (zero where there is none).
/// Rotations are a cubic in the rotation vector relative to the first key's, so the two
/// keys are met exactly.
fn hermite(
    clip: &Clip,
    from: usize,
    to: usize,
    s: &[f64],
    times: Timeline,
) -> Result<Clip, ClipError> {
    let n = clip.skeleton().len();
    let [before, after] = key_velocities(clip, from, to);
    let still = (DVec3::ZERO, DVec3::ZERO);
    let at = |v: &Option<KeyVelocity>, j: usize| v.as_ref().map_or(still, |v| v.joints[j]);
    // Per joint, once: the rotation vector from the first key to the last, and the two keys'
    // velocities (of rotation vectors and of translations).
    let (q0, p0, p1) = (
        clip.rotations(from),
        clip.translations(from),
        clip.translations(to),
    );
    let joints: Vec<[DVec3; 5]> = (0..n)
        .map(|j| {
            let x1 = quat_to_axis_angle(q0[j].inverse() * clip.rotations(to)[j]);
            let ((m0, d0), (m1, d1)) = (at(&before, j), at(&after, j));
            [x1, m0, m1, d0, d1]
        })
        .collect();
    let mut rotations = Vec::with_capacity(s.len() * n);
    let mut translations = Vec::with_capacity(s.len() * n);
    for &u in s {
        let (u2, u3) = (u * u, u * u * u);
        let (h10, h01, h11) = (u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
        let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
        for (j, [x1, m0, m1, d0, d1]) in joints.iter().enumerate() {
            let x = *m0 * h10 + *x1 * h01 + *m1 * h11;
            rotations.push((q0[j] * DQuat::from_scaled_axis(x)).normalize());
            translations.push(p0[j] * h00 + *d0 * h10 + p1[j] * h01 + *d1 * h11);
        }
    }
    Clip::new(clip.skeleton().clone(), times, rotations, translations)
}

/// `p` to `q` along the shorter arc.
fn slerp(p: DQuat, q: DQuat, u: f64) -> DQuat {
    let q = if p.dot(q) < 0.0 { -q } else { q };
    p.slerp(q, u)
}

/// The frames of `made` after its first two (which are its versions of the two keys, at
/// `s = 0` and `s = 1`), each corrected by the keys' residuals blended at its `s`: for every
/// joint, the rotation `truth * made^-1` of each key slerped, and the translation
/// `truth - made` lerped. At `s = 0` and `s = 1` the result is the key itself.
fn meet_keys(made: &Clip, keys: [&Pose; 2], s: &[f64]) -> Motion {
    let n = made.skeleton().len();
    let residual = |k: usize| -> (Vec<DQuat>, Vec<DVec3>) {
        let rotations = keys[k]
            .rotations
            .iter()
            .zip(made.rotations(k))
            .map(|(t, m)| (*t * m.inverse()).normalize())
            .collect();
        let translations = keys[k]
            .translations
            .iter()
            .zip(made.translations(k))
            .map(|(t, m)| *t - *m)
            .collect();
        (rotations, translations)
    };
    let (r0, d0) = residual(0);
    let (r1, d1) = residual(1);
    let mut rotations = Vec::with_capacity(s.len() * n);
    let mut translations = Vec::with_capacity(s.len() * n);
    for (f, &u) in s.iter().enumerate() {
        let frame = f + 2;
        rotations.extend(
            r0.iter()
                .zip(&r1)
                .zip(made.rotations(frame))
                .map(|((a, b), m)| (slerp(*a, *b, u) * *m).normalize()),
        );
        translations.extend(
            d0.iter()
                .zip(&d1)
                .zip(made.translations(frame))
                .map(|((a, b), m)| *m + a.lerp(*b, u)),
        );
    }
    Motion {
        rotations,
        translations,
        s: s.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fk::world_positions;
    use crate::formats::bvh;

    /// The largest distance (file units, cm here) of any joint between two poses.
    fn worst(clip: &Clip, f: usize, truth: &Clip, g: usize) -> f64 {
        let a = world_positions(clip.skeleton(), clip.rotations(f), clip.translations(f));
        let b = world_positions(truth.skeleton(), truth.rotations(g), truth.translations(g));
        a.iter()
            .zip(&b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max)
    }

    /// The Hermite leaves each key at the clip's velocity there; a generator's first step
    /// from each key moves as the clip's step beside it.
    #[test]
    fn the_hermite_and_the_generators_leave_each_key_at_the_velocity_the_clip_has_there() {
        let model = PoseModel::embedded().unwrap();
        let clip = bvh::read(
            motionenc_testdata::workspace_root()
                .join("examples/data/bandai-raise-up-both-hands_active_033.bvh"),
        )
        .unwrap();
        let (from, to) = (10, 20);
        let tl = clip.timeline();
        let (t0, t1, dt) = (
            tl.time(from),
            tl.time(to),
            tl.time(from) - tl.time(from - 1),
        );
        let speed = |a: DQuat, b: DQuat, step: f64| quat_to_axis_angle(a.inverse() * b) / step;
        for method in [Method::Hermite, Method::Bezier, Method::Sine6] {
            let step = if method == Method::Hermite { 1e-4 } else { dt };
            let times = Timeline::variable(vec![t0, t0 + step, t1 - step, t1]).unwrap();
            let out = inbetween(model, &clip, from, to, method, times, None).unwrap();
            let mut moving = 0;
            for j in 0..clip.skeleton().len() {
                // Leaving the first key as the clip arrives at it, arriving at the last as the
                // clip leaves it (rad/s).
                let pairs = [
                    (
                        speed(out.rotations(0)[j], out.rotations(1)[j], step),
                        speed(clip.rotations(from - 1)[j], clip.rotations(from)[j], dt),
                    ),
                    (
                        speed(out.rotations(2)[j], out.rotations(3)[j], step),
                        speed(clip.rotations(to)[j], clip.rotations(to + 1)[j], dt),
                    ),
                ];
                for (made, truth) in pairs {
                    assert!(
                        (made - truth).length() < 1e-2 * (1.0 + truth.length()),
                        "{method}, joint {j}: {made} against {truth} rad/s"
                    );
                    moving += usize::from(truth.length() > 0.1);
                }
            }
            assert!(moving > 10, "the clip moves at the keys");
        }
    }

    #[test]
    fn every_method_meets_both_keys_on_real_clips() {
        let model = PoseModel::embedded().unwrap();
        let mut clips = vec![motionenc_testdata::workspace_root()
            .join("examples/data/bandai-raise-up-both-hands_active_033.bvh")];
        // Dataset 1: joint_Root travels there, and the VAE is far from its gestures.
        if let Some(dir) = motionenc_testdata::bandai1_dir() {
            clips.push(dir.join("dataset-1_bow_normal_001.bvh"));
            clips.push(dir.join("dataset-1_dash_proud_001.bvh"));
        }
        for path in clips {
            let clip = bvh::read(&path).unwrap();
            // From inside the clip, and from its first frame (no velocity there).
            for (from, gap) in [(5, 10), (5, 30), (5, 60), (0, 30)] {
                let to = from + gap;
                if to >= clip.frames() {
                    continue;
                }
                let (t0, t1) = (clip.timeline().time(from), clip.timeline().time(to));
                // 24 fps over the span, and a frame at each key.
                let times = Timeline::at_rate(t0, t1 - t0, 24.0).unwrap();
                let mut with_end = times.times();
                with_end.retain(|&t| t < t1 - 1e-6);
                with_end.push(t1);
                let times = Timeline::variable(with_end).unwrap();
                for method in Method::ALL {
                    let out =
                        inbetween(model, &clip, from, to, method, times.clone(), Some(3)).unwrap();
                    let first = worst(&out, 0, &clip, from);
                    let last = worst(&out, out.frames() - 1, &clip, to);
                    assert!(
                        first < 1e-4 && last < 1e-4,
                        "{}, frames {from} to {to}, {method}: keys off by {first} and {last} cm",
                        path.display()
                    );
                }
            }
        }
    }
}
