//! `motionenc resample IN.bvh -o OUT.bvh (--fps F | --times FILE) [--method curve|slerp]`: a
//! clip (of any format) at a new frame rate or at given timestamps, written as BVH or glTF (a
//! `.glb` input is a character, kept with its meshes in a `.glb` output), sampled from Catmull-Rom cubics through
//! its frames (default), or by slerp of rotations and lerp of translations between the
//! neighbouring frames. Several inputs (or directories) with `-o DIR` run as a batch.

use std::path::PathBuf;

use anyhow::{bail, Context};
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::ExportOptions;
use motionenc_core::Timeline;

use crate::files::extension;
use crate::gltf_out::{animation_name, is_gltf, write_gltf};
use crate::input::{read_clip_with, InputArgs};
use crate::output::{self, Job};
use crate::times::{at_rate, read_times, warn_if_uneven};
use motionenc_core::formats::CLIP_EXTENSIONS;

/// How poses between the source frames are made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Catmull-Rom cubics through every frame (continuous velocity).
    #[default]
    Curve,
    /// Slerp of rotations, lerp of translations between the two neighbouring frames.
    Slerp,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("rate").required(true).args(["fps", "times"])))]
pub struct ResampleArgs {
    /// BVH files, or directories searched for them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input) or directory (several inputs or a directory).
    #[arg(short, long)]
    pub output: PathBuf,
    /// New frame rate: floor(duration * F) + 1 frames from the clip's first timestamp.
    #[arg(long)]
    pub fps: Option<f64>,
    /// A text file of timestamps in seconds, one per line, strictly increasing (`#` starts a
    /// comment).
    #[arg(long)]
    pub times: Option<PathBuf>,
    /// Interpolation between the source frames.
    #[arg(long, value_enum, default_value_t = Method::Curve)]
    pub method: Method,
    #[command(flatten)]
    pub input: InputArgs,
}

/// The new timestamps: at a rate (per clip, from its span) or given once for all clips.
enum Target {
    Fps(f64),
    Times(Vec<f64>),
}

pub fn run(args: ResampleArgs) -> anyhow::Result<()> {
    let target = match (args.fps, &args.times) {
        (Some(fps), _) if !(fps.is_finite() && fps > 0.0) => {
            bail!("--fps must be a positive number of frames per second, got {fps}")
        }
        (Some(fps), _) => Target::Fps(fps),
        (None, Some(path)) => Target::Times(read_times(path)?),
        (None, None) => bail!("give --fps or --times"),
    };
    if let Target::Times(times) = &target {
        warn_if_uneven(times);
    }
    let plan = output::plan(&args.inputs, &args.output, CLIP_EXTENSIONS, "bvh")?;
    output::run(&plan, "resampled", |job, inputs| {
        resample_file(job, inputs, &target, args.method, &args.input)
    })
}

fn resample_file(
    job: &Job,
    inputs: &[PathBuf],
    target: &Target,
    method: Method,
    input: &InputArgs,
) -> anyhow::Result<()> {
    let clip = read_clip_with(&job.input, input)?;
    let timeline = match target {
        Target::Fps(fps) => at_rate(clip.timeline(), clip.skeleton().len(), *fps)
            .with_context(|| format!("{}: cannot resample", job.input.display()))?,
        Target::Times(times) => Timeline::variable(times.clone())?,
    };
    let resampled = match method {
        Method::Curve => clip.resample_smooth(timeline),
        Method::Slerp => clip.resample_slerp(timeline),
    };
    if is_gltf(&job.output) {
        // A glTF input is a character: its meshes and materials go to the output too.
        let onto = (extension(&job.input) == "glb").then_some(job.input.as_path());
        let options = ExportOptions {
            animation_name: animation_name(&job.input),
            ..ExportOptions::default()
        };
        return write_gltf(&resampled, &job.output, inputs, onto, &options);
    }
    output::write_file(&job.output, inputs, |w| Ok(bvh::write(&resampled, w)?))
}
