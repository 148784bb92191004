//! `motionenc export`: a clip (or curve file) as glTF 2.0, for engines and viewers.

use std::path::PathBuf;

use anyhow::{bail, Context};
use motionenc_core::formats::gltf::{Export, ExportOptions, MeshKind};

use crate::files::extension;
use crate::input::load_clip;
use crate::output::write_file;

/// Export a clip as glTF 2.0 (`.glb`, or `.gltf` with its buffer in a `.bin` beside it).
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The clip to export (.bvh), or a curve file (.mcurve) to sample.
    pub input: PathBuf,
    /// The file to write: `.glb` (one binary file) or `.gltf` (JSON + `.bin` beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame rate of the animation's keys (default: the clip's own frames; for a .mcurve, the
    /// encoded clip's timestamps).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Geometry to add: `sticks` is a skinned box per bone so viewers show a moving figure.
    #[arg(long, value_enum, default_value_t = Mesh::None)]
    pub mesh: Mesh,
    /// Metres per file unit (default: guessed from the skeleton's height among metres,
    /// centimetres, millimetres, inches and CMU units).
    #[arg(long)]
    pub scale: Option<f64>,
}

/// `--mesh` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Mesh {
    None,
    Sticks,
}

pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let clip = load_clip(&args.input, args.fps)?;
    let options = ExportOptions {
        scale: args.scale,
        mesh: match args.mesh {
            Mesh::None => MeshKind::None,
            Mesh::Sticks => MeshKind::Sticks,
        },
        animation_name: args.input.file_stem().map_or_else(
            || String::from("motion"),
            |s| s.to_string_lossy().into_owned(),
        ),
    };
    let export = Export::new(&clip, &options)
        .with_context(|| format!("cannot export {}", args.input.display()))?;

    let inputs = [args.input.clone()];
    let bytes = |bytes: Vec<u8>| {
        move |w: &mut dyn std::io::Write| -> anyhow::Result<()> { Ok(w.write_all(&bytes)?) }
    };
    match extension(&args.output).as_str() {
        "glb" => write_file(&args.output, &inputs, bytes(export.to_glb()?))?,
        "gltf" => {
            let bin = args.output.with_extension("bin");
            let bin_name = bin
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            write_file(&bin, &inputs, bytes(export.bin().to_vec()))?;
            write_file(&args.output, &inputs, bytes(export.to_gltf(&bin_name)?))?;
        }
        _ => bail!(
            "{}: unsupported output format (expected a file ending in .glb or .gltf)",
            args.output.display()
        ),
    }
    Ok(())
}
