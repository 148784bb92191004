//! `motionenc decode IN.mcurve -o OUT.bvh [--fps F | --times FILE]`: samples a curve file
//! into a BVH clip (or an AMASS `.npz` for `-o OUT.npz` when the skeleton is SMPL's, or glTF
//! for `-o OUT.glb`, onto a character's file with `--onto`), at the original timestamps by default, or at any frame rate or list of
//! times. Several inputs (or directories) with `-o DIR` run as a batch.

use std::path::PathBuf;

use anyhow::Context;
use glam::{DQuat, DVec3};
use motionenc_core::formats::bvh;
use motionenc_core::formats::gltf::ExportOptions;
use motionenc_core::formats::npz::AmassMotion;
use motionenc_core::Timeline;
use motionenc_core::{Sampler, SamplerError};

use crate::files::has_extension;
use crate::gltf_out::{animation_name, is_gltf, write_gltf};
use crate::output;
use crate::times::{at_rate, read_times, warn_if_uneven};

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("rate").args(["fps", "times"])))]
pub struct DecodeArgs {
    /// .mcurve files, or directories searched for them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input) or directory (several inputs or a directory).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame rate of the output: floor(duration * F) + 1 frames from the first timestamp
    /// [default: the original frame rate; a variable-rate file (`encode --times` or
    /// `--drop-frames`) decodes on the uniform grid its frames came from, or at their median
    /// spacing, over the whole clip].
    #[arg(long)]
    pub fps: Option<f64>,
    /// A text file of timestamps in seconds, one per line, strictly increasing (`#` starts a
    /// comment; times outside the encoded span hold the first or last pose).
    #[arg(long)]
    pub times: Option<PathBuf>,
    /// With `-o OUT.glb`: a character's `.glb` to write the motion onto (its meshes, skins
    /// and materials kept, its animations replaced), matched by joint name.
    #[arg(long, value_name = "CHARACTER.glb")]
    pub onto: Option<PathBuf>,
    /// The model a latent-space file was made with, when it is not the embedded one.
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
}

pub fn run(args: DecodeArgs) -> anyhow::Result<()> {
    let times = args.times.as_deref().map(read_times).transpose()?;
    if let Some(times) = &times {
        warn_if_uneven(times);
    }
    let model = args
        .model
        .as_deref()
        .map(|p| crate::model::load(Some(p)))
        .transpose()?;
    let plan = output::plan(&args.inputs, &args.output, &["mcurve"], "bvh")?;
    output::run(&plan, "decoded", |job, inputs| {
        let cannot = |e: anyhow::Error| {
            let foreign = e
                .downcast_ref::<SamplerError>()
                .is_some_and(|e| matches!(e, SamplerError::Latent { .. }));
            let hint = if foreign {
                " (pass its model: --model PATH)"
            } else {
                ""
            };
            e.context(format!("{}: cannot decode{hint}", job.input.display()))
        };
        let opened = match &model {
            Some(model) => Sampler::with_model(model).open(&job.input),
            None => Sampler::open(&job.input),
        };
        let sampler = match opened {
            Ok(sampler) => sampler,
            // A file that cannot be read says so itself.
            Err(e @ SamplerError::File(_)) => return Err(e.into()),
            Err(e) => return Err(cannot(e.into())),
        };
        let timeline = match (&times, args.fps) {
            (Some(times), _) => Timeline::variable(times.clone())?,
            (None, Some(fps)) => at_rate(sampler.timeline(), sampler.skeleton().len(), fps)?,
            // npz keeps every frame's time.
            (None, None) if has_extension(&job.output, "npz") => sampler.timeline().clone(),
            // BVH stores one frame time: irregular times are never written as uniform.
            (None, None) => {
                let (cover, on_grid) = sampler.timeline().uniform_cover();
                if let (Timeline::Variable(_), false) = (sampler.timeline(), on_grid) {
                    eprintln!(
                        "note: {}: the encoded frames are unevenly spaced; written at {:.3} fps over the whole clip (their median spacing; --fps or --times choose others)",
                        job.input.display(),
                        1.0 / cover.nominal_step()
                    );
                }
                cover
            }
        };
        let npz = has_extension(&job.output, "npz");
        let gltf = is_gltf(&job.output);
        if args.onto.is_some() && !gltf {
            anyhow::bail!(
                "{}: --onto writes onto a character's glTF; name a .glb output",
                job.output.display()
            );
        }
        if !npz && !gltf {
            // Frame by frame as they are written (track files: memory follows the output).
            let mut frames = sampler.frames(&timeline).map_err(|e| cannot(e.into()))?;
            return output::write_file(&job.output, inputs, |w| {
                let frame = |f: usize, r: &mut [DQuat], t: &mut [DVec3]| frames.fill(f, r, t);
                Ok(bvh::write_frames(sampler.skeleton(), &timeline, frame, w)?)
            });
        }
        let clip = sampler.clip(&timeline).map_err(|e| cannot(e.into()))?;
        if gltf {
            let options = ExportOptions {
                animation_name: animation_name(&job.input),
                ..ExportOptions::default()
            };
            return write_gltf(&clip, &job.output, inputs, args.onto.as_deref(), &options);
        }
        let npz = AmassMotion::from_clip(&clip)
            .with_context(|| format!("cannot write {}", job.output.display()))?
            .to_bytes()?;
        output::write_file(&job.output, inputs, |w| Ok(w.write_all(&npz)?))
    })
}
