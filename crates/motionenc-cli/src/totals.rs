//! What a batch of `motionenc encode` cost: the sums over its clips' reports, printed after
//! them (and under `--json`, beside them).

use motionenc_core::encode::Report;
use motionenc_core::metric::ErrorsCm;
use serde::Serialize;

/// Sums over the reports of many clips: what a batch cost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Totals {
    pub files: usize,
    pub frames: usize,
    pub encoded_bytes: usize,
    pub raw_bytes: usize,
    /// Total raw bytes over total encoded bytes.
    pub ratio: f64,
    /// The largest errors over the clips, and the frame-weighted mean joint error.
    #[serde(flatten)]
    pub errors: ErrorsCm,
}

impl Totals {
    /// The totals of `reports`.
    #[must_use]
    pub fn of<'a, I>(reports: I) -> Totals
    where
        I: IntoIterator<Item = &'a Report>,
        I::IntoIter: Clone,
    {
        let reports = reports.into_iter();
        let frames: usize = reports.clone().map(|r| r.frames).sum();
        let encoded_bytes = reports.clone().map(|r| r.encoded_bytes).sum();
        let raw_bytes = reports.clone().map(|r| r.raw_bytes).sum();
        let max =
            |f: fn(&ErrorsCm) -> f64| reports.clone().map(|r| f(&r.errors)).fold(0.0, f64::max);
        Totals {
            files: reports.clone().count(),
            frames,
            encoded_bytes,
            raw_bytes,
            ratio: raw_bytes as f64 / encoded_bytes as f64,
            errors: ErrorsCm {
                max_shell_error_cm: max(|e| e.max_shell_error_cm),
                mean_joint_error_cm: reports
                    .clone()
                    .map(|r| r.errors.mean_joint_error_cm * r.frames as f64)
                    .sum::<f64>()
                    / frames.max(1) as f64,
                max_joint_error_cm: max(|e| e.max_joint_error_cm),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use motionenc_core::encode::{encode, EncodeSpec};
    use motionenc_core::formats::bvh;
    use motionenc_core::Clip;

    use super::*;

    fn walk() -> Clip {
        let data = motionenc_testdata::workspace_root().join("examples/data");
        bvh::read(data.join("m21-walk.bvh")).unwrap()
    }

    #[test]
    fn totals_add_sizes_and_weigh_the_mean_by_frames() {
        let clip = walk();
        let one = encode(&clip, &EncodeSpec::default()).unwrap().report;
        let short = encode(&clip.slice(0..41), &EncodeSpec::default())
            .unwrap()
            .report;
        let t = Totals::of([&one, &short]);
        assert_eq!(t.files, 2);
        assert_eq!(t.frames, 162 + 41);
        assert_eq!(t.encoded_bytes, one.encoded_bytes + short.encoded_bytes);
        let mean = (one.errors.mean_joint_error_cm * 162.0
            + short.errors.mean_joint_error_cm * 41.0)
            / 203.0;
        assert!((t.errors.mean_joint_error_cm - mean).abs() < 1e-12);
        let max = one
            .errors
            .max_shell_error_cm
            .max(short.errors.max_shell_error_cm);
        assert_eq!(t.errors.max_shell_error_cm, max);
    }
}
