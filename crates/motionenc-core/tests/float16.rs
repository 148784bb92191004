//! Storing in float16 must work on real clips: 51 Bandai clips (every 58th file of the set,
//! all motions and styles, and one that used to fail) encode in joint space with every curve family at `--f16`, and the
//! rounding costs little error. Rounding broke two things before: the Bezier time channel
//! (a fit running almost to a stop turned non-monotone) and sines (near-zero frequencies with
//! huge cancelling amplitudes that did not fit in float16).

use motionenc_core::curve::Encoding;
use motionenc_core::encode::{encode, EncodeSpec, Report, WindowsSpec};
use motionenc_core::formats::bvh;
use motionenc_core::Precision;
use motionenc_testdata::{bandai_dir, skip_unless};

#[test]
fn fifty_bandai_clips_store_in_float16() {
    let Some(dir) = skip_unless(bandai_dir(), "Bandai set") else {
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    files.sort();
    let mut sample: Vec<_> = files
        .iter()
        .step_by(files.len() / 50)
        .take(50)
        .cloned()
        .collect();
    assert_eq!(sample.len(), 50);
    // Its Bezier time channel turned non-monotone in float16 before fits kept a margin.
    sample.push(dir.join("dataset-2_raise-up-both-hands_feminine_023.bvh"));
    let count = sample.len() as f64;
    for encoding in [
        Encoding::DEFAULT_BEZIER,
        Encoding::DEFAULT_SINE,
        Encoding::Sine {
            curves: 3,
            local_curves: 3,
        },
    ] {
        let (mut f32_error, mut f16_error) = (0.0, 0.0);
        for path in &sample {
            let clip = bvh::read(path).unwrap();
            let mut options = WindowsSpec {
                encoding,
                ..WindowsSpec::default()
            };
            let full = encode(&clip, &EncodeSpec::windows(options)).unwrap();
            options.precision = Precision::F16;
            let half = encode(&clip, &EncodeSpec::windows(options))
                .unwrap_or_else(|e| panic!("{}: {encoding:?} in f16: {e}", path.display()));
            let error = |report: &Report| {
                assert!(report.windows_encoding().is_some(), "windows kept");
                report.errors.mean_joint_error_cm / count
            };
            f32_error += error(&full.report);
            f16_error += error(&half.report);
        }
        eprintln!(
            "{encoding:?}: mean joint error {f32_error:.3} cm (f32), {f16_error:.3} cm (f16)"
        );
        assert!(
            f16_error < 2.0 * f32_error + 0.1,
            "{encoding:?}: {f16_error} vs {f32_error}"
        );
    }
}
