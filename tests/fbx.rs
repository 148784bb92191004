//! End-to-end tests of FBX input on files a real exporter wrote: Blender 3.4.1's FBX exports
//! of eight shared clips (`../shared/data/dcc/`, its README says how they were made). Each is
//! checked against an independent reader of the same file, three.js's FBXLoader (run by Node
//! from `tests/js`, pinned in its `package.json`; install with `npm ci` in that folder), and
//! against the forward kinematics of the BVH it was made from, at every frame; then through
//! the binary: `encode` and `compare` against the FBX itself, and bad files.
//!
//! Without `node` or the installed packages the three.js test FAILS saying so; without
//! `../shared` the tests on its files say they are skipped.

use std::path::{Path, PathBuf};

use glam::DVec3;
use motionenc_core::formats::{self, bvh, ReadOptions};
use motionenc_core::Clip;
use motionenc_testdata as testdata;

mod common;
use common::js::{self, js_dir};
use common::{assert_one_error, example, json, motionenc, names_in, succeed};

/// The FBX files of `../shared/data/dcc`, sorted; `None` without `../shared`.
fn dcc_files() -> Option<Vec<PathBuf>> {
    let dir = testdata::shared_dir()?.join("data/dcc");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fbx"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 8, "the dcc README lists eight clips");
    Some(files)
}

/// The BVH clip an export of `../shared/data/dcc` was made from (the README's table).
fn source_bvh(export: &Path) -> PathBuf {
    let stem = export.file_stem().unwrap().to_str().unwrap();
    let fixtures = testdata::shared_dir().unwrap().join("data/fixtures");
    match stem {
        "cmu-131_01" => fixtures.join("cmu131-bvh11/resources/131_01.bvh"),
        "m21-walk" => fixtures.join("m21-zzzark/m21_data/content/walk.bvh"),
        "m21-dance" => fixtures.join("m21-zzzark/m21_data/content/dance.bvh"),
        "pymo-AV_8Walk_Meredith" => {
            fixtures.join("pymo/demos/data/AV_8Walk_Meredith_HVHA_Rep1.bvh")
        }
        "bvhtoolbox-mocapbank" => fixtures.join("bvhtoolbox-tests/test_mocapbank.bvh"),
        bandai if bandai.starts_with("bandai-") => testdata::bandai_dir()
            .expect("the Bandai set beside the dcc files")
            .join(format!("{}.bvh", &bandai["bandai-".len()..])),
        other => panic!("no source clip known for {other}"),
    }
}

fn read(path: &Path) -> Clip {
    formats::read_clip(path, &ReadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .clip
}

/// How three.js's FBXLoader names an object (`PropertyBinding.sanitizeNodeName`).
fn three_name(name: &str) -> String {
    name.chars()
        .filter(|c| !"[].:/".contains(*c))
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect()
}

/// World positions three.js gives the joints of `clip` (matched by name) in `fbx` at the
/// times of `clip`'s frames.
fn three_positions(fbx: &Path, clip: &Clip) -> Vec<Vec<DVec3>> {
    let names: Vec<String> = clip
        .skeleton()
        .joints()
        .iter()
        .map(|j| three_name(&j.name))
        .collect();
    js::positions_of(
        "fbx_world_positions.mjs",
        fbx,
        &clip.timeline().times(),
        &names,
    )
}

/// How far a clip may be from three.js: 0.001 file units, plus the single-precision noise of
/// the scale keys Blender writes (0.9999998 to 1.0000002 on every bone, every frame), which
/// three.js applies and a clip, which has no scale, folds into one constant factor (see
/// `formats::nodes`): 1e-6 of the largest coordinate. (ufbx's local transforms composed as
/// matrices, scale and all, agree with three.js to 3e-8 units on these files; the clips differ
/// from it by at most 4.5e-7 of their largest coordinate.)
fn three_tolerance(clip: &Clip) -> f64 {
    let largest = clip
        .world_positions()
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    0.001 + 1e-6 * largest
}

#[test]
fn every_blender_fbx_reads_where_three_js_plays_it_at_every_frame() {
    let Some(files) = testdata::skip_unless(dcc_files(), "dcc exports") else {
        return;
    };
    js_dir();
    for fbx in &files {
        let clip = read(fbx);
        let three = three_positions(fbx, &clip);
        assert_eq!(three.len(), clip.frames());
        let tolerance = three_tolerance(&clip);
        let mut worst: (f64, usize, usize) = (0.0, 0, 0);
        for (f, theirs) in three.iter().enumerate() {
            let ours = clip
                .skeleton()
                .world_positions(clip.rotations(f), clip.translations(f));
            for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
                let d = a.distance(*b);
                if d > worst.0 {
                    worst = (d, f, k);
                }
            }
        }
        let (d, f, k) = worst;
        eprintln!(
            "{}: {} frames, {} joints, largest difference from three.js {d:.2e} units (frame {f}, `{}`; allowed {tolerance:.2e})",
            fbx.display(),
            clip.frames(),
            clip.skeleton().len(),
            clip.skeleton().joints()[k].name
        );
        assert!(
            d <= tolerance,
            "{}: frame {f}, joint `{}` is {d} units from three.js's (allowed {tolerance})",
            fbx.display(),
            clip.skeleton().joints()[k].name
        );
    }
}

/// The exports that are themselves further from their BVH than the dcc README's 0.0005 BVH
/// units somewhere, and how far (in BVH units): Blender's FBX of the Bandai run puts the left
/// foot and toes 0.0031 from the BVH's at frame 3 (three.js reads the same file 0.0031 away
/// there too).
const FILE_ITSELF_OFF: [(&str, f64); 1] = [("bandai-dataset-2_run_active_049", 0.0035)];

#[test]
fn every_blender_fbx_reads_where_its_bvh_is_times_100_at_every_frame() {
    let Some(files) = testdata::skip_unless(dcc_files(), "dcc exports") else {
        return;
    };
    for fbx in &files {
        let clip = read(fbx);
        let source = bvh::read(source_bvh(fbx)).unwrap();
        // BVH frame f is the FBX's frame f, at (f + 1) / fps.
        assert_eq!(clip.frames(), source.frames(), "{}", fbx.display());
        let fps = clip.timeline().fps().expect("a frame rate");
        let bvh_fps = source.timeline().fps().unwrap();
        assert!((fps / bvh_fps - 1.0).abs() < 1e-4, "{fps} vs {bvh_fps}");
        assert!((clip.timeline().time(0) - 1.0 / fps).abs() < 1e-6);
        let order: Vec<usize> = clip
            .skeleton()
            .joints()
            .iter()
            .map(|j| source.skeleton().find(&j.name).expect("the BVH's joint"))
            .collect();
        let mut worst: (f64, usize, usize) = (0.0, 0, 0);
        for f in 0..clip.frames() {
            let ours = clip
                .skeleton()
                .world_positions(clip.rotations(f), clip.translations(f));
            let theirs = source
                .skeleton()
                .world_positions(source.rotations(f), source.translations(f));
            for (k, a) in ours.iter().enumerate() {
                let d = a.distance(theirs[order[k]] * 100.0);
                if d > worst.0 {
                    worst = (d, f, k);
                }
            }
        }
        let (d, f, k) = worst;
        eprintln!(
            "{}: largest difference from 100 x the BVH's FK {d:.2e} units = {:.2e} BVH units (frame {f}, `{}`)",
            fbx.display(),
            d / 100.0,
            clip.skeleton().joints()[k].name
        );
        let stem = fbx.file_stem().unwrap().to_str().unwrap();
        let allowed = FILE_ITSELF_OFF
            .iter()
            .find(|(name, _)| *name == stem)
            .map_or(0.0005, |(_, off)| *off);
        assert!(
            d <= allowed * 100.0,
            "{}: frame {f}, joint `{}` is {d} units from the BVH's (times 100)",
            fbx.display(),
            clip.skeleton().joints()[k].name
        );
    }
}

#[test]
fn encoding_an_fbx_stays_within_the_bound_compare_measures_against_it() {
    let Some(files) = testdata::skip_unless(dcc_files(), "dcc exports") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    for fbx in &files {
        let curves = tmp
            .path()
            .join(fbx.with_extension("mcurve").file_name().unwrap());
        let encoded = json([
            "encode".as_ref(),
            fbx.as_os_str(),
            "-o".as_ref(),
            curves.as_os_str(),
            "--json".as_ref(),
        ]);
        let compared = json([
            "compare".as_ref(),
            fbx.as_os_str(),
            curves.as_os_str(),
            "--json".as_ref(),
        ]);
        let max = compared["max_shell_error_cm"].as_f64().unwrap();
        eprintln!(
            "{}: {} bytes, compare: {max:.4} cm (encode said {})",
            fbx.display(),
            encoded["encoded_bytes"],
            encoded["max_shell_error_cm"]
        );
        assert!(max <= 1.0, "{}: {max} cm", fbx.display());
        assert_eq!(compared["frames"].as_u64(), Some(read(fbx).frames() as u64));
    }
}

#[test]
fn info_lists_the_stack_and_animation_picks_it() {
    let fbx = example("m21-walk.fbx");
    let info = json(["info".as_ref(), fbx.as_os_str(), "--json".as_ref()]);
    assert_eq!(info["frames"], 162);
    assert_eq!(info["joints"].as_array().unwrap().len(), 21);
    for pick in ["Scene", "0"] {
        let out = succeed(
            motionenc()
                .arg("info")
                .arg(&fbx)
                .args(["--animation", pick]),
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains("frames:     162"));
    }
    let out = motionenc()
        .arg("info")
        .arg(&fbx)
        .args(["--animation", "run"])
        .output()
        .unwrap();
    assert_one_error(&out, "no animation `run`: the file has 1: `Scene`");
}

#[test]
fn bad_fbx_files_are_one_error_line_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read(example("m21-walk.fbx")).unwrap();
    let mut garbage = vec![0u8; 2000];
    fastrand_fill(&mut garbage);
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x10\x08\x02\0\0\0".to_vec();
    let cases: [(&str, Vec<u8>, &str); 4] = [
        (
            "truncated.fbx",
            good[..good.len() / 2].to_vec(),
            "truncated FBX file",
        ),
        (
            "garbage.fbx",
            garbage,
            "not an FBX file (neither binary FBX nor FBX text)",
        ),
        ("empty.fbx", Vec::new(), "empty file (not an FBX file)"),
        ("image.fbx", png, "not an FBX file: this is a PNG image"),
    ];
    let out_dir = tmp.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    for (name, bytes, message) in cases {
        let input = tmp.path().join(name);
        std::fs::write(&input, bytes).unwrap();
        for command in ["info", "encode"] {
            let mut cmd = motionenc();
            cmd.arg(command).arg(&input);
            if command == "encode" {
                cmd.arg("-o").arg(out_dir.join("x.mcurve"));
            }
            let out = cmd.output().unwrap();
            assert_one_error(&out, &format!("{}: {message}", input.display()));
        }
    }
    assert!(names_in(&out_dir).is_empty(), "{:?}", names_in(&out_dir));
}

/// Bytes of no kind, the same on every run.
fn fastrand_fill(bytes: &mut [u8]) {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    for b in bytes {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        *b = (state >> 24) as u8;
    }
}
