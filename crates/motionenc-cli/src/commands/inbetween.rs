//! `motionenc inbetween`: the motion between two frames of a clip, generated from the two
//! poses (and the frames beside them, for their velocities) and sampled at any rate.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::formats::bvh;
use motionenc_core::model::{inbetween, InbetweenError, Method, Rate};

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

/// Runs `motionenc inbetween`.
pub fn run(args: InbetweenArgs) -> anyhow::Result<()> {
    let clip = crate::input::read_clip_with(&args.input, &args.input_options)?;
    let rate = match (args.frames, args.fps) {
        (Some(n), _) => Rate::Frames(n),
        (None, Some(fps)) => Rate::Fps(fps),
        (None, None) => Rate::Clip,
    };
    let times = rate.times(&clip, args.from, args.to).map_err(|e| match e {
        InbetweenError::BadFrames { from, to, frames } => anyhow::anyhow!(
            "--from {from} --to {to}: need two increasing frames of the clip's {frames}"
        ),
        InbetweenError::TooFewFrames(n) => anyhow::anyhow!("--frames {n}: need at least 2"),
        InbetweenError::BadRate(fps) => anyhow::anyhow!("--fps {fps}: must be positive"),
        e => e.into(),
    })?;
    let model = crate::model::load(args.model.as_deref())?;
    let name = args.input.display().to_string();
    let choice = Method::choose(&model, &clip, args.from, args.to, args.method)?;
    if let Some(note) = choice.note {
        eprintln!("note: {name}: {note}");
    }
    let out = inbetween(
        &model,
        &clip,
        args.from,
        args.to,
        choice.method,
        times,
        args.seed,
    )
    .with_context(|| name.clone())?;
    crate::output::write_file(&args.output, std::slice::from_ref(&args.input), |w| {
        Ok(bvh::write(&out, w)?)
    })
}
