//! `motionenc eval`: the paper's Table 1 on any data, with the model's VAE and generators.
//!
//! Every validation take of the folders (take number divisible by 10, as `motionenc train`
//! holds them out; `--all` takes every clip, and BVH files given by name are always taken)
//! is cut into disjoint windows:
//! - reconstruction, windows of `--window` frames: the true latent trajectory (the VAE's
//!   codes of every frame) is fitted with a Bezier (4 control points), sine-3 and sine-6 curve
//!   at the frames' times, sampled back and decoded; the VAE row decodes the codes themselves;
//! - point-to-point generation, for each `--gap` G, spans of G + 1 frames from key to key,
//!   with a frame beside each key (which the generators and the Hermite use for the keys'
//!   velocities): latent LERP, the Bezier, sine-3 and sine-6 generators (their mean curves),
//!   joint-space SLERP and the joint-space Hermite, each exactly as `motionenc inbetween`
//!   makes it.
//!
//! Scores are those of `motionenc_core::model::Scores`, with the true global part everywhere:
//! the paper's joint-angle MSE (rad², summed over a window's frames and body joints, mean over
//! windows, so it grows with the window), MPJPE (cm) and the mean rotation error (degrees).
//! A clip shorter than a table's windows is reported as skipped for that table.

use std::path::{Path, PathBuf};

use anyhow::Context;
use motionenc_core::curve::Encoding;
use motionenc_core::model::{inbetween, Method, PoseModel, Scores};
use motionenc_core::takes::{clip_files, is_validation};
use motionenc_core::Clip;
use rayon::prelude::*;
use serde_json::{json, Value};

/// Arguments of `motionenc eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Folders of BVH clips with the model's skeleton, or BVH files.
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Model file (default: the embedded model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Score every clip of the folders, not only the validation takes.
    #[arg(long)]
    pub all: bool,
    /// Use only the first N clips (sorted by path) of those scored.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Frames per reconstruction window (default: the model's generator window).
    #[arg(long)]
    pub window: Option<usize>,
    /// Frames from the first key pose to the last in generation (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "10,30,60")]
    pub gap: Vec<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Print the tables as Markdown (the figures of `MODEL.md`).
    #[arg(long, conflicts_with = "json")]
    pub markdown: bool,
}

/// The reconstruction rows, in order.
const RECONSTRUCTION: [(&str, Option<Encoding>); 4] = [
    ("vae", None),
    ("bezier4", Some(Encoding::Bezier { control_points: 4 })),
    (
        "sine3",
        Some(Encoding::Sine {
            curves: 3,
            local_curves: 0,
        }),
    ),
    (
        "sine6",
        Some(Encoding::Sine {
            curves: 6,
            local_curves: 0,
        }),
    ),
];

/// What the JSON's numbers are measured in.
const UNITS: [(&str, &str); 4] = [
    (
        "joint_angle_mse_per_sequence",
        "rad^2: squared geodesic angle of every body joint's local rotation, summed over a window's frames and joints, mean over windows",
    ),
    (
        "mpjpe_cm",
        "cm: mean over frames and joints of the world-position distance",
    ),
    (
        "max_joint_error_cm",
        "cm: largest world-position distance of any joint in any frame",
    ),
    ("rotation_error_deg", "degrees: mean geodesic angle over frames and body joints"),
];

/// The row name of a generation method (the generators under their curve family's name).
fn method_name(method: Method) -> &'static str {
    method.generator().map_or(method.name(), |k| k.name())
}

/// The clips to score: the validation takes of each folder (every clip with `all`), and
/// every file named, sorted.
fn clips_to_score(data: &[PathBuf], all: bool) -> anyhow::Result<Vec<PathBuf>> {
    let (mut files, mut in_folders) = (Vec::new(), 0);
    for path in data {
        if !path.is_dir() {
            anyhow::ensure!(path.is_file(), "{}: no such file or folder", path.display());
            files.push(path.clone());
            continue;
        }
        let clips = clip_files(std::slice::from_ref(path))?;
        in_folders += clips.len();
        files.extend(clips.into_iter().filter(|p| all || is_validation(p)));
    }
    if files.is_empty() && in_folders > 0 {
        anyhow::bail!(
            "none of the {in_folders} clips in the folders given is a validation take (take number divisible by 10); --all scores every clip"
        );
    }
    files.sort();
    Ok(files)
}

/// Running scores of one clip or of all: reconstruction rows, then per gap the generation
/// rows, with the clips too short for each table.
#[derive(Clone, Default)]
struct Tally {
    recon: Vec<Scores>,
    recon_skipped: Vec<String>,
    generation: Vec<Vec<Scores>>,
    generation_skipped: Vec<Vec<String>>,
}

impl Tally {
    fn new(gaps: usize) -> Tally {
        Tally {
            recon: vec![Scores::default(); RECONSTRUCTION.len()],
            recon_skipped: Vec::new(),
            generation: vec![vec![Scores::default(); Method::ALL.len()]; gaps],
            generation_skipped: vec![Vec::new(); gaps],
        }
    }

    fn merge(&mut self, other: Tally) {
        merge_rows(&mut self.recon, &other.recon);
        self.recon_skipped.extend(other.recon_skipped);
        for (a, b) in self.generation.iter_mut().zip(&other.generation) {
            merge_rows(a, b);
        }
        for (a, b) in self
            .generation_skipped
            .iter_mut()
            .zip(other.generation_skipped)
        {
            a.extend(b);
        }
    }
}

fn merge_rows(into: &mut [Scores], from: &[Scores]) {
    into.iter_mut().zip(from).for_each(|(a, b)| a.merge(b));
}

/// Windows of `len` frames of a clip starting every `step` frames.
fn windows(clip: &Clip, len: usize, step: usize) -> impl Iterator<Item = Clip> + '_ {
    (0..)
        .map(move |k| k * step)
        .take_while(move |start| start + len <= clip.frames())
        .map(move |start| clip.slice(start..start + len))
}

/// Reconstruction scores of one window, a row per entry of [`RECONSTRUCTION`].
fn reconstruction(model: &PoseModel, window: &Clip) -> anyhow::Result<Vec<Scores>> {
    let layout = &model.layout;
    let (l, n) = (model.info.latent, window.frames());
    let (_, body) = layout.split_clip(window);
    let body32: Vec<f32> = body.iter().map(|&v| v as f32).collect();
    let z = model.encode(&body32, n);
    let times = window.timeline().times();
    let mut rows = Vec::new();
    for (_, encoding) in RECONSTRUCTION {
        let path = match encoding {
            None => z.clone(),
            Some(e) => crate::fit_latent::fit_and_sample(e, &times, &z, l)?,
        };
        let decoded: Vec<f64> = model.decode(&path, n).into_iter().map(f64::from).collect();
        let mut s = Scores::default();
        s.add_window(layout, window, &decoded);
        rows.push(s);
    }
    Ok(rows)
}

/// Generation scores of one window between its second and its last but one frame, a row
/// per method: the frames beside the keys are there for the methods that use the keys'
/// velocities, and only the frames from key to key are scored.
fn generation(model: &PoseModel, context: &Clip) -> anyhow::Result<Vec<Scores>> {
    let (from, to) = (1, context.frames() - 2);
    let window = context.slice(from..to + 1);
    let mut rows = Vec::new();
    for method in Method::ALL {
        let mut s = Scores::default();
        // A model without this generator leaves its row empty.
        if method
            .generator()
            .is_none_or(|k| model.generator(k).is_some())
        {
            let made = inbetween(
                model,
                context,
                from,
                to,
                method,
                window.timeline().clone(),
                None,
            )?;
            let (_, body) = model.layout.split_clip(&made);
            s.add_window(&model.layout, &window, &body);
        }
        rows.push(s);
    }
    Ok(rows)
}

/// Scores one clip into a tally.
fn score_clip(
    model: &PoseModel,
    path: &Path,
    window: usize,
    gaps: &[usize],
) -> anyhow::Result<Tally> {
    let clip = crate::input::read_clip(path)?;
    model.check_skeleton(clip.skeleton())?;
    let name = path.display().to_string();
    let mut tally = Tally::new(gaps.len());
    if clip.frames() < window {
        tally.recon_skipped.push(name.clone());
    }
    for w in windows(&clip, window, window) {
        merge_rows(&mut tally.recon, &reconstruction(model, &w)?);
    }
    for (g, &gap) in gaps.iter().enumerate() {
        if clip.frames() < gap + 3 {
            tally.generation_skipped[g].push(name.clone());
        }
        // Neighbouring windows share a key, as a chain of in-betweens would; each has a frame
        // beside each key.
        for w in windows(&clip, gap + 3, gap) {
            merge_rows(&mut tally.generation[g], &generation(model, &w)?);
        }
    }
    Ok(tally)
}

/// One row of the JSON: the scores with their units in their names; null when empty.
fn row(name: &str, s: &Scores, cm_per_unit: f64) -> Value {
    let some = s.sequences() > 0;
    json!({
        "method": name,
        "joint_angle_mse_per_sequence": some.then(|| s.angle_mse_per_sequence()),
        "mpjpe_cm": some.then(|| s.mean_position_error() * cm_per_unit),
        "max_joint_error_cm": some.then(|| s.max_position_error() * cm_per_unit),
        "rotation_error_deg": some.then(|| s.mean_rotation_error_deg()),
    })
}

/// Runs `motionenc eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let model = crate::model::load(args.model.as_deref())?;
    let mut files = clips_to_score(&args.data, args.all)?;
    if let Some(n) = args.limit {
        files.truncate(n);
    }
    let window = args.window.unwrap_or(model.info.window);
    anyhow::ensure!(window >= 2, "--window {window}: need at least 2 frames");
    crate::gaps::check("--gap", &args.gap)?;
    let cm = motionenc_core::units::cm_per_unit(&model.layout.skeleton);
    let per_clip = files
        .par_iter()
        .map(|path| {
            score_clip(&model, path, window, &args.gap).with_context(|| path.display().to_string())
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut tally = Tally::new(args.gap.len());
    for t in per_clip {
        tally.merge(t);
    }
    let longest = args
        .gap
        .iter()
        .map(|g| g + 3)
        .chain([window])
        .max()
        .unwrap_or(window);
    let scored = tally.recon[0].sequences()
        + tally
            .generation
            .iter()
            .map(|g| g[0].sequences())
            .sum::<usize>();
    anyhow::ensure!(
        scored > 0,
        "every clip is shorter than its windows ({} clips; --window {window} needs {window} frames, --gap G needs G + 3 (a frame beside each key), up to {longest})",
        files.len()
    );
    let recon_rows: Vec<Value> = RECONSTRUCTION
        .iter()
        .zip(&tally.recon)
        .map(|((name, _), s)| row(name, s, cm))
        .collect();
    let generation: Vec<Value> = args
        .gap
        .iter()
        .zip(&tally.generation)
        .zip(&tally.generation_skipped)
        .map(|((gap, rows), skipped)| {
            json!({
                "gap": gap,
                "frames_per_sequence": gap + 1,
                "sequences": rows[0].sequences(),
                "skipped_clips": skipped,
                "rows": Method::ALL.iter().zip(rows)
                    .map(|(m, s)| row(method_name(*m), s, cm)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let out = json!({
        "clips": files.len(),
        "units": UNITS.iter().map(|(k, v)| (k.to_string(), json!(v)))
            .collect::<serde_json::Map<_, _>>(),
        "reconstruction": {
            "frames_per_sequence": window,
            "sequences": tally.recon[0].sequences(),
            "skipped_clips": tally.recon_skipped,
            "rows": recon_rows,
        },
        "generation": generation,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else if args.markdown {
        print!("{}", markdown(&out));
    } else {
        print!("{}", text(&out));
    }
    Ok(())
}

/// The tables as aligned text.
fn text(out: &Value) -> String {
    let mut s = format!(
        "{} clips; joint-angle MSE = squared angle (rad^2) summed over a sequence's frames and body joints, mean over sequences; MPJPE in cm\n",
        out["clips"]
    );
    let mut table = |title: String, t: &Value| {
        let skipped = t["skipped_clips"].as_array().map_or(0, Vec::len);
        let note = if skipped > 0 {
            format!(", {skipped} clips too short skipped")
        } else {
            String::new()
        };
        s += &format!(
            "\n{title}: {} sequences of {} frames{note}\n  {:<14} {:>14} {:>10} {:>10} {:>10}\n",
            t["sequences"],
            t["frames_per_sequence"],
            "",
            "angle MSE/seq",
            "MPJPE cm",
            "max cm",
            "rot deg"
        );
        for r in t["rows"].as_array().into_iter().flatten() {
            let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            s += &format!(
                "  {:<14} {:>14.3} {:>10.3} {:>10.3} {:>10.3}\n",
                r["method"].as_str().unwrap_or(""),
                f("joint_angle_mse_per_sequence"),
                f("mpjpe_cm"),
                f("max_joint_error_cm"),
                f("rotation_error_deg")
            );
        }
    };
    table("reconstruction".into(), &out["reconstruction"]);
    for g in out["generation"].as_array().into_iter().flatten() {
        table(format!("generation, gap {}", g["gap"]), g);
    }
    s
}

/// The tables as Markdown: reconstruction, then generation with a column pair per gap.
fn markdown(out: &Value) -> String {
    let num = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.3}"));
    let r = &out["reconstruction"];
    let mut s = format!(
        "Reconstruction: {} windows of {} frames from {} clips.\n\n| | angle MSE / seq (rad²) | MPJPE (cm) | max joint error (cm) | rot. (deg) |\n|---|---|---|---|---|\n",
        r["sequences"], r["frames_per_sequence"], out["clips"]
    );
    for row in r["rows"].as_array().into_iter().flatten() {
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            row["method"].as_str().unwrap_or(""),
            num(&row["joint_angle_mse_per_sequence"]),
            num(&row["mpjpe_cm"]),
            num(&row["max_joint_error_cm"]),
            num(&row["rotation_error_deg"])
        );
    }
    let gens: Vec<&Value> = out["generation"].as_array().into_iter().flatten().collect();
    let Some(first) = gens.first() else {
        return s;
    };
    s += "\nGeneration between two key poses, a frame beside each for their velocities (angle MSE / seq in rad², MPJPE in cm):\n\n|";
    let mut rule = "|---|".to_string();
    for g in &gens {
        s += &format!(
            " | gap {} ({} seq.) angle | MPJPE",
            g["gap"], g["sequences"]
        );
        rule += "---|---|";
    }
    s += " |\n";
    s += &rule;
    s += "\n";
    for (k, method) in first["rows"].as_array().into_iter().flatten().enumerate() {
        s += &format!("| {}", method["method"].as_str().unwrap_or(""));
        for g in &gens {
            let row = &g["rows"][k];
            s += &format!(
                " | {} | {}",
                num(&row["joint_angle_mse_per_sequence"]),
                num(&row["mpjpe_cm"])
            );
        }
        s += " |\n";
    }
    s
}
