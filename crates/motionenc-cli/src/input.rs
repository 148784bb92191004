//! Reading the clip a command was given, whatever its format (by extension).

use std::path::Path;

use anyhow::bail;
use motionenc_core::formats::bvh;
use motionenc_core::Clip;

/// The formats commands read clips from, as file extensions.
pub const CLIP_EXTENSIONS: &[&str] = &["bvh"];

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
    check_file(path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "bvh" => Ok(bvh::read(path)?),
        _ => bail!(
            "{}: unsupported clip format (expected a file ending in .{})",
            path.display(),
            CLIP_EXTENSIONS.join(", .")
        ),
    }
}
