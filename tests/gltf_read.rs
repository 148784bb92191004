//! Reading glTF files that real tools wrote, checked against an independent reader of the
//! same file (three.js's GLTFLoader, with its meshopt decoder, run by Node from `tests/js`)
//! and against the BVH clip they were made from; and writing clips back onto a character.
//!
//! The files: Blender 3.4.1's exports of eight shared clips (`../shared/data/dcc/`, see its
//! README), gltfpack's `-cc` and `-c` output of those (meshopt compression, quantized keys,
//! resampled to 30 Hz), and our own exports.

use std::path::{Path, PathBuf};

use motionenc_core::formats::{bvh, read_clip, ReadOptions};
use motionenc_core::Clip;
use motionenc_testdata as testdata;
use serde_json::Value;

mod common;
use common::js::{gltfpack, js_dir, node, three_positions};
use common::{motionenc, stderr, succeed};

fn read(path: &Path) -> Clip {
    read_clip(path, &ReadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .clip
}

/// The largest distance between our reader's joint world positions of `glb` and three.js's,
/// at every frame of the clip we read.
fn worst_against_three(glb: &Path) -> f64 {
    let clip = read(glb);
    let times = clip.timeline().times();
    let theirs = three_positions(glb, &times, clip.skeleton());
    let ours = clip.world_positions();
    let n = clip.skeleton().len();
    let mut worst: f64 = 0.0;
    for (f, frame) in theirs.iter().enumerate() {
        for (j, p) in frame.iter().enumerate() {
            worst = worst.max(p.distance(ours[f * n + j]));
        }
    }
    worst
}

/// Blender's glTF, gltfpack's output and the BVH they came from.
fn dcc() -> Option<Vec<testdata::DccClip>> {
    testdata::skip_unless(testdata::dcc_clips(), "shared/data/dcc")
}

#[test]
fn blenders_gltf_reads_as_three_js_reads_it_and_as_its_bvh_moves() {
    js_dir();
    let Some(clips) = dcc() else { return };
    for dcc in clips {
        let worst = worst_against_three(&dcc.glb);
        assert!(worst < 1e-3, "{}: {worst} units from three.js", dcc.name);

        // Frame f of the BVH is Blender's frame f + 1, the glTF's key f: compare joint by
        // name, frame by frame, within what Blender's single-precision bake keeps.
        let ours = read(&dcc.glb);
        let source = bvh::read(&dcc.bvh).unwrap();
        assert_eq!(ours.frames(), source.frames(), "{}", dcc.name);
        let fps = source.timeline().fps().unwrap();
        assert!(
            (ours.timeline().time(0) - 1.0 / fps).abs() < 1e-6,
            "{}",
            dcc.name
        );
        let (a, b) = (ours.world_positions(), source.world_positions());
        let (n, m) = (ours.skeleton().len(), source.skeleton().len());
        let mut from_bvh: f64 = 0.0;
        for (k, joint) in ours.skeleton().joints().iter().enumerate() {
            let j = source.skeleton().find(&joint.name).unwrap();
            for f in 0..ours.frames() {
                from_bvh = from_bvh.max(a[f * n + k].distance(b[f * m + j]));
            }
        }
        assert!(
            from_bvh < 0.07,
            "{}: {from_bvh} units from the BVH",
            dcc.name
        );
        // Rotations come back in the BVH's own convention, so the clips compare as clips.
        // (At one centimetre per unit, the shell error of 3 units in units.)
        let shell = motionenc_core::metric::compare(&source, &ours, 3.0, Some(1.0)).unwrap();
        eprintln!(
            "{}: {worst:.1e} units from three.js, {from_bvh:.1e} from the BVH, shell error {:.1e}",
            dcc.name, shell.errors.max_shell_error_cm
        );
    }
}

#[test]
fn gltfpack_output_reads_as_three_js_reads_it() {
    js_dir();
    let Some(clips) = dcc() else { return };
    let tmp = tempfile::tempdir().unwrap();
    for dcc in clips {
        for (flag, args) in [("cc", &["-cc"][..]), ("c", &["-c"][..])] {
            let packed = tmp.path().join(format!("{}-{flag}.glb", dcc.name));
            gltfpack(&dcc.glb, &packed, args);
            let worst = worst_against_three(&packed);
            // 0.01 cm, in the file's units (Blender wrote BVH units, centimetres or inches).
            let cm = read(&packed).skeleton().cm_per_unit();
            assert!(
                worst * cm < 0.01,
                "{} (gltfpack -{flag}): {worst} units from three.js",
                dcc.name
            );
            eprintln!(
                "{} (gltfpack -{flag}): {worst:.1e} units from three.js",
                dcc.name
            );
        }
    }
}

#[test]
fn glb_encodes_and_decodes_within_the_bound() {
    let Some(clips) = dcc() else { return };
    let tmp = tempfile::tempdir().unwrap();
    for dcc in clips.iter().step_by(2) {
        let mcurve = tmp.path().join(format!("{}.mcurve", dcc.name));
        succeed(
            motionenc()
                .arg("encode")
                .arg(&dcc.glb)
                .arg("-o")
                .arg(&mcurve),
        );
        let out = succeed(
            motionenc()
                .arg("compare")
                .arg(&dcc.glb)
                .arg(&mcurve)
                .arg("--json"),
        );
        let report: Value = serde_json::from_slice(&out.stdout).unwrap();
        let error = report["max_shell_error_cm"].as_f64().unwrap();
        assert!(error <= 1.0, "{}: {error} cm", dcc.name);
    }
}

/// `motionenc export BVH -o OUT --mesh sticks`: a character of the clip's skeleton.
fn export_sticks(bvh: &Path, out: &Path) {
    succeed(
        motionenc()
            .arg("export")
            .arg(bvh)
            .arg("-o")
            .arg(out)
            .args(["--mesh", "sticks"]),
    );
}

/// `motionenc decode MCURVE -o OUT --onto CHARACTER`, to run.
fn decode_onto(mcurve: &Path, out: &Path, character: &Path) -> std::process::Command {
    let mut command = motionenc();
    command
        .arg("decode")
        .arg(mcurve)
        .arg("-o")
        .arg(out)
        .arg("--onto")
        .arg(character);
    command
}

/// The bundled walk exported with a stick figure, and encoded.
fn character_and_clip(dir: &Path) -> (PathBuf, PathBuf) {
    let bvh = testdata::workspace_root().join("examples/data/m21-walk.bvh");
    let character = dir.join("walk-sticks.glb");
    export_sticks(&bvh, &character);
    let mcurve = dir.join("walk.mcurve");
    succeed(motionenc().arg("encode").arg(&bvh).arg("-o").arg(&mcurve));
    (character, mcurve)
}

#[test]
fn decode_onto_a_character_keeps_its_mesh_and_three_js_plays_it() {
    js_dir();
    let tmp = tempfile::tempdir().unwrap();
    let (character, mcurve) = character_and_clip(tmp.path());
    let out = tmp.path().join("onto.glb");
    succeed(&mut decode_onto(&mcurve, &out, &character));
    let report: Value =
        serde_json::from_str(node("validate.mjs", &[out.as_os_str()]).trim()).unwrap();
    assert_eq!(report["errors"], 0, "{}", report["messages"]);

    // three.js finds the skinned stick figure, and its bones move as the decoded clip does
    // (in the character's metres).
    let decoded = read(&out);
    let times = decoded.timeline().times();
    let mut args = vec![out.as_os_str().to_owned()];
    args.extend(times.iter().map(|t| t.to_string().into()));
    let args: Vec<_> = args.iter().map(|a| a.as_os_str()).collect();
    let three: Value = serde_json::from_str(&node("world_positions.mjs", &args)).unwrap();
    assert_eq!(three["skinned"][0]["bones"], 21, "{}", three["skinned"]);
    let theirs = three_positions(&out, &times, decoded.skeleton());
    let sampled = motionenc_core::Sampler::open(&mcurve).unwrap();
    let mut pose = motionenc_core::LocalPose::new(sampled.skeleton().len());
    let (mut worst, mut moved): (f64, f64) = (0.0, 0.0);
    for (f, frame) in theirs.iter().enumerate() {
        // Both start at time 0: the export's first key is the clip's first frame.
        sampled.sample_into(times[f] - times[0], &mut pose);
        let rotations: Vec<_> = pose.rotations.iter().map(|q| q.as_dquat()).collect();
        let translations: Vec<_> = pose.translations.iter().map(|t| t.as_dvec3()).collect();
        let want = sampled
            .skeleton()
            .world_positions(&rotations, &translations);
        for (k, p) in frame.iter().enumerate() {
            let j = sampled
                .skeleton()
                .find(&decoded.skeleton().joints()[k].name)
                .unwrap();
            // The character is in metres, the clip in centimetres.
            worst = worst.max(p.distance(want[j] * 0.01));
            moved = moved.max(p.distance(theirs[0][k]));
        }
    }
    assert!(worst < 1e-4, "{worst} m from the decoded clip");
    assert!(moved > 0.5, "the figure walks ({moved} m)");

    // The character's mesh, skin and materials are those of the character file.
    let ours = gltf_json(&out);
    let theirs = gltf_json(&character);
    for key in ["meshes", "skins", "materials", "nodes"] {
        assert_eq!(ours[key], theirs[key], "{key}");
    }
    assert_eq!(ours["animations"].as_array().unwrap().len(), 1);
}

#[test]
fn onto_a_different_skeleton_is_one_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, mcurve) = character_and_clip(tmp.path());
    let other = testdata::workspace_root().join("examples/data/cmu-131_01.bvh");
    let cmu = tmp.path().join("cmu.glb");
    export_sticks(&other, &cmu);
    let out = tmp.path().join("onto.glb");
    let run = decode_onto(&mcurve, &out, &cmu).output().unwrap();
    assert!(!run.status.success());
    let err = stderr(&run);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains("cmu.glb") && err.contains("joint"), "{err}");
    assert!(!out.exists());
}

#[test]
fn resampling_a_character_keeps_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (character, _) = character_and_clip(tmp.path());
    let out = tmp.path().join("30fps.glb");
    succeed(
        motionenc()
            .arg("resample")
            .arg(&character)
            .arg("-o")
            .arg(&out)
            .args(["--fps", "30"]),
    );
    let ours = gltf_json(&out);
    assert_eq!(ours["meshes"], gltf_json(&character)["meshes"]);
    let clip = read(&out);
    assert_eq!(clip.timeline().fps().map(f64::round), Some(30.0));
    assert_eq!(clip.frames(), 81);
}

/// The JSON of a `.glb`.
fn gltf_json(glb: &Path) -> Value {
    let bytes = std::fs::read(glb).unwrap();
    let length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + length]).unwrap()
}

/// The bundled Blender export with its JSON changed by `edit` (and its BIN chunk by `bin`).
fn edited_glb(dir: &Path, name: &str, edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> PathBuf {
    let bytes =
        std::fs::read(testdata::workspace_root().join("examples/data/m21-walk.glb")).unwrap();
    let length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut json: Value = serde_json::from_slice(&bytes[20..20 + length]).unwrap();
    let mut bin = bytes[20 + length + 8..].to_vec();
    edit(&mut json, &mut bin);
    let mut text = serde_json::to_vec(&json).unwrap();
    text.resize(text.len().next_multiple_of(4), b' ');
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + text.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(text);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    let path = dir.join(format!("{name}.glb"));
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn broken_gltf_files_are_one_error_line_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let walk =
        std::fs::read(testdata::workspace_root().join("examples/data/m21-walk.glb")).unwrap();
    let truncated = dir.join("truncated.glb");
    std::fs::write(&truncated, &walk[..walk.len() / 2]).unwrap();
    // The first sampler's input and output accessors, and where the output's data starts.
    let times = |j: &Value| j["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
    let view_start = |j: &Value, accessor: usize| {
        let view = j["accessors"][accessor]["bufferView"].as_u64().unwrap() as usize;
        j["bufferViews"][view]["byteOffset"].as_u64().unwrap_or(0) as usize
    };
    let cases = [
        (truncated, "truncated .glb"),
        (
            edited_glb(dir, "accessor", |j, _| {
                let a = times(j);
                j["accessors"][a]["count"] = serde_json::json!(100_000);
            }),
            "needs 400000 bytes of buffer view",
        ),
        (
            edited_glb(dir, "huge", |j, _| {
                let a = times(j);
                j["accessors"][a]["count"] = serde_json::json!(1u64 << 40);
            }),
            "accessor",
        ),
        (
            edited_glb(dir, "cycle", |j, _| {
                // Hips (the armature's child) made a child of its own left foot.
                j["nodes"][1]["children"] = serde_json::json!([0, 20]);
            }),
            "two parents",
        ),
        (
            edited_glb(dir, "parents", |j, _| {
                j["nodes"][21]["children"] = serde_json::json!([20, 3]);
            }),
            "has two parents",
        ),
        (
            edited_glb(dir, "nan", |j, bin| {
                let output = j["animations"][0]["samplers"][0]["output"]
                    .as_u64()
                    .unwrap() as usize;
                let at = view_start(j, output);
                bin[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            }),
            "not finite",
        ),
        (
            edited_glb(dir, "back", |j, bin| {
                let at = view_start(j, times(j));
                bin[at + 8..at + 12].copy_from_slice(&0.0f32.to_le_bytes());
            }),
            "goes back",
        ),
    ];
    for (file, says) in cases {
        let out = dir.join("out.mcurve");
        let run = motionenc()
            .arg("encode")
            .arg(&file)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = stderr(&run);
        assert_eq!(run.status.code(), Some(1), "{}: {err}", file.display());
        assert_eq!(err.lines().count(), 1, "{err}");
        let name = file.display().to_string();
        assert!(err.starts_with(&format!("error: {name}")), "{err}");
        assert!(err.contains(says), "{name}: `{err}` lacks `{says}`");
        assert!(!out.exists(), "{name}: wrote a file");
    }
}

#[test]
fn a_file_of_several_animations_lists_them_and_reads_the_one_named() {
    let tmp = tempfile::tempdir().unwrap();
    // The walk twice: as Blender wrote it, and a copy called `second`.
    let two = edited_glb(tmp.path(), "two", |j, _| {
        let mut second = j["animations"][0].clone();
        second["name"] = serde_json::json!("second");
        j["animations"].as_array_mut().unwrap().push(second);
    });
    let info = common::json([
        std::ffi::OsStr::new("info"),
        two.as_os_str(),
        std::ffi::OsStr::new("--json"),
    ]);
    let names: Vec<&str> = info["animations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["walk", "second"]);
    let run = motionenc().arg("info").arg(&two).output().unwrap();
    assert!(
        stderr(&run).contains("took animation `walk` (the first of 2)"),
        "{}",
        stderr(&run)
    );
    let named = motionenc()
        .arg("info")
        .arg(&two)
        .args(["--animation", "second"])
        .output()
        .unwrap();
    assert!(
        named.status.success() && stderr(&named).is_empty(),
        "{}",
        stderr(&named)
    );
    let missing = motionenc()
        .arg("info")
        .arg(&two)
        .args(["--animation", "jump"])
        .output()
        .unwrap();
    assert_eq!(
        stderr(&missing).trim(),
        format!(
            "error: {}: no animation `jump`: the file has 2: 0 (`walk`), 1 (`second`)",
            two.display()
        )
    );
}

#[test]
fn encode_animation_all_writes_each_animation_of_a_file_under_its_own_name() {
    let tmp = tempfile::tempdir().unwrap();
    // The walk, its copy under the same name, and a copy whose name is no file name and that
    // moves only the first ten of its channels' properties (a different clip).
    let three = edited_glb(tmp.path(), "three", |j, _| {
        let walk = j["animations"][0].clone();
        j["animations"].as_array_mut().unwrap().push(walk.clone());
        let mut late = walk;
        late["name"] = serde_json::json!("run/fast");
        late["channels"].as_array_mut().unwrap().truncate(10);
        j["animations"].as_array_mut().unwrap().push(late);
    });
    let dir = tmp.path().join("every");
    let run = motionenc()
        .arg("encode")
        .arg(&three)
        .args(["--animation", "all", "--json", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    let clips = report["clips"].as_array().unwrap();
    let labels: Vec<&str> = clips
        .iter()
        .map(|c| c["animation"].as_str().unwrap())
        .collect();
    assert_eq!(labels.len(), 3);
    for label in ["`walk`", "`run/fast`"] {
        assert!(labels.contains(&label), "{labels:?}");
    }
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["animation-1.mcurve", "run_fast.mcurve", "walk.mcurve"]
    );
    assert_ne!(
        std::fs::read(dir.join("walk.mcurve")).unwrap(),
        std::fs::read(dir.join("run_fast.mcurve")).unwrap()
    );
    // Each file is what encoding that one animation writes.
    for (index, name) in [(0, "walk.mcurve"), (2, "run_fast.mcurve")] {
        let one = tmp.path().join(format!("one-{index}.mcurve"));
        let single = motionenc()
            .arg("encode")
            .arg(&three)
            .args(["--animation", &index.to_string(), "-o"])
            .arg(&one)
            .output()
            .unwrap();
        assert!(single.status.success(), "{}", stderr(&single));
        assert_eq!(
            std::fs::read(&one).unwrap(),
            std::fs::read(dir.join(name)).unwrap(),
            "{name}"
        );
    }
    let file = motionenc()
        .arg("encode")
        .arg(&three)
        .args(["--animation", "all", "-o"])
        .arg(tmp.path().join("x.mcurve"))
        .output()
        .unwrap();
    assert_eq!(file.status.code(), Some(1));
    assert!(
        stderr(&file)
            .contains("--animation all writes one .mcurve per animation: -o must be a directory"),
        "{}",
        stderr(&file)
    );
}

#[test]
fn onto_a_character_scaled_to_metres_above_its_root_the_clip_plays_to_scale() {
    // Blender's walk with its `Armature` node scaled by 0.01, as characters converted from
    // centimetre FBX files are: the same skeleton, in metres.
    let tmp = tempfile::tempdir().unwrap();
    let character = edited_glb(tmp.path(), "metres", |j, _| {
        let armature = j["nodes"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .find(|n| n["name"] == "Armature")
            .unwrap();
        armature["scale"] = serde_json::json!([0.01, 0.01, 0.01]);
    });
    let bvh = testdata::workspace_root().join("examples/data/m21-walk.bvh");
    let mcurve = tmp.path().join("walk.mcurve");
    succeed(motionenc().arg("encode").arg(&bvh).arg("-o").arg(&mcurve));
    let out = tmp.path().join("onto.glb");
    succeed(&mut decode_onto(&mcurve, &out, &character));
    let ours = read(&out);
    let clip = motionenc_core::Sampler::open(&mcurve)
        .unwrap()
        .clip(ours.timeline())
        .unwrap();
    let (a, b) = (ours.world_positions(), clip.world_positions());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| p.distance(*q * 0.01))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-5,
        "{worst} m from the clip at a hundredth of its size"
    );
}
