//! `motionenc latents`: the per-frame latent codes of a clip, as a `[frames, latent]` `.npy`.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::formats::bvh;

/// Arguments of `motionenc latents`.
#[derive(clap::Args)]
pub struct LatentsArgs {
    /// The BVH clip.
    pub input: PathBuf,
    /// Where to write the codes (`.npy`, float64, shape `[frames, latent]`).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Model file (default: the embedded model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Runs `motionenc latents`.
pub fn run(args: LatentsArgs) -> anyhow::Result<()> {
    let model = super::model::load(args.model.as_deref())?;
    let clip = bvh::read(&args.input)?;
    let (_, z) = model
        .encode_clip(&clip)
        .with_context(|| format!("{}", args.input.display()))?;
    let values: Vec<f64> = z.into_iter().map(f64::from).collect();
    let bytes = npy_f64(clip.frames(), model.info.latent, &values);
    std::fs::write(&args.output, bytes)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    Ok(())
}

/// A 2-D little-endian float64 `.npy` (format 1.0: magic, header padded to 64 bytes, data).
// TODO(lead): use `formats::npy::float_bytes` once the npz branch lands.
fn npy_f64(rows: usize, cols: usize, values: &[f64]) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    out
}
