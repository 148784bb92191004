//! `motionenc encode IN.bvh -o OUT.mcurve [--max-error CM] [--shell CM] [--json]`: clips to
//! `.mcurve` files whose every frame and joint decodes within `--max-error` (1 cm by default)
//! under the shell metric, reporting size and error (measured on what the file decodes to).
//! The paper's fixed-shape encodings (`--encoding`, `--control-points`, `--curves`,
//! `--local-curves`, `--window`, `--f16`, `--space latent`) stay available for experiments.
//! Several inputs (or directories) with `-o DIR` run as a batch; `--json` then prints one
//! object with the totals and a `clips` list. `--animation all -o DIR` writes every animation
//! of a glTF or FBX file, one `.mcurve` each, named after the animation.
//!
//! What each file becomes (tracks or windows, the fallback, the model's depth) and what it
//! reports are `motionenc_core::encode`'s: this turns flags into an `EncodeSpec`, reads and
//! writes files, and prints.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context;
use motionenc_core::encode::Bound;
use motionenc_core::encode::{DropFrames, EncodeError, EncodeSpec, Report, WindowsSpec};
use motionenc_core::formats::{self, AnimationInfo, ReadOptions};
use motionenc_core::Precision;
use motionenc_core::{Clip, McurveError};
use serde::Serialize;

use crate::encoding::{Family, ShapeArgs};
use crate::input::{read_input_at, InputArgs};
use crate::output::{self, Job};
use crate::print::print_stdout;
use crate::totals::Totals;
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

    /// The windows these arguments ask for (in joint space, kept whatever their error),
    /// refusing settings of another family.
    pub fn windows(&self, precision: Precision) -> anyhow::Result<WindowsSpec<'static>> {
        Ok(WindowsSpec {
            encoding: self
                .shape
                .encoding(self.encoding.unwrap_or(Family::Bezier))?,
            window_frames: self.shape.window(),
            precision,
            ..WindowsSpec::default()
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

/// `--animation` asking for every animation of the file.
const EVERY_ANIMATION: &str = "all";

/// One encoded file in the output: where it came from and went, and the library's report.
#[derive(Serialize)]
struct FileReport {
    input: String,
    /// Which animation of the input, with `--animation all`.
    #[serde(skip_serializing_if = "Option::is_none")]
    animation: Option<String>,
    output: String,
    #[serde(flatten)]
    report: Report,
}

/// A batch in the JSON output: totals over all clips, then each clip.
#[derive(Serialize)]
struct BatchReport<'a> {
    #[serde(flatten)]
    totals: Totals,
    clips: &'a [FileReport],
}

pub fn run(args: EncodeArgs) -> anyhow::Result<()> {
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    let fixed = args.curves.given() || args.f16 || args.space.is_some();
    let windows = if fixed {
        Some(args.curves.windows(precision)?)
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
        Some(crate::model::load(args.model.as_deref())?)
    } else {
        None
    };
    let drop_frames = args
        .drop_frames
        .map(|p| DropFrames::new(p, args.seed))
        .transpose()
        .context("--drop-frames")?;
    let spec = EncodeSpec {
        bound,
        windows: windows.map(|windows| WindowsSpec {
            model: model.as_deref(),
            enforce_bound: args.max_error.is_some(),
            ..windows
        }),
        drop_frames,
    };
    // A bad times file is refused before any clip is read.
    if let Some(times) = &args.times {
        crate::times::read_times(times)?;
    }
    let every = args.input.animation.as_deref() == Some(EVERY_ANIMATION);
    if every {
        check_every_animation(&args)?;
    }
    let plan = output::plan(&args.inputs, &args.output, CLIP_EXTENSIONS, "mcurve")?;
    let done = Mutex::new(Vec::new());
    let result = output::run(&plan, "encoded", |job, inputs| {
        let reports = if every {
            encode_every_animation(job, &args, &spec, inputs, plan.batch)?
        } else {
            let clip = read_input_at(&job.input, &args.input, args.times.as_deref())?.clip;
            vec![encode_to(
                &clip,
                &spec,
                &job.input,
                &job.output,
                inputs,
                args.f16,
            )?]
        };
        done.lock()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))?
            .extend(reports);
        Ok(())
    });
    let mut done = done
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))?;
    done.sort_by(|a, b| a.input.cmp(&b.input));
    let text = match (args.json, plan.batch || every) {
        (true, false) => done
            .first()
            .map(|r| serde_json::to_string(r).map(|s| s + "\n"))
            .transpose()?
            .unwrap_or_default(),
        (true, true) => {
            let batch = BatchReport {
                totals: Totals::of(done.iter().map(|f| &f.report)),
                clips: &done,
            };
            serde_json::to_string(&batch)? + "\n"
        }
        (false, _) => done.iter().map(line).collect(),
    };
    print_stdout(&text)?;
    result
}

/// Encodes `clip` (read from `input`) into `output`, printing the library's notes; one call
/// per output file, so an input that holds several clips writes each in its own call.
fn encode_to(
    clip: &Clip,
    spec: &EncodeSpec<'_>,
    input: &Path,
    output: &Path,
    inputs: &[PathBuf],
    f16: bool,
) -> anyhow::Result<FileReport> {
    let encoded = motionenc_core::encode::encode(clip, spec).map_err(|e| {
        // An f16 window whose parameters do not fit in f16 is refused as it is stored.
        let out_of_f16 = matches!(e, EncodeError::File(McurveError::OutOfRange { .. }));
        let hint = if f16 && out_of_f16 {
            " (try without --f16)"
        } else {
            ""
        };
        anyhow::Error::new(e).context(format!("{}: cannot encode{hint}", input.display()))
    })?;
    let report = encoded.report;
    if let (Some(error_cm), Some(encoding)) = (encoded.beyond_bound, report.windows_encoding()) {
        let max = spec.bound.max_error_cm;
        eprintln!(
            "note: {}: {encoding} is {error_cm:.3} cm from the input (shell error), beyond {max} cm; --max-error {max} would store error-bounded tracks instead",
            input.display(),
        );
    }
    if let Some(fallback) = &report.fallback {
        eprintln!("note: {}: {fallback}", input.display());
    }
    output::write_file(output, inputs, |w| Ok(w.write_all(&encoded.bytes)?))?;
    Ok(FileReport {
        input: input.display().to_string(),
        animation: None,
        output: output.display().to_string(),
        report,
    })
}

/// Refuses what `--animation all` cannot do: one output file, or one set of `--times`.
fn check_every_animation(args: &EncodeArgs) -> anyhow::Result<()> {
    let single = args.inputs.len() == 1 && !args.inputs[0].is_dir();
    if single && (args.output.is_file() || crate::files::has_extension(&args.output, "mcurve")) {
        anyhow::bail!(
            "{}: --animation all writes one .mcurve per animation: -o must be a directory",
            args.output.display()
        );
    }
    if args.times.is_some() {
        anyhow::bail!("--times gives the frames of one clip; it cannot go with --animation all");
    }
    Ok(())
}

/// Encodes every animation of `job`'s input into its own file: in `-o` for one input, in a
/// folder named after the input in a batch.
fn encode_every_animation(
    job: &Job,
    args: &EncodeArgs,
    spec: &EncodeSpec<'_>,
    inputs: &[PathBuf],
    batch: bool,
) -> anyhow::Result<Vec<FileReport>> {
    let options = ReadOptions {
        skeleton: args.input.skeleton.clone(),
        ..ReadOptions::default()
    };
    crate::files::check_file(&job.input)?;
    let clips = formats::read_every_clip(&job.input, &options)?;
    let dir = if batch {
        job.output.with_extension("")
    } else {
        job.output.clone()
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("{}: cannot create this output directory", dir.display()))?;
    let fallback = job
        .input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stems = file_stems(clips.iter().map(|c| c.animation.as_ref()), &fallback);
    let mut reports = Vec::with_capacity(clips.len());
    for (read, stem) in clips.iter().zip(stems) {
        for note in &read.notes {
            eprintln!("note: {}: {note}", job.input.display());
        }
        let output = dir.join(stem).with_extension("mcurve");
        let mut report = encode_to(&read.clip, spec, &job.input, &output, inputs, args.f16)?;
        report.animation = read.animation.as_ref().map(AnimationInfo::label);
        reports.push(report);
    }
    Ok(reports)
}

/// A file name for each animation: its own name made safe for a path (letters, digits, `-`,
/// `_` and `.` kept, anything else `_`), `animation-INDEX` without one or where two would
/// clash, `fallback` (the input's name) for a file of one clip.
fn file_stems<'a>(
    animations: impl Iterator<Item = Option<&'a AnimationInfo>>,
    fallback: &str,
) -> Vec<String> {
    let mut used = std::collections::HashSet::new();
    animations
        .map(|info| {
            let Some(info) = info else {
                return fallback.to_string();
            };
            let safe: String = info
                .name
                .as_deref()
                .unwrap_or_default()
                .chars()
                .map(|c| {
                    if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            let safe = safe.trim_start_matches('.');
            let stem = if safe.is_empty() || used.contains(&safe.to_lowercase()) {
                format!("animation-{}", info.index)
            } else {
                safe.to_string()
            };
            used.insert(stem.to_lowercase());
            stem
        })
        .collect()
}

/// The text line of one encoded file.
fn line(file: &FileReport) -> String {
    let r = &file.report;
    let what = r.stored();
    let animation = file
        .animation
        .as_ref()
        .map(|a| format!(" animation {a}"))
        .unwrap_or_default();
    format!(
        "{}{animation} -> {}: {what}, {} bytes ({} without the skeleton), ratio {:.2}, max shell error {:.4} cm, joint error mean {:.4} cm max {:.4} cm\n",
        file.input,
        file.output,
        r.encoded_bytes,
        r.encoded_bytes.saturating_sub(r.skeleton_bytes),
        r.ratio,
        r.errors.max_shell_error_cm,
        r.errors.mean_joint_error_cm,
        r.errors.max_joint_error_cm,
    )
}
