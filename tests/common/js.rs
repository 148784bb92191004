//! The Node.js clients the tests run from `tests/js` (pinned in its `package.json` and lock
//! file; install with `npm ci` there): the Khronos glTF validator, three.js's loaders and
//! gltfpack. Without `node` or the installed packages the tests that call these FAIL saying
//! so: a file no real client has read is not tested.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use motionenc_core::Skeleton;
use motionenc_testdata as testdata;
use serde_json::Value;

/// The folder of the Node scripts, checked to be ready to run.
pub fn js_dir() -> PathBuf {
    let dir = testdata::workspace_root().join("tests/js");
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "node is not installed: the glTF client tests need Node.js (>= 18) on the PATH"
    );
    for package in ["gltf-validator", "three", "gltfpack"] {
        assert!(
            dir.join("node_modules").join(package).is_dir(),
            "npm package `{package}` is missing: run `npm ci` in {}",
            dir.display()
        );
    }
    dir
}

/// Runs `node SCRIPT ARGS...` in `tests/js` and returns its standard output.
pub fn node(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let dir = js_dir();
    let out = Command::new("node")
        .arg(dir.join(script))
        .args(args)
        .current_dir(&dir)
        .output()
        .expect("run node");
    assert!(
        out.status.success(),
        "node {script} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// World positions three.js computes for `glb` at `times` (seconds from the first frame),
/// keyed by the file's own node names, in the order of `skeleton`'s joints.
pub fn three_positions(glb: &Path, times: &[f64], skeleton: &Skeleton) -> Vec<Vec<DVec3>> {
    let mut args = vec![glb.as_os_str().to_owned()];
    args.extend(times.iter().map(|t| t.to_string().into()));
    let args: Vec<_> = args.iter().map(|a| a.as_os_str()).collect();
    let out: Value = serde_json::from_str(&node("world_positions.mjs", &args)).unwrap();
    let names: Vec<&str> = out["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let order: Vec<usize> = skeleton
        .joints()
        .iter()
        .map(|j| {
            names
                .iter()
                .position(|n| *n == j.name)
                .unwrap_or_else(|| panic!("{}: no node `{}` in {names:?}", glb.display(), j.name))
        })
        .collect();
    out["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|frame| {
            let frame = frame.as_array().unwrap();
            order
                .iter()
                .map(|&i| {
                    let p = frame[i].as_array().unwrap();
                    DVec3::new(
                        p[0].as_f64().unwrap(),
                        p[1].as_f64().unwrap(),
                        p[2].as_f64().unwrap(),
                    )
                })
                .collect()
        })
        .collect()
}

/// Runs gltfpack (meshoptimizer's glTF optimiser, pinned in `tests/js`) on `input`, writing
/// `output`, with `args` (`-cc`, ...).
pub fn gltfpack(input: &Path, output: &Path, args: &[&str]) {
    let dir = js_dir();
    let out = Command::new("node")
        .arg(dir.join("node_modules/gltfpack/cli.js"))
        .arg("-i")
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(args)
        .output()
        .expect("run gltfpack");
    assert!(
        out.status.success() && output.is_file(),
        "gltfpack {args:?} {} failed: {}",
        input.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}
