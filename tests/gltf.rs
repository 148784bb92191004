//! End-to-end tests of `motionenc export` with real glTF clients: the Khronos glTF-Validator
//! and three.js's GLTFLoader + AnimationMixer, both run by Node from `tests/js` (pinned in
//! its `package.json` and lock file; install with `npm ci` in that folder).
//!
//! Without `node` or the installed packages these tests FAIL saying so: a glTF export that no
//! client has read is not tested.

use std::path::{Path, PathBuf};

use glam::DVec3;
use motionenc_core::formats::bvh;
use motionenc_core::Clip;
use motionenc_testdata as testdata;
use serde_json::Value;

mod common;
use common::js::{js_dir, node, three_positions};
use common::{assert_each_refused, motionenc};

/// Every fixture, the bundled clips and a spread of Bandai clips.
fn clips() -> Vec<PathBuf> {
    let mut files = testdata::bundled_bvhs();
    files.extend(testdata::skip_unless(testdata::fixture_bvhs(), "fixtures").unwrap_or_default());
    files.extend(
        testdata::skip_unless(testdata::bandai_sample(6), "Bandai set").unwrap_or_default(),
    );
    files
}

fn export(input: &Path, output: &Path, extra: &[&str]) {
    let out = motionenc()
        .arg("export")
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(extra)
        .output()
        .expect("run motionenc");
    assert!(
        out.status.success(),
        "export {} failed: {}",
        input.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A unique output stem for an input, e.g. `m21-zzzark_m21_data_content_walk`.
fn stem(input: &Path) -> String {
    let root = testdata::shared_dir().unwrap_or_else(testdata::workspace_root);
    let rel = input.strip_prefix(&root).unwrap_or(input);
    rel.with_extension("")
        .to_string_lossy()
        .replace(['/', '\\'], "_")
}

#[test]
fn every_export_passes_the_khronos_validator() {
    js_dir();
    let tmp = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for input in clips() {
        let stem = stem(&input);
        for (mesh, ext) in [
            ("none", "glb"),
            ("sticks", "glb"),
            ("none", "gltf"),
            ("sticks", "gltf"),
        ] {
            let output = tmp.path().join(format!("{stem} {mesh}.{ext}"));
            export(&input, &output, &["--mesh", mesh]);
            outputs.push(output);
        }
    }
    let args: Vec<_> = outputs.iter().map(|p| p.as_os_str()).collect();
    let report = node("validate.mjs", &args);
    let lines: Vec<Value> = report
        .lines()
        .map(|l| serde_json::from_str(l).expect("validator JSON line"))
        .collect();
    assert_eq!(lines.len(), outputs.len());
    for (line, output) in lines.iter().zip(&outputs) {
        assert_eq!(
            line["errors"],
            0,
            "{}: {}",
            output.display(),
            line["messages"]
        );
        assert_eq!(
            line["warnings"],
            0,
            "{}: {}",
            output.display(),
            line["warningMessages"]
        );
        if output.extension().is_some_and(|e| e == "gltf") {
            // The external buffer was found and validated (its name is percent-encoded).
            let resources = line["resources"].as_array().unwrap();
            assert!(
                resources
                    .iter()
                    .any(|r| r.as_str().unwrap().ends_with(".bin")),
                "{}: {resources:?}",
                output.display()
            );
        }
    }
    eprintln!("{} exports validated: 0 errors, 0 warnings", outputs.len());
}

/// Checks that three.js's world positions of `glb` at `times` are `clip`'s FK at the same
/// times (times `scale`), within 1e-3 of the figure's size; returns the largest error (m).
fn check_three(glb: &Path, clip: &Clip, times: &[f64]) -> f64 {
    let scale = clip.skeleton().metres_per_unit();
    let tolerance = 1e-3 * clip.skeleton().figure_size() * scale;
    let start = clip.timeline().time(0);
    let got = three_positions(glb, times, clip.skeleton());
    let mut worst: f64 = 0.0;
    for (t, positions) in times.iter().zip(&got) {
        let pose = clip.pose_at(start + t);
        let want: Vec<DVec3> = clip
            .skeleton()
            .world_positions(&pose.rotations, &pose.translations)
            .into_iter()
            .map(|p| p * scale)
            .collect();
        for (j, (g, w)) in positions.iter().zip(&want).enumerate() {
            let d = g.distance(*w);
            worst = worst.max(d);
            assert!(
                d <= tolerance,
                "{} t={t}: joint `{}` at {g} in three.js, {w} by FK ({d} m > {tolerance} m)",
                glb.display(),
                clip.skeleton().joints()[j].name
            );
        }
    }
    worst
}

#[test]
fn three_js_plays_every_export_at_the_clips_world_positions() {
    js_dir();
    let tmp = tempfile::tempdir().unwrap();
    let mut worst: f64 = 0.0;
    let files = clips();
    for (i, input) in files.iter().enumerate() {
        let clip = bvh::read(input).unwrap();
        // Alternate plain and skinned files: three.js makes Bones of a skin's joints.
        let mesh = if i % 2 == 0 { "sticks" } else { "none" };
        let glb = tmp.path().join(format!("{}.glb", stem(input)));
        export(input, &glb, &["--mesh", mesh]);
        let d = clip.timeline().duration();
        // First frame, between keys, three spread times, the last frame and past the end
        // (LoopOnce + clampWhenFinished holds the last pose).
        let mid = clip.timeline().time(1) - clip.timeline().time(0);
        let times = [0.0, 0.5 * mid, 0.31 * d, 0.5 * d, 0.77 * d, d, d + 1.0];
        worst = worst.max(check_three(&glb, &clip, &times));
    }
    eprintln!(
        "three.js matches FK on {} clips, largest difference {worst:.2e} m",
        files.len()
    );
}

#[test]
fn fps_resamples_the_keys_three_js_plays() {
    js_dir();
    let input = testdata::workspace_root().join("examples/data/cmu-131_01.bvh");
    let clip = bvh::read(&input).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let glb = tmp.path().join("cmu.glb");
    export(&input, &glb, &["--fps", "24", "--mesh", "sticks"]);
    let bytes = std::fs::read(&glb).unwrap();
    let file = ::gltf::Gltf::from_slice(&bytes).unwrap();
    let channel = file.animations().next().unwrap().channels().next().unwrap();
    let keys = channel.sampler().input().count();
    let expected = (clip.timeline().duration() * 24.0).floor() as usize + 1;
    assert_eq!(keys, expected);
    // At the 24 fps keys three.js shows the source's own (slerped) pose.
    let times: Vec<f64> = [0, 7, 50, expected - 1]
        .iter()
        .map(|k| *k as f64 / 24.0)
        .collect();
    check_three(&glb, &clip, &times);
}

#[test]
fn a_curve_file_exports_its_decoded_motion() {
    js_dir();
    let tmp = tempfile::tempdir().unwrap();
    let input = testdata::workspace_root().join("examples/data/m21-walk.bvh");
    let curves = tmp.path().join("walk.mcurve");
    let out = motionenc()
        .arg("encode")
        .arg(&input)
        .arg("-o")
        .arg(&curves)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = motionenc_core::Sampler::open(&curves).unwrap();
    for (fps, glb) in [(None, "walk.glb"), (Some("24"), "walk24.glb")] {
        let glb = tmp.path().join(glb);
        let mut extra = vec!["--mesh", "sticks"];
        extra.extend(fps.iter().flat_map(|f| ["--fps", *f]));
        export(&curves, &glb, &extra);
        let report: Value =
            serde_json::from_str(&node("validate.mjs", &[glb.as_os_str()])).unwrap();
        assert_eq!(report["errors"], 0, "{}", report["messages"]);
        // The keys are the curves sampled at the original times (or at 24 fps).
        let timeline = match fps {
            None => file.timeline().clone(),
            Some(_) => motionenc_core::Timeline::at_rate(
                file.timeline().time(0),
                file.timeline().duration(),
                24.0,
            )
            .unwrap(),
        };
        let decoded = file.clip(&timeline).unwrap();
        let times: Vec<f64> = [0, 5, timeline.len() / 2, timeline.len() - 1]
            .iter()
            .map(|&k| timeline.time(k) - timeline.time(0))
            .collect();
        check_three(&glb, &decoded, &times);
    }
}

#[test]
fn export_rejects_what_it_cannot_write() {
    let input = testdata::workspace_root().join("examples/data/m21-walk.bvh");
    assert_each_refused(
        "export",
        &input,
        &[
            (vec!["-o", "x.fbx"], "unsupported output format"),
            (
                vec!["-o", "x.glb", "--scale=-2"],
                "scale must be a positive",
            ),
            (
                vec!["-o", "x.glb", "--fps", "0"],
                "--fps must be a positive",
            ),
        ],
    );
}
