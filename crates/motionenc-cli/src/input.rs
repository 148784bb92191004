//! Reading the clip a command was given, whatever its format (by extension), and at a frame
//! rate when asked.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use motionenc_core::formats::{self, ReadOptions};
use motionenc_core::Clip;
use motionenc_core::{Sampler, SamplerError};

use crate::files::{check_file, has_extension};
use crate::times::at_rate;

/// Options of the clip inputs that need more than the file itself.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct InputArgs {
    /// Rest skeleton for `.npz` (SMPL) input: a BVH file whose joints carry the SMPL names
    /// (pelvis, left_hip, ...), offsets in metres. Default: the built-in neutral SMPL body.
    #[arg(long, value_name = "FILE.bvh")]
    pub skeleton: Option<PathBuf>,
    /// Which animation of a glTF or FBX file that holds several: its name, or its index
    /// (`motionenc info FILE` lists them). Default: the first. `encode --animation all -o DIR`
    /// writes each animation to its own file.
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
}

impl InputArgs {
    /// The library's options for these arguments, with the frames at the times of `times`.
    fn options(&self, times: Option<&Path>) -> ReadOptions {
        ReadOptions {
            animation: self.animation.clone(),
            skeleton: self.skeleton.clone(),
            times: times.map(Path::to_path_buf),
        }
    }
}

/// The clip at `path`: a `.mcurve` sampled at `fps` (default: the encoded clip's own
/// times), or any other clip file resampled at `fps` by slerp when given.
pub fn load_clip(path: &Path, fps: Option<f64>) -> anyhow::Result<Clip> {
    if has_extension(path, "mcurve") {
        let cannot = || format!("{}: cannot decode", path.display());
        let sampler = match Sampler::open(path) {
            Ok(sampler) => sampler,
            Err(e @ SamplerError::File(_)) => return Err(e.into()),
            Err(e) => return Err(anyhow::Error::new(e).context(cannot())),
        };
        let timeline = match fps {
            Some(fps) => at_rate(sampler.timeline(), sampler.skeleton().len(), fps)?,
            None => sampler.timeline().clone(),
        };
        return sampler.clip(&timeline).with_context(cannot);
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

/// Reads the clip at `path`; errors name the file (and line, where there is one). What the
/// reader noticed is printed as `note:` lines.
pub fn read_clip(path: &Path) -> anyhow::Result<Clip> {
    read_clip_with(path, &InputArgs::default())
}

/// Reads the clip at `path` with the input options of the command, printing its notes.
pub fn read_clip_with(path: &Path, options: &InputArgs) -> anyhow::Result<Clip> {
    Ok(read_input(path, options)?.clip)
}

/// Reads the clip at `path` with the input options of the command, printing what the reader
/// noticed (which animation it took of several, what it left out) as `note:` lines.
pub fn read_input(path: &Path, options: &InputArgs) -> anyhow::Result<formats::ReadClip> {
    read_input_at(path, options, None)
}

/// [`read_input`], with the frames at the times of the times file `times` when given.
pub fn read_input_at(
    path: &Path,
    options: &InputArgs,
    times: Option<&Path>,
) -> anyhow::Result<formats::ReadClip> {
    check_file(path)?;
    if has_extension(path, "mcurve") {
        bail!(
            "{}: a curve file, not a clip (`motionenc decode` turns it into a BVH clip)",
            path.display()
        );
    }
    let read = match formats::read_clip(path, &options.options(times)) {
        Ok(read) => read,
        // The library speaks of a rest skeleton; the user passed a flag.
        Err(formats::ReadError::SkeletonNotNpz { .. }) => {
            bail!(
                "{}: --skeleton applies to .npz (SMPL) clips only",
                path.display()
            )
        }
        Err(e) => return Err(e.into()),
    };
    if let (Some(animation), None) = (&read.animation, &options.animation) {
        if read.animations.len() > 1 {
            eprintln!(
                "note: {}: took animation {} (the first of {}); --animation NAME|INDEX picks another",
                path.display(),
                animation.label(),
                read.animations.len()
            );
        }
    }
    for note in &read.notes {
        eprintln!("note: {}: {note}", path.display());
    }
    Ok(read)
}
