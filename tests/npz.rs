//! End-to-end tests of AMASS `.npz` input and output: synthetic SMPL-H archives written here
//! (AMASS data itself may not be redistributed) go through the commands like BVH files.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use motionenc_core::formats::bvh;
use motionenc_core::formats::npz::AmassMotion;
use motionenc_core::smpl::SmplLayout;
use motionenc_core::Timeline;

use glam::DVec3;

fn motionenc(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_motionenc"))
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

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
        trans: (0..frames).map(|f| DVec3::new(0.0, 0.9, 0.02 * f as f64)).collect(),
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
    let out = motionenc(&[&"info", &npz, &"--json"]);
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
    let out = motionenc(&[&"resample", &npz, &"-o", &bvh_out, &"--fps", &"60"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let clip = bvh::read(&bvh_out).unwrap();
    assert_eq!((clip.frames(), clip.skeleton().len()), (121, 52));
    assert_eq!(clip.skeleton().joints()[0].name, "pelvis");

    // The BVH's rest pose, given back as --skeleton, is the same body: same result.
    let again = dir.path().join("again.bvh");
    let out = motionenc(&[
        &"resample", &npz, &"-o", &again, &"--fps", &"60", &"--skeleton", &bvh_out,
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(&bvh_out).unwrap());

    // A skeleton with other joint names is refused, naming the file and the joint.
    let bandai = motionenc_testdata::bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .unwrap();
    let out = motionenc(&[&"info", &npz, &"--skeleton", &bandai]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains("no joint `pelvis`") && err.contains("bandai"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // --skeleton is for .npz only.
    let out = motionenc(&[&"info", &bandai, &"--skeleton", &bvh_out]);
    assert!(stderr(&out).contains("--skeleton applies to .npz"), "{}", stderr(&out));
}

#[test]
fn broken_npz_files_give_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("picture.npz");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n....").unwrap();
    let empty = dir.path().join("empty.npz");
    std::fs::write(&empty, b"").unwrap();
    for (file, expected) in [(&png, "not a .npz (zip) archive"), (&empty, "not a .npz")] {
        let out = motionenc(&[&"info", file]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.starts_with(&format!("error: {}: ", file.display())), "{err}");
        assert!(err.contains(expected), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
