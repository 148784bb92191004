//! `motionenc encode IN.bvh -o OUT.mcurve [--max-error CM] [--shell CM] [--json]`: clips to
//! `.mcurve` files whose every frame and joint decodes within `--max-error` (1 cm by default)
//! under the shell metric, reporting size and error (measured on what the file decodes to).
//! The paper's fixed-shape encodings (`--encoding`, `--control-points`, `--curves`,
//! `--local-curves`, `--window`, `--f16`, `--space latent`) stay available for experiments.
//! Several inputs (or directories) with `-o DIR` run as a batch; `--json` then prints one
//! object with the totals and a `clips` list.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::Context;
use motionenc_core::codec::report::EncodeReport;
use motionenc_core::codec::{self, EncodeOptions};
use motionenc_core::compress::{self, Bound};
use motionenc_core::formats::mcurve::Precision;
use motionenc_core::metric::ShellReference;
use serde::Serialize;

use motionenc_core::formats::mcurve;
use motionenc_core::irregular;
use motionenc_core::Clip;

use crate::encoding::{Family, ShapeArgs};
use crate::input::{read_clip_with, InputArgs};
use crate::output::{self, Job};
use crate::print::print_stdout;
use motionenc_core::formats::CLIP_EXTENSIONS;

/// The paper's fixed-shape encodings: every window of the same curve family and size.
/// Giving any of these flags encodes with fixed shapes instead of the error-bounded tracks.
#[derive(clap::Args, Clone, Debug)]
pub struct CurveArgs {
    /// Fixed shapes: the curve family of every window [default: bezier].
    #[arg(long, value_enum)]
    pub encoding: Option<Family>,
    #[command(flatten)]
    pub shape: ShapeArgs,
}

impl CurveArgs {
    /// Whether any fixed-shape flag was given.
    pub fn given(&self) -> bool {
        self.encoding.is_some() || self.shape.given()
    }

    /// The options these arguments ask for, refusing settings of another family.
    pub fn options(&self, precision: Precision) -> anyhow::Result<EncodeOptions> {
        Ok(EncodeOptions {
            encoding: self
                .shape
                .encoding(self.encoding.unwrap_or(Family::Bezier))?,
            window_frames: self.shape.window(),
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
    /// The promise: every frame and joint of the input decodes within this many centimetres
    /// under the shell metric (the error of virtual vertices --shell cm along each joint's
    /// local X and Y axes, as ACL measures it). The encoder checks its own output and never
    /// writes a file that breaks it. With fixed-shape flags it is checked only when given, and
    /// a fixed-shape file that breaks it is replaced by error-bounded tracks [default: 1].
    #[arg(long, value_name = "CM", allow_negative_numbers = true)]
    pub max_error: Option<f64>,
    /// Distance of the shell metric's virtual vertices from each joint, in centimetres.
    #[arg(long, value_name = "CM", default_value_t = Bound::DEFAULT_SHELL_CM, allow_negative_numbers = true)]
    pub shell: f64,
    /// Centimetres per unit of the input files [default: guessed from the skeleton's size:
    /// metres, centimetres, millimetres, inches or CMU units].
    #[arg(long, value_name = "CM", allow_negative_numbers = true)]
    pub unit_cm: Option<f64>,
    #[command(flatten)]
    pub curves: CurveArgs,
    /// Fixed shapes: store parameters as float16 (half the size) instead of float32.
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
    /// Fixed shapes: what the curves run through, the pose model's latent codes or the
    /// clip's own joint-space features (any skeleton) [default: joint; the error-bounded
    /// tracks are always in joint space].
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
    /// Why a fixed-shape encoding was replaced by error-bounded tracks.
    #[serde(skip_serializing_if = "Option::is_none")]
    fallback: Option<String>,
    /// `--space latent`: the mean distance of the poses from what the model's VAE reproduces.
    #[serde(skip_serializing_if = "Option::is_none")]
    model_error_cm: Option<f64>,
    frames: usize,
    joints: usize,
    encoded_bytes: usize,
    raw_bytes: usize,
    ratio: f64,
    /// The largest shell error (--shell cm vertices) over every frame and joint.
    max_shell_error_cm: f64,
    mean_joint_error_cm: f64,
    max_joint_error_cm: f64,
    /// The bound asked for, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    max_error_bound_cm: Option<f64>,
    /// The error-bounded encoder's report.
    #[serde(skip_serializing_if = "Option::is_none")]
    bounded: Option<compress::Report>,
    /// The fixed-shape encoder's report.
    #[serde(skip_serializing_if = "Option::is_none")]
    fixed: Option<EncodeReport>,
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
    /// The largest over the clips.
    max_shell_error_cm: f64,
    /// Frame-weighted mean over the clips.
    mean_joint_error_cm: f64,
    max_joint_error_cm: f64,
    clips: &'a [FileReport],
}

pub fn run(args: EncodeArgs) -> anyhow::Result<()> {
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    let fixed = args.curves.given() || args.f16 || args.space.is_some();
    let options = if fixed {
        Some(args.curves.options(precision)?)
    } else {
        None
    };
    let bound = Bound {
        max_error_cm: args.max_error.unwrap_or(Bound::DEFAULT_MAX_ERROR_CM),
        shell_cm: args.shell,
        cm_per_unit: args.unit_cm,
    };
    crate::bound::check(&bound)?;
    let latent = args.space == Some(SpaceArg::Latent);
    if args.model.is_some() && !latent {
        anyhow::bail!("--model is for --space latent; the other encodings do not use it");
    }
    let model = if latent {
        Some(crate::model::load_with_id(args.model.as_deref())?)
    } else {
        None
    };
    if let Some(p) = args.drop_frames {
        irregular::drop_frames(3, p, args.seed).context("--drop-frames")?;
    }
    let times = args
        .times
        .as_deref()
        .map(crate::times::read_times)
        .transpose()?;
    let plan = output::plan(&args.inputs, &args.output, CLIP_EXTENSIONS, "mcurve")?;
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
        let cm = bound
            .cm_per_unit
            .unwrap_or_else(|| motionenc_core::units::cm_per_unit(clip.skeleton()));
        let cannot = || format!("{}: cannot encode", job.input.display());
        let mut fixed_report = None;
        let mut bytes = None;
        // A clip the model cannot reproduce is kept in joint space, under the error bound.
        let mut model_error_cm = None;
        let mut fallback = match &model {
            Some((model, _)) => {
                let (mean, out) = crate::model::depth(model, &clip).with_context(cannot)?;
                model_error_cm = Some(mean);
                out.then(|| {
                    format!(
                        "its poses are {mean:.2} cm on average from what the model reproduces (beyond {} cm, docs/model.md); stored as error-bounded tracks within {} cm",
                        motionenc_core::model::OUT_OF_DEPTH_CM,
                        bound.max_error_cm
                    )
                })
            }
            None => None,
        };
        if let (Some(options), None) = (&options, &fallback) {
            let encoded = match &model {
                Some((model, id)) => codec::encode_latent(&clip, options, model, id),
                None => codec::encode(&clip, options),
            };
            let encoded = encoded.with_context(|| {
                let hint = if args.f16 { " (try without --f16)" } else { "" };
                format!("{}{hint}", cannot())
            })?;
            let file = mcurve::Mcurve::Windows(encoded.file.clone());
            let decoded = decode(&file, clip.timeline(), model.as_ref())?;
            let shell = ShellReference::new(&clip, bound.shell_cm / cm).measure(&decoded);
            match args.max_error {
                Some(max) if shell.max_shell * cm > max => {
                    fallback = Some(format!(
                        "{} misses --max-error {max} cm ({:.3} cm); stored as error-bounded tracks",
                        encoded.report.encoding,
                        shell.max_shell * cm
                    ));
                }
                max => {
                    if max.is_none() && shell.max_shell * cm > bound.max_error_cm {
                        eprintln!(
                            "note: {}: {} is {:.3} cm from the input (shell error), beyond {} cm; --max-error {} would store error-bounded tracks instead",
                            job.input.display(),
                            encoded.report.encoding,
                            shell.max_shell * cm,
                            bound.max_error_cm,
                            bound.max_error_cm
                        );
                    }
                    bytes = Some(encoded.bytes);
                    fixed_report = Some(encoded.report);
                }
            }
        }
        let mut bounded = None;
        let bytes = match bytes {
            Some(bytes) => bytes,
            None => {
                let encoded = compress::encode(&clip, &bound).with_context(cannot)?;
                bounded = Some(encoded.report);
                encoded.bytes
            }
        };
        if let Some(note) = &fallback {
            eprintln!("note: {}: {note}", job.input.display());
        }
        output::write_file(&job.output, inputs, |w| Ok(w.write_all(&bytes)?))?;
        // Measured again from the bytes, against every original frame.
        let file = mcurve::from_bytes(&bytes)?;
        let decoded = decode(&file, original.timeline(), model.as_ref())?;
        let errors = ShellReference::new(&original, bound.shell_cm / cm).measure(&decoded);
        let raw_bytes = 4 * original.skeleton().channel_count() * original.frames();
        let report = FileReport {
            input: job.input.display().to_string(),
            output: job.output.display().to_string(),
            dropped_frames,
            fallback,
            model_error_cm,
            frames: original.frames(),
            joints: original.skeleton().len(),
            encoded_bytes: bytes.len(),
            raw_bytes,
            ratio: raw_bytes as f64 / bytes.len() as f64,
            max_shell_error_cm: errors.max_shell * cm,
            mean_joint_error_cm: errors.mean_joint * cm,
            max_joint_error_cm: errors.max_joint * cm,
            max_error_bound_cm: (args.max_error.is_some() || !fixed || bounded.is_some())
                .then_some(bound.max_error_cm),
            bounded,
            fixed: fixed_report,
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

/// The clip `file` holds at the times of `timeline`.
fn decode(
    file: &mcurve::Mcurve,
    timeline: &motionenc_core::Timeline,
    model: Option<&(
        std::borrow::Cow<'_, motionenc_core::model::PoseModel>,
        String,
    )>,
) -> anyhow::Result<Clip> {
    let model = model.map(|(m, id)| (&**m, id.as_str()));
    Ok(codec::decode_file(file, timeline, model)?)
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
    let frames: usize = clips.iter().map(|c| c.frames).sum();
    let encoded_bytes = clips.iter().map(|c| c.encoded_bytes).sum();
    let raw_bytes = clips.iter().map(|c| c.raw_bytes).sum();
    let max = |f: fn(&FileReport) -> f64| clips.iter().map(f).fold(0.0, f64::max);
    BatchReport {
        files: clips.len(),
        frames,
        encoded_bytes,
        raw_bytes,
        ratio: raw_bytes as f64 / encoded_bytes as f64,
        max_shell_error_cm: max(|c| c.max_shell_error_cm),
        mean_joint_error_cm: clips
            .iter()
            .map(|c| c.mean_joint_error_cm * c.frames as f64)
            .sum::<f64>()
            / frames.max(1) as f64,
        max_joint_error_cm: max(|c| c.max_joint_error_cm),
        clips,
    }
}

/// The text line of one encoded file.
fn line(file: &FileReport) -> String {
    let what = match (&file.fixed, &file.max_error_bound_cm) {
        (Some(r), _) => format!("{} ({}), {} windows", r.encoding, r.precision, r.windows),
        (None, Some(b)) => format!("error-bounded tracks within {b} cm"),
        (None, None) => "error-bounded tracks".into(),
    };
    format!(
        "{} -> {}: {what}, {} bytes, ratio {:.2}, max shell error {:.4} cm, joint error mean {:.4} cm max {:.4} cm\n",
        file.input,
        file.output,
        file.encoded_bytes,
        file.ratio,
        file.max_shell_error_cm,
        file.mean_joint_error_cm,
        file.max_joint_error_cm,
    )
}
