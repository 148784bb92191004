//! What a path names: whether it is a readable file, and its format by extension.

use std::path::Path;

use anyhow::bail;
pub use motionenc_core::formats::{extension, has_extension};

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
