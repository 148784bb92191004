//! Where a command's results go, shared by every command that writes files.
//!
//! - [`write_file`]: writes to a temporary file beside the target and renames it into place,
//!   so a failed run leaves no partial output; refuses to overwrite an input.
//! - [`plan`] and [`run`]: one input to one output, or several inputs (files, or directories
//!   searched for the right extension) into an output directory, processed in parallel with a
//!   progress bar. In a batch a bad file is reported on its own `error:` line and the others
//!   still finish; a summary line counts both, and the exit code says whether any failed.

use std::collections::HashSet;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::files::has_extension;
use crate::report::{error_line, AlreadyReported};

/// Writes a file at `path` through `write`, atomically: the bytes go to a temporary file in
/// the same directory, which is renamed over `path` only once complete. Refuses to write to
/// any of `inputs` (compared as canonical paths).
pub fn write_file(
    path: &Path,
    inputs: &[PathBuf],
    write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    check_not_an_input(path, inputs)?;
    let dir = parent_dir(path);
    if !dir.is_dir() {
        let what = if dir.exists() {
            "is not a directory"
        } else {
            "does not exist"
        };
        bail!(
            "{}: cannot write: output directory {} {what}",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        bail!("{}: cannot write: it is a directory", path.display());
    }
    let mut tmp = tempfile::Builder::new()
        .prefix(TEMP_PREFIX)
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)
        .with_context(|| {
            format!(
                "{}: cannot write: cannot create a file in {}",
                path.display(),
                dir.display()
            )
        })?;
    let mut buffered = std::io::BufWriter::new(tmp.as_file_mut());
    write(&mut buffered).with_context(|| format!("{}: cannot write", path.display()))?;
    buffered
        .flush()
        .with_context(|| format!("{}: cannot write", path.display()))?;
    drop(buffered);
    #[cfg(unix)]
    {
        // Temporary files are private (0600); results are ordinary files.
        use std::os::unix::fs::PermissionsExt;
        let _ = tmp
            .as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644));
    }
    tmp.persist(path)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(())
}

/// Names of the temporary files [`write_file`] writes beside its target: hidden, and ending
/// in neither an input nor an output extension, so a batch never picks one up. A process
/// killed mid-write (SIGKILL, power loss) leaves its temporary file behind; it is harmless
/// (the target is untouched, and each run picks a fresh random name) and safe to delete.
pub const TEMP_PREFIX: &str = ".motionenc-";
/// See [`TEMP_PREFIX`].
pub const TEMP_SUFFIX: &str = ".tmp";

/// The directory a file path lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `path` made absolute with symlinks resolved, also when the file does not exist yet (its
/// directory is resolved instead).
fn canonical(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    match (parent_dir(path).canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Fails when `output` is one of `inputs`: the same path however spelled (`..`, symlinks)
/// or, on Unix, the same file under another name (a hard link).
pub fn check_not_an_input(output: &Path, inputs: &[PathBuf]) -> anyhow::Result<()> {
    let out = canonical(output);
    let out_id = file_id(output);
    if let Some(input) = inputs
        .iter()
        .find(|i| canonical(i) == out || out_id.is_some() && file_id(i) == out_id)
    {
        bail!(
            "{}: refusing to overwrite the input {} (choose another -o)",
            output.display(),
            input.display()
        );
    }
    Ok(())
}

/// The device and inode of an existing file, which name it whatever the path.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

/// One input file and the file its result goes to.
#[derive(Clone, Debug)]
pub struct Job {
    pub input: PathBuf,
    pub output: PathBuf,
}

/// What a command was asked to do: one file, or a batch into a directory.
#[derive(Debug)]
pub struct Plan {
    pub jobs: Vec<Job>,
    /// Every input file, which no output may overwrite.
    pub inputs: Vec<PathBuf>,
    /// Whether this is a batch (several inputs or a directory): then each failure is reported
    /// on its own line and the rest still run.
    pub batch: bool,
}

/// Maps `inputs` (files, or directories searched recursively for files with one of the
/// extensions `input_exts`) to
/// outputs. One input file with an `output` that is not a directory writes `output`; otherwise
/// `output` is a directory (created if missing) and each result keeps its input's path
/// relative to the directory given, with the extension `output_ext`.
pub fn plan(
    inputs: &[PathBuf],
    output: &Path,
    input_exts: &[&str],
    output_ext: &str,
) -> anyhow::Result<Plan> {
    let input_ext = input_exts.join(", .");
    if inputs.is_empty() {
        bail!("no input files given");
    }
    let mut given = HashSet::new();
    for input in inputs {
        if !input.exists() {
            bail!("{}: no such file or directory", input.display());
        }
        if !given.insert(canonical(input)) {
            bail!("{}: given twice", input.display());
        }
    }
    let single = inputs.len() == 1 && !inputs[0].is_dir();
    if single && !output.is_dir() {
        return Ok(Plan {
            jobs: vec![Job {
                input: inputs[0].clone(),
                output: output.to_path_buf(),
            }],
            inputs: inputs.to_vec(),
            batch: false,
        });
    }
    let mut jobs = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let files = files_with_extension(input, input_exts)?;
            if files.is_empty() && inputs.len() == 1 {
                bail!(
                    "{}: no .{input_ext} files in this directory",
                    input.display()
                );
            }
            for file in files {
                let relative = file.strip_prefix(input).unwrap_or(&file).to_path_buf();
                let output = output.join(relative).with_extension(output_ext);
                jobs.push(Job {
                    input: file,
                    output,
                });
            }
        } else {
            let name = input.file_name().map(PathBuf::from).unwrap_or_default();
            jobs.push(Job {
                input: input.clone(),
                output: output.join(name).with_extension(output_ext),
            });
        }
    }
    if jobs.is_empty() {
        bail!("no .{input_ext} files in the inputs given");
    }
    if output.exists() && !output.is_dir() {
        bail!(
            "{}: with several inputs or a directory, -o must be a directory, and this is a file",
            output.display()
        );
    }
    if !output.exists() && has_extension(output, output_ext) {
        bail!(
            "{}: with several inputs or a directory, -o must be a directory, not a .{output_ext} file name",
            output.display()
        );
    }
    let mut seen = HashSet::new();
    for job in &jobs {
        if !seen.insert(canonical(&job.output)) {
            bail!(
                "{}: two inputs would both write {} (rename one of them)",
                job.input.display(),
                job.output.display()
            );
        }
    }
    // Directories are made only once the whole plan is known to be good.
    for job in &jobs {
        let dir = parent_dir(&job.output);
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create this output directory", dir.display()))?;
    }
    Ok(Plan {
        inputs: jobs.iter().map(|j| j.input.clone()).collect(),
        jobs,
        batch: true,
    })
}

/// Every file under `dir` whose extension is one of `exts` (any case), sorted.
fn files_with_extension(dir: &Path, exts: &[&str]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries =
            std::fs::read_dir(&d).with_context(|| format!("cannot list {}", d.display()))?;
        for entry in entries {
            let path = entry
                .with_context(|| format!("cannot list {}", d.display()))?
                .path();
            if path.is_dir() {
                stack.push(path);
            } else if exts.iter().any(|ext| has_extension(&path, ext)) {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Runs `work` on every job of `plan`. A single job's error is returned as it is; in a batch
/// the jobs run in parallel behind a progress bar (hidden when stderr is not a terminal),
/// each failure prints one `error: <file>: ...` line, and a summary line follows.
pub fn run(
    plan: &Plan,
    verb: &str,
    work: impl Fn(&Job, &[PathBuf]) -> anyhow::Result<()> + Sync,
) -> anyhow::Result<()> {
    if !plan.batch {
        return work(&plan.jobs[0], &plan.inputs);
    }
    let bar = ProgressBar::with_draw_target(
        Some(plan.jobs.len() as u64),
        if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} {wide_msg}") {
        bar.set_style(style);
    }
    let failed = AtomicUsize::new(0);
    plan.jobs.par_iter().for_each(|job| {
        if let Err(e) = work(job, &plan.inputs) {
            failed.fetch_add(1, Ordering::Relaxed);
            let mut line = error_line(&e);
            let input = job.input.display().to_string();
            if !line.contains(&input) {
                line = format!("{input}: {line}");
            }
            bar.suspend(|| eprintln!("error: {line}"));
        }
        bar.set_message(job.input.display().to_string());
        bar.inc(1);
    });
    bar.finish_and_clear();
    let failed = failed.into_inner();
    let total = plan.jobs.len();
    eprintln!(
        "{verb} {} of {total} files, {failed} failed",
        total - failed
    );
    if failed > 0 {
        return Err(AlreadyReported.into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(path: &Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, "x").unwrap();
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_write_leaves_nothing_and_a_good_one_replaces_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.bvh");
        let err = write_file(&target, &[], |w| {
            w.write_all(b"partial")?;
            bail!("stopped halfway")
        })
        .unwrap_err();
        assert!(format!("{err:#}").contains("stopped halfway"), "{err:#}");
        assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
        write_file(&target, &[], |w| Ok(w.write_all(b"whole")?)).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        assert_eq!(names(dir.path()), ["out.bvh"]);
    }

    #[test]
    fn refuses_an_input_however_it_is_spelled() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("a.bvh");
        touch(&input);
        let spelled = dir.path().join(".").join("a.bvh");
        let err = write_file(&spelled, std::slice::from_ref(&input), |_| Ok(())).unwrap_err();
        assert!(err.to_string().contains("refusing to overwrite"), "{err}");
        assert_eq!(std::fs::read(&input).unwrap(), b"x");
    }

    #[test]
    fn plans_single_files_and_directory_batches() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("src");
        touch(&src.join("a.bvh"));
        touch(&src.join("deep/b.BVH"));
        touch(&src.join("deep/notes.txt"));
        let one = plan(
            &[src.join("a.bvh")],
            &dir.path().join("o.bvh"),
            &["bvh"],
            "bvh",
        )
        .unwrap();
        assert!(!one.batch);
        assert_eq!(one.jobs[0].output, dir.path().join("o.bvh"));

        let out = dir.path().join("out");
        let batch = plan(std::slice::from_ref(&src), &out, &["bvh"], "mcurve").unwrap();
        assert!(batch.batch);
        let outputs: Vec<&Path> = batch.jobs.iter().map(|j| j.output.as_path()).collect();
        assert_eq!(
            outputs,
            [out.join("a.mcurve").as_path(), &out.join("deep/b.mcurve")]
        );
        assert!(out.join("deep").is_dir());

        // Two inputs of the same name would write the same output.
        touch(&src.join("deep/a.bvh"));
        let err = plan(
            &[src.join("a.bvh"), src.join("deep/a.bvh")],
            &out,
            &["bvh"],
            "bvh",
        )
        .unwrap_err();
        assert!(err.to_string().contains("would both write"), "{err}");
        let err = plan(&[src.join("nope.bvh")], &out, &["bvh"], "bvh").unwrap_err();
        assert!(err.to_string().contains("no such file"), "{err}");
    }
}
