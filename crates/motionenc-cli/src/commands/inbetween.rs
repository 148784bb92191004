//! `motionenc inbetween`: the motion between two frames of a clip, generated from the two
//! poses (and the frames beside them, for their velocities) and sampled at any rate.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::formats::bvh;
use motionenc_core::model::{inbetween, Method, PoseModel, OUT_OF_DEPTH_CM};
use motionenc_core::Clip;
use motionenc_core::Timeline;

/// Arguments of `motionenc inbetween`.
#[derive(clap::Args)]
pub struct InbetweenArgs {
    /// The clip holding the two poses (BVH, glTF, FBX, ...).
    pub input: PathBuf,
    #[command(flatten)]
    pub input_options: crate::input::InputArgs,
    /// First pose (0-based frame).
    #[arg(long)]
    pub from: usize,
    /// Last pose (0-based frame).
    #[arg(long)]
    pub to: usize,
    /// Where to write the generated motion (BVH), from the first pose to the last.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// bezier, sine, sine6 (the generators), lerp (straight line in latent space), slerp or
    /// hermite (joint-space interpolation, no model; the Hermite carries on each key's
    /// velocity); by default the one that measured best on held-out clips, or a joint-space
    /// one when the keys are out of the model's depth (said in one line). The generators and
    /// the Hermite take each key's velocity from the frame beside it (the frame before
    /// `--from`, the frame after `--to`), as zero where the clip has none.
    #[arg(long)]
    pub method: Option<Method>,
    /// Output frame rate (default: the clip's); the span is divided into the nearest whole
    /// number of frames at this rate, both poses included.
    #[arg(long, conflicts_with = "frames")]
    pub fps: Option<f64>,
    /// Number of output frames over the span, both poses included.
    #[arg(long)]
    pub frames: Option<usize>,
    /// Sample the generator's Gaussian with this seed (default: its mean).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Model file (default: the embedded model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// The step of `n` frames over `span` seconds, to 9 significant digits: a span of 30 frames
/// of 0.0333333 s divides back into 0.0333333, not 0.033333299999999996 (what the BVH's
/// Frame Time would print).
fn frame_step(span: f64, n: usize) -> f64 {
    let step = span / (n - 1) as f64;
    format!("{step:.8e}").parse().unwrap_or(step)
}

/// The generator the default picks for keys within the model's depth and gaps of a window or
/// more: the best of the three there on held-out clips (`motionenc eval`, MODEL.md).
const GENERATOR: Method = Method::Bezier;

/// Whether a method uses the keys' velocities (from the frames beside them).
fn uses_velocities(method: Method) -> bool {
    method == Method::Hermite || method.generator().is_some()
}

/// The method to use and, when it is not a generator's curve as asked, why, in one line.
///
/// By default: [`GENERATOR`] when both keys are within the model's depth and the gap is at
/// least the model's window; otherwise a joint-space method, the Hermite for gaps under the
/// window when both keys have a frame beside them (on held-out styles it beat SLERP and every
/// generator at a gap of 10 frames, and overshoots at 30 and 60; MODEL.md), SLERP else. An
/// explicit method is kept, with a warning when the measurements say it loses. A key without
/// a frame beside it (the clip's first or last frame) has its velocity taken as zero, which
/// is said too.
fn choose(
    model: &PoseModel,
    clip: &Clip,
    from: usize,
    to: usize,
    requested: Option<Method>,
) -> anyhow::Result<(Method, Option<String>)> {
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
            let error = model.depth_error_cm(&clip.slice(f..f + 1))?;
            worst = worst.max(error);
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
    Ok(match (requested, why) {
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
    })
}

/// Runs `motionenc inbetween`.
pub fn run(args: InbetweenArgs) -> anyhow::Result<()> {
    let clip = crate::input::read_clip_with(&args.input, &args.input_options)?;
    anyhow::ensure!(
        args.from < args.to && args.to < clip.frames(),
        "--from {} --to {}: need two increasing frames of the clip's {}",
        args.from,
        args.to,
        clip.frames()
    );
    let (t0, t1) = (
        clip.timeline().time(args.from),
        clip.timeline().time(args.to),
    );
    let times = match (args.frames, args.fps) {
        (Some(n), _) => {
            anyhow::ensure!(n >= 2, "--frames {n}: need at least 2");
            Timeline::uniform(t0, frame_step(t1 - t0, n), n)?
        }
        (None, fps) => {
            let fps = fps.or(clip.timeline().fps()).unwrap_or(30.0);
            anyhow::ensure!(
                fps > 0.0 && fps.is_finite(),
                "--fps {fps}: must be positive"
            );
            // Both poses included: the nearest whole number of steps at this rate (a BVH
            // frame time like 0.0333333 makes 30 frames last 0.99999 s).
            let n = ((t1 - t0) * fps).round().max(1.0) as usize + 1;
            Timeline::uniform(t0, frame_step(t1 - t0, n), n)?
        }
    };
    let model = crate::model::load(args.model.as_deref())?;
    let name = args.input.display().to_string();
    let (method, note) = choose(&model, &clip, args.from, args.to, args.method)?;
    if let Some(note) = note {
        eprintln!("note: {name}: {note}");
    }
    let out = inbetween(&model, &clip, args.from, args.to, method, times, args.seed)
        .with_context(|| name.clone())?;
    crate::output::write_file(&args.output, std::slice::from_ref(&args.input), |w| {
        Ok(bvh::write_to(&out, w)?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_steps_print_as_the_source_wrote_them() {
        // 30 frames of a Bandai clip's 0.0333333 s.
        let span = 30.0 * 0.0333333;
        assert_eq!(frame_step(span, 31).to_string(), "0.0333333");
        assert_eq!(frame_step(1.0, 61).to_string(), "0.0166666667");
    }
}
