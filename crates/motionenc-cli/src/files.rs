//! What a path names: whether it is a readable file, and its format by extension.

use std::path::Path;

use anyhow::bail;

/// The lower-case extension of `path` ("" when it has none), which says what format a file
/// is.
pub fn extension(path: &Path) -> String {
    let ext = path.extension().and_then(|e| e.to_str());
    ext.unwrap_or("").to_ascii_lowercase()
}

/// Whether `path` ends in `.{ext}` (`ext` in lower case; the file's in any case).
pub fn has_extension(path: &Path, ext: &str) -> bool {
    extension(path) == ext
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
