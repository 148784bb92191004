//! Reading the clip a command was given, whatever its format (by extension), and at a frame
//! rate when asked.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use motionenc_core::codec;
use motionenc_core::formats::{bvh, mcurve, npz};
use motionenc_core::Clip;

use crate::files::{check_file, extension, has_extension};
use crate::times::at_rate;

/// The formats commands read clips from, as file extensions.
pub const CLIP_EXTENSIONS: &[&str] = &["bvh", "npz"];

/// Options of the clip inputs that need more than the file itself.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct InputArgs {
    /// Rest skeleton for `.npz` (SMPL) input: a BVH file whose joints carry the SMPL names
    /// (pelvis, left_hip, ...), offsets in metres. Default: the built-in neutral SMPL body.
    #[arg(long, value_name = "FILE.bvh")]
    pub skeleton: Option<PathBuf>,
}

/// The clip at `path`: a `.mcurve` sampled at `fps` (default: the encoded clip's own
/// times), or any other clip file resampled at `fps` by slerp when given.
pub fn load_clip(path: &Path, fps: Option<f64>) -> anyhow::Result<Clip> {
    if has_extension(path, "mcurve") {
        let file = mcurve::read(path)?;
        let timeline = match fps {
            Some(fps) => at_rate(file.timeline(), file.skeleton().len(), fps)?,
            None => file.timeline().clone(),
        };
        return codec::decode_file(&file, &timeline, None)
            .with_context(|| format!("{}: cannot decode", path.display()));
    }
    let clip = read_clip(path)?;
    match fps {
        None => Ok(clip),
        Some(fps) => {
            let timeline = at_rate(clip.timeline(), clip.skeleton().len(), fps)?;
            Ok(clip.resample_slerp(timeline))
        }
    }
}

/// Reads the clip at `path`; errors name the file (and line, where there is one).
pub fn read_clip(path: &Path) -> anyhow::Result<Clip> {
    read_clip_with(path, &InputArgs::default())
}

/// Reads the clip at `path` with the input options of the command.
pub fn read_clip_with(path: &Path, options: &InputArgs) -> anyhow::Result<Clip> {
    check_file(path)?;
    let ext = extension(path);
    if ext != "npz" && options.skeleton.is_some() {
        bail!(
            "{}: --skeleton applies to .npz (SMPL) input only; a BVH file has its own",
            path.display()
        );
    }
    match ext.as_str() {
        "bvh" => Ok(bvh::read(path)?),
        "mcurve" => bail!(
            "{}: a curve file, not a clip (`motionenc decode` turns it into a BVH clip)",
            path.display()
        ),
        "npz" => read_npz(path, options.skeleton.as_deref()),
        _ => bail!(
            "{}: unsupported clip format (expected a file ending in .{})",
            path.display(),
            CLIP_EXTENSIONS.join(", .")
        ),
    }
}

/// An AMASS-style `.npz` on the built-in SMPL skeleton or the rest pose of `skeleton`.
fn read_npz(path: &Path, skeleton: Option<&Path>) -> anyhow::Result<Clip> {
    let motion = npz::AmassMotion::read(path)?;
    let rest = match skeleton {
        None => None,
        Some(file) => {
            let rest = bvh::read(file)?;
            let smpl = motion
                .layout
                .skeleton_from(rest.skeleton())
                .with_context(|| {
                    format!(
                        "{}: cannot use it as the rest skeleton of {} ({} SMPL joints)",
                        file.display(),
                        path.display(),
                        motion.layout.joints()
                    )
                })?;
            Some(smpl)
        }
    };
    motion
        .to_clip(rest.as_ref())
        .with_context(|| format!("{}: cannot make a clip", path.display()))
}
