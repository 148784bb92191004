//! Writing a clip as glTF, what `export`, `decode` and `resample` share: a bare skeleton
//! (`.glb`, or `.gltf` with its buffer in a `.bin` beside it), or onto a character's own
//! `.glb`, its meshes, skins and materials kept.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use motionenc_core::formats::gltf::{write_onto, Export, ExportOptions};
use motionenc_core::Clip;

use crate::files::extension;
use crate::output::write_file;

/// Whether `path` names a glTF file (`.glb` or `.gltf`).
pub fn is_gltf(path: &Path) -> bool {
    matches!(extension(path).as_str(), "glb" | "gltf")
}

/// Writes `clip` at `output` (a `.glb` or `.gltf`): onto the character file `onto` when given,
/// else as `options` say.
pub fn write_gltf(
    clip: &Clip,
    output: &Path,
    inputs: &[PathBuf],
    onto: Option<&Path>,
    options: &ExportOptions,
) -> anyhow::Result<()> {
    let bytes = |bytes: Vec<u8>| {
        move |w: &mut dyn std::io::Write| -> anyhow::Result<()> { Ok(w.write_all(&bytes)?) }
    };
    if let Some(character) = onto {
        if extension(output) != "glb" {
            bail!(
                "{}: a clip onto a character is written as .glb (the character's buffers in one file)",
                output.display()
            );
        }
        let glb = write_onto(clip, character, &options.animation_name)?;
        let mut inputs = inputs.to_vec();
        inputs.push(character.to_path_buf());
        return write_file(output, &inputs, bytes(glb));
    }
    let export = Export::new(clip, options)
        .with_context(|| format!("cannot export {}", output.display()))?;
    match extension(output).as_str() {
        "glb" => write_file(output, inputs, bytes(export.to_glb()?)),
        "gltf" => {
            let bin = output.with_extension("bin");
            let bin_name = bin
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            write_file(&bin, inputs, bytes(export.bin().to_vec()))?;
            write_file(output, inputs, bytes(export.to_gltf(&bin_name)?))
        }
        _ => bail!(
            "{}: unsupported output format (expected a file ending in .glb or .gltf)",
            output.display()
        ),
    }
}

/// The name an animation written from `input` gets: the file's stem.
pub fn animation_name(input: &Path) -> String {
    input.file_stem().map_or_else(
        || String::from("motion"),
        |s| s.to_string_lossy().into_owned(),
    )
}
