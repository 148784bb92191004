//! Writing a clip onto a character's own glTF file: everything in the file (meshes, skins,
//! materials, textures, extensions) is kept byte for byte in its JSON and buffer, and its
//! animations are replaced by the clip, whose joints are matched to the character's by name.
//!
//! The clip's rotations are in the BVH convention (identity at rest), the character's nodes
//! have rest rotations of their own; each joint is turned back into its node's frame (the
//! inverse of what reading does), so the clip plays on the character as it played on its own
//! skeleton. The root goes through the world where the clip's goes, scaled from the clip's units
//! to the character's by the two figures' sizes; a joint below it that the clip translates moves
//! from the character's rest offset as the clip's moves from its own, so a character of other
//! proportions keeps its own bones.

use std::path::Path;

use serde_json::{json, Value};

use super::error::{GltfError, GltfErrorKind as Kind};
use super::glb;
use super::read::GltfFile;
use super::write::Export;
use crate::clip::Clip;
use crate::skeleton::{Joint, Skeleton};
use crate::units::figure_size;

/// How far (degrees) a bone of the clip's rest pose may point from the character's: beyond
/// it, the clip's rotations would not pose the character as they posed the clip's skeleton.
const MAX_REST_ANGLE_DEG: f64 = 5.0;

/// The `.glb` bytes of the character at `path` animated by `clip` (its animations replaced
/// by one called `name`).
pub fn write_onto(clip: &Clip, path: &Path, name: &str) -> Result<Vec<u8>, GltfError> {
    let read_error = |e| GltfError::at(path, Kind::Io(e));
    let bytes = std::fs::read(path).map_err(read_error)?;
    let character = GltfFile::at(&bytes, path)?;
    let rig = character.rig()?;
    let posed = pose(clip, &rig.clip, &rig.frames, path)?;
    let nodes: Vec<usize> = (0..rig.frames.len()).map(|k| rig.frames.node(k)).collect();
    let export = |source| GltfError::at(path, Kind::Onto(Box::new(source)));
    let animation = Export::animation_for(&posed, &nodes, name).map_err(export)?;
    merge(&bytes, path, &animation).map_err(|e| match e {
        Merge::Export(source) => export(source),
        Merge::Onto(e) => e,
    })
}

enum Merge {
    Export(GltfError),
    Onto(GltfError),
}

/// The clip as the character's nodes move: one joint per joint of the character, in the
/// file's convention and units.
fn pose(
    clip: &Clip,
    character: &Clip,
    frames: &crate::formats::nodes::RestFrames,
    path: &Path,
) -> Result<Clip, GltfError> {
    let ours = clip.skeleton();
    let theirs = character.skeleton();
    // The character's joint of each of the clip's joints.
    let mut matched = vec![None; theirs.len()];
    for (j, joint) in ours.joints().iter().enumerate() {
        let k = theirs.find(&joint.name).ok_or_else(|| {
            let joint = joint.name.clone();
            GltfError::at(path, Kind::MissingJoint { joint })
        })?;
        let name = |s: &Skeleton, p: Option<usize>| {
            p.map_or_else(|| String::from("nothing"), |p| s.joints()[p].name.clone())
        };
        let (a, b) = (
            name(ours, joint.parent),
            name(theirs, theirs.joints()[k].parent),
        );
        if a != b {
            let joint = joint.name.clone();
            let parent = Kind::Parent {
                joint,
                ours: a,
                theirs: b,
            };
            return Err(GltfError::at(path, parent));
        }
        matched[k] = Some(j);
    }
    let scale = figure_size(theirs) / figure_size(ours).max(f64::MIN_POSITIVE);
    for (k, joint) in theirs.joints().iter().enumerate() {
        let Some(j) = matched[k] else { continue };
        let (a, b) = (ours.joints()[j].offset, joint.offset);
        let long = 0.01 * figure_size(theirs);
        if joint.parent.is_some() && a.length() * scale > long && b.length() > long {
            let angle = a.angle_between(b).to_degrees();
            if angle > MAX_REST_ANGLE_DEG {
                let joint = joint.name.clone();
                return Err(GltfError::at(path, Kind::RestPose { joint, angle }));
            }
        }
    }
    let n = theirs.len();
    let mut rotations = Vec::with_capacity(n * clip.frames());
    let mut translations = Vec::with_capacity(n * clip.frames());
    for f in 0..clip.frames() {
        for (k, joint) in theirs.joints().iter().enumerate() {
            let (q, t) = match matched[k] {
                // A root goes where the clip's goes, to scale; a joint below it moves from
                // the character's own rest offset as the clip's moves from its.
                Some(j) if joint.parent.is_none() => {
                    (clip.rotations(f)[j], clip.translations(f)[j] * scale)
                }
                Some(j) => {
                    let moved = clip.translations(f)[j] - ours.joints()[j].offset;
                    (clip.rotations(f)[j], joint.offset + moved * scale)
                }
                None => (character.rotations(0)[k], joint.offset),
            };
            let (q, t) = frames.to_file(k, q, t);
            rotations.push(q);
            translations.push(t);
        }
    }
    let skeleton = Skeleton::new(
        theirs
            .joints()
            .iter()
            .enumerate()
            .map(|(k, joint)| Joint {
                // Translation channels where the clip moves the joint.
                channels: match matched[k] {
                    Some(j) if ours.joints()[j].has_position() => ours.joints()[j].channels.clone(),
                    _ => joint
                        .channels
                        .iter()
                        .copied()
                        .filter(|c| c.is_rotation())
                        .collect(),
                },
                ..joint.clone()
            })
            .collect(),
    )
    .expect("the character's own skeleton");
    Ok(
        Clip::new(skeleton, clip.timeline().clone(), rotations, translations)
            .expect("finite transforms of finite clips"),
    )
}

/// The character's `.glb` (or self-contained `.gltf`) with its animations replaced by
/// `animation`'s, whose buffer is appended to the file's.
fn merge(bytes: &[u8], path: &Path, animation: &Export) -> Result<Vec<u8>, Merge> {
    let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
        let g = glb::split(bytes).expect("read as glTF above");
        (g.json, g.bin)
    } else {
        (bytes, None)
    };
    let mut doc: Value = serde_json::from_slice(json_bytes).expect("read as glTF above");
    let ours = serde_json::to_value(animation.document()).expect("glTF JSON");
    let mut bin: Vec<u8> = bin.map(<[u8]>::to_vec).unwrap_or_default();

    // Our data goes into buffer 0, the .glb's own (made if the file has none).
    let buffers = doc["buffers"].as_array_mut();
    match buffers {
        None => doc["buffers"] = json!([{ "byteLength": 0 }]),
        Some(b) if b.is_empty() => b.push(json!({ "byteLength": 0 })),
        Some(b) if b[0].get("uri").is_some() => {
            return Err(Merge::Onto(GltfError::at(path, Kind::NotSelfContained)))
        }
        Some(_) => {}
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    let base = bin.len();
    bin.extend_from_slice(animation.bin());
    doc["buffers"][0]["byteLength"] = json!(bin.len());

    let count = |doc: &Value, key: &str| doc[key].as_array().map_or(0, Vec::len);
    let (views, accessors) = (count(&doc, "bufferViews"), count(&doc, "accessors"));
    for mut view in ours["bufferViews"].as_array().cloned().unwrap_or_default() {
        view["buffer"] = json!(0);
        let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize + base;
        view["byteOffset"] = json!(offset);
        push(&mut doc, "bufferViews", view);
    }
    for mut accessor in ours["accessors"].as_array().cloned().unwrap_or_default() {
        if let Some(v) = accessor["bufferView"].as_u64() {
            accessor["bufferView"] = json!(v as usize + views);
        }
        push(&mut doc, "accessors", accessor);
    }
    let mut animations = ours["animations"].clone();
    for animation in animations.as_array_mut().into_iter().flatten() {
        for sampler in animation["samplers"].as_array_mut().into_iter().flatten() {
            for key in ["input", "output"] {
                let a = sampler[key].as_u64().unwrap_or(0) as usize;
                sampler[key] = json!(a + accessors);
            }
        }
    }
    doc["animations"] = animations;

    let json = serde_json::to_vec(&doc).expect("JSON");
    let total = 12 + 8 + json.len().next_multiple_of(4) + 8 + bin.len();
    let length = u32::try_from(total).map_err(|_| Merge::Export(Kind::TooLarge(total).into()))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length,
        },
        json: std::borrow::Cow::Owned(json),
        bin: Some(std::borrow::Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| Merge::Export(Kind::Glb(e).into()))
}

fn push(doc: &mut Value, key: &str, item: Value) {
    match doc[key].as_array_mut() {
        Some(list) => list.push(item),
        None => doc[key] = json!([item]),
    }
}
