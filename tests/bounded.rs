//! End-to-end tests of the error-bounded encoder (`encode`, by default within 1 cm): on real
//! clips the promise is checked from outside the encoder. Every file is decoded by
//! `motionenc decode` and measured by `motionenc compare` (the library's shell metric on the
//! decoded BVH text, independent of the encoder's own report), at several bounds; frames
//! dropped before encoding and uneven capture times are measured against every original
//! frame; bad bounds are one error line.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use motionenc_testdata::{bundled_bvhs, fixture_bvhs, skip_unless};
use serde_json::Value;

mod common;
use common::{assert_one_error, json, output, stderr};

fn ok<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) {
    let out = output(args);
    assert!(out.status.success(), "{}", stderr(&out));
}

/// `motionenc compare ORIGINAL DECODED --json`.
fn compare(original: &Path, decoded: &Path) -> Value {
    json([
        OsStr::new("compare"),
        original.as_os_str(),
        decoded.as_os_str(),
        OsStr::new("--json"),
    ])
}

fn number(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

fn frames_of(path: &Path) -> usize {
    motionenc_core::formats::bvh::read(path).unwrap().frames()
}

/// Fixtures of other exporters beside the bundled clips: a 55-joint Mixamo rig (names with
/// colons, ZYX), a 19-joint clip, a 35-frame clip, CMU in metres, a clip in its own unit.
const FIXTURES: [&str; 5] = [
    "test_freebvh.bvh",
    "test_mocapbank.bvh",
    "t.bvh",
    "scaled_131_01.bvh",
    "AV_8Walk_Meredith_HVHA_Rep1.bvh",
];

/// The bundled clips and [`FIXTURES`] copied into `dir/clips` under distinct names.
fn real_clips(dir: &Path) -> (PathBuf, Vec<PathBuf>) {
    let mut sources = bundled_bvhs();
    assert!(sources.len() >= 3, "bundled clips in examples/data");
    if let Some(fixtures) = skip_unless(fixture_bvhs(), "fixtures") {
        for name in FIXTURES {
            let found = fixtures.iter().find(|p| p.ends_with(name));
            sources.push(found.unwrap_or_else(|| panic!("fixture {name}")).clone());
        }
    }
    let clips = dir.join("clips");
    std::fs::create_dir(&clips).unwrap();
    let copies = sources
        .iter()
        .map(|source| {
            let copy = clips.join(source.file_name().unwrap());
            std::fs::copy(source, &copy).unwrap();
            copy
        })
        .collect();
    (clips, copies)
}

/// The clip of a batch report for input `path`.
fn clip_report<'a>(batch: &'a Value, path: &Path) -> &'a Value {
    let input = path.display().to_string();
    batch["clips"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["input"] == input.as_str())
        .unwrap_or_else(|| panic!("{input} not in {batch}"))
}

/// On the bundled clips and fixtures every clip decodes within each bound as `compare`
/// measures it, and a looser bound gives a smaller file (the errors and ratios reached are in
/// `docs/results.md`).
#[test]
fn every_bound_holds_on_real_clips_as_compare_measures_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (clips, inputs) = real_clips(tmp.path());
    // `None`: the default, which must be 1 cm.
    let bounds = [(0.1, Some("0.1")), (1.0, None), (5.0, Some("5"))];
    let mut sizes: Vec<Vec<u64>> = vec![Vec::new(); inputs.len()];
    for (bound, flag) in bounds {
        let label = flag.unwrap_or("default");
        let encoded = tmp.path().join(format!("encoded-{label}"));
        let mut args = vec![
            OsStr::new("encode"),
            clips.as_os_str(),
            OsStr::new("-o"),
            encoded.as_os_str(),
            OsStr::new("--json"),
        ];
        if let Some(flag) = flag {
            args.extend([OsStr::new("--max-error"), OsStr::new(flag)]);
        }
        let batch = json(&args);
        assert_eq!(batch["files"], inputs.len(), "{batch}");
        assert!(number(&batch, "max_shell_error_cm") <= bound, "{batch}");
        let decoded = tmp.path().join(format!("decoded-{label}"));
        ok([
            OsStr::new("decode"),
            encoded.as_os_str(),
            OsStr::new("-o"),
            decoded.as_os_str(),
        ]);
        for (i, input) in inputs.iter().enumerate() {
            let name = input.file_name().unwrap();
            let what = format!("{} at {label}", input.display());
            let report = clip_report(&batch, input);
            assert_eq!(number(report, "max_error_bound_cm"), bound, "{what}");
            assert_eq!(report["bounded"]["encoding"], "bounded", "{what}");
            assert!(number(report, "ratio") > 1.0, "{what}: {report}");
            let file = encoded.join(name).with_extension("mcurve");
            let size = std::fs::metadata(&file).unwrap().len();
            assert_eq!(report["encoded_bytes"].as_u64(), Some(size), "{what}");
            sizes[i].push(size);

            let measured = compare(input, &decoded.join(name));
            let frames = frames_of(input);
            assert_eq!(measured["frames"], frames, "{what}");
            assert_eq!(report["frames"], frames, "{what}");
            let error = number(&measured, "max_shell_error_cm");
            assert!(error <= bound, "{what}: {error} cm > {bound} cm");
            // The encoder's own figure is what a reader of the file gets (the BVH text
            // rounds it by far less than 0.001 cm).
            let claimed = number(report, "max_shell_error_cm");
            assert!(
                (claimed - error).abs() < 1e-3,
                "{what}: {claimed} vs {error}"
            );
        }
    }
    // A looser bound, a smaller file.
    for (input, sizes) in inputs.iter().zip(&sizes) {
        assert!(
            sizes[0] > sizes[1] && sizes[1] > sizes[2],
            "{}: {sizes:?} bytes at 0.1, 1, 5 cm",
            input.display()
        );
    }
    // The default is exactly `--max-error 1`.
    let explicit = tmp.path().join("encoded-1");
    ok([
        OsStr::new("encode"),
        clips.as_os_str(),
        OsStr::new("-o"),
        explicit.as_os_str(),
        OsStr::new("--max-error"),
        OsStr::new("1"),
    ]);
    for input in &inputs {
        let name = Path::new(input.file_name().unwrap()).with_extension("mcurve");
        let default = std::fs::read(tmp.path().join("encoded-default").join(&name)).unwrap();
        let one = std::fs::read(explicit.join(&name)).unwrap();
        assert!(default == one, "{}", input.display());
    }
}

#[test]
fn bad_bounds_are_one_error_line_and_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let clip = &bundled_bvhs()[0];
    let out = tmp.path().join("out.mcurve");
    for (flag, value) in [
        ("--max-error", "0"),
        ("--max-error", "-1"),
        ("--max-error", "nan"),
        ("--max-error", "inf"),
        ("--max-error", "0.00001"),
        ("--shell", "0"),
        ("--shell", "-3"),
        ("--unit-cm", "0"),
        ("--unit-cm", "nan"),
    ] {
        let result = output([
            OsStr::new("encode"),
            clip.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new(flag),
            OsStr::new(value),
        ]);
        // The library's reason, after the flag it came from.
        assert_one_error(&result, &format!("{flag}: the "));
        let said = stderr(&result).to_lowercase();
        assert!(
            said.contains(&format!("got {value}")),
            "{flag} {value}: {said}"
        );
        assert_eq!(result.status.code(), Some(1), "{flag} {value}");
        assert!(!out.exists(), "{flag} {value}: output written");
    }
    // `compare` checks its shell and unit as `encode` does, in the same words.
    for (flag, value) in [("--shell", "0"), ("--unit-cm", "-1")] {
        let result = output([
            OsStr::new("compare"),
            clip.as_os_str(),
            clip.as_os_str(),
            OsStr::new(flag),
            OsStr::new(value),
        ]);
        assert_one_error(&result, &format!("{flag}: the "));
        assert_eq!(result.status.code(), Some(1), "compare {flag} {value}");
    }
}

/// `--drop-frames`: the file holds the kept frames only, and every error reported is against
/// all the original frames, as `decode` and `compare` find them.
#[test]
fn dropped_frames_are_measured_against_every_original_frame() {
    let tmp = tempfile::tempdir().unwrap();
    for clip in bundled_bvhs()
        .into_iter()
        .filter(|p| !p.to_string_lossy().contains("cmu"))
    {
        let frames = frames_of(&clip);
        let curves = tmp.path().join("dropped.mcurve");
        let report = json([
            OsStr::new("encode"),
            clip.as_os_str(),
            OsStr::new("-o"),
            curves.as_os_str(),
            OsStr::new("--drop-frames"),
            OsStr::new("0.3"),
            OsStr::new("--seed"),
            OsStr::new("5"),
            OsStr::new("--json"),
        ]);
        let what = clip.display();
        // The first and last frames are kept; 30% of the others are dropped.
        let dropped = (0.3 * (frames - 2) as f64).round() as usize;
        assert_eq!(report["dropped_frames"], dropped, "{what}: {report}");
        assert_eq!(report["frames"], frames, "{what}");
        let bounded = &report["bounded"];
        assert_eq!(bounded["frames"], frames - dropped, "{what}");
        // The bound holds on the frames encoded ...
        assert!(number(bounded, "max_shell_error_cm") <= 1.0, "{what}");
        // ... and the reported errors are those of every original frame.
        let decoded = tmp.path().join("dropped.bvh");
        ok([
            OsStr::new("decode"),
            curves.as_os_str(),
            OsStr::new("-o"),
            decoded.as_os_str(),
        ]);
        assert_eq!(frames_of(&decoded), frames, "{what}");
        for measured in [compare(&clip, &decoded), compare(&clip, &curves)] {
            assert_eq!(measured["frames"], frames, "{what}");
            for key in [
                "max_shell_error_cm",
                "mean_joint_error_cm",
                "max_joint_error_cm",
            ] {
                let (a, b) = (number(&report, key), number(&measured, key));
                assert!((a - b).abs() < 1e-3, "{what}: {key} {a} vs {b}");
            }
        }
        // Frames between the kept ones are interpolated: the error over all of them is at
        // least the error over the kept ones.
        assert!(
            number(&report, "max_shell_error_cm") >= number(bounded, "max_shell_error_cm"),
            "{what}"
        );
    }
}

/// `--times`: frames captured unevenly are encoded at their true times; decoded at those
/// times, every frame is within the bound.
#[test]
fn uneven_capture_times_round_trip_within_the_bound() {
    let tmp = tempfile::tempdir().unwrap();
    for clip in bundled_bvhs()
        .into_iter()
        .filter(|p| !p.to_string_lossy().contains("cmu"))
    {
        let frames = frames_of(&clip);
        let what = clip.display();
        // Gaps of 8 to 25 ms around 60 fps.
        let times: String = (0..frames)
            .map(|i| {
                let i = i as f64;
                format!("{}\n", i / 60.0 + 0.004 * (1.7 * i).sin())
            })
            .collect();
        let times_file = tmp.path().join("clip.times");
        std::fs::write(&times_file, times).unwrap();
        let curves = tmp.path().join("uneven.mcurve");
        let report = json([
            OsStr::new("encode"),
            clip.as_os_str(),
            OsStr::new("-o"),
            curves.as_os_str(),
            OsStr::new("--times"),
            times_file.as_os_str(),
            OsStr::new("--json"),
        ]);
        assert_eq!(report["frames"], frames, "{what}");
        assert_eq!(report["bounded"]["frames"], frames, "{what}");
        let claimed = number(&report, "max_shell_error_cm");
        assert!(claimed <= 1.0, "{what}: {report}");
        let info = json([OsStr::new("info"), curves.as_os_str(), OsStr::new("--json")]);
        assert_eq!(info["frames"], frames, "{what}");
        assert_eq!(info["fps"], Value::Null, "{what}: a variable rate");

        let decoded = tmp.path().join("uneven.bvh");
        ok([
            OsStr::new("decode"),
            curves.as_os_str(),
            OsStr::new("-o"),
            decoded.as_os_str(),
            OsStr::new("--times"),
            times_file.as_os_str(),
        ]);
        let measured = compare(&clip, &decoded);
        assert_eq!(measured["frames"], frames, "{what}");
        let error = number(&measured, "max_shell_error_cm");
        assert!(error <= 1.0, "{what}: {error} cm");
        assert!(
            (claimed - error).abs() < 1e-3,
            "{what}: {claimed} vs {error}"
        );
    }
}

/// `info` counts how a track file stores each joint, and shows none of a windows file's
/// fields (no windows, no window length).
#[test]
fn info_describes_a_track_file_by_its_tracks() {
    let path = common::example("m21-walk.mcurve");
    let info = json([OsStr::new("info"), path.as_os_str(), OsStr::new("--json")]);
    assert_eq!(info["encoding"], "bounded", "{info}");
    for key in ["windows", "window_frames", "dims", "inversion", "precision"] {
        assert!(info.get(key).is_none(), "{key}: {info}");
    }
    let joints = info["joints"].as_u64().unwrap();
    for kind in ["rotations", "translations"] {
        let counts = &info["tracks"][kind];
        let sum: u64 = ["rest", "constant", "animated"]
            .iter()
            .map(|k| counts[k].as_u64().unwrap())
            .sum();
        assert_eq!(sum, joints, "{kind}: {info}");
    }
    assert!(info["tracks"]["rotations"]["animated"].as_u64().unwrap() > 0);
    assert!(info["tracks"]["control_values"].as_u64().unwrap() > 0);
    let text = String::from_utf8(output([OsStr::new("info"), path.as_os_str()]).stdout).unwrap();
    assert!(
        text.contains("error-bounded tracks") && !text.contains("windows"),
        "{text}"
    );
}
