//! The glTF reader on documents built here key by key: every interpolation, sparse and
//! normalized accessors, several animations on other timelines, and each kind of broken file.
//! Real exporters' files are read in the workspace's `tests/gltf_read.rs`.

use base64::Engine as _;
use glam::{DQuat, DVec3};
use serde_json::{json, Value};

use super::{GltfErrorKind, GltfFile};
use crate::formats::NodesError;

/// A glTF document under construction: its JSON and the bytes of its one buffer.
struct Doc {
    json: Value,
    bin: Vec<u8>,
}

impl Doc {
    /// A root `Armature` above `hip` (1 unit up) above `knee` (half a unit down), no rest
    /// rotation.
    fn new() -> Doc {
        Doc {
            json: json!({
                "asset": { "version": "2.0" },
                "nodes": [
                    { "name": "Armature", "children": [1] },
                    { "name": "hip", "translation": [0.0, 1.0, 0.0], "children": [2] },
                    { "name": "knee", "translation": [0.0, -0.5, 0.0] }
                ],
                "scenes": [{ "nodes": [0] }],
                "accessors": [], "bufferViews": [], "animations": []
            }),
            bin: Vec::new(),
        }
    }

    /// Appends `bytes` as a buffer view and an accessor over it; returns the accessor.
    fn accessor(
        &mut self,
        bytes: &[u8],
        component: u32,
        type_: &str,
        count: usize,
        normalized: bool,
    ) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let views = self.json["bufferViews"].as_array_mut().unwrap();
        views.push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() }));
        let view = views.len() - 1;
        let accessors = self.json["accessors"].as_array_mut().unwrap();
        let mut a = json!({ "bufferView": view, "componentType": component, "type": type_, "count": count });
        if normalized {
            a["normalized"] = json!(true);
        }
        accessors.push(a);
        accessors.len() - 1
    }

    fn floats(&mut self, values: &[f32], type_: &str, width: usize) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, type_, values.len() / width, false)
    }

    /// An animation of `channels` (node, path, input, output, interpolation).
    fn animation(&mut self, name: &str, channels: &[(usize, &str, usize, usize, &str)]) {
        let samplers: Vec<Value> = channels
            .iter()
            .map(|&(_, _, input, output, interpolation)| {
                json!({ "input": input, "output": output, "interpolation": interpolation })
            })
            .collect();
        let channels: Vec<Value> = channels
            .iter()
            .enumerate()
            .map(|(s, &(node, path, ..))| json!({ "sampler": s, "target": { "node": node, "path": path } }))
            .collect();
        self.json["animations"]
            .as_array_mut()
            .unwrap()
            .push(json!({ "name": name, "samplers": samplers, "channels": channels }));
    }

    /// The document as `.gltf` JSON with its buffer as a data URI.
    fn gltf(&self) -> Vec<u8> {
        let mut json = self.json.clone();
        let data = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        json["buffers"] = json!([{
            "byteLength": self.bin.len(),
            "uri": format!("data:application/octet-stream;base64,{data}")
        }]);
        serde_json::to_vec(&json).unwrap()
    }

    fn open(&self) -> Result<GltfFile, super::GltfError> {
        GltfFile::from_slice(&self.gltf(), None)
    }
}

fn quat_i16(q: DQuat) -> [u8; 8] {
    let mut out = [0u8; 8];
    for (i, c) in q.to_array().iter().enumerate() {
        let v = (c * 32767.0).round() as i16;
        out[2 * i..2 * i + 2].copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// Two animations: `steps` (a STEP rotation of normalized shorts at 0, 0.5 and 1 s, and a
/// LINEAR translation at 0, 0.25 and 1 s) and `cubic` (a CUBICSPLINE translation, and a sparse
/// rotation of the knee).
fn two_animations() -> Doc {
    let mut doc = Doc::new();
    let t3 = doc.floats(&[0.0, 0.5, 1.0], "SCALAR", 1);
    let turns: Vec<u8> = (0..3)
        .flat_map(|i| quat_i16(DQuat::from_rotation_y(0.5 * f64::from(i))))
        .collect();
    let rot = doc.accessor(&turns, 5122, "VEC4", 3, true);
    let t3b = doc.floats(&[0.0, 0.25, 1.0], "SCALAR", 1);
    let moves = doc.floats(&[0.0, 1.0, 0.0, 0.5, 1.0, 0.0, 2.0, 1.0, 0.0], "VEC3", 3);
    doc.animation(
        "steps",
        &[
            (1, "rotation", t3, rot, "STEP"),
            (1, "translation", t3b, moves, "LINEAR"),
        ],
    );
    // Cubic: keys at 0 and 1 s, (in-tangent, value, out-tangent) per key.
    let t2 = doc.floats(&[0.0, 1.0], "SCALAR", 1);
    let cubic = doc.floats(
        &[
            0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0,
            0.0,
        ],
        "VEC3",
        3,
    );
    // Sparse: two identity rotations, the second replaced by a turn about X.
    let base: Vec<f32> = [0.0, 0.0, 0.0, 1.0].repeat(2);
    let rotations = doc.floats(&base, "VEC4", 4);
    let turn = DQuat::from_rotation_x(0.8).as_quat().to_array();
    let values = doc.floats(&turn, "VEC4", 4);
    let values_view = doc.json["accessors"][values]["bufferView"].clone();
    let index_view = {
        let bytes = 1u16.to_le_bytes();
        let a = doc.accessor(&bytes, 5123, "SCALAR", 1, false);
        doc.json["accessors"][a]["bufferView"].clone()
    };
    doc.json["accessors"][rotations]["sparse"] = json!({
        "count": 1,
        "indices": { "bufferView": index_view, "componentType": 5123 },
        "values": { "bufferView": values_view }
    });
    doc.animation(
        "cubic",
        &[
            (1, "translation", t2, cubic, "CUBICSPLINE"),
            (2, "rotation", t2, rotations, "LINEAR"),
        ],
    );
    doc
}

#[test]
fn step_and_linear_tracks_on_two_timelines_merge_into_one_variable_rate_clip() {
    let file = two_animations().open().unwrap();
    assert_eq!(file.animation_count(), 2);
    let read = file.clip(None).unwrap();
    let clip = &read.clip;
    assert_eq!(
        read.animation.as_ref().unwrap().name.as_deref(),
        Some("steps")
    );
    assert_eq!(clip.timeline().times(), [0.0, 0.25, 0.5, 1.0]);
    assert!(clip.timeline().fps().is_none());
    let hip = clip.skeleton().find("hip").unwrap();
    let turn = |a: f64| DQuat::from_rotation_y(a);
    // STEP holds each key until the next; normalized shorts are read as [-1, 1].
    for (frame, angle) in [(0, 0.0), (1, 0.0), (2, 0.5), (3, 1.0)] {
        let got = clip.rotations(frame)[hip];
        assert!(
            got.angle_between(turn(angle)) < 1e-4,
            "frame {frame}: {got}"
        );
    }
    // LINEAR between the translation's own keys, at the other track's key time too; the
    // `Armature` node above is folded into the hip.
    let at = |f: usize| clip.translations(f)[hip];
    assert!(at(1).distance(DVec3::new(0.5, 1.0, 0.0)) < 1e-6);
    assert!(
        at(2).distance(DVec3::new(1.0, 1.0, 0.0)) < 1e-6,
        "{}",
        at(2)
    );
    assert!(clip.skeleton().joints()[hip].has_position());
}

#[test]
fn cubic_splines_and_sparse_accessors_read_as_gltf_defines_them() {
    let file = two_animations().open().unwrap();
    let index = file.find_animation("cubic").unwrap();
    assert_eq!(file.find_animation("1").unwrap(), index);
    let clip = file.clip(Some(index)).unwrap().clip;
    assert_eq!(clip.frames(), 2);
    let hip = clip.skeleton().find("hip").unwrap();
    assert!(clip.translations(0)[hip].distance(DVec3::new(0.0, 1.0, 0.0)) < 1e-9);
    assert!(clip.translations(1)[hip].distance(DVec3::new(1.0, 1.0, 0.0)) < 1e-9);
    let knee = clip.skeleton().find("knee").unwrap();
    assert!(clip.rotations(0)[knee].angle_between(DQuat::IDENTITY) < 1e-6);
    assert!(clip.rotations(1)[knee].angle_between(DQuat::from_rotation_x(0.8)) < 1e-6);
    // Between the keys, the cubic Hermite with its tangents times the key spacing: at
    // u = 0.5 the value is 0.5 * (0 + 1) + 0.125 * (3 - 0) = 0.875 along X.
    let mut doc = two_animations();
    let t = doc.floats(&[0.0, 0.5, 1.0], "SCALAR", 1);
    let still = doc.floats(&[0.0, 0.0, 0.0, 1.0].repeat(3), "VEC4", 4);
    let animations = doc.json["animations"].as_array_mut().unwrap();
    animations[1]["samplers"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "input": t, "output": still }));
    animations[1]["channels"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "sampler": 2, "target": { "node": 1, "path": "rotation" } }));
    let clip = doc.open().unwrap().clip(Some(1)).unwrap().clip;
    assert_eq!(clip.frames(), 3);
    assert!(
        (clip.translations(1)[hip].x - 0.875).abs() < 1e-6,
        "{}",
        clip.translations(1)[hip]
    );
}

#[test]
fn a_missing_animation_names_those_there_are() {
    let file = two_animations().open().unwrap();
    let err = file.find_animation("jump").unwrap_err().to_string();
    assert_eq!(
        err,
        "no animation `jump`: the file has 2: 0 (`steps`), 1 (`cubic`)"
    );
}

#[test]
fn a_file_without_animation_is_its_rest_pose_and_one_without_a_skeleton_is_an_error() {
    let mut doc = Doc::new();
    doc.json["skins"] = json!([{ "joints": [1, 2] }]);
    let read = doc.open().unwrap().clip(None).unwrap();
    assert_eq!(read.clip.frames(), 1);
    assert_eq!(read.clip.skeleton().len(), 2);
    assert!(read.notes[0].contains("no animation"), "{:?}", read.notes);
    let bare = Doc::new().open().unwrap().clip(None).unwrap_err();
    assert!(matches!(bare.kind, GltfErrorKind::NoSkeleton));
}

#[test]
fn morph_weights_are_ignored_with_a_note_and_animated_scale_is_named() {
    let mut doc = Doc::new();
    let t = doc.floats(&[0.0, 1.0], "SCALAR", 1);
    let w = doc.floats(&[0.0, 1.0], "SCALAR", 1);
    let grow = doc.floats(&[1.0, 1.0, 1.0, 2.0, 2.0, 2.0], "VEC3", 3);
    let r = doc.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "VEC4", 4);
    doc.animation(
        "weights",
        &[
            (2, "weights", t, w, "LINEAR"),
            (1, "rotation", t, r, "LINEAR"),
        ],
    );
    doc.animation("grow", &[(2, "scale", t, grow, "LINEAR")]);
    let file = doc.open().unwrap();
    let read = file.clip(Some(0)).unwrap();
    assert!(
        read.notes.iter().any(|n| n.contains("morph-target weight")),
        "{:?}",
        read.notes
    );
    let err = file.clip(Some(1)).unwrap_err();
    assert!(
        matches!(err.kind, GltfErrorKind::Nodes(NodesError::AnimatedScale { ref node, .. }) if node == "2 (`knee`)"),
        "{err}"
    );
}

/// `doc` after `edit`, opened and read: the error it gives.
fn broken(edit: impl FnOnce(&mut Doc)) -> String {
    let mut doc = two_animations();
    edit(&mut doc);
    match doc.open() {
        Err(e) => e.to_string(),
        Ok(file) => file
            .clip(None)
            .map(|_| String::from("read"))
            .unwrap_or_else(|e| e.to_string()),
    }
}

#[test]
fn broken_files_are_errors_that_say_where() {
    // An accessor that reads past its buffer view.
    let e = broken(|d| d.json["accessors"][1]["count"] = json!(300));
    assert!(
        e.contains("accessor 1 needs 2400 bytes of buffer view 1, which has 24"),
        "{e}"
    );
    // A count no file could hold: refused before anything is allocated.
    let e = broken(|d| d.json["accessors"][0]["count"] = json!(1u64 << 60));
    assert!(e.contains("accessor 0"), "{e}");
    // A node that is its own ancestor, and one with two parents.
    let e = broken(|d| d.json["nodes"][2]["children"] = json!([1]));
    assert!(e.contains("two parents") || e.contains("cycle"), "{e}");
    let e = broken(|d| d.json["nodes"][0]["children"] = json!([1, 2]));
    assert!(e.contains("node 2 (`knee`) has two parents"), "{e}");
    let e = broken(|d| {
        d.json["nodes"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .for_each(|n| n["children"] = json!([0]))
    });
    assert!(e.contains("two parents") || e.contains("cycle"), "{e}");
    // Keys that are not numbers, times that go back.
    let e = broken(|d| {
        let at = d.json["bufferViews"][3]["byteOffset"].as_u64().unwrap() as usize;
        d.bin[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    assert!(e.contains("sampler 1") && e.contains("not finite"), "{e}");
    let e = broken(|d| {
        let at = d.json["bufferViews"][0]["byteOffset"].as_u64().unwrap() as usize;
        d.bin[at + 4..at + 8].copy_from_slice(&2.0f32.to_le_bytes());
    });
    assert!(e.contains("goes back from 2 s"), "{e}");
    // Indices out of range, JSON that is not glTF, a buffer shorter than its views.
    let e = broken(|d| d.json["animations"][0]["channels"][0]["target"]["node"] = json!(9));
    assert!(
        e.contains("animations[0].channels[0].target.node") && e.contains("index out of range"),
        "{e}"
    );
    let e = broken(|d| d.json["accessors"][0]["componentType"] = json!("five"));
    assert!(e.starts_with("line 1: not valid glTF JSON"), "{e}");
    let e = broken(|d| d.bin.truncate(8));
    assert!(
        e.contains("buffer view 0 spans bytes 0..12 of buffer 0, which has 8"),
        "{e}"
    );
}

#[test]
fn glb_and_foreign_bytes_are_told_apart() {
    let e = GltfFile::from_slice(b"\x89PNG\r\n\x1a\n", None)
        .unwrap_err()
        .to_string();
    assert_eq!(e, "not a glTF file: this is a PNG image");
    let e = GltfFile::from_slice(b"glTF\x02\0\0\0\xff\0\0\0", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("truncated .glb"), "{e}");
    let e = GltfFile::from_slice(b"", None).unwrap_err().to_string();
    assert!(e.contains("not a glTF file"), "{e}");
}

#[test]
#[cfg(feature = "bvh")]
fn the_bundled_blender_export_reads_back_as_its_bvh() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/data/");
    let file = GltfFile::open(format!("{root}m21-walk.glb")).unwrap();
    let gltf = file.clip(None).unwrap().clip;
    let bvh = crate::formats::bvh::read(format!("{root}m21-walk.bvh")).unwrap();
    assert!(gltf.skeleton().same_topology(bvh.skeleton()));
    let (a, b) = (
        crate::fk::clip_world_positions(&gltf),
        crate::fk::clip_world_positions(&bvh),
    );
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max);
    // Blender bakes bone-space transforms in single precision (shared/data/dcc/README.md).
    assert!(worst < 1e-3, "{worst}");
    // Rotations come back in the BVH's convention, not Blender's bone frames.
    for f in [0, 80, 161] {
        for (p, q) in gltf.rotations(f).iter().zip(bvh.rotations(f)) {
            assert!(p.angle_between(*q) < 1e-3, "frame {f}");
        }
    }
}
