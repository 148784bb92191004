//! `motionenc compare ORIGINAL DECODED [--shell CM] [--unit-cm CM] [--json]`: the shell error
//! and the joint-position error of one clip against another of the same skeleton and frames
//! (for example a BVH and its decoding), measured by the library's metric independently of
//! any encoder's own report.

use std::path::PathBuf;

use motionenc_core::encode::Bound;
use motionenc_core::metric::{self, CompareError};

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

pub fn run(args: CompareArgs) -> anyhow::Result<()> {
    crate::bound::check(&Bound {
        shell_cm: args.shell,
        cm_per_unit: args.unit_cm,
        ..Bound::default()
    })?;
    let original = read_clip(&args.original)?;
    let decoded = if crate::files::has_extension(&args.decoded, "mcurve") {
        motionenc_core::Sampler::open(&args.decoded)?.clip(original.timeline())?
    } else {
        read_clip(&args.decoded)?
    };
    let (a, b) = (args.original.display(), args.decoded.display());
    let c =
        metric::compare(&original, &decoded, args.shell, args.unit_cm).map_err(|e| match e {
            CompareError::Skeletons => anyhow::anyhow!("{a} and {b} have different skeletons"),
            e => e.into(),
        })?;
    let text = if args.json {
        serde_json::to_string(&c)? + "\n"
    } else {
        let e = &c.errors;
        format!(
            "{} frames, {} joints: max shell error {:.4} cm ({} cm shell), joint error mean {:.4} cm, max {:.4} cm\n",
            c.frames, c.joints, e.max_shell_error_cm, c.shell_cm, e.mean_joint_error_cm, e.max_joint_error_cm
        )
    };
    print_stdout(&text)
}
