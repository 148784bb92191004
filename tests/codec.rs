//! End-to-end tests of `motionenc encode`, `decode`, `resample --method curve` and `info` on
//! `.mcurve` files, on the real fixtures.

use std::path::{Path, PathBuf};
use std::process::Output;

use motionenc_core::formats::bvh;
use motionenc_testdata::{fixture_bvhs, skip_unless};
use serde_json::Value;

mod common;
use common::{output_mixed, stderr};

fn json(out: &Output) -> Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// The fixtures copied into one folder, so a batch can run over them.
fn fixture_dir(into: &Path) -> Option<Vec<PathBuf>> {
    let files = skip_unless(fixture_bvhs(), "fixtures")?;
    let dir = into.join("fixtures");
    std::fs::create_dir(&dir).unwrap();
    let mut copies = Vec::new();
    for (i, f) in files.iter().enumerate() {
        // Several fixtures share a name: number them.
        let copy = dir.join(format!(
            "{i:02}-{}",
            f.file_name().unwrap().to_string_lossy()
        ));
        std::fs::copy(f, &copy).unwrap();
        copies.push(copy);
    }
    Some(copies)
}

#[test]
fn encode_and_decode_every_fixture() {
    let tmp = tempfile::tempdir().unwrap();
    let Some(inputs) = fixture_dir(tmp.path()) else {
        return;
    };
    let encoded = tmp.path().join("encoded");
    let report = json(&output_mixed(&[
        &"encode",
        &tmp.path().join("fixtures"),
        &"-o",
        &encoded,
        &"--json",
    ]));
    assert_eq!(report["files"], inputs.len());
    let clips = report["clips"].as_array().unwrap();
    assert_eq!(clips.len(), inputs.len());
    for clip in clips {
        // By default: error-bounded tracks within 1 cm, measured on all frames.
        assert_eq!(clip["bounded"]["encoding"], "bounded", "{clip}");
        assert!(clip.get("fixed").is_none(), "{clip}");
        assert_eq!(clip["max_error_bound_cm"], 1.0, "{clip}");
        assert!(
            clip["max_shell_error_cm"].as_f64().unwrap() <= 1.0,
            "{clip}"
        );
        assert!(clip["ratio"].as_f64().unwrap() > 1.0, "{clip}");
        assert!(
            clip["mean_joint_error_cm"].as_f64().unwrap() < 1.0,
            "{clip}"
        );
        assert!(
            clip["max_joint_error_cm"].as_f64().unwrap() < 12.0,
            "{clip}"
        );
        let output = clip["output"].as_str().unwrap();
        assert_eq!(
            std::fs::metadata(output).unwrap().len(),
            clip["encoded_bytes"].as_u64().unwrap()
        );
    }
    let decoded = tmp.path().join("decoded");
    let out = output_mixed(&[&"decode", &encoded, &"-o", &decoded]);
    assert!(out.status.success(), "{}", stderr(&out));
    for input in &inputs {
        let original = bvh::read(input).unwrap();
        let name = input.file_name().unwrap();
        let back = bvh::read(decoded.join(name)).unwrap();
        assert_eq!(back.frames(), original.frames(), "{}", input.display());
        assert!(back.skeleton().same_topology(original.skeleton()));
        let (a, b) = (original.timeline(), back.timeline());
        assert!((a.nominal_step() - b.nominal_step()).abs() < 1e-6);
    }
}

#[test]
fn one_file_reports_one_json_object_and_decodes_at_any_rate() {
    let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
        return;
    };
    let walk = files.iter().find(|f| f.ends_with("walk.bvh")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let curves = tmp.path().join("walk.mcurve");
    let report = json(&output_mixed(&[
        &"encode",
        walk,
        &"-o",
        &curves,
        &"--encoding",
        &"sine",
        &"--curves",
        &"6",
        &"--json",
    ]));
    for key in [
        "ratio",
        "encoded_bytes",
        "max_shell_error_cm",
        "mean_joint_error_cm",
        "max_joint_error_cm",
    ] {
        assert!(report[key].as_f64().is_some(), "{key} in {report}");
    }
    // A fixed-shape encoding: its own report, no bound unless one is asked for.
    let fixed = &report["fixed"];
    assert!(
        fixed["mean_rotation_error_deg"].as_f64().is_some(),
        "{report}"
    );
    assert_eq!(fixed["encoding"], "sine-6");
    assert!(report.get("bounded").is_none(), "{report}");
    assert!(report.get("max_error_bound_cm").is_none(), "{report}");

    let at_120 = tmp.path().join("walk-120.bvh");
    let out = output_mixed(&[&"decode", &curves, &"-o", &at_120, &"--fps", &"120"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let original = bvh::read(walk).unwrap();
    let back = bvh::read(&at_120).unwrap();
    let expected = (original.timeline().duration() * 120.0 + 1e-9).floor() as usize + 1;
    assert_eq!(back.frames(), expected);
    assert!((back.timeline().fps().unwrap() - 120.0).abs() < 1e-6);

    let times = tmp.path().join("times.txt");
    std::fs::write(&times, "0\n0.25\n0.5\n1.0\n").unwrap();
    let some = tmp.path().join("walk-some.bvh");
    let out = output_mixed(&[&"decode", &curves, &"-o", &some, &"--times", &times]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(bvh::read(&some).unwrap().frames(), 4);

    let info = json(&output_mixed(&[&"info", &curves, &"--json"]));
    assert_eq!(info["encoding"], "sine-6");
    assert_eq!(info["frames"], original.frames());
    assert_eq!(info["file_size"], report["encoded_bytes"]);
    assert!((info["ratio"].as_f64().unwrap() - report["ratio"].as_f64().unwrap()).abs() < 1e-9);
}

/// The command with no flags writes what the library's default spec writes: the bundled
/// `m21-walk.mcurve` (which the library's own test checks against that spec).
#[test]
fn the_command_writes_the_bundled_file_byte_for_byte() {
    let data = motionenc_testdata::workspace_root().join("examples/data");
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("walk.mcurve");
    let out = output_mixed(&[&"encode", &data.join("m21-walk.bvh"), &"-o", &path]);
    assert!(out.status.success(), "{}", stderr(&out));
    let bundled = std::fs::read(data.join("m21-walk.mcurve")).unwrap();
    assert!(std::fs::read(path).unwrap() == bundled, "the bytes differ");
}

#[test]
fn identical_runs_write_identical_bytes() {
    let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let outputs: Vec<Vec<u8>> = (0..2)
        .map(|i| {
            let path = tmp.path().join(format!("{i}.mcurve"));
            let out = output_mixed(&[&"encode", &files[0], &"-o", &path, &"--f16"]);
            assert!(out.status.success(), "{}", stderr(&out));
            std::fs::read(path).unwrap()
        })
        .collect();
    assert_eq!(outputs[0], outputs[1]);
}

#[test]
fn resample_through_curves_on_every_fixture() {
    let tmp = tempfile::tempdir().unwrap();
    let Some(inputs) = fixture_dir(tmp.path()) else {
        return;
    };
    let out_dir = tmp.path().join("at60");
    let out = output_mixed(&[
        &"resample",
        &tmp.path().join("fixtures"),
        &"-o",
        &out_dir,
        &"--fps",
        &"60",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    for input in &inputs {
        let original = bvh::read(input).unwrap();
        let at60 = bvh::read(out_dir.join(input.file_name().unwrap())).unwrap();
        let expected = (original.timeline().duration() * 60.0 + 1e-9).floor() as usize + 1;
        assert_eq!(at60.frames(), expected, "{}", input.display());
    }
}

/// Bad `.mcurve` files: one `error:` line, a non-zero exit, no output left behind.
#[test]
fn bad_curve_files_fail_cleanly() {
    let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.mcurve");
    let out = output_mixed(&[&"encode", &files[0], &"-o", &good]);
    assert!(out.status.success(), "{}", stderr(&out));
    let bytes = std::fs::read(&good).unwrap();
    let mut flipped = bytes.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x01;
    let mut newer = bytes.clone();
    newer[8] = 4;
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x01\0\0\0\x01\x08\x02\0\0\0".to_vec();
    let cases: [(&str, Vec<u8>, &str); 6] = [
        ("truncated", bytes[..bytes.len() / 3].to_vec(), "truncated"),
        ("flipped", flipped, "checksum"),
        ("newer", newer, "version 4"),
        ("bvh", std::fs::read(&files[0]).unwrap(), "BVH"),
        ("png", png, "PNG"),
        ("empty", Vec::new(), "empty"),
    ];
    for (name, content, says) in cases {
        let bad = tmp.path().join(format!("{name}.mcurve"));
        std::fs::write(&bad, content).unwrap();
        let output = tmp.path().join(format!("{name}.bvh"));
        for args in [
            vec![
                &"decode" as &dyn AsRef<std::ffi::OsStr>,
                &bad,
                &"-o",
                &output,
            ],
            vec![&"info", &bad],
        ] {
            let out = output_mixed(&args);
            let err = stderr(&out);
            assert!(!out.status.success(), "{name}");
            assert_eq!(err.lines().count(), 1, "{name}: {err}");
            assert!(err.starts_with("error: "), "{name}: {err}");
            assert!(err.contains(says), "{name}: {err}");
            assert!(err.contains(&format!("{name}.mcurve")), "{name}: {err}");
            assert!(!output.exists(), "{name}: output left behind");
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn settings_of_another_family_are_refused() {
    let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("x.mcurve");
    let out = output_mixed(&[&"encode", &files[0], &"-o", &path, &"--curves", &"3"]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).starts_with("error: --curves"),
        "{}",
        stderr(&out)
    );
    assert!(!path.exists());
}
