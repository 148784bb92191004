//! Reading the clip a command was given, whatever its format (by extension).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use motionenc_core::formats::{bvh, npz};
use motionenc_core::Clip;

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

/// Checks that `path` names a file that can be opened, with the plain words a user expects
/// (`no such file`, `is a directory`) rather than an operating system error code.
pub fn check_file(path: &Path) -> anyhow::Result<()> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!("{}: no such file", path.display())
        }
        Err(e) => bail!("{}: cannot read: {e}", path.display()),
        Ok(m) if m.is_dir() => bail!("{}: is a directory, not a file", path.display()),
        Ok(_) => Ok(()),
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

/// The lower-case extension of `path` ("" when it has none).
fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether `path` ends in `.{ext}` (any case).
#[must_use]
pub fn has_extension(path: &Path, ext: &str) -> bool {
    extension(path) == ext
}
