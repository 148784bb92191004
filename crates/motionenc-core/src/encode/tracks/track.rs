//! The cheapest representation of one track within a tolerance.
//!
//! A track is tried as its rest value, as a constant, and as quantised control points of
//! each candidate curve: the frames themselves (linear in between), and uniform cubic and
//! linear splines with knots every 2 to 16 (cubic) or 64 (linear) frames, fitted by least squares at the frames' own
//! times. For each curve the coarsest quantisation step on a grid of quarter powers of two
//! that keeps every frame within the tolerance is found by decoding through the sampler's own
//! code; the candidate with the fewest bits wins. Errors are remembered per curve and step,
//! so searching again with another tolerance mostly reuses them.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{DQuat, DVec3, Quat};

use crate::clip::Clip;
use crate::curve::bspline::{Fitter, Spline};
use crate::formats::tracks::{
    coded_bits, fixed_rotation, to_fixed, Basis, Body, RotationTrack, TranslationTrack,
    FIXED_CONSTANT_BITS,
};
use crate::sample::{reference_rotation, At, Controls, RotationCurve, TranslationCurve};

/// Knot spacings tried for cubic and for linear splines, in frames.
const CUBIC_SPACINGS: [usize; 7] = [2, 3, 4, 6, 8, 12, 16];
const LINEAR_SPACINGS: [usize; 6] = [2, 4, 8, 16, 32, 64];
/// How many of the best candidates of a full search are tried again at nearby tolerances.
const RANKED: usize = 3;
/// Quantised values are kept below this magnitude.
const MAX_QUANTISED: f64 = (1u64 << 30) as f64;

/// A curve candidate: its basis, its fitted control points (f64), their fit error.
#[derive(Clone, Debug)]
struct Candidate {
    basis: Basis,
    controls: Vec<f64>,
    fit_error: f64,
}

/// The spline fitters of every candidate shape for the frames of `clip` (shared by its
/// tracks, which are all sampled at the same times).
#[must_use]
pub(crate) fn fitters(clip: &Clip) -> Vec<Fitter> {
    let times = clip.timeline().times();
    let frames = times.len();
    let (start, end) = clip.timeline().span();
    let mut out: Vec<Fitter> = Vec::new();
    for (degree, spacings) in [(3, &CUBIC_SPACINGS[..]), (1, &LINEAR_SPACINGS[..])] {
        for &k in spacings {
            let segments = (frames.saturating_sub(1)).div_ceil(k) as u32;
            let spline = Spline { degree, segments };
            if segments == 0
                || spline.controls() + 1 >= frames
                || out.iter().any(|f| f.spline() == spline)
            {
                continue;
            }
            if let Ok(fitter) = Fitter::new(spline, start, end, &times) {
                out.push(fitter);
            }
        }
    }
    out
}

/// A candidate quantised at one step: its bits, its body, its decoded error once measured.
#[derive(Clone, Debug)]
struct Quantised {
    bits: u64,
    error: Option<Measured>,
    body: Body,
}

/// What is known of a decoded error: its value, or that it is larger than a value (the
/// frames were checked only until one broke the tolerance asked for).
#[derive(Clone, Copy, Debug)]
enum Measured {
    Exactly(f64),
    Above(f64),
}

/// What one track's values are and how its error is measured.
#[derive(Clone, Debug)]
enum Kind {
    /// Errors are `|vec(conj(original) * decoded)|`, the sine of half the angle between them.
    Rotation {
        original: Vec<DQuat>,
        stored_reference: [i16; 3],
        reference: Quat,
        full: bool,
        /// The mean rotation (`w >= 0`): the constant, in f32 or in fixed point.
        mean: DQuat,
    },
    /// Errors are distances.
    Translation {
        original: Vec<DVec3>,
        offset: DVec3,
        constant: [f32; 3],
    },
}

/// The search for one track of one clip.
#[derive(Clone, Debug)]
struct Search {
    kind: Kind,
    at: Arc<Vec<At>>,
    channels: usize,
    candidates: Vec<Candidate>,
    rest_error: f64,
    constant_error: f64,
    /// Values `[channels]` per frame, for the lossless fallback.
    lossless_step: u16,
    /// Quantisations tried, per (candidate, step exponent).
    tried: HashMap<(usize, i32), Option<Quantised>>,
    /// The frames' values (`channels` per frame) and the spline fitters at their times.
    values: Vec<f64>,
    fitters: Arc<Vec<Fitter>>,
    splines_fitted: bool,
    /// The candidates that did best at tolerance `ranked_at`, best first.
    ranking: Vec<usize>,
    ranked_at: Option<f64>,
}

/// The search for a joint's rotation track.
#[derive(Clone, Debug)]
pub(crate) struct RotationSearch(Search);

/// The search for a joint's translation track.
#[derive(Clone, Debug)]
pub(crate) struct TranslationSearch(Search);

impl RotationSearch {
    /// The search for the rotation of joint `j` of `clip`; `at` locates each frame's time,
    /// `fitters` fit the spline candidates at the frames' times.
    #[must_use]
    pub(crate) fn new(
        clip: &Clip,
        j: usize,
        at: Arc<Vec<At>>,
        fitters: Arc<Vec<Fitter>>,
    ) -> RotationSearch {
        let n = clip.skeleton().len();
        // Signs made continuous, so that the components are smooth.
        let mut original: Vec<DQuat> = Vec::with_capacity(clip.frames());
        for q in clip.all_rotations().iter().skip(j).step_by(n) {
            let q = match original.last() {
                Some(p) if p.dot(*q) < 0.0 => -*q,
                _ => *q,
            };
            original.push(q);
        }
        let sum = original
            .iter()
            .fold(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), |s, q| s + *q);
        let mean = if sum.length_squared() > 1e-12 {
            sum.normalize()
        } else {
            original[0]
        };
        let mean = if mean.w < 0.0 { -mean } else { mean };
        let stored_reference = to_fixed(mean, 16).map(|c| c as i16);
        let reference = reference_rotation(stored_reference);
        let conj = reference.as_dquat().conjugate();
        let mut relative: Vec<DQuat> = original.iter().map(|q| conj * *q).collect();
        if relative[0].w < 0.0 {
            for r in &mut relative {
                *r = -*r;
            }
        }
        // The vector part alone is enough while the rotation stays well within half a turn
        // of the reference; beyond, all four components are stored.
        let full = relative.iter().any(|r| r.w < 0.2);
        let channels = if full { 4 } else { 3 };
        let values: Vec<f64> = relative
            .iter()
            .flat_map(|r| {
                let v = [r.x, r.y, r.z, r.w];
                v.into_iter().take(channels)
            })
            .collect();
        let kind = Kind::Rotation {
            original,
            stored_reference,
            reference,
            full,
            mean,
        };
        RotationSearch(Search::new(kind, at, channels, values, 1.0, fitters))
    }

    /// The cheapest track within `angle` radians at every frame (0: nearly lossless).
    pub(crate) fn best(&mut self, angle: f64) -> RotationTrack {
        let tolerance = (angle.min(std::f64::consts::PI) / 2.0).sin();
        let Kind::Rotation {
            stored_reference,
            full,
            mean,
            ..
        } = self.0.kind
        else {
            unreachable!()
        };
        match self.0.best(tolerance) {
            Choice::Rest => RotationTrack::Rest,
            Choice::Constant => match self.0.fixed_constant(CONSTANT_SHARE * tolerance) {
                Some((bits, xyz)) => RotationTrack::FixedConstant { bits, xyz },
                None => RotationTrack::Constant(mean.as_quat().to_array()),
            },
            Choice::Animated(body) => RotationTrack::Animated {
                reference: stored_reference,
                full,
                body,
            },
        }
    }
}

impl TranslationSearch {
    /// The search for the translation of joint `j` of `clip`.
    #[must_use]
    pub(crate) fn new(
        clip: &Clip,
        j: usize,
        at: Arc<Vec<At>>,
        fitters: Arc<Vec<Fitter>>,
    ) -> TranslationSearch {
        let n = clip.skeleton().len();
        let original: Vec<DVec3> = clip
            .all_translations()
            .iter()
            .skip(j)
            .step_by(n)
            .copied()
            .collect();
        let mean = original.iter().copied().sum::<DVec3>() / original.len() as f64;
        let values: Vec<f64> = original.iter().flat_map(|t| t.to_array()).collect();
        let magnitude = original
            .iter()
            .map(|t| t.abs().max_element())
            .fold(1.0, f64::max);
        let kind = Kind::Translation {
            original,
            offset: clip.skeleton().joints()[j].offset,
            constant: mean.as_vec3().to_array(),
        };
        TranslationSearch(Search::new(kind, at, 3, values, magnitude, fitters))
    }

    /// The cheapest track within `distance` file units at every frame (0: nearly lossless).
    pub(crate) fn best(&mut self, distance: f64) -> TranslationTrack {
        let Kind::Translation { constant, .. } = self.0.kind else {
            unreachable!()
        };
        match self.0.best(distance) {
            Choice::Rest => TranslationTrack::Rest,
            Choice::Constant => TranslationTrack::Constant(constant),
            Choice::Animated(body) => TranslationTrack::Animated(body),
        }
    }
}

/// The share of a rotation track's tolerance a fixed-point constant may take: two more bits a
/// component cost little, and a constant that used all of its tolerance would leave the clip's
/// other tracks to pay for it where the closed loop tightens the bound.
const CONSTANT_SHARE: f64 = 0.25;

/// What a search chose.
enum Choice {
    Rest,
    Constant,
    Animated(Body),
}

/// Steps per doubling of the quantisation step on its grid.
const STEPS_PER_OCTAVE: i32 = 4;

/// The f16 bit pattern of the step `2^(exponent / STEPS_PER_OCTAVE)` (saturating at f16's
/// range).
fn step_bits(exponent: i32) -> u16 {
    let step = 2f64
        .powf(f64::from(exponent) / f64::from(STEPS_PER_OCTAVE))
        .clamp(6e-8, 60000.0);
    half::f16::from_f64(step).to_bits()
}

impl Search {
    fn new(
        kind: Kind,
        at: Arc<Vec<At>>,
        channels: usize,
        values: Vec<f64>,
        magnitude: f64,
        fitters: Arc<Vec<Fitter>>,
    ) -> Search {
        let candidates = vec![Candidate {
            basis: Basis::Samples,
            controls: values.clone(),
            fit_error: 0.0,
        }];
        // Fine enough for the f32 values a reader computes: about 2^-22 of the magnitude.
        let lossless =
            (f64::from(STEPS_PER_OCTAVE) * (magnitude * 2f64.powi(-22)).log2()).floor() as i32;
        let mut search = Search {
            kind,
            at,
            channels,
            candidates,
            rest_error: 0.0,
            constant_error: 0.0,
            lossless_step: step_bits(lossless),
            tried: HashMap::new(),
            values,
            fitters,
            splines_fitted: false,
            ranking: Vec::new(),
            ranked_at: None,
        };
        search.rest_error = search.fixed_error(true);
        search.constant_error = search.fixed_error(false);
        search
    }

    /// Fits the spline candidates (once, when the track first needs a curve).
    fn fit_splines(&mut self) {
        if self.splines_fitted {
            return;
        }
        self.splines_fitted = true;
        let fitters = self.fitters.clone();
        for fitter in fitters.iter() {
            let Ok(controls) = fitter.fit(&self.values, self.channels) else {
                continue;
            };
            self.candidates.push(Candidate {
                basis: Basis::Spline(fitter.spline()),
                controls,
                fit_error: f64::INFINITY,
            });
            let i = self.candidates.len() - 1;
            self.candidates[i].fit_error = self.fit_error(i);
        }
    }

    /// The error of the rest value (`rest`) or the constant.
    fn fixed_error(&self, rest: bool) -> f64 {
        match &self.kind {
            Kind::Rotation { original, mean, .. } => {
                let q = if rest {
                    DQuat::IDENTITY
                } else {
                    mean.as_quat().normalize().as_dquat()
                };
                original
                    .iter()
                    .map(|o| rotation_error(*o, q))
                    .fold(0.0, f64::max)
            }
            Kind::Translation {
                original,
                offset,
                constant,
            } => {
                let t = if rest {
                    offset.as_vec3().as_dvec3()
                } else {
                    glam::Vec3::from_array(*constant).as_dvec3()
                };
                original.iter().map(|o| o.distance(t)).fold(0.0, f64::max)
            }
        }
    }

    /// The fewest bits a fixed-point constant rotation takes to stay within `tolerance` of
    /// every frame, and its integers (`None`: no precision does, so the f32 constant stays).
    fn fixed_constant(&self, tolerance: f64) -> Option<(u8, [i32; 3])> {
        let Kind::Rotation { original, mean, .. } = &self.kind else {
            return None;
        };
        FIXED_CONSTANT_BITS.into_iter().find_map(|bits| {
            let xyz = to_fixed(*mean, bits);
            let q = fixed_rotation(bits, xyz).as_dquat();
            let meets = original.iter().all(|o| rotation_error(*o, q) <= tolerance);
            meets.then_some((bits, xyz))
        })
    }

    /// The error of candidate `i`'s unquantised curve in the space of its channels (the
    /// largest distance of a fitted sample from the frame's values): a guide for which
    /// candidates can meet a tolerance and at which step, not the measured error.
    fn fit_error(&self, i: usize) -> f64 {
        let c = &self.candidates[i];
        let Basis::Spline(spline) = c.basis else {
            return 0.0;
        };
        let ch = self.channels;
        let mut max: f64 = 0.0;
        for (f, at) in self.at.iter().enumerate() {
            let (first, w) = spline.weights(at.u() * f64::from(spline.segments));
            let mut d2 = 0.0;
            for k in 0..ch {
                let v: f64 = (0..=spline.degree as usize)
                    .map(|m| w[m] * c.controls[(first + m) * ch + k])
                    .sum();
                d2 += (v - self.values[f * ch + k]).powi(2);
            }
            max = max.max(d2);
        }
        max.sqrt()
    }

    /// The largest error over the frames of `body` decoded as a reader decodes it.
    fn decoded_error(&self, body: &Body, give_up: f64) -> Measured {
        let controls = Controls::new(body, self.channels);
        let mut max: f64 = 0.0;
        let mut check = |e: f64| {
            max = max.max(e);
            max > give_up
        };
        let stopped = match &self.kind {
            Kind::Rotation {
                original,
                reference,
                full,
                ..
            } => {
                let curve = RotationCurve::Relative {
                    reference: *reference,
                    full: *full,
                    controls,
                };
                self.at
                    .iter()
                    .zip(original)
                    .any(|(at, o)| check(rotation_error(*o, curve.eval(at).as_dquat())))
            }
            Kind::Translation { original, .. } => {
                let curve = TranslationCurve::Curve(controls);
                self.at
                    .iter()
                    .zip(original)
                    .any(|(at, o)| check(o.distance(curve.eval(at).as_dvec3())))
            }
        };
        if stopped {
            Measured::Above(max)
        } else {
            Measured::Exactly(max)
        }
    }

    /// Candidate `i` quantised with step `2^(exponent/4)`: its bits and body, `None` if its
    /// values do not fit.
    fn quantised(&mut self, i: usize, exponent: i32) -> Option<Quantised> {
        if let Some(known) = self.tried.get(&(i, exponent)) {
            return known.clone();
        }
        let result = self.quantise(i, step_bits(exponent));
        self.tried.insert((i, exponent), result.clone());
        result
    }

    /// The decoded error of a quantised candidate (remembered).
    /// Whether candidate `i` at step `exponent` (quantised already) meets `tolerance`; the
    /// frames are checked until one breaks it, and what was learnt is remembered.
    fn meets(&mut self, i: usize, exponent: i32, tolerance: f64) -> bool {
        let Some(Some(q)) = self.tried.get(&(i, exponent)) else {
            return false;
        };
        match q.error {
            Some(Measured::Exactly(e)) => return e <= tolerance,
            Some(Measured::Above(e)) if e > tolerance => return false,
            _ => {}
        }
        let measured = self.decoded_error(&q.body, tolerance);
        if let Some(Some(q)) = self.tried.get_mut(&(i, exponent)) {
            q.error = Some(measured);
        }
        matches!(measured, Measured::Exactly(_))
    }

    fn quantise(&self, i: usize, step: u16) -> Option<Quantised> {
        let c = &self.candidates[i];
        let s = f64::from(half::f16::from_bits(step).to_f32());
        let inverse = 1.0 / s;
        let mut values = Vec::with_capacity(c.controls.len());
        for &x in &c.controls {
            // Rounded half away from zero without a call to `round` (not inlined on
            // baseline x86-64); either neighbour of a tie is a valid quantisation.
            let r = x * inverse;
            if r.abs() >= MAX_QUANTISED - 0.5 {
                return None;
            }
            values.push((r + 0.5f64.copysign(r)) as i32);
        }
        let ch = self.channels;
        let (first, second) = (0..ch)
            .map(|k| coded_bits(&values, ch, k))
            .fold((0, 0), |(a, b), (x, y)| (a + x, b + y));
        let order = if second < first { 2 } else { 1 };
        let header = match c.basis {
            Basis::Samples => 2 + 16 + 1,
            Basis::Spline(_) => 2 + 24 + 16 + 1,
        };
        Some(Quantised {
            bits: header + first.min(second),
            error: None,
            body: Body {
                basis: c.basis,
                step,
                order,
                values,
            },
        })
    }

    /// The cheapest choice within `tolerance` (0: the frames at the finest step).
    fn best(&mut self, tolerance: f64) -> Choice {
        if tolerance <= 0.0 {
            let body = self.quantise(0, self.lossless_step).map(|q| q.body);
            return Choice::Animated(body.expect("the finest step fits in range"));
        }
        if self.rest_error <= tolerance {
            return Choice::Rest;
        }
        if self.constant_error <= tolerance {
            return Choice::Constant;
        }
        self.fit_splines();
        // The closed loop asks again at tolerances near the last ones: the candidates that
        // did best then are the only ones tried again, until the tolerance has moved by more
        // than half (or none of them meets it).
        let near = self
            .ranked_at
            .is_some_and(|t| (tolerance / t).max(t / tolerance) < 1.5);
        let tried: Vec<usize> = if near {
            self.ranking.clone()
        } else {
            (0..self.candidates.len()).collect()
        };
        let mut best: Option<(u64, Body)> = None;
        let mut scored: Vec<(u64, usize)> = Vec::new();
        let root3 = if self.channels == 4 { 2.0 } else { 3f64.sqrt() };
        for i in tried {
            let fit = self.candidates[i].fit_error;
            if fit >= 0.9 * tolerance {
                continue;
            }
            // Rounding moves a sample by at most sqrt(channels) / 2 steps; the measured error
            // is usually well below that, so a few coarser steps are tried first. Finer steps
            // only cost more bits: a step that already costs more than the best so far ends
            // the candidate (ranked by that cost).
            let guess = 2.0 * (tolerance - fit) / root3;
            let start = (f64::from(STEPS_PER_OCTAVE) * guess.log2()).floor() as i32;
            let octave = STEPS_PER_OCTAVE;
            for exponent in (start - octave..=start + octave).rev() {
                let Some(q) = self.quantised(i, exponent) else {
                    continue;
                };
                if best.as_ref().is_some_and(|b| q.bits >= b.0) {
                    scored.push((q.bits, i));
                    break;
                }
                if self.meets(i, exponent, tolerance) {
                    scored.push((q.bits, i));
                    best = Some((q.bits, q.body));
                    break;
                }
            }
        }
        if best.is_none() && near {
            self.ranked_at = None;
            return self.best(tolerance);
        }
        if !near {
            scored.sort_unstable();
            self.ranking = scored.iter().take(RANKED).map(|&(_, i)| i).collect();
            if !self.ranking.contains(&0) {
                self.ranking.push(0);
            }
            self.ranked_at = Some(tolerance);
        }
        match best {
            Some((_, body)) => Choice::Animated(body),
            None => self.best(0.0),
        }
    }
}

/// `|vec(conj(a) * b)|`: the sine of half the angle between two rotations.
#[inline]
fn rotation_error(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    DVec3::new(d.x, d.y, d.z).length()
}
