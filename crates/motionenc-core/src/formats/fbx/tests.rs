use std::path::PathBuf;

use glam::DVec3;

use super::*;
use crate::formats::bvh;
use crate::{fk, Clip};

mod craft;
use craft::{Document, Record, Value};

fn bundled(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/data")
        .join(name)
}

/// Each joint of `clip`'s world positions at every frame, frame-major, in the joint order of
/// `names`' skeleton (joints matched by name).
fn world_by_name(clip: &Clip, names: &Clip) -> Vec<DVec3> {
    let order: Vec<usize> = names
        .skeleton()
        .joints()
        .iter()
        .map(|j| {
            clip.skeleton()
                .find(&j.name)
                .unwrap_or_else(|| panic!("no joint `{}`", j.name))
        })
        .collect();
    let world = fk::clip_world_positions(clip);
    let n = clip.skeleton().len();
    (0..clip.frames())
        .flat_map(|f| order.iter().map(move |&k| f * n + k))
        .map(|i| world[i])
        .collect()
}

#[test]
fn the_bundled_walk_moves_its_joints_where_its_bvh_does_times_100() {
    let bvh = bvh::read(bundled("m21-walk.bvh")).unwrap();
    let read = read_clip(&bundled("m21-walk.fbx"), None).unwrap();
    let clip = &read.clip;
    assert_eq!(read.animations.len(), 1);
    assert_eq!(read.animations[0].name.as_deref(), Some("Scene"));
    assert_eq!(
        read.animation.as_ref().and_then(|a| a.name.as_deref()),
        Some("Scene")
    );
    assert!(read.notes.is_empty(), "{:?}", read.notes);
    assert_eq!(clip.skeleton().len(), bvh.skeleton().len());
    assert_eq!(clip.frames(), bvh.frames());
    // Blender's frame 1 is the BVH's frame 0: the clip starts one frame in, at the file's
    // own rate (Blender writes 60 fps as 59.9988, and its key times agree).
    let fps = clip.timeline().fps().expect("one frame rate");
    assert!((fps - 59.9988).abs() < 1e-4, "{fps}");
    assert!((clip.timeline().time(0) - 1.0 / fps).abs() < 1e-9);
    // The joints keep the BVH's names and tree.
    for (a, b) in clip.skeleton().joints().iter().zip(bvh.skeleton().joints()) {
        assert_eq!(a.name, b.name);
        assert_eq!(
            a.parent.map(|p| &clip.skeleton().joints()[p].name),
            b.parent.map(|p| &bvh.skeleton().joints()[p].name)
        );
    }
    let ours = world_by_name(clip, &bvh);
    let theirs = fk::clip_world_positions(&bvh);
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| a.distance(*b * 100.0))
        .fold(0.0, f64::max);
    assert!(worst < 0.0005 * 100.0, "{worst} FBX units");
    // ... and not by chance: a frame later is far off.
    let shifted = ours[..ours.len() - 21]
        .iter()
        .zip(&theirs[21..])
        .map(|(a, b)| a.distance(*b * 100.0))
        .fold(0.0, f64::max);
    assert!(shifted > 1.0, "{shifted}");
}

#[test]
fn the_rest_pose_is_the_nodes_own_transforms() {
    // Blender writes no bind pose for a bare armature, and as the nodes' own transforms the
    // pose of the frame it exported from: the BVH's first. So that frame is the rest, every
    // joint turned by the identity, and the offsets are the BVH's bones (times 100) turned
    // into that pose.
    let bvh = bvh::read(bundled("m21-walk.bvh")).unwrap();
    let clip = read_clip(&bundled("m21-walk.fbx"), None).unwrap().clip;
    for (k, (a, b)) in clip
        .skeleton()
        .joints()
        .iter()
        .zip(bvh.skeleton().joints())
        .enumerate()
    {
        if k > 0 {
            let (ours, theirs) = (a.offset.length(), 100.0 * b.offset.length());
            assert!(
                (ours - theirs).abs() < 0.01,
                "joint `{}`: {ours} vs {theirs}",
                a.name
            );
        }
        // Only the hips carry position channels (Blender writes constant translation keys
        // for every bone, which stay offsets).
        assert_eq!(a.has_position(), k == 0, "joint `{}`", a.name);
        let turn = clip.rotations(0)[k].angle_between(glam::DQuat::IDENTITY);
        assert!(turn < 1e-5, "joint `{}` turned {turn} rad at rest", a.name);
    }
    // Later frames turn.
    let turn = clip.rotations(80)[1].angle_between(glam::DQuat::IDENTITY);
    assert!(turn > 0.1, "{turn}");
}

#[test]
fn animations_are_listed_and_found_by_name_or_index() {
    let path = bundled("m21-walk.fbx");
    let list = read_clip(&path, None).unwrap().animations;
    assert_eq!(list.len(), 1);
    assert_eq!(list[0].label(), "`Scene`");
    // Three curves for each of three properties of 22 nodes (the bones and `Armature`).
    assert_eq!(list[0].channels, 66);
    let (begin, end) = list[0].span;
    assert!((begin - 1.0 / 59.9988).abs() < 1e-6 && (end - 162.0 / 59.9988).abs() < 1e-6);
    let file = FbxFile::open(&path).unwrap();
    assert_eq!(file.animations(), list);
    assert_eq!(file.find_animation("Scene").unwrap(), 0);
    assert_eq!(file.find_animation("0").unwrap(), 0);
    let err = file.find_animation("run").unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: no animation `run`: the file has 1: `Scene`",
            path.display()
        )
    );
    let err = file.clip(Some(1)).unwrap_err();
    assert!(matches!(err.kind, FbxErrorKind::NoSuchAnimation { .. }));
    assert_eq!(read_every_clip(&path).unwrap().len(), 1);
}

/// The error reading `bytes` as a file called `name`, and the line it prints.
fn error_of(name: &str, bytes: &[u8]) -> (FbxErrorKind, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let err = read_clip(&path, None).unwrap_err();
    let line = err.to_string();
    assert!(line.starts_with(&format!("{}: ", path.display())), "{line}");
    assert_eq!(line.lines().count(), 1, "{line}");
    (err.kind, line)
}

#[test]
fn a_file_cut_short_anywhere_is_an_error_naming_it() {
    let bytes = std::fs::read(bundled("m21-walk.fbx")).unwrap();
    for cut in [
        10,
        27,
        100,
        1000,
        bytes.len() / 3,
        bytes.len() / 2,
        bytes.len() - 200,
    ] {
        let (kind, line) = error_of("cut.fbx", &bytes[..cut]);
        assert!(
            matches!(kind, FbxErrorKind::Truncated | FbxErrorKind::Malformed(_)),
            "cut at {cut}: {line}"
        );
    }
    let (kind, _) = error_of("cut.fbx", &bytes[..bytes.len() / 2]);
    assert!(matches!(kind, FbxErrorKind::Truncated), "{kind:?}");
}

#[test]
fn garbage_empty_files_and_pictures_are_named_as_what_they_are() {
    let (kind, line) = error_of("empty.fbx", b"");
    assert!(matches!(kind, FbxErrorKind::Empty), "{line}");
    assert!(line.ends_with("empty file (not an FBX file)"), "{line}");

    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x10\x08\x02\0\0\0";
    let (kind, line) = error_of("picture.fbx", png);
    assert!(matches!(kind, FbxErrorKind::NotFbx(_)), "{line}");
    assert!(
        line.ends_with("not an FBX file: this is a PNG image"),
        "{line}"
    );

    let bvh = std::fs::read(bundled("m21-walk.bvh")).unwrap();
    let (_, line) = error_of("walk.fbx", &bvh);
    assert!(
        line.ends_with("not an FBX file: this is a BVH file"),
        "{line}"
    );

    // Bytes of no known kind: ufbx parses them as FBX text and fails.
    let mut garbage = vec![0u8; 4096];
    fastrand::Rng::with_seed(7).fill(&mut garbage);
    let (kind, line) = error_of("garbage.fbx", &garbage);
    assert!(
        matches!(
            kind,
            FbxErrorKind::Malformed(_) | FbxErrorKind::Unrecognised
        ),
        "{line}"
    );

    // A binary header with nothing after it.
    let (kind, line) = error_of("header.fbx", b"Kaydara FBX Binary  \0\x1a\0\xe8\x1c\0\0");
    assert!(
        matches!(kind, FbxErrorKind::Truncated | FbxErrorKind::Malformed(_)),
        "{line}"
    );
}

#[test]
fn bytes_and_paths_read_the_same() {
    let bytes = std::fs::read(bundled("m21-walk.fbx")).unwrap();
    let a = FbxFile::from_slice(&bytes).unwrap().clip(None).unwrap();
    let b = FbxFile::open(bundled("m21-walk.fbx"))
        .unwrap()
        .clip(None)
        .unwrap();
    assert_eq!(a.clip, b.clip);
    let err = FbxFile::from_slice(b"").unwrap_err();
    assert_eq!(err.to_string(), "empty file (not an FBX file)");
}

/// The bundled walk as records, to change.
fn walk_records() -> Document {
    Document::parse(&std::fs::read(bundled("m21-walk.fbx")).unwrap())
}

/// Reads FBX bytes written to a file called `name`.
fn read_bytes(name: &str, bytes: &[u8]) -> Result<ReadClip, FbxError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    read_clip(&path, None)
}

fn text(v: &Value) -> String {
    match v {
        Value::Str(s) => String::from_utf8_lossy(s).into_owned(),
        other => panic!("not a string: {other:?}"),
    }
}

fn id(v: &Value) -> i64 {
    match v {
        Value::I64(x) => *x,
        other => panic!("not an id: {other:?}"),
    }
}

/// The `Objects` record called `name` (of class `class`), to change.
fn object<'a>(doc: &'a mut Document, class: &str, name: &str) -> &'a mut Record {
    let full = format!("{name}\0\x01{class}");
    doc.record_mut("Objects")
        .children
        .iter_mut()
        .find(|r| r.values.get(1).is_some_and(|v| text(v) == full))
        .unwrap_or_else(|| panic!("no {class} `{name}`"))
}

/// Sets the `Properties70` entry `name` of `record` to the numbers `values` (adding it).
fn set_property(record: &mut Record, name: &str, kind: &str, values: Vec<Value>) {
    let props = record.child_mut("Properties70");
    props.children.retain(|p| text(&p.values[0]) != name);
    let mut entry = vec![
        Value::Str(name.into()),
        Value::Str(kind.into()),
        Value::Str(Vec::new()),
        Value::Str(b"A".to_vec()),
    ];
    entry.extend(values);
    props.children.push(Record {
        name: String::from("P"),
        values: entry,
        children: Vec::new(),
    });
}

/// The ids of the curves (x, y, z) of node `name`'s property `property`.
fn curves(doc: &Document, name: &str, property: &str) -> Vec<i64> {
    let objects = doc.records.iter().find(|r| r.name == "Objects").unwrap();
    let model = objects
        .children
        .iter()
        .find(|r| {
            r.values
                .get(1)
                .is_some_and(|v| text(v) == format!("{name}\0\x01Model"))
        })
        .map(|r| id(&r.values[0]))
        .expect("the model");
    let links = &doc
        .records
        .iter()
        .find(|r| r.name == "Connections")
        .unwrap()
        .children;
    let target = |child: i64, parent: i64, label: &str| {
        links.iter().any(|c| {
            id(&c.values[1]) == child
                && id(&c.values[2]) == parent
                && c.values.get(3).is_some_and(|v| text(v) == label)
        })
    };
    let node = objects
        .children
        .iter()
        .map(|r| id(&r.values[0]))
        .find(|&n| target(n, model, property))
        .expect("the curve node");
    ["d|X", "d|Y", "d|Z"]
        .iter()
        .map(|axis| {
            objects
                .children
                .iter()
                .map(|r| id(&r.values[0]))
                .find(|&c| target(c, node, axis))
                .expect("the curve")
        })
        .collect()
}

/// The key values of curve `curve`, to change.
fn key_values(doc: &mut Document, curve: i64) -> &mut Vec<f32> {
    let record = doc
        .record_mut("Objects")
        .children
        .iter_mut()
        .find(|r| id(&r.values[0]) == curve)
        .unwrap();
    match &mut record.child_mut("KeyValueFloat").values[0] {
        Value::F32s(v) => v,
        other => panic!("{other:?}"),
    }
}

#[test]
fn records_written_again_as_binary_or_as_text_read_as_the_file_does() {
    let doc = walk_records();
    assert_eq!(doc.version, 7400);
    let ours = read_clip(&bundled("m21-walk.fbx"), None).unwrap();
    let binary = read_bytes("again.fbx", &doc.to_binary()).unwrap();
    assert_eq!(binary.clip, ours.clip);
    // FBX text: the same clip, to ufbx's text parsing of numbers (not quite correctly
    // rounded: a few 1e-8 rad).
    let ascii = doc.to_ascii();
    assert!(ascii.starts_with("; FBX 7.4.0 project file"));
    let text = read_bytes("text.fbx", ascii.as_bytes()).unwrap();
    assert_eq!(text.clip.skeleton(), ours.clip.skeleton());
    assert_eq!(text.clip.timeline(), ours.clip.timeline());
    let worst = text
        .clip
        .all_rotations()
        .iter()
        .zip(ours.clip.all_rotations())
        .map(|(a, b)| a.angle_between(*b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");
    let (a, b) = (
        fk::clip_world_positions(&text.clip),
        fk::clip_world_positions(&ours.clip),
    );
    let far = a
        .iter()
        .zip(&b)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(far < 1e-3, "{far} units");
    // Cut short, the text says so too.
    let err = read_bytes("cut.fbx", &ascii.as_bytes()[..ascii.len() / 2]).unwrap_err();
    assert!(
        matches!(
            err.kind,
            FbxErrorKind::Truncated | FbxErrorKind::Malformed(_)
        ),
        "{err}"
    );
}

#[test]
fn nan_keys_and_keys_that_go_back_are_errors_naming_the_curve() {
    let mut doc = walk_records();
    let rotation = curves(&doc, "LeftLeg", "Lcl Rotation");
    key_values(&mut doc, rotation[1])[5] = f32::NAN;
    let err = read_bytes("nan.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string().ends_with(
            "animation `Scene`: node 6 (`LeftLeg`), `Lcl Rotation`: key 5 is not finite"
        ),
        "{err}"
    );

    let mut doc = walk_records();
    let curve = curves(&doc, "Spine", "Lcl Translation")[0];
    let record = doc
        .record_mut("Objects")
        .children
        .iter_mut()
        .find(|r| id(&r.values[0]) == curve)
        .unwrap();
    let Value::I64s(times) = &mut record.child_mut("KeyTime").values[0] else {
        panic!("KeyTime");
    };
    times.swap(10, 11);
    let err = read_bytes("back.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        matches!(err.kind, FbxErrorKind::KeysGoBack { key: 11, .. }),
        "{err}"
    );
}

#[test]
fn scale_that_a_clip_cannot_hold_and_spheric_rotation_are_errors_naming_the_node() {
    // Blender's bones are scaled 1 (in single precision): make one 1, 2, 1.
    let mut doc = walk_records();
    for (axis, curve) in curves(&doc, "LeftArm", "Lcl Scaling")
        .into_iter()
        .enumerate()
    {
        let v = if axis == 1 { 2.0 } else { 1.0 };
        key_values(&mut doc, curve).iter_mut().for_each(|x| *x = v);
    }
    let err = read_bytes("flat.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string()
            .contains("node 17 (`LeftArm`): non-uniform scale [1.0, 2.0, 1.0]"),
        "{err}"
    );
    // Growing over the clip.
    let mut doc = walk_records();
    for curve in curves(&doc, "LeftArm", "Lcl Scaling") {
        for (i, x) in key_values(&mut doc, curve).iter_mut().enumerate() {
            *x = 1.0 + i as f32 / 100.0;
        }
    }
    let err = read_bytes("grow.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string()
            .contains("node 17 (`LeftArm`): animated scale (from 1 to 2.61"),
        "{err}"
    );
    let mut doc = walk_records();
    let hips = object(&mut doc, "Model", "Hips");
    set_property(hips, "RotationActive", "bool", vec![Value::I32(1)]);
    set_property(hips, "RotationOrder", "enum", vec![Value::I32(6)]);
    let err = read_bytes("spheric.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("node 2 (`Hips`): rotation order SphericXYZ is not supported"),
        "{err}"
    );
}

#[test]
fn a_span_of_years_over_few_keys_is_an_error_not_an_allocation() {
    let mut doc = walk_records();
    let stack = object(&mut doc, "AnimStack", "Scene");
    // FBX time: 46186158000 ticks a second.
    let stop = Value::I64(46_186_158_000 * 100_000_000);
    set_property(stack, "LocalStop", "KTime", vec![stop.clone()]);
    set_property(stack, "ReferenceStop", "KTime", vec![stop]);
    let err = read_bytes("long.fbx", &doc.to_binary()).unwrap_err();
    assert!(matches!(err.kind, FbxErrorKind::TooLong { .. }), "{err}");
    // 21 joints, 9 curves each, 162 keys a curve.
    assert!(
        err.to_string()
            .contains("are more than its 30618 keys allow"),
        "{err}"
    );
}

/// `doc` cut to the first `n` keys of every curve, its stack and take ending at the last.
fn cut(doc: &mut Document, n: usize) {
    let mut stop = 0;
    for record in &mut doc.record_mut("Objects").children {
        if record.name != "AnimationCurve" {
            continue;
        }
        for child in &mut record.children {
            match (child.name.as_str(), &mut child.values[0]) {
                ("KeyTime", Value::I64s(times)) => {
                    times.truncate(n);
                    stop = stop.max(*times.last().unwrap());
                }
                ("KeyValueFloat", Value::F32s(values)) => values.truncate(n),
                ("KeyAttrRefCount", Value::I32s(counts)) => *counts = vec![n as i32],
                _ => {}
            }
        }
    }
    let stack = object(doc, "AnimStack", "Scene");
    for name in ["LocalStop", "ReferenceStop"] {
        set_property(stack, name, "KTime", vec![Value::I64(stop)]);
    }
    let take = doc.record_mut("Takes").child_mut("Take");
    for name in ["LocalTime", "ReferenceTime"] {
        take.child_mut(name).values[1] = Value::I64(stop);
    }
}

/// `doc` with only the models called `keep` (and what belongs to them: attributes, curve
/// nodes, curves and their connections).
fn keep_models(doc: &mut Document, keep: &[&str]) {
    use std::collections::HashSet;
    let links: Vec<(i64, i64)> = doc
        .records
        .iter()
        .find(|r| r.name == "Connections")
        .unwrap()
        .children
        .iter()
        .map(|c| (id(&c.values[1]), id(&c.values[2])))
        .collect();
    let objects = &doc.record_mut("Objects").children;
    let class = |r: &Record| {
        text(&r.values[1])
            .rsplit('\x01')
            .next()
            .unwrap()
            .to_string()
    };
    let mut kept: HashSet<i64> = objects
        .iter()
        .filter(|r| {
            let c = class(r);
            !["Model", "NodeAttribute", "AnimCurveNode", "AnimCurve"].contains(&c.as_str())
                || (c == "Model" && keep.contains(&text(&r.values[1]).split('\0').next().unwrap()))
        })
        .map(|r| id(&r.values[0]))
        .collect();
    let class_of: std::collections::HashMap<i64, String> = objects
        .iter()
        .map(|r| (id(&r.values[0]), class(r)))
        .collect();
    let is = |id: i64, c: &str| class_of.get(&id).is_some_and(|k| k == c);
    // Attributes of kept models and curve nodes on them, then the curves on those.
    for (part, owner) in [
        ("NodeAttribute", "Model"),
        ("AnimCurveNode", "Model"),
        ("AnimCurve", "AnimCurveNode"),
    ] {
        for &(child, parent) in &links {
            if is(child, part) && is(parent, owner) && kept.contains(&parent) {
                kept.insert(child);
            }
        }
    }
    let objects = &mut doc.record_mut("Objects").children;
    objects.retain(|r| kept.contains(&id(&r.values[0])));
    doc.record_mut("Connections").children.retain(|c| {
        let (child, parent) = (id(&c.values[1]), id(&c.values[2]));
        kept.contains(&child) && (parent == 0 || kept.contains(&parent))
    });
}

/// The fuzz target's seeds (`fuzz/seeds/fbx`): the bundled walk's first four joints (its
/// armature, hips and left leg) cut to three keys a curve, as binary FBX 7.4, as 7.5 (64-bit
/// record offsets) and as FBX text.
fn seeds() -> Vec<(&'static str, Vec<u8>)> {
    let mut doc = walk_records();
    keep_models(&mut doc, &["Armature", "Hips", "LeftUpLeg", "LeftLeg"]);
    cut(&mut doc, 3);
    let mut wide = doc.clone();
    wide.version = 7500;
    vec![
        ("m21-walk-3keys-7400.fbx", doc.to_binary()),
        ("m21-walk-3keys-7500.fbx", wide.to_binary()),
        ("m21-walk-3keys-ascii.fbx", doc.to_ascii().into_bytes()),
    ]
}

#[test]
fn the_walk_cut_short_reads_as_its_first_frames_in_every_form_of_the_file() {
    let whole = read_clip(&bundled("m21-walk.fbx"), None).unwrap().clip;
    let whole = fk::clip_world_positions(&whole);
    let seeds = seeds();
    for (name, bytes) in &seeds {
        let clip = read_bytes(name, bytes)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .clip;
        assert_eq!(clip.frames(), 3, "{name}");
        let names: Vec<&str> = clip.skeleton().joints().iter().map(|j| &*j.name).collect();
        assert_eq!(names, ["Hips", "LeftUpLeg", "LeftLeg"], "{name}");
        // The hips and left leg are the whole walk's first three joints.
        let ours = fk::clip_world_positions(&clip);
        for f in 0..3 {
            for k in 0..3 {
                let d = ours[f * 3 + k].distance(whole[f * 21 + k]);
                assert!(d < 1e-3, "{name}: frame {f} joint {k}: {d}");
            }
        }
    }
    // The committed seeds are these (`MOTIONENC_WRITE_FUZZ_SEEDS=1` writes them again).
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/seeds/fbx");
    for (name, bytes) in &seeds {
        let path = dir.join(name);
        if std::env::var_os("MOTIONENC_WRITE_FUZZ_SEEDS").is_some() {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, bytes).unwrap();
        }
        let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            &committed == bytes,
            "{} is not the walk cut as this test cuts it",
            path.display()
        );
    }
}

/// Adds the connection `child` -> `parent` (object to object) to `doc`.
fn connect(doc: &mut Document, child: i64, parent: i64) {
    doc.record_mut("Connections").children.push(Record {
        name: String::from("C"),
        values: vec![
            Value::Str(b"OO".to_vec()),
            Value::I64(child),
            Value::I64(parent),
        ],
        children: Vec::new(),
    });
}

fn model_id(doc: &mut Document, name: &str) -> i64 {
    id(&object(doc, "Model", name).values[0])
}

#[test]
fn a_second_parent_or_a_cycle_in_the_connections_is_refused_naming_the_node() {
    // `LeftLeg` connected under `RightArm` too: ufbx would keep the second parent and move the
    // leg to the arm without a word.
    let mut doc = walk_records();
    let (leg, arm) = (
        model_id(&mut doc, "LeftLeg"),
        model_id(&mut doc, "RightArm"),
    );
    connect(&mut doc, leg, arm);
    let err = read_bytes("two.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("node 17 (`LeftLeg`) has two parents (3 (`LeftUpLeg`) and 15 (`RightArm`))"),
        "{err}"
    );
    // `Hips` under its own grandchild: a cycle, refused by ufbx.
    let mut doc = walk_records();
    let (hips, knee) = (model_id(&mut doc, "Hips"), model_id(&mut doc, "LeftLeg"));
    connect(&mut doc, hips, knee);
    let err = read_bytes("cycle.fbx", &doc.to_binary()).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("not a valid FBX file: cyclic node hierarchy"),
        "{err}"
    );
}

/// Reads `bytes` with the keys read by this reader's own pass (where it can) and by ufbx
/// alone, and asserts the same outcome: the same clip (every joint's rotation and translation
/// at every frame to 1e-12, the same timeline, skeleton, notes and stacks) or the same error.
/// Returns whether the fast path read it.
fn both_paths_agree(name: &str, bytes: &[u8]) -> bool {
    let fast = FbxFile::from_slice(bytes);
    let full = FbxFile::from_slice_by_ufbx(bytes);
    let (fast, full) = match (fast, full) {
        (Ok(fast), Ok(full)) => (fast, full),
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string(), "{name}");
            return false;
        }
        (a, b) => panic!("{name}: {a:?} but {b:?}"),
    };
    assert!(full.keys_by_ufbx(), "{name}");
    assert_eq!(fast.animations(), full.animations(), "{name}");
    let ours: Vec<_> = fast.clips().collect();
    let theirs: Vec<_> = full.clips().collect();
    assert_eq!(ours.len(), theirs.len(), "{name}");
    for (a, b) in ours.into_iter().zip(theirs) {
        let (a, b) = match (a, b) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string(), "{name}");
                continue;
            }
            (a, b) => panic!("{name}: {a:?} but {b:?}"),
        };
        assert_eq!(a.notes, b.notes, "{name}");
        assert_eq!(a.animation, b.animation, "{name}");
        assert_eq!(a.clip.skeleton(), b.clip.skeleton(), "{name}");
        assert_eq!(a.clip.timeline(), b.clip.timeline(), "{name}");
        let rotations = a
            .clip
            .all_rotations()
            .iter()
            .zip(b.clip.all_rotations())
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f64::max);
        let translations = a
            .clip
            .all_translations()
            .iter()
            .zip(b.clip.all_translations())
            .map(|(p, q)| (*p - *q).length() / (1.0 + q.length()))
            .fold(0.0, f64::max);
        assert!(
            rotations <= 1e-12 && translations <= 1e-12,
            "{name}: {rotations} {translations}"
        );
    }
    !fast.keys_by_ufbx()
}

/// The `AnimationCurve` record of curve `curve`, to change.
fn curve_record(doc: &mut Document, curve: i64) -> &mut Record {
    doc.record_mut("Objects")
        .children
        .iter_mut()
        .find(|r| id(&r.values[0]) == curve)
        .unwrap()
}

/// The bundled walk with one byte of its first deflated `KeyTime` array changed.
fn walk_with_damaged_deflate() -> Vec<u8> {
    let mut bytes = std::fs::read(bundled("m21-walk.fbx")).unwrap();
    let at = bytes
        .windows(8)
        .position(|w| w == b"KeyTimel")
        .expect("a KeyTime array")
        + 8;
    let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    assert_eq!(word(at + 4), 1, "deflated");
    let stored = word(at + 8);
    bytes[at + 12 + stored / 2] ^= 0x5a;
    bytes
}

#[test]
fn keys_read_by_our_pass_or_by_ufbx_give_the_same_clips_and_errors() {
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    if let Some(shared) = motionenc_testdata::shared_dir() {
        let mut dcc: Vec<PathBuf> = std::fs::read_dir(shared.join("data/dcc"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "fbx"))
            .collect();
        dcc.sort();
        assert!(dcc.len() >= 8, "{dcc:?}");
        for path in dcc {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            files.push((name, std::fs::read(&path).unwrap()));
        }
    }
    // The crafted files of the tests above.
    let doc = walk_records();
    let mut wide = doc.clone();
    wide.version = 7500;
    files.push((String::from("walk-again"), doc.to_binary()));
    files.push((String::from("walk-7500"), wide.to_binary()));
    for (name, bytes) in seeds() {
        files.push((name.to_string(), bytes));
    }
    let mut nan = walk_records();
    let rotation = curves(&nan, "LeftLeg", "Lcl Rotation");
    key_values(&mut nan, rotation[1])[5] = f32::NAN;
    files.push((String::from("nan"), nan.to_binary()));
    let mut grow = walk_records();
    for curve in curves(&grow, "LeftArm", "Lcl Scaling") {
        for (i, x) in key_values(&mut grow, curve).iter_mut().enumerate() {
            *x = 1.0 + i as f32 / 100.0;
        }
    }
    files.push((String::from("grow"), grow.to_binary()));
    let mut spheric = walk_records();
    let hips = object(&mut spheric, "Model", "Hips");
    set_property(hips, "RotationActive", "bool", vec![Value::I32(1)]);
    set_property(hips, "RotationOrder", "enum", vec![Value::I32(6)]);
    files.push((String::from("spheric"), spheric.to_binary()));
    let mut pivot = walk_records();
    let leg = object(&mut pivot, "Model", "LeftLeg");
    set_property(
        leg,
        "RotationPivot",
        "Vector3D",
        vec![Value::F64(0.0), Value::F64(3.0), Value::F64(0.0)],
    );
    files.push((String::from("pivot"), pivot.to_binary()));
    // Cubic keys and extrapolation by repeating: ufbx's, through the full load.
    let mut cubic = walk_records();
    let curve = curves(&cubic, "LeftLeg", "Lcl Rotation")[0];
    let record = curve_record(&mut cubic, curve);
    let Value::I32s(flags) = &mut record.child_mut("KeyAttrFlags").values[0] else {
        panic!("KeyAttrFlags");
    };
    flags.iter_mut().for_each(|f| *f = 0x8);
    files.push((String::from("cubic"), cubic.to_binary()));
    let mut repeat = walk_records();
    let curve = curves(&repeat, "LeftLeg", "Lcl Rotation")[0];
    curve_record(&mut repeat, curve).children.push(Record {
        name: String::from("Post-Extrapolation"),
        values: Vec::new(),
        children: vec![Record {
            name: String::from("Type"),
            values: vec![Value::I32(i32::from(b'R'))],
            children: Vec::new(),
        }],
    });
    files.push((String::from("repeat"), repeat.to_binary()));
    for n in [1, 2, 7] {
        let mut short = walk_records();
        cut(&mut short, n);
        files.push((format!("cut-{n}"), short.to_binary()));
    }
    files.push((String::from("damaged-deflate"), walk_with_damaged_deflate()));
    let bytes = std::fs::read(bundled("m21-walk.fbx")).unwrap();
    for cut in [1000, bytes.len() / 3, bytes.len() / 2, bytes.len() - 200] {
        files.push((format!("walk-cut-at-{cut}"), bytes[..cut].to_vec()));
    }
    files.push((String::from("m21-walk"), bytes));
    // Those our pass does not read: text, a pivot, spheric rotation, cubic keys, extrapolation
    // by repeating, and the files ufbx refuses.
    let by_ufbx = [
        "m21-walk-3keys-ascii.fbx",
        "pivot",
        "spheric",
        "cubic",
        "repeat",
        "damaged-deflate",
    ];
    for (name, bytes) in &files {
        let read_fast = both_paths_agree(name, bytes);
        let expected = !by_ufbx.contains(&name.as_str()) && !name.starts_with("walk-cut-at-");
        assert_eq!(read_fast, expected, "{name}: read by our pass: {read_fast}");
    }
}
