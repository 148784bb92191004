//! Which in-between method runs, and at which times: what `motionenc inbetween` does by
//! default, for any caller that wants the same.
//!
//! [`Method::choose`] keeps an explicit method (warning when the measurements say it loses).
//! Otherwise it rehearses: it makes the same gap's in-between with each candidate (the
//! generator, when the keys are within the model's depth; the joint Hermite; joint SLERP) on
//! stretches of the clip's own motion outside the span being replaced, and takes the one that
//! came closest there. A model is only as good as the motion it learnt, and the clip around a
//! gap is the best evidence of what the motion in it is like. Where the clip has no such
//! stretch, or a key has no frame beside it, a fixed rule measured on held-out clips decides:
//! the generator for gaps of a window or more, a joint-space method else. Either way it says
//! in one line which method and why. [`Rate::times`] divides the span into whole frames.
//!
//! ```
//! use motionenc_core::model::{Method, PoseModel, Rate};
//! use motionenc_core::formats::bvh;
//!
//! let clip = bvh::read("../../examples/data/bandai-raise-up-both-hands_active_033.bvh")?;
//! let model = PoseModel::embedded()?;
//! let choice = Method::choose(model, &clip, 10, 20, None)?;
//! // The Hermite came closest on the clip's own stretches of a 10-frame gap, and it says so.
//! assert_eq!(choice.method, Method::Hermite);
//! println!("{}", choice.note.unwrap_or_default());
//! let times = Rate::Frames(21).times(&clip, 10, 20)?;
//! assert_eq!(times.len(), 21);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::inbetween::check_keys;
use super::{inbetween, InbetweenError, Method, PoseModel, OUT_OF_DEPTH_CM};
use crate::clip::Clip;
use glam::DVec3;

use crate::fk::{position_error, world_positions};
use crate::rotation::rotation_angle_deg;
use crate::timeline::Timeline;

/// The generator the default picks for keys within the model's depth and gaps of a window or
/// more: the best of the three there on held-out clips (`motionenc eval`, `MODEL.md`).
const GENERATOR: Method = Method::Bezier;

/// The most stretches of the clip's own motion a default choice is rehearsed on (the nearest
/// to the gap, alternately before and after it): enough to outvote one odd stretch, few
/// enough to cost little beside the in-between itself.
const REHEARSALS: usize = 4;

/// The share of its rehearsal score the generator is let off: a few stretches are noisy
/// evidence, and on motion like its training data the generator is the better choice more
/// often than they show (chosen on the validation sets of `MODEL.md`, not on held-out clips).
const GENERATOR_CREDIT: f64 = 0.2;

/// The method an in-betweening runs, and what a user should hear about it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    pub method: Method,
    /// One line: why the default gave way to a joint-space method, why an explicit method is
    /// doubtful, or that a key's velocity is taken as zero. `None` when there is nothing to
    /// say.
    pub note: Option<String>,
}

/// Whether a method uses the keys' velocities (from the frames beside them).
fn uses_velocities(method: Method) -> bool {
    method == Method::Hermite || method.generator().is_some()
}

impl Method {
    /// The method for the keys `from` and `to` of `clip`, `requested` or the default.
    ///
    /// By default, when both keys have a frame beside them and the clip has stretches of the same
    /// gap outside the span: the candidate closest on those stretches (the Bezier generator, when
    /// the clip is of the model's skeleton and its keys within the model's depth; the joint
    /// Hermite; joint SLERP). Otherwise the rule: the Bezier generator when both keys are within
    /// the model's depth and the gap is at least the model's window; else a joint-space method,
    /// the Hermite for gaps under the window when both keys have a frame beside them (on held-out
    /// styles it beat SLERP and every generator at a gap of 10 frames, and overshoots at 30 and
    /// 60; `MODEL.md`), SLERP else. An explicit method is kept, with a note when the measurements
    /// say it loses. A key without a frame beside it (the clip's first or last frame) has its
    /// velocity taken as zero, which is noted too.
    pub fn choose(
        model: &PoseModel,
        clip: &Clip,
        from: usize,
        to: usize,
        requested: Option<Method>,
    ) -> Result<Choice, InbetweenError> {
        check_keys(clip, from, to)?;
        let (gap, window) = (to - from, model.info.window);
        let beside = from > 0 && to + 1 < clip.frames();
        let joint_space = if gap < window && beside {
            Method::Hermite
        } else {
            Method::Slerp
        };
        let (key, side) = if from == 0 {
            (from, "before")
        } else {
            (to, "after")
        };
        let still = || {
            format!("the key at frame {key} has no frame {side} it: its velocity is taken as zero")
        };
        let velocity_note = |m: Method| (!beside && uses_velocities(m)).then(still);
        let fits = model.check_skeleton(clip.skeleton()).is_ok();
        // How far the keys are from what the model reproduces, where it can say.
        let depth = if fits && !matches!(requested, Some(Method::Slerp | Method::Hermite)) {
            let mut worst: f64 = 0.0;
            for f in [from, to] {
                worst = worst.max(model.depth_error_cm(&clip.slice(f..f + 1))?);
            }
            Some(worst)
        } else {
            None
        };
        let out_of_depth = depth.filter(|&worst| worst > OUT_OF_DEPTH_CM);
        let trained = GENERATOR
            .generator()
            .is_some_and(|k| model.generator(k).is_some());
        if requested.is_none() && beside {
            let generator = fits && out_of_depth.is_none() && trained;
            let candidates: Vec<Method> = [GENERATOR, Method::Hermite, Method::Slerp]
                .into_iter()
                .filter(|&m| m != GENERATOR || generator)
                .collect();
            if let Some(choice) = rehearse(model, clip, from, to, &candidates)? {
                return Ok(choice);
            }
        }
        let why = if matches!(requested, Some(Method::Slerp | Method::Hermite)) {
            None
        } else if !fits {
            // An explicit model method then fails with the mismatch.
            requested
                .is_none()
                .then(|| "the clip's skeleton is not the model's".to_string())
        } else if requested.is_none() && !trained {
            Some("the model has no generator of that kind".to_string())
        } else if let Some(worst) = out_of_depth {
            Some(format!(
                "the key poses are up to {worst:.2} cm from what the model reproduces (beyond {OUT_OF_DEPTH_CM} cm, docs/model.md)"
            ))
        } else if gap < window && beside {
            Some(format!(
                "at a gap of {gap} frames (under {window}) the joint Hermite measured closer to the true joint positions than the generators on motion unlike the training data (MODEL.md)"
            ))
        } else if gap < window {
            Some(format!(
                "at a gap of {gap} frames (under {window}) the generators are measured only with a frame beside each key, and the key at frame {key} has none {side} it (MODEL.md)"
            ))
        } else {
            None
        };
        let (method, note) = match (requested, why) {
            (Some(m), None) => (m, velocity_note(m)),
            (None, None) => (GENERATOR, velocity_note(GENERATOR)),
            (None, Some(why)) => {
                let name = if joint_space == Method::Hermite {
                    "joint Hermite"
                } else {
                    "joint SLERP"
                };
                (joint_space, Some(format!("{name}, not {GENERATOR}: {why}")))
            }
            (Some(m), Some(why)) => (
                m,
                Some(format!(
                    "{m}, as asked, though {why}; --method {joint_space} needs no model"
                )),
            ),
        };
        Ok(Choice { method, note })
    }
}

/// The key pairs `(a, a + gap)` of stretches of a clip of `frames` frames that have a frame
/// beside each key and lie outside the frames strictly between `from` and `to` (what an
/// in-between replaces), nearest to that span first, alternately before and after it.
fn rehearsal_keys(frames: usize, from: usize, to: usize) -> Vec<(usize, usize)> {
    let gap = to - from;
    // Before: the last key's neighbour at `from` or earlier, the first key's at frame 0 or later.
    let before = (0..)
        .map(move |k| from.checked_sub(1 + k * gap))
        .take_while(move |b| b.is_some_and(|b| b > gap))
        .map(move |b| b.map(|b| (b - gap, b)));
    // After: the first key's neighbour at `to` or later, the last key's inside the clip.
    let after = (0..)
        .map(move |k| to + 1 + k * gap)
        .take_while(move |&a| a + gap + 1 < frames)
        .map(move |a| Some((a, a + gap)));
    let (mut before, mut after) = (before.flatten().peekable(), after.flatten().peekable());
    let mut keys = Vec::new();
    while keys.len() < REHEARSALS && (before.peek().is_some() || after.peek().is_some()) {
        keys.extend(before.next());
        if keys.len() < REHEARSALS {
            keys.extend(after.next());
        }
    }
    keys
}

/// Errors of an in-between against the truth it replaced, whose world positions are
/// `truth_positions` (frame by frame): the summed world-position distance and the summed
/// squared local rotation angle (radians) over every frame and joint.
fn errors(made: &Clip, truth: &Clip, truth_positions: &[Vec<DVec3>]) -> (f64, f64) {
    let skeleton = truth.skeleton();
    let (mut position, mut angle) = (0.0, 0.0);
    for (f, b) in truth_positions.iter().enumerate() {
        let a = world_positions(skeleton, made.rotations(f), made.translations(f));
        position += position_error(&a, b).0 * b.len() as f64;
        angle += made
            .rotations(f)
            .iter()
            .zip(truth.rotations(f))
            .map(|(p, q)| rotation_angle_deg(*p, *q).to_radians().powi(2))
            .sum::<f64>();
    }
    (position, angle)
}

/// The candidate that came closest on the clip's own stretches of the same gap, judged by
/// joint positions and joint angles together (each relative to the best candidate's, so
/// neither unit outweighs the other; the generator's with [`GENERATOR_CREDIT`]); `None` when
/// the clip has no such stretch.
fn rehearse(
    model: &PoseModel,
    clip: &Clip,
    from: usize,
    to: usize,
    candidates: &[Method],
) -> Result<Option<Choice>, InbetweenError> {
    let keys = rehearsal_keys(clip.frames(), from, to);
    if keys.is_empty() || candidates.len() < 2 {
        return Ok(None);
    }
    let mut totals = vec![(0.0, 0.0); candidates.len()];
    let mut frames = 0;
    for &(a, b) in &keys {
        let truth = clip.slice(a..b + 1);
        frames += truth.frames() * clip.skeleton().len();
        let truth_positions: Vec<Vec<DVec3>> = (0..truth.frames())
            .map(|f| world_positions(truth.skeleton(), truth.rotations(f), truth.translations(f)))
            .collect();
        for (total, &method) in totals.iter_mut().zip(candidates) {
            let made = inbetween(model, clip, a, b, method, truth.timeline().clone(), None)?;
            let (p, q) = errors(&made, &truth, &truth_positions);
            *total = (total.0 + p, total.1 + q);
        }
    }
    let best = |pick: fn(&(f64, f64)) -> f64| totals.iter().map(pick).fold(f64::INFINITY, f64::min);
    let (best_position, best_angle) = (best(|t| t.0), best(|t| t.1));
    let relative = |x: f64, best: f64| (x + 1e-12) / (best + 1e-12);
    let score = |i: usize| {
        let t = &totals[i];
        let s = relative(t.0, best_position) + relative(t.1, best_angle);
        if candidates[i].generator().is_some() {
            s * (1.0 - GENERATOR_CREDIT)
        } else {
            s
        }
    };
    let k = (0..totals.len())
        .min_by(|&i, &j| score(i).total_cmp(&score(j)))
        .expect("candidates");
    let cm = crate::units::cm_per_unit(clip.skeleton()) / frames as f64;
    let others: Vec<String> = candidates
        .iter()
        .zip(&totals)
        .filter(|(m, _)| **m != candidates[k])
        .map(|(m, t)| format!("{m} {:.2}", t.0 * cm))
        .collect();
    let note = format!(
        "{}: closest on {} stretches of this clip's own motion with the same {}-frame gap \
         (mean joint error {:.2} cm against {})",
        candidates[k],
        keys.len(),
        to - from,
        totals[k].0 * cm,
        others.join(", ")
    );
    Ok(Some(Choice {
        method: candidates[k],
        note: Some(note),
    }))
}

impl Rate {
    /// The times an in-betweening between frames `from` and `to` of `clip` is sampled at at
    /// this rate: the span from key to key divided evenly, both keys included.
    pub fn times(self, clip: &Clip, from: usize, to: usize) -> Result<Timeline, InbetweenError> {
        span_times(clip, from, to, self)
    }
}

/// How many frames an in-betweening makes over its span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rate {
    /// This many frames, both keys included.
    Frames(usize),
    /// Frames at this rate: the nearest whole number of steps over the span.
    Fps(f64),
    /// At the clip's own rate (30 fps for a clip of variable rate).
    Clip,
}

/// The times an in-betweening between frames `from` and `to` of `clip` is sampled at: the
/// span from key to key divided evenly, both keys included.
pub(crate) fn span_times(
    clip: &Clip,
    from: usize,
    to: usize,
    rate: Rate,
) -> Result<Timeline, InbetweenError> {
    check_keys(clip, from, to)?;
    let (t0, t1) = (clip.timeline().time(from), clip.timeline().time(to));
    let n = match rate {
        Rate::Frames(n) if n < 2 => return Err(InbetweenError::TooFewFrames(n)),
        Rate::Frames(n) => n,
        Rate::Fps(_) | Rate::Clip => {
            let fps = match rate {
                Rate::Fps(fps) => fps,
                _ => clip.timeline().fps().unwrap_or(30.0),
            };
            if !(fps > 0.0 && fps.is_finite()) {
                return Err(InbetweenError::BadRate(fps));
            }
            // Both poses included: the nearest whole number of steps at this rate (a BVH
            // frame time like 0.0333333 makes 30 frames last 0.99999 s).
            ((t1 - t0) * fps).round().max(1.0) as usize + 1
        }
    };
    Ok(Timeline::uniform(t0, frame_step(t1 - t0, n), n)?)
}

/// The step of `n` frames over `span` seconds, to 9 significant digits: a span of 30 frames
/// of 0.0333333 s divides back into 0.0333333, not 0.033333299999999996 (what the BVH's
/// Frame Time would print).
fn frame_step(span: f64, n: usize) -> f64 {
    let step = span / (n - 1) as f64;
    format!("{step:.8e}").parse().unwrap_or(step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "bvh")]
    fn clip(name: &str) -> Clip {
        let path = motionenc_testdata::workspace_root()
            .join("examples/data")
            .join(name);
        crate::formats::bvh::read(path).unwrap()
    }

    /// On a Bandai clip (the model's skeleton, 54 frames, the model's window 30): the
    /// generator for a gap of a window with no room to rehearse, the rehearsal's pick under
    /// it, SLERP when a short gap's key has no frame beside it; an explicit generator is kept
    /// with the reason it loses; another skeleton gets SLERP or the Hermite, saying why.
    #[cfg(feature = "bvh")]
    #[test]
    fn the_default_follows_the_gap_the_neighbours_and_the_skeleton() {
        let model = PoseModel::embedded().unwrap();
        let bandai = clip("bandai-raise-up-both-hands_active_033.bvh");
        let choose = |from, to, m| Method::choose(model, &bandai, from, to, m).unwrap();
        assert_eq!(
            choose(10, 40, None),
            Choice {
                method: Method::Bezier,
                note: None
            }
        );
        // Room for stretches of a 10-frame gap after the span: rehearsed there.
        let short = choose(10, 20, None);
        assert_eq!(short.method, Method::Hermite);
        let note = short.note.unwrap();
        assert!(
            note.starts_with(
                "hermite: closest on 3 stretches of this clip's own motion with the same \
                 10-frame gap (mean joint error"
            ) && note.contains("against bezier")
                && note.contains("slerp"),
            "{note}"
        );
        let first = choose(0, 20, None);
        assert_eq!(first.method, Method::Slerp);
        assert!(first
            .note
            .unwrap()
            .contains("the key at frame 0 has none before it"));
        let long_first = choose(0, 40, None);
        assert_eq!(long_first.method, Method::Bezier);
        assert!(long_first
            .note
            .unwrap()
            .contains("velocity is taken as zero"));
        let asked = choose(10, 20, Some(Method::Bezier));
        assert_eq!(asked.method, Method::Bezier);
        assert!(asked
            .note
            .unwrap()
            .starts_with("bezier, as asked, though at a gap of 10"));
        assert_eq!(choose(10, 40, Some(Method::Slerp)).note, None);
        assert!(matches!(
            Method::choose(model, &bandai, 40, 10, None),
            Err(InbetweenError::BadFrames { .. })
        ));

        // Another skeleton: the joint-space methods rehearsed where there is room, the rule
        // where there is none (a 162-frame clip has no 60-frame stretch beside frames 50-110).
        let walk = clip("m21-walk.bvh");
        let other = Method::choose(model, &walk, 10, 40, None).unwrap();
        assert_eq!(other.method, Method::Hermite);
        let note = other.note.unwrap();
        assert!(
            note.contains("against slerp") && !note.contains("bezier"),
            "{note}"
        );
        let other = Method::choose(model, &walk, 50, 110, None).unwrap();
        assert_eq!(other.method, Method::Slerp);
        assert_eq!(
            other.note.as_deref(),
            Some("joint SLERP, not bezier: the clip's skeleton is not the model's")
        );
    }

    #[cfg(feature = "bvh")]
    #[test]
    fn the_span_is_whole_frames_at_the_rate_asked_for() {
        let bandai = clip("bandai-raise-up-both-hands_active_033.bvh");
        let at_clip = span_times(&bandai, 10, 40, Rate::Clip).unwrap();
        assert_eq!(at_clip.len(), 31);
        assert_eq!(at_clip.time(0), bandai.timeline().time(10));
        assert_eq!(
            span_times(&bandai, 10, 40, Rate::Fps(60.0)).unwrap().len(),
            61
        );
        assert_eq!(
            span_times(&bandai, 10, 40, Rate::Frames(11)).unwrap().len(),
            11
        );
        assert!(matches!(
            span_times(&bandai, 10, 40, Rate::Frames(1)),
            Err(InbetweenError::TooFewFrames(1))
        ));
        assert!(matches!(
            span_times(&bandai, 10, 40, Rate::Fps(-1.0)),
            Err(InbetweenError::BadRate(_))
        ));
    }

    /// Rehearsal stretches never touch the frames between the keys (what the in-between
    /// replaces, unknown to it), each has a frame beside both its keys inside the clip, and
    /// the nearest come first, alternately before and after.
    #[test]
    fn rehearsals_keep_out_of_the_span_they_stand_for() {
        assert_eq!(
            rehearsal_keys(200, 100, 130),
            [(69, 99), (131, 161), (39, 69), (161, 191)]
        );
        assert_eq!(
            rehearsal_keys(200, 40, 50),
            [(29, 39), (51, 61), (19, 29), (61, 71)]
        );
        // Room after the span only; and no room at all.
        assert_eq!(rehearsal_keys(54, 10, 20), [(21, 31), (31, 41), (41, 51)]);
        assert!(rehearsal_keys(54, 10, 40).is_empty());
        for frames in [40, 97, 200] {
            for (from, to) in [(1, 11), (30, 60), (5, 35), (60, 70)] {
                if to >= frames {
                    continue;
                }
                for (a, b) in rehearsal_keys(frames, from, to) {
                    assert_eq!(b - a, to - from);
                    assert!(a >= 1 && b + 1 < frames, "{frames} {from} {to}: {a} {b}");
                    // Its frames a - 1 ..= b + 1 end at `from` or start at `to`.
                    assert!(b < from || a > to, "{frames} {from} {to}: {a} {b}");
                }
            }
        }
    }

    #[test]
    fn frame_steps_print_as_the_source_wrote_them() {
        // 30 frames of a Bandai clip's 0.0333333 s.
        let span = 30.0 * 0.0333333;
        assert_eq!(frame_step(span, 31).to_string(), "0.0333333");
        assert_eq!(frame_step(1.0, 61).to_string(), "0.0166666667");
    }
}
