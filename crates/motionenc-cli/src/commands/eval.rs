//! `motionenc eval`: the paper's Table 1 on any data, with the model's VAE and generators.
//!
//! Every validation take of the folders (take number divisible by 10, as `motionenc train`
//! holds them out; `--all` takes every clip) is cut into disjoint windows of the model's
//! window length. Per window:
//! - reconstruction: the true latent trajectory (the VAE's codes of every frame) is fitted
//!   with a Bezier (4 control points), sine-3 and sine-6 curve at the frames' times, sampled
//!   back and decoded; the VAE row decodes the codes themselves;
//! - point-to-point generation from the two end frames: latent LERP, the Bezier, sine-3 and
//!   sine-6 generators (their mean curves), and joint-space SLERP of the two end poses.
//!
//! Scores are those of `motionenc_core::model::Scores` (joint-angle MSE summed per sequence,
//! mean joint position error, mean rotation error), with the true global part everywhere.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::curve::Encoding;
use motionenc_core::formats::bvh;
use motionenc_core::model::{latent_path, Method, PoseModel, Scores};
use motionenc_core::rotation::{quat_from_6d, quat_to_6d};
use motionenc_core::takes::{bvh_files, is_validation};
use motionenc_core::Clip;
use rayon::prelude::*;
use serde_json::json;

/// Arguments of `motionenc eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Folders of BVH clips with the model's skeleton.
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Model file (default: the embedded model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Score every clip, not only the validation takes.
    #[arg(long)]
    pub all: bool,
    /// Use only the first N clips (sorted by path) of those scored.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The rows of the table, in order.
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

/// Scores of one window for every row: reconstruction rows then generation rows.
fn score_window(model: &PoseModel, window: &Clip) -> anyhow::Result<(Vec<Scores>, Vec<Scores>)> {
    let layout = &model.layout;
    let (l, d, n) = (model.info.latent, layout.body_dims(), window.frames());
    let (_, body) = layout.split_clip(window);
    let body32: Vec<f32> = body.iter().map(|&v| v as f32).collect();
    let z = model.encode(&body32, n);
    let times = window.timeline().times();
    let decode =
        |z: &[f32]| -> Vec<f64> { model.decode(z, n).into_iter().map(f64::from).collect() };
    let mut recon = Vec::new();
    for (_, encoding) in RECONSTRUCTION {
        let path = match encoding {
            None => z.clone(),
            Some(e) => crate::fit_latent::fit_and_sample(e, &times, &z, l)?,
        };
        let mut s = Scores::default();
        s.add_window(layout, window, &decode(&path));
        recon.push(s);
    }
    let (t0, t1) = (times[0], times[n - 1]);
    let s: Vec<f32> = times
        .iter()
        .map(|t| ((t - t0) / (t1 - t0)) as f32)
        .collect();
    let (z0, z1) = (&z[..l], &z[(n - 1) * l..]);
    let mut generation = Vec::new();
    for method in Method::ALL {
        if method
            .generator()
            .is_some_and(|k| model.generator(k).is_none())
        {
            // A model without this generator: the row stays empty.
            generation.push(Scores::default());
            continue;
        }
        let predicted = if method == Method::Slerp {
            slerp_body(
                &body[..d],
                &body[(n - 1) * d..],
                &s,
                layout.body_joints.len(),
            )
        } else {
            decode(&latent_path(model, method, z0, z1, &s, None)?)
        };
        let mut sc = Scores::default();
        sc.add_window(layout, window, &predicted);
        generation.push(sc);
    }
    Ok((recon, generation))
}

/// Joint-space SLERP of every body joint between two poses' body features.
fn slerp_body(a: &[f64], b: &[f64], s: &[f32], joints: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(s.len() * a.len());
    for &u in s {
        for k in 0..joints {
            let p = quat_from_6d(std::array::from_fn(|i| a[6 * k + i]));
            let q = quat_from_6d(std::array::from_fn(|i| b[6 * k + i]));
            let q = if p.dot(q) < 0.0 { -q } else { q };
            out.extend(quat_to_6d(p.slerp(q, f64::from(u))));
        }
    }
    out
}

/// Runs `motionenc eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let model = crate::model::load(args.model.as_deref())?;
    let mut files: Vec<PathBuf> = bvh_files(&args.data)?
        .into_iter()
        .filter(|p| args.all || is_validation(p))
        .collect();
    if let Some(n) = args.limit {
        files.truncate(n);
    }
    anyhow::ensure!(
        !files.is_empty(),
        "no clips to evaluate in the folders given"
    );
    let window = model.info.window;
    let per_clip = files
        .par_iter()
        .map(|path| -> anyhow::Result<(Vec<Scores>, Vec<Scores>)> {
            let clip = bvh::read(path)?;
            model
                .check_skeleton(clip.skeleton())
                .with_context(|| format!("{}", path.display()))?;
            let mut recon = vec![Scores::default(); RECONSTRUCTION.len()];
            let mut generation = vec![Scores::default(); Method::ALL.len()];
            let mut start = 0;
            while start + window <= clip.frames() {
                let (r, g) = score_window(&model, &clip.slice(start..start + window))?;
                recon.iter_mut().zip(&r).for_each(|(a, b)| a.merge(b));
                generation.iter_mut().zip(&g).for_each(|(a, b)| a.merge(b));
                start += window;
            }
            Ok((recon, generation))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut recon = vec![Scores::default(); RECONSTRUCTION.len()];
    let mut generation = vec![Scores::default(); Method::ALL.len()];
    for (r, g) in &per_clip {
        recon.iter_mut().zip(r).for_each(|(a, b)| a.merge(b));
        generation.iter_mut().zip(g).for_each(|(a, b)| a.merge(b));
    }
    let row = |name: &str, s: &Scores| {
        if s.sequences() == 0 {
            return json!({"method": name, "joint_angle_mse_per_sequence": null,
                          "mean_joint_position_error": null, "mean_rotation_error_deg": null});
        }
        json!({
            "method": name,
            "joint_angle_mse_per_sequence": s.angle_mse_per_sequence(),
            "mean_joint_position_error": s.mean_position_error(),
            "mean_rotation_error_deg": s.mean_rotation_error_deg(),
        })
    };
    let recon_rows: Vec<_> = RECONSTRUCTION
        .iter()
        .zip(&recon)
        .map(|((name, _), s)| row(name, s))
        .collect();
    let gen_rows: Vec<_> = Method::ALL
        .iter()
        .zip(&generation)
        .map(|(m, s)| {
            row(
                if *m == Method::Bezier {
                    "bezier4"
                } else if *m == Method::Sine {
                    "sine3"
                } else {
                    m.name()
                },
                s,
            )
        })
        .collect();
    let sequences = recon[0].sequences();
    if args.json {
        let out = json!({
            "clips": files.len(),
            "sequences": sequences,
            "frames_per_sequence": window,
            "reconstruction": recon_rows,
            "generation": gen_rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} clips, {} sequences of {} frames; joint-angle MSE = sum over a sequence's frames and joints of squared angle (rad^2), mean over sequences",
        files.len(),
        sequences,
        window
    );
    for (title, rows) in [("reconstruction", &recon_rows), ("generation", &gen_rows)] {
        println!(
            "\n{title:<16} {:>14} {:>12} {:>10}",
            "angle MSE/seq", "mean pos cm", "rot deg"
        );
        for r in rows.iter() {
            println!(
                "  {:<14} {:>14.3} {:>12.3} {:>10.3}",
                r["method"].as_str().unwrap_or(""),
                r["joint_angle_mse_per_sequence"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
                r["mean_joint_position_error"].as_f64().unwrap_or(f64::NAN),
                r["mean_rotation_error_deg"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    Ok(())
}
