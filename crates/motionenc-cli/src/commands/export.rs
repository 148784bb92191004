//! `motionenc export`: a clip (or curve file) as glTF 2.0, for engines and viewers.

use std::path::PathBuf;

use anyhow::bail;
use motionenc_core::formats::gltf::{ExportOptions, MeshKind};

use crate::gltf_out::{animation_name, write_gltf};
use crate::input::load_clip;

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
    /// A character's `.glb` to write the animation onto (its meshes, skins and materials
    /// kept; its animations replaced), matched by joint name.
    #[arg(long, value_name = "CHARACTER.glb")]
    pub onto: Option<PathBuf>,
}

/// `--mesh` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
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
        animation_name: animation_name(&args.input),
    };
    if args.onto.is_some() && (args.mesh != Mesh::None || args.scale.is_some()) {
        bail!("--onto keeps the character's own meshes and units; --mesh and --scale do not apply");
    }
    write_gltf(
        &clip,
        &args.output,
        std::slice::from_ref(&args.input),
        args.onto.as_deref(),
        &options,
    )
}
