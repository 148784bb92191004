//! Which in-between method runs, and at which times: what `motionenc inbetween` does by
//! default, for any caller that wants the same.
//!
//! [`choose_method`] keeps an explicit method (warning when the measurements say it loses)
//! and otherwise takes the generator for keys within the model's depth and gaps of a window
//! or more, a joint-space method else; it says why in one line whenever the motion is not
//! the plain default. [`span_times`] divides the span between the keys into whole frames.
//!
//! ```
//! use motionenc_core::model::{choose_method, span_times, Method, PoseModel, Rate};
//! use motionenc_core::formats::bvh;
//!
//! let clip = bvh::read("../../examples/data/bandai-raise-up-both-hands_active_033.bvh")?;
//! let model = PoseModel::embedded()?;
//! let choice = choose_method(model, &clip, 10, 20, None)?;
//! assert_eq!(choice.method, Method::Hermite); // a gap under the model's window
//! println!("{}", choice.note.unwrap_or_default());
//! let times = span_times(&clip, 10, 20, Rate::Frames(21))?;
//! assert_eq!(times.len(), 21);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::inbetween::check_keys;
use super::{InbetweenError, Method, PoseModel, OUT_OF_DEPTH_CM};
use crate::clip::Clip;
use crate::timeline::Timeline;

/// The generator the default picks for keys within the model's depth and gaps of a window or
/// more: the best of the three there on held-out clips (`motionenc eval`, `MODEL.md`).
const GENERATOR: Method = Method::Bezier;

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

/// The method for the keys `from` and `to` of `clip`, `requested` or the default.
///
/// By default: the Bezier generator when both keys are within the model's depth and the gap
/// is at least the model's window; otherwise a joint-space method, the Hermite for gaps under the
/// window when both keys have a frame beside them (on held-out styles it beat SLERP and every
/// generator at a gap of 10 frames, and overshoots at 30 and 60; `MODEL.md`), SLERP else. An
/// explicit method is kept, with a note when the measurements say it loses. A key without a
/// frame beside it (the clip's first or last frame) has its velocity taken as zero, which is
/// noted too.
pub fn choose_method(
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
    let still =
        || format!("the key at frame {key} has no frame {side} it: its velocity is taken as zero");
    let velocity_note = |m: Method| (!beside && uses_velocities(m)).then(still);
    let why = if matches!(requested, Some(Method::Slerp | Method::Hermite)) {
        None
    } else if model.check_skeleton(clip.skeleton()).is_err() {
        // An explicit model method then fails with the mismatch.
        requested
            .is_none()
            .then(|| "the clip's skeleton is not the model's".to_string())
    } else {
        let mut worst: f64 = 0.0;
        for f in [from, to] {
            worst = worst.max(model.depth_error_cm(&clip.slice(f..f + 1))?);
        }
        if worst > OUT_OF_DEPTH_CM {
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
        }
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
pub fn span_times(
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
    /// generator for a gap of a window, the Hermite under it, SLERP when a short gap's key has
    /// no frame beside it; an explicit generator is kept with the reason it loses; another
    /// skeleton gets SLERP or the Hermite, saying why.
    #[cfg(feature = "bvh")]
    #[test]
    fn the_default_follows_the_gap_the_neighbours_and_the_skeleton() {
        let model = PoseModel::embedded().unwrap();
        let bandai = clip("bandai-raise-up-both-hands_active_033.bvh");
        let choose = |from, to, m| choose_method(model, &bandai, from, to, m).unwrap();
        assert_eq!(
            choose(10, 40, None),
            Choice {
                method: Method::Bezier,
                note: None
            }
        );
        let short = choose(10, 20, None);
        assert_eq!(short.method, Method::Hermite);
        assert!(short
            .note
            .unwrap()
            .starts_with("joint Hermite, not bezier: at a gap of 10"));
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
            choose_method(model, &bandai, 40, 10, None),
            Err(InbetweenError::BadFrames { .. })
        ));

        let walk = clip("m21-walk.bvh");
        let other = choose_method(model, &walk, 10, 40, None).unwrap();
        assert_eq!(other.method, Method::Slerp);
        assert_eq!(
            other.note.as_deref(),
            Some("joint SLERP, not bezier: the clip's skeleton is not the model's")
        );
        let other = choose_method(model, &walk, 10, 20, None).unwrap();
        assert_eq!(other.method, Method::Hermite);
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

    #[test]
    fn frame_steps_print_as_the_source_wrote_them() {
        // 30 frames of a Bandai clip's 0.0333333 s.
        let span = 30.0 * 0.0333333;
        assert_eq!(frame_step(span, 31).to_string(), "0.0333333");
        assert_eq!(frame_step(1.0, 61).to_string(), "0.0166666667");
    }
}
