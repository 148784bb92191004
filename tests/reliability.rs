//! Reliability of the `motionenc` binary under faults and hostile inputs:
//!
//! - nothing lost: a write killed with SIGKILL leaves the old file or the new one, never a
//!   truncated one; an input is never overwritten, however the output path spells it; an
//!   unusable output path is one clear error; a batch finishes every good file;
//! - deterministic: the same input and options give the same bytes, run after run and with
//!   one worker thread or many;
//! - bounded: memory follows the size of the input, never a number the input claims.
//!
//! Peak memory is the child's maximum resident set, as GNU time reports it.

use std::ffi::OsStr;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use motionenc_testdata::bundled_bvhs;

mod common;
use common::{assert_one_error, is_temp_name, motionenc, names_in, nested_bvh, Finished};

/// How a run of the binary ended.
#[derive(Debug)]
struct Outcome {
    /// The exit code, or minus the signal that ended the process.
    code: i32,
    stderr: String,
    /// Peak resident memory of the process, in KiB.
    max_rss_kib: u64,
}

impl Outcome {
    fn ok(&self) -> bool {
        self.code == 0
    }
}

impl Finished for Outcome {
    fn code(&self) -> Option<i32> {
        (self.code >= 0).then_some(self.code)
    }

    fn stderr_text(&self) -> String {
        self.stderr.clone()
    }
}

/// Where GNU time is, which measures a child from a small process of its own: the test
/// process cannot use `wait4` itself, since a child spawned from it (vfork, or fork) is
/// charged the parent's resident memory up to its `exec`.
const GNU_TIME: &str = "/usr/bin/time";

/// Runs `motionenc args` to its end, its stderr captured in a file (no pipe to fill up) and
/// its stdout dropped, and measures its peak memory with GNU time (0 when that is absent).
fn measured(cmd: &mut Command) -> Outcome {
    let mut err = tempfile::tempfile().unwrap();
    let timed = Path::new(GNU_TIME).is_file();
    let mut wrapped = if timed {
        let mut w = Command::new(GNU_TIME);
        w.args(["-f", "max_rss_kib=%M"]).arg(cmd.get_program());
        w.args(cmd.get_args());
        w
    } else {
        Command::new(cmd.get_program())
    };
    if !timed {
        wrapped.args(cmd.get_args());
    }
    for (key, value) in cmd.get_envs() {
        match value {
            Some(v) => wrapped.env(key, v),
            None => wrapped.env_remove(key),
        };
    }
    if let Some(dir) = cmd.get_current_dir() {
        wrapped.current_dir(dir);
    }
    let status = wrapped
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err.try_clone().unwrap())
        .status()
        .expect("runs the binary");
    let mut stderr = String::new();
    err.rewind().unwrap();
    err.read_to_string(&mut stderr).unwrap();
    let mut max_rss_kib = 0;
    if timed {
        let at = stderr.rfind("max_rss_kib=").expect("GNU time's report");
        max_rss_kib = stderr[at + 12..].trim().parse().unwrap();
        stderr.truncate(at);
        if let Some(at) = stderr.rfind("Command exited with non-zero status") {
            stderr.truncate(at);
        }
    }
    Outcome {
        code: status.code().unwrap_or(-1),
        stderr,
        max_rss_kib,
    }
}

fn run<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Outcome {
    measured(motionenc().args(args))
}

/// One BVH clip made of the motion rows of `clips` (all of the first clip's skeleton; the
/// others are checked to have the same joints and channels, and skipped if not), repeated
/// or cut, to exactly `frames` frames. Offsets are the first clip's: every joint of the
/// clips this is used with has position channels, which replace them.
fn concatenate(clips: &[PathBuf], frames: usize) -> String {
    let split = |path: &Path| -> (String, f64, Vec<String>) {
        let text = std::fs::read_to_string(path).unwrap();
        let at = text.find("MOTION").unwrap();
        let (hierarchy, motion) = text.split_at(at);
        let mut lines = motion.lines();
        let mut step = None;
        for line in lines.by_ref() {
            if let Some(rest) = line.trim().strip_prefix("Frame Time:") {
                step = rest.trim().parse().ok();
                break;
            }
        }
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(str::to_owned)
            .collect();
        (hierarchy.to_string(), step.unwrap(), rows)
    };
    let shape = |hierarchy: &str| -> String {
        hierarchy
            .lines()
            .filter(|l| !l.trim_start().starts_with("OFFSET"))
            .map(str::trim)
            .collect::<Vec<_>>()
            .join("\n")
    };
    let (hierarchy, step, mut rows) = split(&clips[0]);
    let skeleton = shape(&hierarchy);
    for clip in &clips[1..] {
        if rows.len() >= frames {
            break;
        }
        let (h, s, r) = split(clip);
        if shape(&h) == skeleton && (s - step).abs() < 1e-9 {
            rows.extend(r);
        }
    }
    let one_pass = rows.len();
    while rows.len() < frames {
        let next = rows[rows.len() % one_pass].clone();
        rows.push(next);
    }
    rows.truncate(frames);
    let mut text = hierarchy;
    text += &format!("MOTION\nFrames: {}\nFrame Time: {step}\n", rows.len());
    for row in rows {
        text += &row;
        text.push('\n');
    }
    text
}

/// The bundled Bandai clip, repeated to `frames` frames, written to `path`.
fn long_bandai_clip(path: &Path, frames: usize) {
    let bandai = bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .unwrap();
    std::fs::write(path, concatenate(&[bandai], frames)).unwrap();
}

/// The value after `key` in a BVH text.
fn declared<'a>(text: &'a str, key: &str) -> &'a str {
    let at = text.find(key).unwrap() + key.len();
    text[at..].split_whitespace().next().unwrap()
}

/// Whether `bytes` is a whole BVH file: every declared motion row present, and a final
/// newline.
fn is_complete_bvh(bytes: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return false;
    };
    let Some(at) = text.find("Frame Time:") else {
        return false;
    };
    let frames: usize = declared(text, "Frames:").parse().unwrap_or(usize::MAX);
    let rows = text[at..].lines().skip(1).filter(|l| !l.is_empty()).count();
    text.ends_with('\n') && rows == frames
}

// ---------------------------------------------------------------------------------------
// Nothing lost
// ---------------------------------------------------------------------------------------

#[test]
fn a_write_killed_midway_leaves_the_old_file_and_the_next_run_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("long.bvh");
    // 36 s of motion; at 1000 fps the output is about 50 MB of text.
    long_bandai_clip(&input, 1080);
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let target = out_dir.join("dense.bvh");
    let old = b"the previous result, which must survive\n";
    std::fs::write(&target, old).unwrap();
    let args = [
        OsStr::new("resample"),
        input.as_os_str(),
        OsStr::new("-o"),
        target.as_os_str(),
        OsStr::new("--fps"),
        OsStr::new("1000"),
    ];

    let mut child = motionenc()
        .args(args)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    // Wait until the temporary file holds part of the output, then SIGKILL.
    let temp = loop {
        let partial = names_in(&out_dir)
            .into_iter()
            .filter(|n| is_temp_name(n))
            .map(|n| out_dir.join(n))
            .find(|p| std::fs::metadata(p).is_ok_and(|m| m.len() > 0));
        if let Some(temp) = partial {
            break Some(temp);
        }
        if child.try_wait().unwrap().is_some() {
            break None;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "no temp file");
        std::thread::sleep(Duration::from_millis(2));
    };
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    let Some(temp) = temp else {
        panic!("the run ended ({status}) before its temporary file was seen");
    };
    let partial_len = std::fs::metadata(&temp).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "killed after {:?} with {partial_len} bytes in {}",
        started.elapsed(),
        temp.display()
    );

    // The target is the old file, or (had the rename won the race) the whole new one.
    let now = std::fs::read(&target).unwrap();
    assert!(
        now == old || is_complete_bvh(&now),
        "truncated target: {} bytes",
        now.len()
    );
    // SIGKILL gives no chance to clean up: the hidden temporary file stays, and is the only
    // other file in the directory.
    let left = names_in(&out_dir);
    assert!(
        left.iter().all(|n| n == "dense.bvh" || is_temp_name(n)),
        "{left:?}"
    );

    // The next run is not disturbed by it and replaces the target with a whole file.
    let again = run(args);
    assert!(again.ok(), "{again:?}");
    let written = std::fs::read(&target).unwrap();
    assert!(is_complete_bvh(&written));
    let text = std::str::from_utf8(&written).unwrap();
    assert_eq!(
        declared(text, "Frames:"),
        "35967",
        "floor(35.966 s * 1000) + 1"
    );
    // A batch over the directory ignores the leftover (it is not a .bvh file).
    let batch_out = dir.path().join("batch");
    let batch = run([
        OsStr::new("resample"),
        out_dir.as_os_str(),
        OsStr::new("-o"),
        batch_out.as_os_str(),
        OsStr::new("--fps"),
        OsStr::new("10"),
    ]);
    assert!(batch.ok(), "{batch:?}");
    assert!(batch.stderr.contains("resampled 1 of 1 files"), "{batch:?}");
}

/// Every command that writes a file writes it through the one atomic writer: when the disk
/// refuses the bytes (here a file-size limit of 512 bytes, so writing fails with EFBIG), the
/// run is one error, no output file appears, a file already there keeps its bytes, and no
/// temporary file is left behind.
#[test]
#[cfg(target_os = "linux")]
fn a_failed_write_leaves_no_partial_output() {
    use std::os::unix::process::CommandExt;

    let dir = tempfile::tempdir().unwrap();
    let clip = common::example("bandai-raise-up-both-hands_active_033.bvh");
    let curves = dir.path().join("clip.mcurve");
    let made = run([
        OsStr::new("encode"),
        clip.as_os_str(),
        OsStr::new("-o"),
        curves.as_os_str(),
        OsStr::new("--encoding"),
        OsStr::new("bezier"),
    ]);
    assert!(made.ok(), "{made:?}");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let writes: [(&str, &str, Vec<&OsStr>); 8] = [
        ("encode", "x.mcurve", vec![clip.as_os_str()]),
        ("decode", "x.bvh", vec![curves.as_os_str()]),
        (
            "resample",
            "x.bvh",
            vec![clip.as_os_str(), OsStr::new("--fps"), OsStr::new("10")],
        ),
        ("latents", "x.npy", vec![clip.as_os_str()]),
        (
            "inbetween",
            "x.bvh",
            vec![
                clip.as_os_str(),
                OsStr::new("--from"),
                OsStr::new("10"),
                OsStr::new("--to"),
                OsStr::new("40"),
            ],
        ),
        ("export", "x.glb", vec![clip.as_os_str()]),
        ("render", "x.png", vec![clip.as_os_str()]),
        ("plot", "x.svg", vec![curves.as_os_str()]),
    ];
    for (command, name, args) in writes {
        for existing in [None, Some(b"old bytes".as_slice())] {
            let target = out_dir.join(name);
            let _ = std::fs::remove_file(&target);
            if let Some(old) = existing {
                std::fs::write(&target, old).unwrap();
            }
            let mut cmd = motionenc();
            cmd.arg(command).args(&args).arg("-o").arg(&target);
            // SAFETY: setrlimit and signal are async-signal-safe; the child only calls them
            // between fork and exec.
            unsafe {
                cmd.pre_exec(|| {
                    let limit = libc::rlimit {
                        rlim_cur: 512,
                        rlim_max: 512,
                    };
                    // Past the limit a write fails (EFBIG) instead of killing the process.
                    libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
            let outcome = cmd.output().expect("runs the binary");
            let what = format!("{command} -o {name}, existing {}", existing.is_some());
            assert_one_error(&outcome, "cannot write");
            match existing {
                None => assert!(!target.exists(), "{what}: partial output"),
                Some(old) => assert_eq!(std::fs::read(&target).unwrap(), old, "{what}"),
            }
            let left = names_in(&out_dir);
            assert!(left.iter().all(|n| !is_temp_name(n)), "{what}: {left:?}");
        }
    }
}

#[test]
fn an_input_is_never_overwritten_however_the_output_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("clip.bvh");
    std::fs::copy(&bundled_bvhs()[0], &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let symlink = dir.path().join("link.bvh");
    std::os::unix::fs::symlink(&input, &symlink).unwrap();
    let hard_link = dir.path().join("hard.bvh");
    std::fs::hard_link(&input, &hard_link).unwrap();
    let outputs = [
        input.clone(),
        sub.join("../clip.bvh"),
        dir.path().join("./clip.bvh"),
        symlink.clone(),
        hard_link,
    ];
    for output in &outputs {
        let outcome = run([
            OsStr::new("resample"),
            input.as_os_str(),
            OsStr::new("-o"),
            output.as_os_str(),
            OsStr::new("--fps"),
            OsStr::new("10"),
        ]);
        assert_one_error(&outcome, "refusing to overwrite the input");
    }
    // The input named through the symlink, the output as the file itself; and a relative
    // output path from another working directory.
    let outcome = run([
        OsStr::new("resample"),
        symlink.as_os_str(),
        OsStr::new("-o"),
        input.as_os_str(),
        OsStr::new("--fps"),
        OsStr::new("10"),
    ]);
    assert_one_error(&outcome, "refusing to overwrite the input");
    let outcome = measured(
        motionenc()
            .current_dir(&sub)
            .args(["resample", "../clip.bvh", "-o", "../sub/../clip.bvh"])
            .args(["--fps", "10"]),
    );
    assert_one_error(&outcome, "refusing to overwrite the input");
    // A batch whose output directory is the folder of its inputs.
    let batch = dir.path().join("batch");
    std::fs::create_dir(&batch).unwrap();
    std::fs::copy(&input, batch.join("clip.bvh")).unwrap();
    let outcome = run([
        OsStr::new("resample"),
        batch.as_os_str(),
        OsStr::new("-o"),
        batch.as_os_str(),
        OsStr::new("--fps"),
        OsStr::new("10"),
    ]);
    assert_ne!(outcome.code, 0);
    assert!(
        outcome.stderr.contains("refusing to overwrite the input"),
        "{}",
        outcome.stderr
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
    assert_eq!(std::fs::read(batch.join("clip.bvh")).unwrap(), before);
    assert!(names_in(dir.path()).iter().all(|n| !is_temp_name(n)));
}

/// Whether this process can write into a directory without write permission (root can).
fn writes_ignore_permissions(dir: &Path) -> bool {
    let probe = dir.join("probe");
    let wrote = std::fs::write(&probe, "x").is_ok();
    let _ = std::fs::remove_file(probe);
    wrote
}

#[test]
fn unusable_output_directories_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let source = &bundled_bvhs()[0];
    let resample_to = |out: &Path| {
        run([
            OsStr::new("resample"),
            source.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--fps"),
            OsStr::new("10"),
        ])
    };
    let missing = dir.path().join("no/such/dir/out.bvh");
    assert_one_error(
        &resample_to(&missing),
        &format!(
            "{}: cannot write: output directory {} does not exist",
            missing.display(),
            missing.parent().unwrap().display()
        ),
    );
    // A path under a regular file: no one, root included, can create it.
    let file = dir.path().join("some_file.bvh");
    std::fs::write(&file, "x").unwrap();
    let under_file = file.join("out.bvh");
    assert_one_error(
        &resample_to(&under_file),
        &format!("output directory {} is not a directory", file.display()),
    );
    // `-o` naming a directory with one input writes into it, keeping the input's name.
    let into = dir.path().join("into");
    std::fs::create_dir(&into).unwrap();
    assert!(resample_to(&into).ok());
    assert!(is_complete_bvh(
        &std::fs::read(into.join(source.file_name().unwrap())).unwrap()
    ));

    // A read-only directory; root writes there regardless of permissions (the kernel skips
    // the check for CAP_DAC_OVERRIDE), so as root this part cannot fail and is skipped; the
    // path under a regular file above is the failure root cannot get round.
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mut perms = std::fs::metadata(&locked).unwrap().permissions();
    perms.set_readonly(true);
    std::fs::set_permissions(&locked, perms).unwrap();
    if writes_ignore_permissions(&locked) {
        eprintln!("read-only directory part skipped: this user (root) writes in any directory");
        return;
    }
    assert_one_error(
        &resample_to(&locked.join("out.bvh")),
        "cannot write: cannot create a file in",
    );
    assert!(names_in(&locked).is_empty());
}

#[test]
fn a_batch_finishes_every_good_file_and_reports_each_bad_one_once() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in");
    std::fs::create_dir_all(inputs.join("deeper")).unwrap();
    let bundled = bundled_bvhs();
    let mut good = Vec::new();
    for i in 0..9 {
        let name = format!("{}good-{i}.bvh", if i % 3 == 0 { "deeper/" } else { "" });
        std::fs::copy(&bundled[i % bundled.len()], inputs.join(&name)).unwrap();
        good.push(name);
    }
    let clip = std::fs::read_to_string(&bundled[0]).unwrap();
    let bad: [(&str, Vec<u8>, &str); 4] = [
        ("empty.bvh", Vec::new(), ":1: empty file"),
        (
            "image.bvh",
            b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec(),
            ":1: not a BVH file: this is a PNG image",
        ),
        (
            "truncated.bvh",
            clip.as_bytes()[..clip.len() * 2 / 3].to_vec(),
            "motion row has",
        ),
        (
            "deeper/curves.bvh",
            b"\x89MCURVE\n\x01\0\0\0".to_vec(),
            ":1: not a BVH file: this is a .mcurve curve file",
        ),
    ];
    for (name, bytes, _) in &bad {
        std::fs::write(inputs.join(name), bytes).unwrap();
    }
    // A file that is not a clip is passed over; a clip named beside the folder is one more.
    std::fs::write(inputs.join("deeper/notes.txt"), "not a clip").unwrap();
    let extra = dir.path().join("extra.bvh");
    std::fs::copy(&bundled[0], &extra).unwrap();
    good.push(String::from("extra.bvh"));
    let out = dir.path().join("out");
    let resample_to = |out: &Path| {
        run([
            OsStr::new("resample"),
            inputs.as_os_str(),
            extra.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--fps"),
            OsStr::new("20"),
        ])
    };
    let outcome = resample_to(&out);
    assert_ne!(
        outcome.code, 0,
        "a failed file makes the exit code non-zero"
    );
    assert!(outcome.code > 0, "{outcome:?}");
    let lines: Vec<&str> = outcome.stderr.lines().collect();
    assert_eq!(lines.len(), bad.len() + 1, "{}", outcome.stderr);
    for (name, _, needle) in &bad {
        let path = inputs.join(name).display().to_string();
        let mine: Vec<&&str> = lines
            .iter()
            .filter(|l| l.starts_with(&format!("error: {path}:")))
            .collect();
        assert_eq!(mine.len(), 1, "{name}: {}", outcome.stderr);
        assert!(mine[0].contains(needle), "{name}: {}", mine[0]);
    }
    assert_eq!(
        lines.last().copied(),
        Some("resampled 10 of 14 files, 4 failed")
    );
    for name in &good {
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert!(is_complete_bvh(&bytes), "{name}");
    }
    for (name, _, _) in &bad {
        assert!(!out.join(name).exists(), "{name}");
    }
    assert!(!out.join("deeper/notes.txt").exists());
    assert!(!outcome.stderr.contains("panicked"));

    // Without the bad files: exit 0 and the same summary line.
    for (name, _, _) in &bad {
        std::fs::remove_file(inputs.join(name)).unwrap();
    }
    let outcome = resample_to(&dir.path().join("out2"));
    assert_eq!(outcome.code, 0, "{outcome:?}");
    assert_eq!(
        outcome.stderr.lines().last(),
        Some("resampled 10 of 10 files, 0 failed")
    );
}

// ---------------------------------------------------------------------------------------
// Deterministic
// ---------------------------------------------------------------------------------------

/// Runs `args` with `RAYON_NUM_THREADS` set to `threads` (unset for `None`), asserting
/// success.
fn run_with_threads(args: &[&OsStr], threads: Option<usize>) {
    let mut cmd = motionenc();
    cmd.args(args);
    match threads {
        Some(n) => cmd.env("RAYON_NUM_THREADS", n.to_string()),
        None => cmd.env_remove("RAYON_NUM_THREADS"),
    };
    let outcome = measured(&mut cmd);
    assert!(outcome.ok(), "{args:?}: {outcome:?}");
}

/// Every file under `dir` with its bytes, sorted by path.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.push((path.strip_prefix(dir).unwrap().to_path_buf(), bytes));
            }
        }
    }
    out.sort();
    out
}

/// Runs `make(out)` (a command writing into the fresh directory `out`) three times: twice
/// with the default thread count and once with one thread; the three trees must be the same
/// bytes. Returns the tree.
fn same_bytes_every_time(
    what: &str,
    make: impl Fn(&Path) -> Vec<std::ffi::OsString>,
) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = tempfile::tempdir().unwrap();
    let mut trees = Vec::new();
    for (i, threads) in [None, Some(1), None].into_iter().enumerate() {
        let out = dir.path().join(format!("run-{i}"));
        std::fs::create_dir(&out).unwrap();
        let args = make(&out);
        let args: Vec<&OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        run_with_threads(&args, threads);
        trees.push(tree(&out));
    }
    assert!(!trees[0].is_empty(), "{what}: nothing written");
    for (i, t) in trees.iter().enumerate().skip(1) {
        let names = |t: &[(PathBuf, Vec<u8>)]| t.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(t), names(&trees[0]), "{what}: run {i}");
        for (a, b) in t.iter().zip(&trees[0]) {
            assert!(a.1 == b.1, "{what}: {} differs in run {i}", a.0.display());
        }
    }
    trees.swap_remove(0)
}

#[test]
fn resampled_bvh_is_byte_identical_across_runs_and_thread_counts() {
    let inputs = bundled_bvhs();
    let tree = same_bytes_every_time("resample batch", |out| {
        let mut args: Vec<std::ffi::OsString> = vec!["resample".into()];
        args.extend(inputs.iter().map(|p| p.clone().into_os_string()));
        args.extend(["-o".into(), out.into(), "--fps".into(), "47".into()]);
        args
    });
    assert_eq!(tree.len(), inputs.len());
    for (name, bytes) in &tree {
        assert!(is_complete_bvh(bytes), "{}", name.display());
    }
}

// ---------------------------------------------------------------------------------------
// Bounded resources
// ---------------------------------------------------------------------------------------

/// Peak memory allowed for reading a small hostile file: the binary's own footprint (a few
/// MiB) with room to spare, far below what any of the claims below would need.
const SMALL_INPUT_LIMIT_KIB: u64 = 48 * 1024;

/// A valid two-joint BVH file with `frames_line` for its `Frames:` line and `rows` rows.
fn bvh_claiming(frames_line: &str, rows: usize) -> String {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Knee\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\n",
    );
    text += frames_line;
    text += "\nFrame Time: 0.04\n";
    for i in 0..rows {
        text += &format!("{i} 90 0 5 0 0 20 0 0\n");
    }
    text
}

/// Runs `info` and the memory-hungriest command on `path`, asserting each fails with one
/// error line containing `needle` within `limit_kib` of memory.
fn assert_refused_within(path: &Path, needle: &str, limit_kib: u64) {
    let out = path.with_extension("out.bvh");
    for args in [
        vec![OsStr::new("info"), path.as_os_str()],
        vec![
            OsStr::new("resample"),
            path.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--fps"),
            OsStr::new("30"),
        ],
    ] {
        let outcome = run(&args);
        assert_one_error(&outcome, needle);
        assert!(
            outcome.max_rss_kib < limit_kib,
            "{args:?}: {} KiB, limit {limit_kib} KiB",
            outcome.max_rss_kib
        );
        eprintln!("{args:?}: peak {} KiB", outcome.max_rss_kib);
    }
    assert!(!out.exists());
}

/// Writes `bytes` as `DIR/NAME.mcurve`, then runs `info` and `decode` on it, asserting each
/// fails with one error line containing `needle` within [`SMALL_INPUT_LIMIT_KIB`] of memory
/// and that `decode` writes nothing.
fn assert_mcurve_refused(dir: &Path, name: &str, bytes: &[u8], needle: &str) {
    let path = dir.join(format!("{name}.mcurve"));
    std::fs::write(&path, bytes).unwrap();
    let out = dir.join(format!("{name}.bvh"));
    for args in [
        vec![OsStr::new("info"), path.as_os_str()],
        vec![
            OsStr::new("decode"),
            path.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
        ],
    ] {
        let outcome = run(&args);
        assert_one_error(&outcome, needle);
        assert!(
            outcome.max_rss_kib < SMALL_INPUT_LIMIT_KIB,
            "{args:?}: {} KiB",
            outcome.max_rss_kib
        );
    }
    assert!(!out.exists(), "{name}: output left behind");
}

#[test]
fn bvh_claims_cost_no_memory() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "frames",
            bvh_claiming("Frames: 18446744073709551615", 3),
            ":22: file ends after 3 motion rows, but `Frames:` declares 18446744073709551615",
        ),
        (
            "frames-overflow",
            bvh_claiming("Frames: 99999999999999999999999", 3),
            ":17: `99999999999999999999999` is not a number",
        ),
        (
            "channels",
            bvh_claiming("Frames: 3", 3).replace("CHANNELS 3", "CHANNELS 4000000000"),
            ":9: CHANNELS declares 4000000000 channels but names 3",
        ),
    ];
    for (name, text, needle) in cases {
        let path = dir.path().join(format!("{name}.bvh"));
        std::fs::write(&path, text).unwrap();
        assert_refused_within(&path, needle, SMALL_INPUT_LIMIT_KIB);
    }
}

#[test]
fn deep_nesting_costs_memory_in_proportion_to_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let depth = 100_000;
    let (open, whole) = nested_bvh(depth);
    // Unclosed: the reader must say so without recursing 100 000 deep.
    let unclosed = dir.path().join("unclosed.bvh");
    std::fs::write(&unclosed, &open).unwrap();
    let size_kib = open.len() as u64 / 1024;
    let limit = SMALL_INPUT_LIMIT_KIB + 32 * size_kib;
    assert_refused_within(&unclosed, "missing `}`: joint `j99999`", limit);
    // Closed, with motion: read and resampled within the same bound.
    let deep = dir.path().join("deep.bvh");
    std::fs::write(&deep, &whole).unwrap();
    let out = dir.path().join("deep-out.bvh");
    let outcome = run([
        OsStr::new("resample"),
        deep.as_os_str(),
        OsStr::new("-o"),
        out.as_os_str(),
        OsStr::new("--fps"),
        OsStr::new("4"),
    ]);
    assert!(outcome.ok(), "{outcome:?}");
    eprintln!(
        "{depth}-deep resample of {size_kib} KiB: peak {} KiB",
        outcome.max_rss_kib
    );
    // Resampling fits curves to 600 000 feature dimensions (6 per joint): measured 290 MB
    // for this 4.7 MB file, proportional to it but a large factor (see docs/reliability.md).
    let fit_limit = SMALL_INPUT_LIMIT_KIB + 80 * size_kib;
    assert!(
        outcome.max_rss_kib < fit_limit,
        "{} KiB",
        outcome.max_rss_kib
    );
    assert!(is_complete_bvh(&std::fs::read(&out).unwrap()));
}

/// `.mcurve` bytes without the checks of `Mcurve::to_bytes` (which refuses what these tests
/// need to write): header with a correct length and checksum, then `payload` (a version-2
/// payload: the kind tag, then the record).
fn mcurve_bytes(payload: &[u8]) -> Vec<u8> {
    use motionenc_core::Mcurve;
    let mut bytes = Mcurve::MAGIC.to_vec();
    bytes.extend_from_slice(&Mcurve::FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&u32::try_from(payload.len()).unwrap().to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

#[test]
fn mcurve_claims_cost_no_memory() {
    use motionenc_core::Mcurve;
    use motionenc_core::Timeline;
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip.bvh");
    std::fs::copy(&bundled_bvhs()[0], &clip).unwrap();
    let real = dir.path().join("real.mcurve");
    let outcome = run([
        OsStr::new("encode"),
        clip.as_os_str(),
        OsStr::new("-o"),
        real.as_os_str(),
        OsStr::new("--encoding"),
        OsStr::new("bezier"),
    ]);
    assert!(outcome.ok(), "{outcome:?}");
    let bytes = std::fs::read(&real).unwrap();
    let file = Mcurve::from_bytes(&bytes).unwrap().into_windows().unwrap();
    // The version-2 payload of a windows file: tag 0 (Windows), then the record.
    let windows_payload = |file: &motionenc_core::WindowFile| {
        let mut payload = vec![0];
        payload.extend(postcard::to_allocvec(file).unwrap());
        payload
    };

    // The header claims a 4 GiB payload.
    let mut huge_length = bytes.clone();
    huge_length[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    // The payload claims 2^62 windows (the window list is the payload's last field; an empty
    // one is the single byte 0, replaced here by the varint of 2^62).
    let mut no_windows = file.clone();
    no_windows.windows.clear();
    let mut payload = windows_payload(&no_windows);
    assert_eq!(payload.pop(), Some(0));
    let mut n = 1u64 << 62;
    while n >= 0x80 {
        payload.push((n as u8) | 0x80);
        n >>= 7;
    }
    payload.push(n as u8);
    let many_windows = mcurve_bytes(&payload);
    // The timeline claims 10^15 frames, and windows 1000 frames long.
    let mut long_timeline = file.clone();
    long_timeline.timeline = Timeline::Uniform {
        start: 0.0,
        step: 1.0 / 30.0,
        len: 1_000_000_000_000_000,
    };
    let long_timeline = mcurve_bytes(&windows_payload(&long_timeline));
    let mut long_windows = file.clone();
    long_windows.window_frames = u32::MAX;
    let long_windows = mcurve_bytes(&windows_payload(&long_windows));

    let cases = [
        ("huge-length", huge_length, "truncated .mcurve file"),
        ("many-windows", many_windows, "malformed .mcurve payload"),
        (
            "long-timeline",
            long_timeline,
            "for 1000000000000000 frames of 30-frame windows",
        ),
        (
            "long-windows",
            long_windows,
            "window of 4294967295 frames (2 to 1024 allowed)",
        ),
    ];
    for (name, bytes, needle) in cases {
        assert_mcurve_refused(dir.path(), name, &bytes, needle);
    }
}

#[test]
fn encoded_and_decoded_files_are_byte_identical_across_runs_and_thread_counts() {
    let inputs = bundled_bvhs();
    let encoded = same_bytes_every_time("encode batch", |out| {
        let mut args: Vec<std::ffi::OsString> = vec!["encode".into()];
        args.extend(inputs.iter().map(|p| p.clone().into_os_string()));
        args.extend(["-o".into(), out.into()]);
        args
    });
    assert_eq!(encoded.len(), inputs.len());
    let dir = tempfile::tempdir().unwrap();
    let curves: Vec<PathBuf> = encoded
        .iter()
        .map(|(name, bytes)| {
            let path = dir.path().join(name);
            std::fs::write(&path, bytes).unwrap();
            path
        })
        .collect();
    let decoded = same_bytes_every_time("decode batch", |out| {
        let mut args: Vec<std::ffi::OsString> = vec!["decode".into()];
        args.extend(curves.iter().map(|p| p.clone().into_os_string()));
        args.extend(["-o".into(), out.into(), "--fps".into(), "60".into()]);
        args
    });
    for (name, bytes) in &decoded {
        assert!(is_complete_bvh(bytes), "{}", name.display());
    }
    let exported = same_bytes_every_time("export", |out| {
        vec![
            "export".into(),
            inputs[0].clone().into_os_string(),
            "-o".into(),
            out.join("clip.glb").into_os_string(),
            "--mesh".into(),
            "sticks".into(),
        ]
    });
    assert_eq!(exported.len(), 1);
}

// ---------------------------------------------------------------------------------------
// Error-bounded track files (the default encoding, .mcurve version 2)
// ---------------------------------------------------------------------------------------

/// A small real track file: the bundled Bandai clip cut to 8 frames, encoded by the binary
/// with the default encoder. Returns its path and bytes.
fn small_track_file(dir: &Path) -> (PathBuf, Vec<u8>) {
    let clip = dir.join("short.bvh");
    long_bandai_clip(&clip, 8);
    let curves = dir.join("short.mcurve");
    let outcome = run([
        OsStr::new("encode"),
        clip.as_os_str(),
        OsStr::new("-o"),
        curves.as_os_str(),
    ]);
    assert!(outcome.ok(), "{outcome:?}");
    let bytes = std::fs::read(&curves).unwrap();
    (curves, bytes)
}

/// What reading `bytes` gives, a panic turned into `Err` with its message; an accepted file
/// must also write back to bytes that read the same, and decode without panicking (at its own
/// frames, or 2 s of them at 16 fps for a long one).
fn read_without_panic(bytes: &[u8]) -> Result<Result<(), motionenc_core::McurveError>, String> {
    use motionenc_core::Mcurve;
    use motionenc_core::Timeline;
    std::panic::catch_unwind(|| {
        let file = Mcurve::from_bytes(bytes)?;
        if let Ok(written) = file.to_bytes() {
            let again = Mcurve::from_bytes(&written).expect("a written file reads back");
            assert_eq!(again.to_bytes().ok(), Some(written));
        }
        let timeline = if file.timeline().len() <= 64 {
            file.timeline().clone()
        } else {
            let (start, end) = file.timeline().span();
            Timeline::at_rate(start, (end - start).min(2.0), 16.0).unwrap()
        };
        if let Ok(sampler) = motionenc_core::Sampler::from_bytes(bytes) {
            let _ = sampler.clip(&timeline);
        }
        Ok(())
    })
    .map_err(|panic| {
        panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}

#[test]
fn every_cut_and_every_flipped_byte_of_a_real_track_file_is_an_error() {
    use motionenc_core::{Mcurve, McurveError};
    let dir = tempfile::tempdir().unwrap();
    let (curves, bytes) = small_track_file(dir.path());
    assert!(
        matches!(Mcurve::from_bytes(&bytes), Ok(Mcurve::Tracks(_))),
        "the default encoding writes tracks"
    );
    assert_eq!(bytes[8..12], Mcurve::FORMAT_VERSION.to_le_bytes());
    eprintln!("{}: {} bytes", curves.display(), bytes.len());

    // As stored: the header and the checksum catch every cut and every flipped byte.
    for len in 0..bytes.len() {
        match Mcurve::from_bytes(&bytes[..len]) {
            Err(McurveError::Empty) => assert_eq!(len, 0),
            Err(McurveError::Truncated { got, .. }) => assert_eq!(got, len as u64),
            other => panic!("{len} bytes: {other:?}"),
        }
    }
    for i in 0..bytes.len() {
        for mask in [0x01, 0x10, 0xff] {
            let mut bad = bytes.clone();
            bad[i] ^= mask;
            // A flipped version may name an older version this crate reads: the payload is
            // then read by that version's rules (the checksum covers only the payload).
            let version = u32::from_le_bytes([bad[8], bad[9], bad[10], bad[11]]);
            let readable = (1..=Mcurve::FORMAT_VERSION).contains(&version);
            let Err(e) = Mcurve::from_bytes(&bad) else {
                assert!(readable, "byte {i} ^ {mask:#04x} reads");
                continue;
            };
            let fitting = match i {
                0..8 => matches!(e, McurveError::NotMcurve { .. }),
                8..12 if readable => true,
                8..12 => matches!(e, McurveError::UnsupportedVersion { .. }),
                12..16 => matches!(
                    e,
                    McurveError::Truncated { .. } | McurveError::TrailingBytes { .. }
                ),
                _ => matches!(e, McurveError::Checksum { .. }),
            };
            assert!(fitting, "byte {i} ^ {mask:#04x}: {e}");
        }
    }

    // Past the checksum (length and CRC-32 recomputed, as the fuzz target does): every cut of
    // the payload is an error, and every flipped bit an error or a file that reads, writes
    // and decodes, never a panic.
    let payload = &bytes[Mcurve::HEADER_LEN..];
    for len in 0..payload.len() {
        let outcome = read_without_panic(&mcurve_bytes(&payload[..len]));
        assert!(
            matches!(outcome, Ok(Err(_))),
            "payload cut to {len} bytes: {outcome:?}"
        );
    }
    let mut rejected = 0;
    for i in 0..payload.len() {
        for bit in 0..8 {
            let mut bad = payload.to_vec();
            bad[i] ^= 1 << bit;
            match read_without_panic(&mcurve_bytes(&bad)) {
                Ok(Err(_)) => rejected += 1,
                Ok(Ok(())) => {}
                Err(panic) => panic!("payload byte {i} bit {bit}: panicked: {panic}"),
            }
        }
    }
    eprintln!(
        "{rejected} of {} flipped payload bits rejected",
        8 * payload.len()
    );

    // The binary: one error line, no output.
    let cases = [
        (
            "cut",
            bytes[..bytes.len() - 1].to_vec(),
            "truncated .mcurve file",
        ),
        (
            "flipped",
            {
                let mut bad = bytes.clone();
                bad[bytes.len() / 2] ^= 0x10;
                bad
            },
            "checksum",
        ),
    ];
    for (name, bad, needle) in cases {
        assert_mcurve_refused(dir.path(), name, &bad, needle);
    }
}

/// A track file whose timeline claims `frames` frames: the payload of `bytes` (a real track
/// file) with its timeline replaced.
fn track_file_claiming(bytes: &[u8], frames: usize) -> Vec<u8> {
    use motionenc_core::Mcurve;
    use motionenc_core::Timeline;
    // Payload: tag 1 (Tracks), the deflated skeleton (bytes), the timeline, the bits.
    let payload = &bytes[Mcurve::HEADER_LEN..];
    assert_eq!(payload[0], 1, "a track file");
    let (skeleton, rest): (Vec<u8>, &[u8]) = postcard::take_from_bytes(&payload[1..]).unwrap();
    let (timeline, bits): (Timeline, &[u8]) = postcard::take_from_bytes(rest).unwrap();
    let long = Timeline::Uniform {
        start: timeline.time(0),
        step: timeline.nominal_step(),
        len: frames,
    };
    let mut claimed = vec![1];
    claimed.extend(postcard::to_allocvec(&skeleton).unwrap());
    claimed.extend(postcard::to_allocvec(&long).unwrap());
    claimed.extend_from_slice(bits);
    mcurve_bytes(&claimed)
}

/// A one-joint track file whose rotation is stored as one sample per frame: the shape whose
/// size follows the timeline. The encoder stores a zigzag of four frames so (no spline of
/// fewer control points keeps its bound, and the frames' own values are the cheaper basis).
fn per_frame_track_file() -> Vec<u8> {
    use motionenc_core::encode::{encode, EncodeSpec};
    use motionenc_core::TrackKind;
    use motionenc_core::{Channel, Clip, Joint, Mcurve, Skeleton, Timeline};
    let hips = Joint {
        name: "Hips".into(),
        parent: None,
        offset: glam::DVec3::ZERO,
        channels: vec![Channel::Zrotation],
        end_site: Some(glam::DVec3::Y),
    };
    let zigzag = [0.0f64, 40.0, 0.0, 40.0]
        .map(|deg| glam::DQuat::from_rotation_z(deg.to_radians()))
        .to_vec();
    let clip = Clip::new(
        Skeleton::new(vec![hips]).unwrap(),
        Timeline::uniform(0.0, 1.0 / 30.0, 4).unwrap(),
        zigzag,
        vec![glam::DVec3::ZERO; 4],
    )
    .unwrap();
    let bytes = encode(&clip, &EncodeSpec::default()).unwrap().bytes;
    let Ok(Mcurve::Tracks(file)) = Mcurve::from_bytes(&bytes) else {
        panic!("the default encoding writes tracks");
    };
    let kinds: Vec<_> = file.track_kinds().collect();
    // Four frames of three rotation channels, one control point per frame: a timeline that
    // claims more frames claims more control points than the bits hold (a spline's would not).
    assert_eq!(
        kinds,
        [[TrackKind::Animated { control_values: 12 }, TrackKind::Rest]]
    );
    assert!(Mcurve::from_bytes(&track_file_claiming(&bytes, 100)).is_err());
    bytes
}

#[test]
fn track_file_claims_cost_no_memory() {
    let dir = tempfile::tempdir().unwrap();
    let (_, real) = small_track_file(dir.path());
    let per_frame = per_frame_track_file();
    let cases = [
        (
            "real-long",
            track_file_claiming(&real, 1_000_000_000_000_000),
        ),
        (
            "per-frame-long",
            track_file_claiming(&per_frame, 1_000_000_000_000_000),
        ),
        ("per-frame-2^40", track_file_claiming(&per_frame, 1 << 40)),
    ];
    for (name, bytes) in cases {
        assert_mcurve_refused(dir.path(), name, &bytes, &format!("{name}.mcurve"));
    }
}
