//! Where the tests find real motion data.
//!
//! - `examples/data/`: the few clips bundled with the project (always present).
//! - `../shared/data/fixtures/`: BVH files of several exporters (present beside a checkout on
//!   the team's machines and in CI).
//! - the Bandai-Namco dataset 2 and the 110-clip subset of dataset 1: unpacked from
//!   `../shared/data/*.tar.xz` into the ignored `data/` folder of the workspace on first use,
//!   so `cargo test` on a fresh clone needs no setup step.
//!
//! Tests call these and skip (with a message) only when `../shared` itself is absent; with
//! `MOTIONENC_REQUIRE_DATA=1` (CI sets it) a missing folder or archive fails instead, naming
//! it, so a run that lost its data cannot pass.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const BANDAI: &str = "Bandai-Namco-Research-Motiondataset-2";
const BANDAI1: &str = "Bandai-Namco-Research-Motiondataset-1-train";

/// The workspace root (the folder holding the top-level `Cargo.toml`).
#[must_use]
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root exists")
}

/// The variable that turns every skip for want of data into a failure.
pub const REQUIRE_DATA: &str = "MOTIONENC_REQUIRE_DATA";

/// Whether `MOTIONENC_REQUIRE_DATA=1`: missing data fails the test instead of skipping it.
#[must_use]
pub fn data_required() -> bool {
    std::env::var_os(REQUIRE_DATA).is_some_and(|v| v == "1")
}

/// `None`, or with [`data_required`] a panic naming `what` is missing.
fn missing<T>(what: &str) -> Option<T> {
    assert!(!data_required(), "{REQUIRE_DATA}=1 and {what} is missing");
    None
}

/// The read-only `shared/` folder beside the checkout, if there is one (or the folder the
/// `MOTIONENC_SHARED` variable names, for checkouts that do not sit beside it, like worktrees).
///
/// # Panics
/// Without the folder when [`data_required`].
#[must_use]
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("MOTIONENC_SHARED")
        .map_or_else(|| workspace_root().join("../shared"), PathBuf::from);
    if dir.is_dir() {
        Some(dir)
    } else {
        missing(&format!("the shared data folder {}", dir.display()))
    }
}

/// The clips bundled in `examples/data/`.
#[must_use]
pub fn bundled_bvhs() -> Vec<PathBuf> {
    bvh_files(&workspace_root().join("examples/data"))
}

/// Every BVH file under `shared/data/fixtures`, sorted; `None` without `shared/`.
#[must_use]
pub fn fixture_bvhs() -> Option<Vec<PathBuf>> {
    let dir = shared_dir()?.join("data/fixtures");
    Some(bvh_files(&dir))
}

/// The folder of Bandai-Namco dataset-2 BVH clips, unpacking the archive first if needed;
/// `None` without `shared/`.
///
/// # Panics
/// If the archive exists but cannot be unpacked (a broken machine, not a skipped test).
#[must_use]
pub fn bandai_dir() -> Option<PathBuf> {
    unpacked(BANDAI)
}

/// The folder of the Bandai-Namco dataset-1 subset's BVH clips (its `SUBSET.md` says which),
/// unpacking the archive first if needed; `None` without `shared/`.
///
/// # Panics
/// If the archive exists but cannot be unpacked.
#[must_use]
pub fn bandai1_dir() -> Option<PathBuf> {
    unpacked(BANDAI1)
}

/// The `data/` folder of the set `name`, unpacked from `shared/data/<name>.tar.xz` once.
fn unpacked(name: &str) -> Option<PathBuf> {
    let root = workspace_root().join("data");
    let clips = root.join(name).join("data");
    if clips.is_dir() {
        return Some(clips);
    }
    let archive = shared_dir()?.join(format!("data/{name}.tar.xz"));
    if !archive.is_file() {
        return missing(&archive.display().to_string());
    }
    fs::create_dir_all(&root).expect("create data/");
    // Serialise concurrent test binaries: the first unpacks, the others wait on the lock.
    let lock = fs::File::create(root.join(".unpack.lock")).expect("create lock file");
    lock.lock().expect("lock data/");
    if !clips.is_dir() {
        let staging = root.join(format!(".{name}.partial"));
        let _ = fs::remove_dir_all(&staging);
        fs::create_dir_all(&staging).expect("create staging folder");
        let status = Command::new("sh")
            .arg("-c")
            .arg(r#"xz -dc "$1" | tar -x -C "$2""#)
            .arg("sh")
            .arg(&archive)
            .arg(&staging)
            .status()
            .expect("run xz and tar");
        assert!(status.success(), "unpacking {} failed", archive.display());
        fs::rename(staging.join(name), root.join(name)).expect("move unpacked set");
        let _ = fs::remove_dir_all(&staging);
    }
    Some(clips)
}

/// `n` Bandai clips spread evenly over the sorted set (all motions and styles), or `None`
/// without `shared/`.
#[must_use]
pub fn bandai_sample(n: usize) -> Option<Vec<PathBuf>> {
    let all = bvh_files(&bandai_dir()?);
    if all.is_empty() || n == 0 {
        return Some(Vec::new());
    }
    let step = (all.len() / n).max(1);
    Some(all.into_iter().step_by(step).take(n).collect())
}

/// One clip as a real exporter wrote it: Blender 3.4.1's glTF and FBX exports of a BVH clip
/// (`shared/data/dcc/`, whose README says how they were made), with the BVH they came from.
#[derive(Clone, Debug)]
pub struct DccClip {
    /// The pair's name (`m21-walk`).
    pub name: String,
    /// Blender's binary glTF.
    pub glb: PathBuf,
    /// Blender's binary FBX 7.4.
    pub fbx: PathBuf,
    /// The source BVH clip.
    pub bvh: PathBuf,
}

/// The clips of `shared/data/dcc/`, in name order (unpacking the Bandai set for the sources of
/// its three); `None` without `shared/`.
///
/// # Panics
/// If `shared/data/dcc` lacks a file its README lists.
#[must_use]
pub fn dcc_clips() -> Option<Vec<DccClip>> {
    let shared = shared_dir()?;
    let fixtures = shared.join("data/fixtures");
    let bandai = bandai_dir()?;
    let sources = [
        (
            "bandai-dataset-2_run_active_049",
            bandai.join("dataset-2_run_active_049.bvh"),
        ),
        (
            "bandai-dataset-2_walk_normal_004",
            bandai.join("dataset-2_walk_normal_004.bvh"),
        ),
        (
            "bandai-dataset-2_wave-left-hand_elderly_023",
            bandai.join("dataset-2_wave-left-hand_elderly_023.bvh"),
        ),
        (
            "bvhtoolbox-mocapbank",
            fixtures.join("bvhtoolbox-tests/test_mocapbank.bvh"),
        ),
        (
            "cmu-131_01",
            fixtures.join("cmu131-bvh11/resources/131_01.bvh"),
        ),
        (
            "m21-dance",
            fixtures.join("m21-zzzark/m21_data/content/dance.bvh"),
        ),
        (
            "m21-walk",
            fixtures.join("m21-zzzark/m21_data/content/walk.bvh"),
        ),
        (
            "pymo-AV_8Walk_Meredith",
            fixtures.join("pymo/demos/data/AV_8Walk_Meredith_HVHA_Rep1.bvh"),
        ),
    ];
    let dcc = shared.join("data/dcc");
    let clips: Vec<DccClip> = sources
        .into_iter()
        .map(|(name, bvh)| DccClip {
            name: name.to_string(),
            glb: dcc.join(format!("{name}.glb")),
            fbx: dcc.join(format!("{name}.fbx")),
            bvh,
        })
        .collect();
    for clip in &clips {
        for file in [&clip.glb, &clip.fbx, &clip.bvh] {
            assert!(file.is_file(), "{} is missing", file.display());
        }
    }
    Some(clips)
}

/// Prints why a test is skipped; returns the value so tests can write
/// `let Some(dir) = skip_unless(bandai_dir(), "Bandai set") else { return };`.
///
/// # Panics
/// When `value` is `None` and [`data_required`]: the test fails, naming `what`.
pub fn skip_unless<T>(value: Option<T>, what: &str) -> Option<T> {
    if value.is_none() {
        missing::<()>(what);
        eprintln!("skipped: {what} not available (no ../shared beside the checkout)");
    }
    value
}

fn bvh_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
            {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_real_data() {
        let Some(fixtures) = skip_unless(fixture_bvhs(), "fixtures") else {
            return;
        };
        assert!(fixtures.len() >= 20, "{} fixtures", fixtures.len());
        let sample = bandai_sample(10).expect("shared/ is present");
        assert_eq!(sample.len(), 10);
        assert!(sample.iter().all(|p| p.is_file()));
    }
}
