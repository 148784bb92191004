//! `motionenc compare ORIGINAL DECODED [--shell CM] [--unit-cm CM] [--json]`: the shell error
//! and the joint-position error of one clip against another of the same skeleton and frames
//! (for example a BVH and its decoding), measured by the library's metric independently of
//! any encoder's own report.

use std::path::PathBuf;

use anyhow::bail;
use motionenc_core::compress::Bound;
use motionenc_core::metric::ShellReference;
use serde::Serialize;

use crate::input::read_clip;
use crate::print::print_stdout;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// The original clip (any clip file).
    pub original: PathBuf,
    /// The clip to measure against it (any clip file or `.mcurve`), sampled at the original's
    /// times (a clip at other times by slerp between its frames, as glTF's LINEAR keys play).
    pub decoded: PathBuf,
    /// Distance of the shell metric's virtual vertices from each joint, in centimetres.
    #[arg(long, value_name = "CM", default_value_t = Bound::DEFAULT_SHELL_CM, allow_negative_numbers = true)]
    pub shell: f64,
    /// Centimetres per unit of the files [default: guessed from the skeleton's size].
    #[arg(long, value_name = "CM", allow_negative_numbers = true)]
    pub unit_cm: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `compare` prints.
#[derive(Serialize)]
struct Comparison {
    frames: usize,
    joints: usize,
    cm_per_unit: f64,
    shell_cm: f64,
    max_shell_error_cm: f64,
    mean_joint_error_cm: f64,
    max_joint_error_cm: f64,
}

pub fn run(args: CompareArgs) -> anyhow::Result<()> {
    crate::bound::check(&Bound {
        shell_cm: args.shell,
        cm_per_unit: args.unit_cm,
        ..Bound::default()
    })?;
    let original = read_clip(&args.original)?;
    let decoded = if crate::files::has_extension(&args.decoded, "mcurve") {
        let file = motionenc_core::formats::mcurve::read(&args.decoded)?;
        motionenc_core::codec::decode_file(&file, original.timeline(), None)?
    } else {
        read_clip(&args.decoded)?
    };
    if !original.skeleton().same_topology(decoded.skeleton()) {
        bail!(
            "{} and {} have different skeletons",
            args.original.display(),
            args.decoded.display()
        );
    }
    // Frame for frame when both have as many; a clip with other frames (a file resampled by
    // a tool such as gltfpack) is measured where the original has frames, from its start, as
    // a player interpolates it.
    let decoded = if decoded.frames() == original.frames() {
        decoded
    } else {
        let shift = decoded.timeline().time(0) - original.timeline().time(0);
        let times = original
            .timeline()
            .times()
            .iter()
            .map(|t| t + shift)
            .collect();
        decoded.resample_slerp(motionenc_core::Timeline::variable(times)?)
    };
    let cm = args
        .unit_cm
        .unwrap_or_else(|| motionenc_core::units::cm_per_unit(original.skeleton()));
    let errors = ShellReference::new(&original, args.shell / cm).measure(&decoded);
    let c = Comparison {
        frames: original.frames(),
        joints: original.skeleton().len(),
        cm_per_unit: cm,
        shell_cm: args.shell,
        max_shell_error_cm: errors.max_shell * cm,
        mean_joint_error_cm: errors.mean_joint * cm,
        max_joint_error_cm: errors.max_joint * cm,
    };
    let text = if args.json {
        serde_json::to_string(&c)? + "\n"
    } else {
        format!(
            "{} frames, {} joints: max shell error {:.4} cm ({} cm shell), joint error mean {:.4} cm, max {:.4} cm\n",
            c.frames, c.joints, c.max_shell_error_cm, c.shell_cm, c.mean_joint_error_cm, c.max_joint_error_cm
        )
    };
    print_stdout(&text)
}
