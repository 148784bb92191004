//! `motionenc inbetween`: the motion between two frames of a clip, generated from the two
//! poses alone and sampled at any rate.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::formats::bvh;
use motionenc_core::model::{inbetween, Method};
use motionenc_core::Timeline;

/// Arguments of `motionenc inbetween`.
#[derive(clap::Args)]
pub struct InbetweenArgs {
    /// The BVH clip holding the two poses.
    pub input: PathBuf,
    /// First pose (0-based frame).
    #[arg(long)]
    pub from: usize,
    /// Last pose (0-based frame).
    #[arg(long)]
    pub to: usize,
    /// Where to write the generated motion (BVH), from the first pose to the last.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// bezier, sine, sine6 (the generators), lerp (straight line in latent space) or slerp
    /// (joint-space interpolation, no model).
    #[arg(long, default_value = "bezier")]
    pub method: Method,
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

/// Runs `motionenc inbetween`.
pub fn run(args: InbetweenArgs) -> anyhow::Result<()> {
    let clip = bvh::read(&args.input)?;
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
    let out = inbetween(
        &model,
        &clip,
        args.from,
        args.to,
        args.method,
        times,
        args.seed,
    )
    .with_context(|| format!("{}", args.input.display()))?;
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
