//! Reading the clip a command was given, whatever its format (by extension).

use std::path::Path;

use anyhow::bail;
use motionenc_core::formats::bvh;
use motionenc_core::Clip;

/// The formats commands read clips from, as file extensions.
pub const CLIP_EXTENSIONS: &[&str] = &["bvh"];

/// Reads the clip at `path`; errors name the file (and line, where there is one).
pub fn read_clip(path: &Path) -> anyhow::Result<Clip> {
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
