//! `motionenc encode IN.bvh -o OUT.mcurve [--encoding bezier|sine|lerp] [--curves N]
//! [--local-curves N] [--control-points N] [--window FRAMES] [--f16] [--json]`: clips to
//! `.mcurve` curve files, reporting size and error (measured on what the file decodes to).
//! Several inputs (or directories) with `-o DIR` run as a batch; `--json` then prints one
//! object with the totals and a `clips` list.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::{bail, Context};
use motionenc_core::codec::{self, EncodeOptions, EncodeReport};
use motionenc_core::curve::Encoding;
use motionenc_core::formats::mcurve::Precision;
use serde::Serialize;

use crate::commands::info::print_stdout;
use crate::input::{read_clip_with, InputArgs};
use crate::output::{self, Job};
use motionenc_core::irregular;
use motionenc_core::Clip;

/// The curve family, as named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Family {
    /// Time-channel Bezier curves (default: 4 free control points).
    Bezier,
    /// Sums of sines with shared frequencies (default: 3 global curves, no local ones).
    Sine,
    /// Straight lines between the window's ends (the baseline).
    Lerp,
}

/// Which curves to fit, shared by the commands that fit (`encode`, `resample`).
#[derive(clap::Args, Clone, Debug)]
pub struct CurveArgs {
    /// Curve family of every window. Bezier-4 is the default: on 50 random Bandai clips it
    /// gave less than half of sine-3's mean joint error (0.38 vs 0.85 cm) at a higher
    /// compression ratio (4.2 vs 3.3), and keeps that accuracy with --f16.
    #[arg(long, value_enum, default_value_t = Family::Bezier)]
    pub encoding: Family,
    /// Sine: number of global sines [default: 3].
    #[arg(long)]
    pub curves: Option<usize>,
    /// Sine: number of local sines, each acting on part of the window [default: 0].
    #[arg(long)]
    pub local_curves: Option<usize>,
    /// Bezier: number of free control points between the window's ends [default: 4].
    #[arg(long)]
    pub control_points: Option<usize>,
    /// Frames per window, the boundary frame shared with the next window included.
    #[arg(long, default_value_t = EncodeOptions::DEFAULT_WINDOW_FRAMES)]
    pub window: u32,
}

impl CurveArgs {
    /// The options these arguments ask for, refusing settings of another family.
    pub fn options(&self, precision: Precision) -> anyhow::Result<EncodeOptions> {
        let misplaced = |flag: &str, family: &str| {
            anyhow::anyhow!("{flag} applies to --encoding {family} only")
        };
        let encoding = match self.encoding {
            Family::Bezier => {
                if self.curves.is_some() || self.local_curves.is_some() {
                    return Err(misplaced("--curves and --local-curves", "sine"));
                }
                Encoding::Bezier {
                    control_points: self.control_points.unwrap_or(4),
                }
            }
            Family::Sine => {
                if self.control_points.is_some() {
                    return Err(misplaced("--control-points", "bezier"));
                }
                Encoding::Sine {
                    curves: self.curves.unwrap_or(3),
                    local_curves: self.local_curves.unwrap_or(0),
                }
            }
            Family::Lerp => {
                if self.control_points.is_some() {
                    return Err(misplaced("--control-points", "bezier"));
                }
                if self.curves.is_some() || self.local_curves.is_some() {
                    return Err(misplaced("--curves and --local-curves", "sine"));
                }
                Encoding::Lerp
            }
        };
        if let Encoding::Sine {
            curves: 0,
            local_curves: 0,
        } = encoding
        {
            bail!("a sine encoding needs at least one curve");
        }
        Ok(EncodeOptions {
            encoding,
            window_frames: self.window,
            precision,
            ..EncodeOptions::default()
        })
    }
}

#[derive(clap::Args)]
pub struct EncodeArgs {
    /// BVH files, or directories searched for them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input) or directory (several inputs or a directory).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub curves: CurveArgs,
    /// Store parameters as float16 (half the size) instead of float32.
    #[arg(long)]
    pub f16: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub input: InputArgs,
    /// The true capture times of the input's frames: a text file with one timestamp in
    /// seconds per frame, strictly increasing (for clips not captured evenly).
    #[arg(long, value_name = "FILE")]
    pub times: Option<PathBuf>,
    /// Drop this fraction of the frames at random before encoding (the first and last are
    /// kept), to study irregular sampling; the errors reported are then against ALL the
    /// original frames.
    #[arg(long, value_name = "P")]
    pub drop_frames: Option<f64>,
    /// Seed of --drop-frames: the same seed drops the same frames.
    #[arg(long, default_value_t = 0, requires = "drop_frames")]
    pub seed: u64,
    /// What the curves run through: the pose model's latent codes (the default when the
    /// clip's skeleton is the model's) or the clip's own joint-space features (any skeleton).
    #[arg(long, value_enum)]
    pub space: Option<SpaceArg>,
    /// A model file made by `motionenc train` (default: the embedded model).
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
}

/// `--space`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SpaceArg {
    Latent,
    Joint,
}

/// One encoded file in the output.
#[derive(Serialize)]
struct FileReport {
    input: String,
    output: String,
    /// Frames dropped by --drop-frames before encoding (the error fields are measured on
    /// all original frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    dropped_frames: Option<usize>,
    #[serde(flatten)]
    report: EncodeReport,
}

/// A batch in the JSON output: totals over all clips, then each clip.
#[derive(Serialize)]
struct BatchReport<'a> {
    files: usize,
    frames: usize,
    encoded_bytes: usize,
    raw_bytes: usize,
    /// Total raw bytes over total encoded bytes.
    ratio: f64,
    /// Frame-weighted mean over the clips.
    mean_joint_error_cm: f64,
    max_joint_error_cm: f64,
    /// Weighted by joints times frames.
    mean_rotation_error_deg: f64,
    max_rotation_error_deg: f64,
    clips: &'a [FileReport],
}

pub fn run(args: EncodeArgs) -> anyhow::Result<()> {
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    let options = args.curves.options(precision)?;
    let (model, model_id) = crate::commands::model::load_with_id(args.model.as_deref())?;
    if args.model.is_some() && args.space == Some(SpaceArg::Joint) {
        anyhow::bail!("--model is for latent space; it does nothing with --space joint");
    }
    if let Some(p) = args.drop_frames {
        irregular::drop_frames(3, p, args.seed)?;
    }
    let times = args
        .times
        .as_deref()
        .map(irregular::read_times)
        .transpose()?;
    let plan = output::plan(&args.inputs, &args.output, "bvh", "mcurve")?;
    let done = Mutex::new(Vec::new());
    let result = output::run(&plan, "encoded", |job, inputs| {
        let original = input_clip(job, &args, times.as_deref())?;
        let (clip, dropped_frames) = match args.drop_frames {
            None => (original.clone(), None),
            Some(p) => {
                let kept = irregular::drop_frames(original.frames(), p, args.seed)?;
                let dropped = original.frames() - kept.len();
                (irregular::keep_frames(&original, &kept)?, Some(dropped))
            }
        };
        let latent = match args.space {
            Some(SpaceArg::Latent) => true,
            Some(SpaceArg::Joint) => false,
            // Latent when the model knows this skeleton; joint space works for any.
            None => model.check_skeleton(clip.skeleton()).is_ok(),
        };
        let encoded = if latent {
            codec::encode_latent(&clip, &options, &model, &model_id)
        } else {
            codec::encode(&clip, &options)
        };
        let encoded = encoded.with_context(|| {
            let hint = if args.f16 { " (try without --f16)" } else { "" };
            format!("{}: cannot encode{hint}", job.input.display())
        })?;
        output::write_file(&job.output, inputs, |w| Ok(w.write_all(&encoded.bytes)?))?;
        let report = match dropped_frames {
            None => encoded.report,
            Some(_) => {
                let decoded = codec::decode_with_model(
                    &encoded.file,
                    original.timeline(),
                    &model,
                    &model_id,
                )?;
                codec::measure(&original, &decoded, &encoded.file, encoded.bytes.len())
            }
        };
        let report = FileReport {
            input: job.input.display().to_string(),
            output: job.output.display().to_string(),
            dropped_frames,
            report,
        };
        done.lock()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))?
            .push(report);
        Ok(())
    });
    let mut done = done
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))?;
    done.sort_by(|a, b| a.input.cmp(&b.input));
    let text = match (args.json, plan.batch) {
        (true, false) => done
            .first()
            .map(|r| serde_json::to_string(r).map(|s| s + "\n"))
            .transpose()?
            .unwrap_or_default(),
        (true, true) => serde_json::to_string(&batch(&done))? + "\n",
        (false, _) => done.iter().map(line).collect(),
    };
    print_stdout(&text)?;
    result
}

/// The clip of `job`, at the times of `--times` when given.
fn input_clip(job: &Job, args: &EncodeArgs, times: Option<&[f64]>) -> anyhow::Result<Clip> {
    let clip = read_clip_with(&job.input, &args.input)?;
    match (times, &args.times) {
        (Some(times), Some(file)) => Ok(irregular::with_times(
            &clip,
            times.to_vec(),
            &file.display().to_string(),
        )?),
        _ => Ok(clip),
    }
}

/// Totals of a batch.
fn batch(clips: &[FileReport]) -> BatchReport<'_> {
    let sum = |f: fn(&EncodeReport) -> f64| clips.iter().map(|c| f(&c.report)).sum::<f64>();
    let max = |f: fn(&EncodeReport) -> f64| clips.iter().map(|c| f(&c.report)).fold(0.0, f64::max);
    let frames: usize = clips.iter().map(|c| c.report.frames).sum();
    let encoded_bytes = clips.iter().map(|c| c.report.encoded_bytes).sum();
    let raw_bytes = clips.iter().map(|c| c.report.raw_bytes).sum();
    let joint_frames = sum(|r| (r.frames * r.joints) as f64);
    BatchReport {
        files: clips.len(),
        frames,
        encoded_bytes,
        raw_bytes,
        ratio: raw_bytes as f64 / encoded_bytes as f64,
        mean_joint_error_cm: sum(|r| r.mean_joint_error_cm * r.frames as f64) / frames as f64,
        max_joint_error_cm: max(|r| r.max_joint_error_cm),
        mean_rotation_error_deg: sum(|r| r.mean_rotation_error_deg * (r.frames * r.joints) as f64)
            / joint_frames,
        max_rotation_error_deg: max(|r| r.max_rotation_error_deg),
        clips,
    }
}

/// The text line of one encoded file.
fn line(file: &FileReport) -> String {
    let r = &file.report;
    format!(
        "{} -> {}: {} ({}), {} windows, {} bytes, ratio {:.2}, joint error mean {:.3} cm max {:.3} cm, rotation error mean {:.3} deg max {:.3} deg\n",
        file.input,
        file.output,
        r.encoding,
        r.precision,
        r.windows,
        r.encoded_bytes,
        r.ratio,
        r.mean_joint_error_cm,
        r.max_joint_error_cm,
        r.mean_rotation_error_deg,
        r.max_rotation_error_deg
    )
}
