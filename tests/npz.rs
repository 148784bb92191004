//! End-to-end tests of AMASS `.npz` input and output: synthetic SMPL-H archives written here
//! (AMASS data itself may not be redistributed) go through the commands like BVH files.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};
use std::process::Command;

use motionenc_core::formats::bvh;
use motionenc_core::formats::npz::AmassMotion;
use motionenc_core::formats::smpl::SmplLayout;
use motionenc_core::Timeline;

use glam::DVec3;

mod common;
use common::{output_mixed, stderr};

/// 61 frames (2 s at 30 fps) of SMPL-H: the right knee bends and straightens, the left arm
/// waves about its own axis, the root walks forward.
fn synthetic(dir: &Path) -> PathBuf {
    let frames = 61;
    let mut poses = vec![DVec3::ZERO; frames * 52];
    for f in 0..frames {
        let s = (f as f64 / 60.0 * std::f64::consts::PI).sin();
        poses[f * 52 + 5] = DVec3::new(FRAC_PI_2 * s, 0.0, 0.0);
        poses[f * 52 + 16] = DVec3::new(0.0, 0.0, 0.8 * s);
        poses[f * 52 + 25] = DVec3::new(0.0, 0.0, -0.4 * s);
    }
    let motion = AmassMotion {
        layout: SmplLayout::SmplH,
        poses,
        trans: (0..frames)
            .map(|f| DVec3::new(0.0, 0.9, 0.02 * f as f64))
            .collect(),
        timeline: Timeline::uniform(0.0, 1.0 / 30.0, frames).unwrap(),
        betas: Some(vec![0.0; 16]),
        gender: Some("neutral".into()),
    };
    let path = dir.join("wave.npz");
    std::fs::write(&path, motion.to_bytes().unwrap()).unwrap();
    path
}

#[test]
fn info_reads_npz_like_bvh() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    let out = output_mixed(&[&"info", &npz, &"--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["frames"], 61);
    assert_eq!(info["fps"], 30.0);
    assert_eq!(info["joints"].as_array().map(Vec::len), Some(52));
}

#[test]
fn resample_writes_the_smpl_body_as_bvh_and_takes_it_back_as_rest_skeleton() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    let bvh_out = dir.path().join("wave60.bvh");
    let out = output_mixed(&[&"resample", &npz, &"-o", &bvh_out, &"--fps", &"60"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let clip = bvh::read(&bvh_out).unwrap();
    assert_eq!((clip.frames(), clip.skeleton().len()), (121, 52));
    assert_eq!(clip.skeleton().joints()[0].name, "pelvis");

    // The BVH's rest pose, given back as --skeleton, is the same body: same result.
    let again = dir.path().join("again.bvh");
    let out = output_mixed(&[
        &"resample",
        &npz,
        &"-o",
        &again,
        &"--fps",
        &"60",
        &"--skeleton",
        &bvh_out,
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&bvh_out).unwrap()
    );

    // A skeleton with other joint names is refused, naming the file and the joint.
    let bandai = motionenc_testdata::bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .unwrap();
    let out = output_mixed(&[&"info", &npz, &"--skeleton", &bandai]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("no joint `pelvis`") && err.contains("bandai"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // --skeleton is for .npz only.
    let out = output_mixed(&[&"info", &bandai, &"--skeleton", &bvh_out]);
    assert!(
        stderr(&out).contains("--skeleton applies to .npz"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn broken_npz_files_give_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("picture.npz");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n....").unwrap();
    let empty = dir.path().join("empty.npz");
    std::fs::write(&empty, b"").unwrap();
    for (file, expected) in [(&png, "not a .npz (zip) archive"), (&empty, "not a .npz")] {
        let out = output_mixed(&[&"info", file]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.starts_with(&format!("error: {}: ", file.display())),
            "{err}"
        );
        assert!(err.contains(expected), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

fn run_ok(args: &[&dyn AsRef<std::ffi::OsStr>]) -> String {
    let out = output_mixed(args);
    assert!(out.status.success(), "{}", stderr(&out));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn smplh_npz_round_trips_through_encode_and_decode() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    let curves = dir.path().join("wave.mcurve");
    let json = run_ok(&[&"encode", &npz, &"-o", &curves, &"--json"]);
    let report: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(report["frames"], 61);
    // The default bound, 1 cm of shell error (metres are recognised).
    assert_eq!(report["bounded"]["cm_per_unit"], 100.0, "{json}");
    assert!(
        report["max_shell_error_cm"].as_f64().unwrap() <= 1.0,
        "{json}"
    );
    let mean_cm = report["mean_joint_error_cm"].as_f64().unwrap();
    assert!(mean_cm < 0.5, "{json}");

    let back = dir.path().join("back.npz");
    run_ok(&[&"decode", &curves, &"-o", &back]);
    let original = AmassMotion::read(&npz).unwrap();
    let decoded = AmassMotion::read(&back).unwrap();
    assert_eq!(decoded.layout, SmplLayout::SmplH);
    assert_eq!(decoded.timeline, original.timeline);
    // Measured on the .npz written: every joint within the bound.
    let compared: serde_json::Value =
        serde_json::from_str(&run_ok(&[&"compare", &npz, &back, &"--json"])).unwrap();
    assert!(
        compared["max_shell_error_cm"].as_f64().unwrap() <= 1.0,
        "{compared}"
    );
    // The knee and the waving arm (long levers: the bound holds their angles tight) come
    // back within a degree; a hand joint may turn more, its shell vertices staying within
    // the bound. The root walks the same path.
    let angle = |f: usize, j: usize| {
        let (a, b) = (decoded.poses[f * 52 + j], original.poses[f * 52 + j]);
        glam::DQuat::from_scaled_axis(a)
            .angle_between(glam::DQuat::from_scaled_axis(b))
            .to_degrees()
    };
    for joint in [5, 16] {
        let worst = (0..61).map(|f| angle(f, joint)).fold(0.0, f64::max);
        assert!(worst < 1.0, "joint {joint}: rotation error {worst} deg");
    }
    for (a, b) in decoded.trans.iter().zip(&original.trans) {
        assert!(a.distance(*b) < 0.01, "{a} vs {b}");
    }
    // A BVH clip cannot be written as .npz: it is not an SMPL body.
    let bandai = motionenc_testdata::bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .unwrap();
    let bandai_curves = dir.path().join("bandai.mcurve");
    run_ok(&[&"encode", &bandai, &"-o", &bandai_curves]);
    let out = output_mixed(&[
        &"decode",
        &bandai_curves,
        &"-o",
        &dir.path().join("bandai.npz"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("only SMPL skeletons"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn uneven_times_are_encoded_and_decoded_at_their_true_times() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    // 61 frames captured unevenly: gaps of 20 to 47 ms.
    let times: Vec<f64> = (0..61)
        .map(|i| f64::from(i) / 30.0 + 0.01 * (f64::from(i) * 1.7).sin())
        .collect();
    let times_file = dir.path().join("wave.times");
    let text: String = times.iter().map(|t| format!("{t}\n")).collect();
    std::fs::write(&times_file, text).unwrap();
    let curves = dir.path().join("wave.mcurve");
    run_ok(&[&"encode", &npz, &"-o", &curves, &"--times", &times_file]);
    let back = dir.path().join("back.npz");
    run_ok(&[&"decode", &curves, &"-o", &back]);
    let decoded = AmassMotion::read(&back).unwrap();
    for (a, b) in decoded.timeline.times().iter().zip(&times) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    // Wrong count and non-increasing times are refused with the file (and line).
    std::fs::write(&times_file, "0\n0.1\n0.2\n").unwrap();
    let out = output_mixed(&[&"encode", &npz, &"-o", &curves, &"--times", &times_file]);
    assert!(
        stderr(&out).contains("3 timestamps for a clip of 61 frames"),
        "{}",
        stderr(&out)
    );
    std::fs::write(&times_file, "0\n0.1\n0.1\n").unwrap();
    let out = output_mixed(&[&"encode", &npz, &"-o", &curves, &"--times", &times_file]);
    let err = stderr(&out);
    assert!(
        err.contains("wave.times:3: timestamp 0.1 is not after"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn dropped_frames_are_reported_against_all_original_frames() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    let curves = dir.path().join("wave.mcurve");
    let encode = |seed: &str| -> serde_json::Value {
        let json = run_ok(&[
            &"encode",
            &npz,
            &"-o",
            &curves,
            &"--json",
            &"--drop-frames",
            &"0.3",
            &"--seed",
            &seed,
        ]);
        serde_json::from_str(&json).unwrap()
    };
    let report = encode("7");
    // 59 interior frames, round(0.3 * 59) = 18 dropped; the error is over all 61.
    assert_eq!(report["dropped_frames"], 18);
    assert_eq!(report["frames"], 61);
    assert!(
        report["mean_joint_error_cm"].as_f64().unwrap() < 1.0,
        "{report}"
    );
    assert_eq!(encode("7"), report, "the same seed drops the same frames");
    let out = output_mixed(&[&"encode", &npz, &"-o", &curves, &"--drop-frames", &"1.5"]);
    assert!(
        stderr(&out).contains("--drop-frames: the fraction of frames to drop must be in [0, 1)"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn npz_exports_to_a_gltf_the_khronos_validator_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let npz = synthetic(dir.path());
    let glb = dir.path().join("wave.glb");
    run_ok(&[&"export", &npz, &"-o", &glb, &"--mesh", &"sticks"]);
    let js = motionenc_testdata::workspace_root().join("tests/js");
    if !js.join("node_modules/gltf-validator").is_dir() {
        panic!(
            "npm package gltf-validator is missing: run `npm ci` in {}",
            js.display()
        );
    }
    let out = Command::new("node")
        .arg(js.join("validate.mjs"))
        .arg(&glb)
        .current_dir(&js)
        .output()
        .expect("run node");
    assert!(out.status.success(), "{}", stderr(&out));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(line["errors"], 0, "{}", line["messages"]);
    assert_eq!(line["warnings"], 0, "{}", line["warningMessages"]);
}
