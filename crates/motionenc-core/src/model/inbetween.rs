//! Point-to-point generation: the motion between two poses of a clip, from the generators'
//! latent curves, a straight line in latent space, or a joint-space SLERP.
//!
//! Only the two endpoint poses are used. The body comes from the method; the global part
//! (root translation and heading) is interpolated linearly between the endpoints for every
//! method, so methods differ only where the latent does. The result is sampled at any times
//! in the span, which is how a 12 fps window is re-generated at 24 fps.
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

use super::{GeneratorForm, GeneratorKind, PoseModel, SkeletonMismatch, GLOBAL_DIMS};
use crate::clip::{Clip, ClipError, Pose};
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
}

impl Method {
    /// Every method, in the order of the evaluation table.
    pub const ALL: [Method; 5] = [
        Method::Lerp,
        Method::Bezier,
        Method::Sine,
        Method::Sine6,
        Method::Slerp,
    ];

    /// The generator the method uses, if any.
    #[must_use]
    pub fn generator(self) -> Option<GeneratorKind> {
        match self {
            Method::Bezier => Some(GeneratorKind::Bezier4),
            Method::Sine => Some(GeneratorKind::Sine3),
            Method::Sine6 => Some(GeneratorKind::Sine6),
            Method::Lerp | Method::Slerp => None,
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
    #[error("unknown method `{0}` (expected bezier, sine, sine6, lerp or slerp)")]
    UnknownMethod(String),
    #[error("frames {from}..{to} are not an increasing pair of frames of a {frames}-frame clip")]
    BadFrames {
        from: usize,
        to: usize,
        frames: usize,
    },
    #[error(transparent)]
    Skeleton(#[from] SkeletonMismatch),
    #[error("the model has no {0} generator")]
    NoGenerator(GeneratorKind),
    #[error(transparent)]
    Clip(#[from] ClipError),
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

/// The latent curve parameters a generator gives for two endpoint codes `gap` seconds apart:
/// the mean, or with `seed` a sample of the predicted Gaussian; and the generator's form.
pub fn curve_params(
    model: &PoseModel,
    kind: GeneratorKind,
    z0: &[f32],
    z1: &[f32],
    gap: f64,
    seed: Option<u64>,
) -> Result<(Vec<f32>, GeneratorForm), InbetweenError> {
    let endpoints: Vec<f32> = z0.iter().chain(z1).copied().collect();
    let (mut mean, logvar, form) = model
        .generate(kind, &endpoints, &[gap as f32], 1)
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

/// Latent codes at normalised times `s` (each in `[0, 1]`) between `z0` and `z1`, `gap`
/// seconds apart: the generator's curve, or the straight line for `Method::Lerp`.
pub fn latent_path(
    model: &PoseModel,
    method: Method,
    z0: &[f32],
    z1: &[f32],
    gap: f64,
    s: &[f32],
    seed: Option<u64>,
) -> Result<Vec<f32>, InbetweenError> {
    let l = z0.len();
    let mut out = vec![0.0; s.len() * l];
    match method.generator() {
        Some(kind) => {
            let (params, form) = curve_params(model, kind, z0, z1, gap, seed)?;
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
/// space and carried across the span (see `meet_keys`).
pub fn inbetween(
    model: &PoseModel,
    clip: &Clip,
    from: usize,
    to: usize,
    method: Method,
    times: Timeline,
    seed: Option<u64>,
) -> Result<Clip, InbetweenError> {
    if from >= to || to >= clip.frames() {
        return Err(InbetweenError::BadFrames {
            from,
            to,
            frames: clip.frames(),
        });
    }
    let (t0, t1) = (clip.timeline().time(from), clip.timeline().time(to));
    let s: Vec<f64> = times
        .times()
        .iter()
        .map(|&t| ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
        .collect();
    let skeleton = clip.skeleton();
    let (a, b) = (clip.pose(from), clip.pose(to));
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
    let ends = clip.slice(from..to + 1);
    let (global, z) = model.encode_clip(&ends)?;
    let l = model.info.latent;
    let last = ends.frames() - 1;
    let (z0, z1) = (&z[..l], &z[last * l..(last + 1) * l]);
    let (g0, g1) = (&global[..GLOBAL_DIMS], &global[last * GLOBAL_DIMS..]);
    // The made motion at the keys' own times first, then at the requested times.
    let mut s_all = vec![0.0, 1.0];
    s_all.extend_from_slice(&s);
    let s32: Vec<f32> = s_all.iter().map(|&u| u as f32).collect();
    let path = latent_path(model, method, z0, z1, t1 - t0, &s32, seed)?;
    let global: Vec<f64> = s_all
        .iter()
        .flat_map(|&u| (0..GLOBAL_DIMS).map(move |k| g0[k] + (g1[k] - g0[k]) * u))
        .collect();
    let unit = Timeline::uniform(0.0, 1.0, s_all.len()).expect("a positive step");
    let made = model.decode_clip(&global, &path, skeleton, unit)?;
    Ok(meet_keys(&made, [&a, &b], &s, times)?)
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
fn meet_keys(made: &Clip, keys: [&Pose; 2], s: &[f64], times: Timeline) -> Result<Clip, ClipError> {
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
    Clip::new(made.skeleton().clone(), times, rotations, translations)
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
            for gap in [10, 30, 60] {
                let (from, to) = (5, 5 + gap);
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
                        "{}, gap {gap}, {method}: keys off by {first} and {last} cm",
                        path.display()
                    );
                }
            }
        }
    }
}
