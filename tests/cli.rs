//! End-to-end tests of the `motionenc` binary: `info` and `resample` on real clips, every bad
//! input giving one `error:` line and no output, batches with a bad file.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Output;

use motionenc_testdata::{bandai_sample, bundled_bvhs, fixture_bvhs, skip_unless};

mod common;
use common::{assert_one_error, motionenc, names_in, nested_bvh};

/// Runs the binary; returns its exit status, stdout and stderr.
fn run<I, S>(args: I) -> (bool, String, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let Output {
        status,
        stdout,
        stderr,
    } = motionenc().args(args).output().expect("runs the binary");
    (
        status.success(),
        String::from_utf8_lossy(&stdout).into_owned(),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}

/// Runs `motionenc resample INPUTS... -o OUT EXTRA...`.
fn resample(inputs: &[&Path], out: &Path, extra: &[&str]) -> (bool, String, String) {
    let mut args: Vec<&OsStr> = vec![OsStr::new("resample")];
    args.extend(inputs.iter().map(|p| p.as_os_str()));
    args.extend([OsStr::new("-o"), out.as_os_str()]);
    args.extend(extra.iter().map(OsStr::new));
    run(args)
}

/// `info --json` of a file, parsed.
fn info_json(path: &Path) -> serde_json::Value {
    let (ok, out, err) = run([Path::new("info"), path, Path::new("--json")]);
    assert!(ok, "info {}: {err}", path.display());
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// What a BVH file declares: (joints, frames, frame time), read straight from its text.
fn declared(path: &Path) -> (usize, usize, f64) {
    let text = std::fs::read_to_string(path).unwrap();
    let joints = text
        .lines()
        .filter(|l| matches!(l.split_whitespace().next(), Some("ROOT" | "JOINT")))
        .count();
    let after = |key: &str| -> String {
        let start = text.find(key).unwrap() + key.len();
        text[start..].split_whitespace().next().unwrap().to_string()
    };
    (
        joints,
        after("Frames:").parse().unwrap(),
        after("Frame Time:").parse().unwrap(),
    )
}

/// The real clips the tests run on: bundled ones, every fixture, a few Bandai clips.
fn real_clips() -> Vec<PathBuf> {
    let mut clips = bundled_bvhs();
    assert!(clips.len() >= 3, "bundled clips in examples/data");
    if let Some(fixtures) = skip_unless(fixture_bvhs(), "fixtures") {
        clips.extend(fixtures);
    }
    if let Some(bandai) = skip_unless(bandai_sample(4), "Bandai-Namco set") {
        clips.extend(bandai);
    }
    clips
}

#[test]
fn help_lists_commands() {
    let (ok, out, _) = run(["--help"]);
    assert!(ok);
    assert!(out.contains("info") && out.contains("resample"), "{out}");
}

#[test]
fn info_describes_every_real_clip() {
    for path in real_clips() {
        let (joints, frames, step) = declared(&path);
        let info = info_json(&path);
        let what = path.display();
        assert_eq!(info["joints"].as_array().unwrap().len(), joints, "{what}");
        assert_eq!(info["frames"].as_u64().unwrap() as usize, frames, "{what}");
        assert_eq!(info["frame_time_s"].as_f64().unwrap(), step, "{what}");
        let fps = info["fps"].as_f64().unwrap();
        assert!((fps - 1.0 / step).abs() < 1e-9, "{what}: {fps}");
        let duration = info["duration_s"].as_f64().unwrap();
        assert!(
            (duration - (frames - 1) as f64 * step).abs() < 1e-9,
            "{what}"
        );
        assert_eq!(
            info["file_size"].as_u64().unwrap(),
            std::fs::metadata(&path).unwrap().len()
        );
        let (ok, text, err) = run([Path::new("info"), &path]);
        assert!(ok, "{err}");
        assert!(text.contains(&format!("frames:     {frames}\n")), "{text}");
        assert!(text.contains(&format!("joints:     {joints} (")), "{text}");
    }
}

#[test]
fn resample_every_real_clip() {
    let dir = tempfile::tempdir().unwrap();
    for (i, path) in real_clips().into_iter().enumerate() {
        let (_, frames, step) = declared(&path);
        let duration = (frames - 1) as f64 * step;
        for fps in [30.0, 47.5] {
            let out = dir.path().join(format!("{i}-{fps}.bvh"));
            let (ok, _, err) = resample(&[&path], &out, &["--fps", &fps.to_string()]);
            assert!(ok, "{}: {err}", path.display());
            let info = info_json(&out);
            let expect = (duration * fps + 1e-9).floor() as u64 + 1;
            assert_eq!(
                info["frames"].as_u64().unwrap(),
                expect,
                "{}",
                path.display()
            );
            assert!((info["fps"].as_f64().unwrap() - fps).abs() < 1e-9);
            let (joints, _, _) = declared(&path);
            assert_eq!(info["joints"].as_array().unwrap().len(), joints);
        }
    }
    // Nothing but the outputs: no temporary files left behind.
    assert!(names_in(dir.path()).iter().all(|n| n.ends_with(".bvh")));
}

#[test]
fn resample_counts_frames_from_the_exact_frame_time() {
    let source = bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("same.bvh");
    let (ok, _, err) = resample(&[&source], &out, &["--fps", "30", "--method", "slerp"]);
    assert!(ok, "{err}");
    let a = info_json(&source);
    let b = info_json(&out);
    assert_eq!(a["joints"], b["joints"]);
    // 54 frames at 1/0.0333333 fps span 1.7666649 s; at 30 fps that is 53 frames + 1.
    assert_eq!(b["frames"].as_u64(), Some(53));
}

#[test]
fn resample_to_given_times() {
    let dir = tempfile::tempdir().unwrap();
    let source = &bundled_bvhs()[0];
    let times = dir.path().join("times.txt");
    std::fs::write(&times, "0\n0.1\n\n0.25\n0.5\n").unwrap();
    let out = dir.path().join("at-times.bvh");
    let result = resample(&[source], &out, &["--times", times.to_str().unwrap()]);
    assert!(result.0, "{}", result.2);
    assert!(result.2.starts_with("warning: "), "{}", result.2);
    assert!(!result.2.contains("error"), "{}", result.2);
    assert_eq!(info_json(&out)["frames"].as_u64(), Some(4));

    for (text, needle) in [
        (
            "0\n0.1\nsoon\n",
            "times.txt:3: `soon` is not a timestamp in seconds",
        ),
        (
            "0\n0.2\n0.1\n",
            "times.txt:3: timestamp 0.1 is not after the previous one (0.2); times must increase strictly",
        ),
        ("0\n0\n", "times.txt:2: timestamp 0 is not after the previous one (0)"),
        ("0\ninf\n", "times.txt:2: timestamp inf is not finite"),
        ("0\nnan\n", "times.txt:2:"),
        ("\n\n", "no timestamps"),
    ] {
        std::fs::write(&times, text).unwrap();
        let bad_out = dir.path().join("bad.bvh");
        let result = resample(&[source], &bad_out, &["--times", times.to_str().unwrap()]);
        assert_one_error(&result, needle);
        assert!(!bad_out.exists());
    }
}

/// One parser reads every times file: what `encode --times` takes (comments, blank lines),
/// `decode --times` and `resample --times` take too, and they sample at exactly those times.
#[test]
fn every_command_reads_the_same_times_files() {
    let dir = tempfile::tempdir().unwrap();
    let source = &bundled_bvhs()[0];
    let (_, frames, step) = declared(source);
    let mut text = String::from("# capture times of a phone, one per frame\n");
    let times: Vec<f64> = (0..frames)
        .map(|i| i as f64 * step + if i % 3 == 1 { 0.3 * step } else { 0.0 })
        .collect();
    for (i, t) in times.iter().enumerate() {
        text.push_str(&format!("{t}"));
        text.push_str(if i == 1 { "  # late\n\n" } else { "\n" });
    }
    let file = dir.path().join("times.txt");
    std::fs::write(&file, text).unwrap();
    let curves = dir.path().join("clip.mcurve");
    let decoded = dir.path().join("decoded.bvh");
    let resampled = dir.path().join("resampled.bvh");
    for args in [
        vec![
            OsStr::new("encode"),
            source.as_os_str(),
            OsStr::new("-o"),
            curves.as_os_str(),
        ],
        vec![
            OsStr::new("decode"),
            curves.as_os_str(),
            OsStr::new("-o"),
            decoded.as_os_str(),
        ],
        vec![
            OsStr::new("resample"),
            source.as_os_str(),
            OsStr::new("-o"),
            resampled.as_os_str(),
        ],
    ] {
        let result = run(args
            .iter()
            .chain([&OsStr::new("--times"), &file.as_os_str()]));
        assert!(result.0, "{args:?}: {}", result.2);
    }
    assert_eq!(info_json(&curves)["frames"].as_u64(), Some(frames as u64));
    let encoded_times = motionenc_core::Mcurve::read(&curves).unwrap();
    for (got, want) in encoded_times.timeline().times().iter().zip(&times) {
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
    for out in [&decoded, &resampled] {
        assert_eq!(declared(out).1, frames, "{}", out.display());
    }
}

#[test]
fn resample_rejects_bad_rates_and_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let source = &bundled_bvhs()[0];
    let out = dir.path().join("out.bvh");
    for fps in ["0", "-30", "nan", "inf"] {
        let result = resample(&[source], &out, &[&format!("--fps={fps}")]);
        assert_one_error(&result, "--fps");
        assert!(!out.exists());
    }
    let result = resample(&[source], &out, &["--fps", "1e15"]);
    assert_one_error(&result, "too many");
    // Neither or both of --fps and --times, an unknown method: usage errors.
    for extra in [
        vec![],
        vec!["--fps", "30", "--times", "t.txt"],
        vec!["--fps", "30", "--method", "cubic"],
    ] {
        let (ok, _, err) = resample(&[source], &out, &extra);
        assert!(!ok && err.contains("error:"), "{err}");
        assert!(!out.exists());
    }
}

/// One bad BVH file per kind of problem, with the line the error must name.
fn bad_files() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let good = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Knee\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n0 90 0 0 0 0 10 0 0\n1 90 0 5 0 0 20 0 0\n";
    let with = |from: &str, to: &str| {
        assert!(good.contains(from), "{from}");
        good.replacen(from, to, 1).into_bytes()
    };
    let mut non_utf8 = good.as_bytes().to_vec();
    non_utf8[good.find("Knee").unwrap()] = 0xfe;
    vec![
        ("empty", Vec::new(), ":1: empty file"),
        (
            "truncated-hierarchy",
            good.as_bytes()[..good.find("  End Site").unwrap()].to_vec(),
            ":10: missing `}`: joint `Knee` opened at line 6",
        ),
        (
            "truncated-motion",
            good.as_bytes()[..good.len() - 6].to_vec(),
            ":20: motion row has 7 values",
        ),
        ("missing-brace", with(" }\n}\n", "}\n"), ":15: missing `}`"),
        (
            "extra-brace",
            with("}\nMOTION", "}\n}\nMOTION"),
            ":16: unmatched `}`",
        ),
        (
            "unknown-channel",
            with(
                "Zrotation Xrotation Yrotation\n  End",
                "Zrotation Xrotation Yrot\n  End",
            ),
            ":9: unknown channel name `Yrot`",
        ),
        (
            "channel-count",
            with("CHANNELS 3", "CHANNELS 2"),
            ":9: CHANNELS declares 2",
        ),
        (
            "short-row",
            with("0 90 0 0 0 0 10 0 0", "0 90 0 0 0 0 10 0"),
            ":19: motion row has 8 values",
        ),
        (
            "long-row",
            with("0 90 0 0 0 0 10 0 0", "0 90 0 0 0 0 10 0 0 0"),
            ":19: motion row has 10 values",
        ),
        (
            "non-numeric",
            with("1 90 0 5", "1 90 O 5"),
            ":20: `O` is not a number",
        ),
        (
            "nan",
            with("1 90 0 5", "1 90 nan 5"),
            ":20: `nan` is not a finite number",
        ),
        (
            "inf",
            with("1 90 0 5", "1 90 -inf 5"),
            ":20: `-inf` is not a finite number",
        ),
        (
            "too-few-rows",
            with("Frames: 2", "Frames: 3"),
            ":21: file ends after 2 motion rows",
        ),
        (
            "too-many-rows",
            with("Frames: 2", "Frames: 1"),
            ":20: extra motion row",
        ),
        (
            "absurd-frames",
            with("Frames: 2", "Frames: 99999999999"),
            ":21: file ends after 2 motion rows, but `Frames:` declares 99999999999",
        ),
        (
            "zero-frame-time",
            with("Frame Time: 0.04", "Frame Time: 0"),
            ":18: Frame Time must be a positive",
        ),
        (
            "negative-frame-time",
            with("Frame Time: 0.04", "Frame Time: -0.04"),
            ":18: Frame Time must be a positive",
        ),
        (
            "nan-frame-time",
            with("Frame Time: 0.04", "Frame Time: NaN"),
            ":18: Frame Time must be a positive",
        ),
        (
            "duplicate-joint",
            with("JOINT Knee", "JOINT Hips"),
            ":6: duplicate joint name `Hips`",
        ),
        ("non-utf8", non_utf8, ":6: not UTF-8"),
    ]
}

#[test]
fn every_bad_input_is_one_error_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    for (name, bytes, needle) in bad_files() {
        let path = dir.path().join(format!("{name}.bvh"));
        std::fs::write(&path, bytes).unwrap();
        let shown = format!("error: {}{needle}", path.display());
        let result = run([Path::new("info"), &path]);
        assert_one_error(&result, &shown);
        let out = out_dir.join(format!("{name}.bvh"));
        let result = resample(&[&path], &out, &["--fps", "60"]);
        assert_one_error(&result, &shown);
        assert!(names_in(&out_dir).is_empty(), "{name}: output left behind");
    }
    assert_one_error(&run(["info", "/no/such/file.bvh"]), "/no/such/file.bvh");
    let text = dir.path().join("clip.txt");
    std::fs::write(&text, "hello").unwrap();
    assert_one_error(&run([Path::new("info"), &text]), "unsupported clip format");
}

#[test]
fn nesting_thousands_deep_is_no_stack_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let depth = 20_000;
    let (open, whole) = nested_bvh(depth);
    let unclosed = dir.path().join("unclosed.bvh");
    std::fs::write(&unclosed, &open).unwrap();
    assert_one_error(&run([Path::new("info"), &unclosed]), "missing `}`");
    let deep = dir.path().join("deep.bvh");
    std::fs::write(&deep, &whole).unwrap();
    let info = info_json(&deep);
    assert_eq!(info["joints"].as_array().unwrap().len(), depth);
    let out = dir.path().join("deep-out.bvh");
    let (ok, _, err) = resample(&[&deep], &out, &["--fps", "4"]);
    assert!(ok, "{err}");
    assert_eq!(info_json(&out)["frames"].as_u64(), Some(3));
}
