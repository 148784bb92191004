//! What the end-to-end tests of the binary share: running it, reading what it said, and
//! checking that a failure is one `error:` line. Each test file includes this module
//! (`mod common;`) and uses part of it.
#![allow(dead_code)]

pub mod js;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub fn motionenc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_motionenc"))
}

/// Runs the binary with `args` to its end.
pub fn output<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Output {
    motionenc().args(args).output().expect("runs the binary")
}

/// [`output`] for arguments of mixed types: `output_mixed(&[&"info", &path])`.
pub fn output_mixed(args: &[&dyn AsRef<OsStr>]) -> Output {
    output(args)
}

/// What a run printed on stderr.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs `cmd`, asserting success (the failure shows its stderr).
pub fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("runs the binary");
    assert!(out.status.success(), "{cmd:?} failed: {}", stderr(&out));
    out
}

/// Runs the binary, asserting success, and parses its stdout as one JSON object.
pub fn json<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> serde_json::Value {
    let out = succeed(motionenc().args(args));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)))
}

/// A finished run of the binary, however a test keeps it.
pub trait Finished {
    /// The exit code; `None` when a signal ended the process.
    fn code(&self) -> Option<i32>;
    /// What it printed on stderr.
    fn stderr_text(&self) -> String;
}

impl Finished for Output {
    fn code(&self) -> Option<i32> {
        self.status.code()
    }

    fn stderr_text(&self) -> String {
        stderr(self)
    }
}

/// `(succeeded, stdout, stderr)`.
impl Finished for (bool, String, String) {
    fn code(&self) -> Option<i32> {
        Some(if self.0 { 0 } else { 1 })
    }

    fn stderr_text(&self) -> String {
        self.2.clone()
    }
}

/// Asserts a failed run: a non-zero exit (not a signal), exactly one line on stderr, starting
/// with `error:` and containing `needle`, and no panic.
pub fn assert_one_error(run: &impl Finished, needle: &str) {
    let err = run.stderr_text();
    match run.code() {
        Some(0) => panic!("should fail: {err}"),
        None => panic!("killed by a signal: {err}"),
        Some(_) => {}
    }
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(lines[0].contains(needle), "`{needle}` not in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Runs `command INPUT ARGS...` for each `(ARGS, needle)` of `cases` in a fresh working
/// directory, asserting each fails with one `error:` line, containing its needle (a usage
/// error may add clap's hint to `--help` after it), and writes nothing there.
pub fn assert_each_refused(command: &str, input: &Path, cases: &[(Vec<&str>, &str)]) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    for (args, needle) in cases {
        let out = motionenc()
            .current_dir(dir.path())
            .arg(command)
            .arg(input)
            .args(args)
            .output()
            .expect("runs the binary");
        let err = stderr(&out);
        assert!(
            !out.status.success() && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
        assert!(
            errors.len() == 1 && errors[0].contains(needle),
            "{args:?}: {err}"
        );
        assert!(
            names_in(dir.path()).is_empty(),
            "{args:?}: output left behind"
        );
    }
}

/// A clip bundled in `examples/data`.
pub fn example(name: &str) -> PathBuf {
    motionenc_testdata::workspace_root()
        .join("examples/data")
        .join(name)
}

/// Every name in `dir`, sorted (temporary files included).
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Whether `name` is one of the temporary files the binary writes before renaming.
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with(".motionenc-") && name.ends_with(".tmp")
}

/// A chain of `depth` joints of one rotation channel each, as BVH text: without its closing
/// braces (a reader must say so), and whole, with two frames of motion.
pub fn nested_bvh(depth: usize) -> (String, String) {
    let mut open = String::from("HIERARCHY\n");
    for i in 0..depth {
        let kw = if i == 0 { "ROOT" } else { "JOINT" };
        open += &format!("{kw} j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n");
    }
    let mut whole = open.clone();
    whole += &"}\n".repeat(depth);
    whole += "MOTION\nFrames: 2\nFrame Time: 0.5\n";
    whole += &format!("{}\n{}\n", "1 ".repeat(depth), "2 ".repeat(depth));
    (open, whole)
}
