//! `motionenc eval`: the paper's Table 1 on any data, with the model's VAE and generators.
//!
//! Every validation take of the folders (take number divisible by 10, as `motionenc train`
//! holds them out; `--all` takes every clip, and clip files given by name are always taken)
//! is scored by the library's protocol (`motionenc_core::model::Protocol`: which windows, which
//! rows, how each is made): reconstruction windows of `--window` frames, generation spans for
//! each `--gap`. The library reads the clips (through the binary's reader) and scores them in
//! parallel; this prints the tables.
//!
//! Scores are those of the library's protocol (`motionenc_core::model::Protocol`), with the
//! true global part everywhere:
//! the paper's joint-angle MSE (rad², summed over a window's frames and body joints, mean over
//! windows, so it grows with the window), MPJPE (cm) and the mean rotation error (degrees).
//! A clip shorter than a table's windows is reported as skipped for that table.

use std::path::PathBuf;

use motionenc_core::model::{EvalError, Protocol, Table, Table1};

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

/// Runs `motionenc eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let model = crate::model::load(args.model.as_deref())?;
    let mut files = Protocol::clips_to_score(&args.data, args.all).map_err(|e| match e {
        EvalError::NoValidationTakes(clips) => anyhow::anyhow!(
            "none of the {clips} clips in the folders given is a validation take (take number divisible by 10); --all scores every clip"
        ),
        e => e.into(),
    })?;
    if let Some(n) = args.limit {
        files.truncate(n);
    }
    crate::gaps::check("--gap", &args.gap)?;
    let protocol = Protocol::new(&model, args.window, args.gap.clone()).map_err(|e| match e {
        EvalError::BadWindow(w) => anyhow::anyhow!("--window {w}: need at least 2 frames"),
        e => e.into(),
    })?;
    let tables = protocol
        .evaluate(&model, &files, crate::input::read_clip)
        .map_err(|e| match e {
            EvalError::TooShort {
                clips,
                window,
                longest,
            } => anyhow::anyhow!(
                "every clip is shorter than its windows ({clips} clips; --window {window} needs {window} frames, --gap G needs G + 3 (a frame beside each key), up to {longest})"
            ),
            e => e.into(),
        })?;
    if args.json {
        // Through a JSON value, whose keys are sorted: the order the output has always had.
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&tables)?)?
        );
    } else if args.markdown {
        print!("{}", markdown(&tables));
    } else {
        print!("{}", text(&tables));
    }
    Ok(())
}

/// A number of a table, right-aligned in `width`, `-` where the row scored nothing.
fn cell(v: Option<f64>, width: usize) -> String {
    v.map_or_else(|| format!("{:>width$}", "-"), |x| format!("{x:>width$.3}"))
}

/// The line naming the generators the model has none of, or nothing.
fn not_trained(out: &Table1) -> String {
    if out.not_trained.is_empty() {
        return String::new();
    }
    format!(
        "not trained in this model (no rows): {}\n",
        out.not_trained.join(", ")
    )
}

/// What the default row picked over a table's windows: `bezier4 120, hermite 36`.
fn picked(t: &Table) -> String {
    let counts: Vec<String> = t
        .default_picked
        .iter()
        .map(|(method, n)| format!("{method} {n}"))
        .collect();
    counts.join(", ")
}

/// The tables as aligned text.
fn text(out: &Table1) -> String {
    let mut s = format!(
        "{} clips; joint-angle MSE = squared angle (rad^2) summed over a sequence's frames and body joints, mean over sequences; MPJPE in cm\n",
        out.clips
    );
    s += &not_trained(out);
    let mut table = |title: String, t: &Table| {
        let skipped = t.skipped_clips.len();
        let note = if skipped > 0 {
            format!(", {skipped} clips too short skipped")
        } else {
            String::new()
        };
        s += &format!(
            "\n{title}: {} sequences of {} frames{note}\n  {:<14} {:>14} {:>10} {:>10} {:>10}\n",
            t.sequences,
            t.frames_per_sequence,
            "",
            "angle MSE/seq",
            "MPJPE cm",
            "max cm",
            "rot deg"
        );
        for r in &t.rows {
            s += &format!(
                "  {:<14} {} {} {} {}\n",
                r.method,
                cell(r.joint_angle_mse_per_sequence, 14),
                cell(r.mpjpe_cm, 10),
                cell(r.max_joint_error_cm, 10),
                cell(r.rotation_error_deg, 10)
            );
        }
        if !t.default_picked.is_empty() {
            s += &format!(
                "  (default picked: {})
",
                picked(t)
            );
        }
    };
    table("reconstruction".into(), &out.reconstruction);
    for g in &out.generation {
        table(format!("generation, gap {}", g.gap.unwrap_or_default()), g);
    }
    s
}

/// The tables as Markdown: reconstruction, then generation with a column pair per gap.
fn markdown(out: &Table1) -> String {
    let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    let r = &out.reconstruction;
    let mut s = format!(
        "Reconstruction: {} windows of {} frames from {} clips.\n\n| | angle MSE / seq (rad²) | MPJPE (cm) | max joint error (cm) | rot. (deg) |\n|---|---|---|---|---|\n",
        r.sequences, r.frames_per_sequence, out.clips
    );
    for row in &r.rows {
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            row.method,
            num(row.joint_angle_mse_per_sequence),
            num(row.mpjpe_cm),
            num(row.max_joint_error_cm),
            num(row.rotation_error_deg)
        );
    }
    let gens = &out.generation;
    let Some(first) = gens.first() else {
        return s;
    };
    if !out.not_trained.is_empty() {
        s += &format!("\n{}", not_trained(out));
    }
    s += "\nGeneration between two key poses, a frame beside each for their velocities (angle MSE / seq in rad², MPJPE in cm):\n\n|";
    let mut rule = "|---|".to_string();
    for g in gens {
        s += &format!(
            " | gap {} ({} seq.) angle | MPJPE",
            g.gap.unwrap_or_default(),
            g.sequences
        );
        rule += "---|---|";
    }
    s += " |\n";
    s += &rule;
    s += "\n";
    for (k, method) in first.rows.iter().enumerate() {
        s += &format!("| {}", method.method);
        for g in gens {
            let row = &g.rows[k];
            s += &format!(
                " | {} | {}",
                num(row.joint_angle_mse_per_sequence),
                num(row.mpjpe_cm)
            );
        }
        s += " |\n";
    }
    let picks: Vec<String> = gens
        .iter()
        .map(|g| format!("gap {}: {}", g.gap.unwrap_or_default(), picked(g)))
        .collect();
    s += &format!(
        "\n`default` is what `motionenc inbetween` picks, by rehearsing its candidates on the clip's own frames outside each span ({}).\n",
        picks.join("; ")
    );
    s
}
