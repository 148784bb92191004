//! Irregular sampling: a Bandai walk (30 fps) encoded with 30% of its frames dropped at random
//! and decoded at all the original timestamps stays close to the walk encoded from every frame.

use motionenc_core::curve::Encoding;
use motionenc_core::encode::{encode, DropFrames, EncodeSpec, WindowsSpec};
use motionenc_core::formats::bvh;
use motionenc_testdata::{bandai_dir, skip_unless};

/// How much larger the mean joint error may get when 30% of the frames are missing, with the
/// default options (30 frames per window, so each window of the thinned clip spans ~43
/// original frames). The curves are fitted at the remaining frames' own times; what is lost
/// is the detail between them (the factors measured are in docs/variable-rate.md).
const ALLOWED_FACTOR: f64 = 3.5;
/// Below this mean error (cm) a change is noise from parameter rounding, not a loss.
const FLOOR_CM: f64 = 0.05;

#[test]
fn dropping_30_percent_of_frames_costs_little() {
    let Some(dir) = skip_unless(bandai_dir(), "Bandai set") else {
        return;
    };
    let clip = bvh::read(dir.join("dataset-2_walk_normal_001.bvh")).unwrap();
    let dropped_frames = (0.3 * (clip.frames() - 2) as f64).round() as usize;
    eprintln!("| encoding | all frames | 30% dropped | factor | 30% dropped, 21-frame windows |");
    for (name, encoding) in [
        ("bezier-4", Encoding::DEFAULT_BEZIER),
        ("sine-3", Encoding::DEFAULT_SINE),
        (
            "sine-6",
            Encoding::Sine {
                curves: 6,
                local_curves: 0,
            },
        ),
    ] {
        let options = WindowsSpec {
            encoding,
            ..WindowsSpec::default()
        };
        // Fixed-shape windows of the clip, or of the clip without 30% of its frames (seed 42),
        // measured at every frame of the whole clip.
        let error = |options: WindowsSpec, drop: bool| {
            let spec = EncodeSpec {
                windows: Some(options),
                drop_frames: drop.then(|| DropFrames::new(0.3, 42).unwrap()),
                ..EncodeSpec::default()
            };
            let report = encode(&clip, &spec).unwrap().report;
            assert!(report.fallback.is_none(), "{name}: stored as tracks");
            assert_eq!(report.dropped_frames, drop.then_some(dropped_frames));
            (
                report.errors.mean_joint_error_cm,
                report.errors.max_joint_error_cm,
            )
        };
        let (full_mean, full_max) = error(options, false);
        let (drop_mean, drop_max) = error(options, true);
        // For the table: windows of the same duration as the full clip's (30% fewer frames).
        let same_duration = WindowsSpec {
            window_frames: 21,
            ..options
        };
        let (short_mean, short_max) = error(same_duration, true);
        let factor = drop_mean / full_mean;
        eprintln!(
            "| {name} | {full_mean:.2} / {full_max:.1} | {drop_mean:.2} / {drop_max:.1} | {factor:.2} | {short_mean:.2} / {short_max:.1} |"
        );
        assert!(
            drop_mean <= ALLOWED_FACTOR * full_mean + FLOOR_CM,
            "{name}: {drop_mean:.3} cm with 30% dropped vs {full_mean:.3} cm"
        );
    }
}
