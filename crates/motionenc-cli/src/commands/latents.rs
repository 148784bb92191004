//! `motionenc latents`: the per-frame latent codes of a clip, as a `[frames, latent]` `.npy`.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::formats::npy;

use crate::output::write_file;

/// Arguments of `motionenc latents`.
#[derive(clap::Args)]
pub struct LatentsArgs {
    /// The clip (BVH, glTF, FBX, ...).
    pub input: PathBuf,
    #[command(flatten)]
    pub input_options: crate::input::InputArgs,
    /// Where to write the codes (`.npy`, float64, shape `[frames, latent]`).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Model file (default: the embedded model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Runs `motionenc latents`.
pub fn run(args: LatentsArgs) -> anyhow::Result<()> {
    let model = crate::model::load(args.model.as_deref())?;
    let clip = crate::input::read_clip_with(&args.input, &args.input_options)?;
    let (_, z) = model
        .encode_clip(&clip)
        .with_context(|| format!("{}", args.input.display()))?;
    let values: Vec<f64> = z.into_iter().map(f64::from).collect();
    let bytes = npy::FloatArray {
        shape: vec![clip.frames(), model.info.latent],
        data: values,
    }
    .to_bytes()?;
    write_file(&args.output, std::slice::from_ref(&args.input), |w| {
        Ok(w.write_all(&bytes)?)
    })
}
