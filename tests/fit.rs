//! End-to-end tests of `motionenc fit`.

use std::path::Path;

use ndarray::{Array1, Array2};
use ndarray_npy::write_npy;

mod common;
use common::motionenc;

/// The real trajectory bundled for the benchmarks (PCA-32 of Bandai clips), if present.
fn bundled() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../motionenc-core/benches/data/bandai_pca32.npy"
    ))
}

fn fit_json(args: &[&str]) -> serde_json::Value {
    let out = motionenc()
        .arg("fit")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn fits_a_real_trajectory_with_every_encoding() {
    let path = bundled();
    let path = path.to_str().unwrap();
    // 1857 frames: 64 windows of 30 frames sharing their boundary frame.
    let mut errors = Vec::new();
    for args in [
        vec!["--encoding", "lerp"],
        vec!["--encoding", "sine"],
        vec!["--encoding", "sine", "--local-curves", "3"],
        vec!["--encoding", "bezier"],
    ] {
        let mut all = vec![path, "--threads", "1"];
        all.extend(&args);
        let report = fit_json(&all);
        assert_eq!(report["frames"], 1857);
        assert_eq!(report["dims"], 32);
        assert_eq!(report["windows"], 64);
        let (fastest, median) = (
            report["windows_per_s"].as_f64().unwrap(),
            report["windows_per_s_median"].as_f64().unwrap(),
        );
        assert!(fastest >= median && median > 0.0, "{fastest} {median}");
        errors.push(report["mse"].as_f64().unwrap());
    }
    // Every curve family beats the straight line, and more sines fit better.
    assert!(errors[1] < 0.2 * errors[0], "{errors:?}");
    assert!(errors[2] < errors[1], "{errors:?}");
    assert!(errors[3] < 0.2 * errors[0], "{errors:?}");
}

#[test]
fn uses_the_given_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 61;
    // Variable frame rate: a sine sampled at uneven times is still fitted exactly.
    let times: Array1<f64> = (0..frames)
        .map(|i| (i as f64 / 30.0) + 0.004 * (i as f64).sin())
        .collect();
    let z = Array2::from_shape_fn((frames, 2), |(i, d)| ((3.0 + d as f64) * times[i]).sin());
    write_npy(dir.path().join("z.npy"), &z).unwrap();
    write_npy(dir.path().join("t.npy"), &times).unwrap();
    let z_path = dir.path().join("z.npy");
    let t_path = dir.path().join("t.npy");
    let report = fit_json(&[
        z_path.to_str().unwrap(),
        "--times",
        t_path.to_str().unwrap(),
        "--encoding",
        "sine",
    ]);
    assert_eq!(report["windows"], 3);
    assert!(report["mse"].as_f64().unwrap() < 1e-12, "{report}");
}

#[test]
fn rejects_bad_input_with_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let flat = dir.path().join("flat.npy");
    write_npy(&flat, &Array1::<f64>::zeros(10)).unwrap();
    let nan = dir.path().join("nan.npy");
    let mut z = Array2::<f32>::zeros((5, 2));
    z[[3, 1]] = f32::NAN;
    write_npy(&nan, &z).unwrap();
    let text = dir.path().join("text.npy");
    std::fs::write(&text, text_npy("walk")).unwrap();
    let lying = dir.path().join("lying.npy");
    // A header claiming 10^9 values over 80 bytes of data: the padding gives up the spaces
    // the longer shape takes, so the header length stays valid.
    let bytes = motionenc_core::formats::npy::FloatArray {
        shape: vec![5, 2],
        data: vec![0.0; 10],
    }
    .to_bytes()
    .unwrap();
    let (head, data) = bytes.split_at(bytes.len() - 80);
    let head = String::from_utf8_lossy(&head[10..])
        .replace("(5, 2)", "(500000000, 2)")
        .replacen("        \n", "\n", 1);
    std::fs::write(&lying, [&bytes[..10], head.as_bytes(), data].concat()).unwrap();
    let good = dir.path().join("good.npy");
    write_npy(&good, &Array2::<f64>::zeros((5, 2))).unwrap();
    let back = dir.path().join("back.npy");
    write_npy(&back, &Array1::from(vec![0.0, 1.0, 0.5, 2.0, 3.0])).unwrap();
    let short = dir.path().join("short.npy");
    write_npy(&short, &Array1::from(vec![0.0, 1.0])).unwrap();
    let missing = dir.path().join("missing.npy");
    let p = |p: &Path| p.to_str().unwrap().to_string();
    for (args, expected) in [
        (vec![p(&flat)], "expected a [frames, dims] array"),
        (vec![p(&nan)], "frame 3, dim 1 is not finite"),
        (
            vec![p(&text)],
            "where a float or integer dtype was expected",
        ),
        (
            vec![p(&lying)],
            "needs 8000000000 data bytes, the array has 80",
        ),
        (
            vec![p(&good), "--times".into(), p(&back)],
            "strictly increasing",
        ),
        (
            vec![p(&good), "--times".into(), p(&short)],
            "2 timestamps for 5 frames",
        ),
        (vec![p(&missing)], "missing.npy: no such file"),
        (
            vec![concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../examples/data/m21-walk.bvh"
            )
            .into()],
            "not a NumPy array (.npy): this is a BVH file",
        ),
        (
            vec![p(&good), "--window".into(), "1".into()],
            "at least 2 frames",
        ),
        // The flags are checked as `encode` checks them.
        (
            vec![
                p(&good),
                "--encoding".into(),
                "bezier".into(),
                "--curves".into(),
                "5".into(),
            ],
            "--curves and --local-curves applies to --encoding sine only",
        ),
    ] {
        let out = motionenc().arg("fit").args(&args).output().unwrap();
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.starts_with("error: "), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(expected), "{expected:?} not in {stderr}");
    }
}

/// A string scalar as `.npy` bytes (`<U{n}`), as `numpy.save("walk.npy", np.array("walk"))`
/// writes it: the magic, version 1.0, a header padded to 64 bytes, then UTF-32 characters.
fn text_npy(text: &str) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '<U{}', 'fortran_order': False, 'shape': (), }}",
        text.len()
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(text.chars().flat_map(|c| (c as u32).to_le_bytes()));
    bytes
}
