//! End-to-end tests of the latent commands with the embedded model: `latents`, `inbetween`,
//! `eval`, the skeleton check, and (with the `train` feature) a tiny `train` run.

use std::path::{Path, PathBuf};

use motionenc_core::formats::bvh;

mod common;
use common::{example, motionenc, succeed};

const BANDAI: &str = "bandai-raise-up-both-hands_active_033.bvh";
/// The latent size of the embedded model (`crates/motionenc-core/models/MODEL.md`).
const LATENT: usize = 104;

/// A folder holding the Bandai clip twice: as a training take and a validation take.
fn bandai_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for take in ["001", "010"] {
        std::fs::copy(
            example(BANDAI),
            dir.path().join(format!("dataset-2_raise_{take}.bvh")),
        )
        .unwrap();
    }
    dir
}

#[test]
fn latents_of_a_bandai_clip_are_one_row_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("z.npy");
    succeed(
        motionenc()
            .arg("latents")
            .arg(example(BANDAI))
            .arg("-o")
            .arg(&out),
    );
    let bytes = std::fs::read(&out).unwrap();
    let header = String::from_utf8_lossy(&bytes[..128]);
    assert!(
        header.contains(&format!("'shape': (54, {LATENT})")),
        "{header}"
    );
    assert_eq!(bytes.len() % 64, (54 * LATENT * 8) % 64);
    let values: Vec<f64> = bytes[bytes.len() - 54 * LATENT * 8..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert!(values.iter().all(|v| v.is_finite()));
    // Codes of a moving clip move.
    let spread = values.iter().cloned().fold(f64::MIN, f64::max)
        - values.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.1, "{spread}");
}

#[test]
fn a_clip_of_another_skeleton_is_refused_with_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let out = motionenc()
        .arg("latents")
        .arg(example("cmu-131_01.bvh"))
        .arg("-o")
        .arg(dir.path().join("z.npy"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("31 joints") && err.contains("22 joints"),
        "{err}"
    );
    assert!(
        err.contains("--space joint") && err.contains("motionenc train"),
        "{err}"
    );
}

#[test]
fn inbetween_fills_the_span_at_any_rate_and_meets_both_poses() {
    let dir = tempfile::tempdir().unwrap();
    let clip = bvh::read(example(BANDAI)).unwrap();
    for method in ["bezier", "sine", "sine6", "lerp", "slerp", "hermite"] {
        let out = dir.path().join(format!("{method}.bvh"));
        succeed(
            motionenc()
                .arg("inbetween")
                .arg(example(BANDAI))
                .args([
                    "--from", "10", "--to", "40", "--fps", "60", "--method", method,
                ])
                .arg("-o")
                .arg(&out),
        );
        let made = bvh::read(&out).unwrap();
        // One second at 60 fps: 61 frames, first and last at the two poses' times.
        assert_eq!(made.frames(), 61, "{method}");
        // Every method passes through both keys, at every joint.
        for (f, key) in [(0, 10), (60, 40)] {
            let at = |c: &motionenc_core::Clip, f: usize| {
                c.skeleton()
                    .world_positions(c.rotations(f), c.translations(f))
            };
            let worst = farthest(&at(&made, f), &at(&clip, key));
            assert!(
                worst < 0.01,
                "{method}: frame {f} is {worst} cm off its key"
            );
        }
    }
    // At the clip's own rate the Frame Time is the clip's.
    let out = dir.path().join("own-rate.bvh");
    succeed(
        motionenc()
            .arg("inbetween")
            .arg(example(BANDAI))
            .args(["--from", "10", "--to", "40", "-o"])
            .arg(&out),
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("Frame Time: 0.0333333\n"),
        "{}",
        &text[text.find("MOTION").unwrap()..][..60]
    );
}

#[test]
fn eval_prints_every_row_as_json() {
    let data = bandai_folder();
    let out = succeed(
        motionenc()
            .arg("eval")
            .arg("--data")
            .arg(data.path())
            .arg("--json"),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["clips"], 1);
    assert!(v["units"]["mpjpe_cm"].as_str().unwrap().starts_with("cm"));
    assert!(v["units"]["joint_angle_mse_per_sequence"]
        .as_str()
        .unwrap()
        .starts_with("rad^2"));
    // 54 frames: one reconstruction window of 30.
    let recon = &v["reconstruction"];
    assert_eq!(recon["sequences"], 1);
    let rows = recon["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let vae = rows[0]["mpjpe_cm"].as_f64().unwrap();
    assert!(vae > 0.0 && vae < 3.0, "VAE error {vae} cm");
    let worst = rows[0]["max_joint_error_cm"].as_f64().unwrap();
    assert!(worst > vae && worst < 30.0, "VAE max error {worst} cm");
    assert!(v["units"]["max_joint_error_cm"]
        .as_str()
        .unwrap()
        .starts_with("cm"));
    // Generation at gaps 10, 30 and 60: 5 and 1 windows, and the clip too short for 60.
    let generation = v["generation"].as_array().unwrap();
    let gaps: Vec<_> = generation
        .iter()
        .map(|g| g["gap"].as_u64().unwrap())
        .collect();
    assert_eq!(gaps, [10, 30, 60]);
    assert_eq!(generation[0]["sequences"], 5);
    assert_eq!(generation[1]["sequences"], 1);
    assert_eq!(generation[2]["sequences"], 0);
    assert_eq!(generation[2]["skipped_clips"].as_array().unwrap().len(), 1);
    for g in &generation[..2] {
        let rows = g["rows"].as_array().unwrap();
        let names: Vec<_> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
        assert_eq!(
            names,
            ["lerp", "bezier4", "sine3", "sine6", "slerp", "hermite", "default"]
        );
        for row in rows.iter().chain(recon["rows"].as_array().unwrap()) {
            assert!(
                row["joint_angle_mse_per_sequence"].as_f64().unwrap() > 0.0,
                "{row}"
            );
            assert!(row["mpjpe_cm"].as_f64().unwrap() > 0.0, "{row}");
        }
    }
    assert!(generation[2]["rows"][0]["mpjpe_cm"].is_null());
}

/// On clips of a style the embedded model never saw (dataset-1's `proud` takes), the default
/// in-between is at least as close to the truth as the better of joint SLERP and the joint
/// Hermite at every gap, in joint angles and in joint positions (2% tolerance), and its
/// table says what it picked for every window.
#[test]
fn the_default_inbetween_is_never_worse_than_the_classical_methods_on_unseen_styles() {
    let Some(dir) = motionenc_testdata::skip_unless(
        motionenc_testdata::bandai1_dir(),
        "Bandai dataset-1 subset",
    ) else {
        return;
    };
    let proud: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.to_string_lossy().contains("_proud_") && p.extension().is_some_and(|e| e == "bvh")
        })
        .collect();
    assert!(proud.len() >= 10, "{proud:?}");
    let out = succeed(motionenc().args(["eval", "--json", "--data"]).args(&proud));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for table in v["generation"].as_array().unwrap() {
        let row = |name: &str| {
            table["rows"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["method"] == name)
                .unwrap_or_else(|| panic!("no {name} row: {table}"))
                .clone()
        };
        let (default, slerp, hermite) = (row("default"), row("slerp"), row("hermite"));
        for metric in ["joint_angle_mse_per_sequence", "mpjpe_cm"] {
            let of = |r: &serde_json::Value| r[metric].as_f64().unwrap();
            let classical = of(&slerp).min(of(&hermite));
            assert!(
                of(&default) <= 1.02 * classical,
                "gap {}: {metric} {} against {classical}",
                table["gap"],
                of(&default)
            );
        }
        let picked: u64 = table["default_picked"]
            .as_object()
            .unwrap()
            .values()
            .map(|n| n.as_u64().unwrap())
            .sum();
        assert_eq!(picked, table["sequences"].as_u64().unwrap(), "{table}");
    }
}

#[test]
fn eval_says_what_it_cannot_score() {
    // No validation take: the error names --all.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(example(BANDAI), dir.path().join("dataset-2_raise_001.bvh")).unwrap();
    let out = motionenc()
        .arg("eval")
        .arg("--data")
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--all"), "{err}");
    // Every clip shorter than every window: an error, not an empty table.
    let out = motionenc()
        .arg("eval")
        .arg("--data")
        .arg(example(BANDAI))
        .args(["--window", "60", "--gap", "60,90"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("shorter"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // A file given by name is scored; Markdown has a row per method.
    let out = succeed(
        motionenc()
            .arg("eval")
            .arg("--data")
            .arg(example(BANDAI))
            .args(["--window", "20", "--gap", "20", "--markdown"]),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("| sine6 |") && text.contains("| slerp |"),
        "{text}"
    );
    assert!(text.contains("gap 20 (2 seq.)"), "{text}");
}

#[cfg(feature = "train")]
#[test]
fn train_refuses_repeat_counts_its_folders_do_not_have() {
    let data = bandai_folder();
    let dir = tempfile::tempdir().unwrap();
    for repeat in ["1,2", "0"] {
        let out = motionenc()
            .args(["train", "vae", "--data"])
            .arg(data.path())
            .args(["--repeat", repeat, "-o"])
            .arg(dir.path().join("m.safetensors"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "--repeat {repeat}");
        assert!(
            err.starts_with("error: --repeat") && err.contains("one count of at least 1"),
            "{err}"
        );
    }
}

#[cfg(feature = "train")]
#[test]
fn a_tiny_training_run_gives_a_model_the_commands_use() {
    let data = bandai_folder();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    for (stage, extra) in [
        ("vae", vec![]),
        ("generator", vec!["--generators", "bezier4"]),
    ] {
        succeed(
            motionenc()
                .args(["train", stage, "--data"])
                .arg(data.path())
                .arg("-o")
                .arg(&model)
                .args([
                    "--epochs", "2", "--hidden", "16", "--latent", "4", "--seed", "3",
                ])
                .args(extra),
        );
    }
    let out = dir.path().join("z.npy");
    succeed(
        motionenc()
            .arg("latents")
            .arg(example(BANDAI))
            .arg("-o")
            .arg(&out)
            .arg("--model")
            .arg(&model),
    );
    let header = String::from_utf8_lossy(&std::fs::read(&out).unwrap()[..128]).to_string();
    assert!(header.contains("'shape': (54, 4)"), "{header}");
    // Same seed, same weights.
    let again = dir.path().join("again.safetensors");
    succeed(
        motionenc()
            .args(["train", "vae", "--data"])
            .arg(data.path())
            .arg("-o")
            .arg(&again)
            .args([
                "--epochs", "2", "--hidden", "16", "--latent", "4", "--seed", "3",
            ]),
    );
    let first = motionenc_core::model::PoseModel::load(&model).unwrap();
    let second = motionenc_core::model::PoseModel::load(&again).unwrap();
    // The first file has generators trained onto it since; the VAEs are the same.
    let vae = |m: &motionenc_core::model::PoseModel| {
        let mut layers = m.layers();
        layers.retain(|(name, _)| name.starts_with("vae."));
        layers
            .into_iter()
            .map(|(n, l)| (n, l.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(vae(&first), vae(&second));
}

/// The last number of the stderr line that starts with `prefix`.
#[cfg(feature = "train")]
fn last_number(err: &str, prefix: &str) -> f64 {
    let line = err
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line {prefix:?} in {err}"));
    line.rsplit(' ').next().unwrap().parse().unwrap()
}

/// A new user's folder of CMU clips (31 joints, no take numbers in the names) with a folder
/// of validation clips beside it: `train vae` and `train generator` run, and the model
/// serves `eval` (the untrained generators named, not printed as NaN), `inbetween` (keys
/// met), `latents` and latent `encode` (which finds the tiny model out of its depth).
#[cfg(feature = "train")]
#[test]
fn a_model_trained_on_a_folder_of_cmu_clips_serves_eval_inbetween_and_latents() {
    let (data, valid, dir) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let cmu = example("cmu-131_01.bvh");
    std::fs::copy(&cmu, data.path().join("131_01.bvh")).unwrap();
    std::fs::copy(&cmu, valid.path().join("131_01-held.bvh")).unwrap();
    let model = dir.path().join("cmu.safetensors");
    let train = |stage: &str, extra: &[&str]| {
        let out = succeed(
            motionenc()
                .args(["train", stage, "--data"])
                .arg(data.path())
                .arg("--valid")
                .arg(valid.path())
                .arg("-o")
                .arg(&model)
                .args([
                    "--epochs", "2", "--hidden", "16", "--latent", "4", "--seed", "3",
                ])
                .args(["--subsample", "4", "--gaps", "10,20"])
                .args(extra),
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = train("vae", &[]);
    assert!(err.contains("validation: the clips of "), "{err}");
    assert!(
        err.contains("1 training clips, 1 validation clips"),
        "{err}"
    );
    assert!(last_number(&err, "vae: ").is_finite(), "{err}");
    let err = train("generator", &["--generators", "bezier4"]);
    assert!(last_number(&err, "bezier4: ").is_finite(), "{err}");

    let out = succeed(
        motionenc()
            .arg("eval")
            .arg("--model")
            .arg(&model)
            .arg("--data")
            .arg(&cmu)
            .args(["--gap", "10"]),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("NaN"), "{text}");
    assert!(
        text.contains("not trained in this model (no rows): sine3, sine6"),
        "{text}"
    );
    // The reconstruction rows are curve fits, not generators: all four stay.
    let generation = text.split("generation, gap 10").nth(1).unwrap();
    assert!(
        generation.contains("  bezier4 ") && !generation.contains("  sine3 "),
        "{text}"
    );

    let made = dir.path().join("made.bvh");
    succeed(
        motionenc()
            .arg("inbetween")
            .arg(&cmu)
            .args([
                "--from", "100", "--to", "160", "--method", "bezier", "--model",
            ])
            .arg(&model)
            .arg("-o")
            .arg(&made),
    );
    let (clip, made) = (bvh::read(&cmu).unwrap(), bvh::read(&made).unwrap());
    assert_eq!(made.skeleton().len(), 31);
    let at = |c: &motionenc_core::Clip, f: usize| {
        c.skeleton()
            .world_positions(c.rotations(f), c.translations(f))
    };
    for (f, key) in [(0, 100), (made.frames() - 1, 160)] {
        let worst = farthest(&at(&made, f), &at(&clip, key));
        assert!(worst < 0.01, "frame {f} is {worst} off its key");
    }

    let z = dir.path().join("z.npy");
    succeed(
        motionenc()
            .arg("latents")
            .arg(&cmu)
            .arg("-o")
            .arg(&z)
            .arg("--model")
            .arg(&model),
    );
    let header = String::from_utf8_lossy(&std::fs::read(&z).unwrap()[..128]).to_string();
    assert!(header.contains("'shape': (994, 4)"), "{header}");

    let curves = dir.path().join("cmu.mcurve");
    let out = succeed(
        motionenc()
            .arg("encode")
            .arg(&cmu)
            .arg("-o")
            .arg(&curves)
            .args(["--space", "latent", "--json", "--model"])
            .arg(&model),
    );
    // A model this small reproduces CMU poses only to several centimetres: latent encoding
    // measures that on the clip's own skeleton, says so and keeps the bound in joint space.
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let error = report["model_error_cm"].as_f64().unwrap();
    assert!(
        error > motionenc_core::model::PoseModel::OUT_OF_DEPTH_CM,
        "{report}"
    );
    assert!(report["fallback"]
        .as_str()
        .unwrap()
        .contains("error-bounded tracks"));
    assert!(
        report["max_shell_error_cm"].as_f64().unwrap() <= 1.0,
        "{report}"
    );
    let back = dir.path().join("back.bvh");
    succeed(motionenc().arg("decode").arg(&curves).arg("-o").arg(&back));
    assert_eq!(bvh::read(&back).unwrap().frames(), 994);
}

/// `motionenc encode CLIP -o OUT --space SPACE --json`, asserting success: its report and
/// what it said on stderr.
fn encode_json(clip: &Path, out: &Path, space: &str) -> (serde_json::Value, String) {
    let out = succeed(
        motionenc()
            .arg("encode")
            .arg(clip)
            .arg("-o")
            .arg(out)
            .args(["--space", space, "--json"]),
    );
    let report = serde_json::from_slice(&out.stdout).unwrap();
    (report, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_bandai_clip_encodes_in_latent_space_with_the_embedded_model_and_decodes_at_any_rate() {
    let dir = tempfile::tempdir().unwrap();
    let clip = example("bandai-raise-up-both-hands_active_033.bvh");
    let curves = dir.path().join("clip.mcurve");
    let (report, _) = encode_json(&clip, &curves, "latent");
    // The latent dims plus 4 global channels per frame.
    assert_eq!(report["fixed"]["dims"], LATENT + 4, "{report}");
    let mean = report["mean_joint_error_cm"].as_f64().unwrap();
    assert!(mean > 0.0 && mean < 2.0, "mean joint error {mean} cm");
    // 108 channels a frame against the joint windows' 130: smaller, not by much.
    assert!(report["ratio"].as_f64().unwrap() > 3.5, "{report}");
    let info = succeed(motionenc().arg("info").arg(&curves).arg("--json"));
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert!(info["space"].as_str().unwrap().starts_with("latent:"));

    // Joint space stays available, and is more accurate at a lower ratio.
    let joint = dir.path().join("joint.mcurve");
    let (joint_report, _) = encode_json(&clip, &joint, "joint");
    assert!(joint_report["mean_joint_error_cm"].as_f64().unwrap() < mean);

    let decoded = dir.path().join("clip60.bvh");
    succeed(
        motionenc()
            .arg("decode")
            .arg(&curves)
            .arg("-o")
            .arg(&decoded)
            .args(["--fps", "60"]),
    );
    let back = bvh::read(&decoded).unwrap();
    let original = bvh::read(&clip).unwrap();
    let expected = (original.timeline().duration() * 60.0 + 1e-9).floor() as usize + 1;
    assert_eq!(back.frames(), expected);
}

/// The bundled Bandai clip with every joint below the hips turned 100 degrees: poses no
/// person makes, far from anything the model learnt.
fn contorted(dir: &Path) -> PathBuf {
    let clip = bvh::read(example(BANDAI)).unwrap();
    let n = clip.skeleton().len();
    let turn = glam::DQuat::from_rotation_x(100f64.to_radians());
    let rotations: Vec<glam::DQuat> = clip
        .all_rotations()
        .iter()
        .enumerate()
        .map(|(i, q)| if i % n > 2 { *q * turn } else { *q })
        .collect();
    let bent = motionenc_core::Clip::new(
        clip.skeleton().clone(),
        clip.timeline().clone(),
        rotations,
        clip.all_translations().to_vec(),
    )
    .unwrap();
    let path = dir.join("contorted.bvh");
    bvh::write(&bent, std::fs::File::create(&path).unwrap()).unwrap();
    path
}

#[test]
fn inbetween_says_which_method_it_used_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.bvh");
    let inbetween = |clip: &Path, args: &[&str]| {
        let o = succeed(
            motionenc()
                .arg("inbetween")
                .arg(clip)
                .args(args)
                .arg("-o")
                .arg(&out),
        );
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // Keys within the model's depth, a gap of a window: the generator, nothing to say.
    assert_eq!(
        inbetween(&example(BANDAI), &["--from", "10", "--to", "40"]),
        ""
    );
    // A short gap with room for stretches like it after the span: the method closest on
    // them (the joint Hermite), in one line that says so.
    let note = inbetween(&example(BANDAI), &["--from", "10", "--to", "20"]);
    assert_eq!(note.lines().count(), 1, "{note}");
    assert!(
        note.contains("hermite: closest on 3 stretches of this clip's own motion")
            && note.contains("10-frame gap")
            && note.contains("against bezier"),
        "{note}"
    );
    let made = bvh::read(&out).unwrap();
    inbetween(
        &example(BANDAI),
        &["--from", "10", "--to", "20", "--method", "hermite"],
    );
    let hermite = bvh::read(&out).unwrap();
    assert_eq!(made.all_rotations(), hermite.all_rotations());
    // From the clip's first frame: no velocity there, said.
    let note = inbetween(&example(BANDAI), &["--from", "0", "--to", "30"]);
    assert!(
        note.contains("frame 0 has no frame before it") && note.lines().count() == 1,
        "{note}"
    );
    // A short gap from the first frame: SLERP, which needs no velocity.
    let note = inbetween(&example(BANDAI), &["--from", "0", "--to", "10"]);
    assert!(
        note.contains("joint SLERP, not bezier") && note.contains("frame 0 has none before it"),
        "{note}"
    );
    // Keys out of the model's depth: SLERP by default, a warning for an explicit generator.
    let bent = contorted(dir.path());
    let note = inbetween(&bent, &["--from", "5", "--to", "45"]);
    assert_eq!(note.lines().count(), 1, "{note}");
    assert!(
        note.contains("joint SLERP") && note.contains("cm from what the model reproduces"),
        "{note}"
    );
    let note = inbetween(&bent, &["--from", "5", "--to", "45", "--method", "sine6"]);
    assert!(note.contains("sine6, as asked"), "{note}");
}

#[test]
fn latent_encode_keeps_poses_out_of_the_models_depth_in_joint_space() {
    let dir = tempfile::tempdir().unwrap();
    let bent = contorted(dir.path());
    let curves = dir.path().join("bent.mcurve");
    let (report, err) = encode_json(&bent, &curves, "latent");
    let error = report["model_error_cm"].as_f64().unwrap();
    assert!(
        error > motionenc_core::model::PoseModel::OUT_OF_DEPTH_CM,
        "{report}"
    );
    assert!(
        report["fallback"]
            .as_str()
            .unwrap()
            .contains("error-bounded tracks"),
        "{report}"
    );
    assert!(
        report["max_shell_error_cm"].as_f64().unwrap() <= 1.0,
        "{report}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // The bundled clip itself is within the model's depth and stays latent.
    let (report, _) = encode_json(&example(BANDAI), &curves, "latent");
    assert!(report["fallback"].is_null(), "{report}");
    assert!(report["model_error_cm"].as_f64().unwrap() < 1.5, "{report}");
}

/// The largest distance between corresponding joints of two position lists.
fn farthest(a: &[glam::DVec3], b: &[glam::DVec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max)
}
