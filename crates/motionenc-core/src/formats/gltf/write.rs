//! Writing a clip as glTF 2.0: the document and its buffer, as `.glb` or `.gltf` + `.bin`.

use std::borrow::Cow;
use std::collections::BTreeMap;

use glam::{Mat4, Vec3};
use gltf_json as json;
use json::accessor::{ComponentType, GenericComponentType, Type};
use json::animation::{Interpolation, Property};
use json::buffer::Target;
use json::validation::{Checked::Valid, USize64};
use json::Index;

use super::error::{GltfError, GltfErrorKind as Kind};
use crate::clip::Clip;
use crate::rotation::make_sign_consistent;
use crate::skeleton::Skeleton;
use crate::units::{figure_size, metres_per_unit, rest_positions};

/// What geometry, besides the animated joint nodes, the file gets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MeshKind {
    /// Joint nodes only (engines retarget from them; viewers show nothing).
    #[default]
    None,
    /// A skinned box per bone, so any viewer shows a moving stick figure.
    Sticks,
}

/// How to export a clip.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportOptions {
    /// Metres per file unit; `None` guesses it with
    /// [`Skeleton::metres_per_unit`](crate::Skeleton::metres_per_unit).
    pub scale: Option<f64>,
    /// Geometry to add.
    pub mesh: MeshKind,
    /// Name of the animation (e.g. the source file's stem).
    pub animation_name: String,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            scale: None,
            mesh: MeshKind::None,
            animation_name: String::from("motion"),
        }
    }
}

/// A glTF document built from a clip and its binary buffer, ready to be written either way.
#[derive(Clone, Debug)]
pub struct Export {
    root: json::Root,
    bin: Vec<u8>,
}

impl Export {
    /// Builds the document of `clip`.
    pub fn new(clip: &Clip, options: &ExportOptions) -> Result<Export, GltfError> {
        let scale = options
            .scale
            .unwrap_or_else(|| metres_per_unit(clip.skeleton()));
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Kind::BadScale(scale).into());
        }
        let mut builder = Builder::new();
        let nodes = builder.nodes(clip.skeleton(), scale);
        builder.animation(clip, scale, &nodes, &options.animation_name)?;
        let mut scene_nodes: Vec<_> = clip
            .skeleton()
            .joints()
            .iter()
            .zip(&nodes)
            .filter(|(j, _)| j.parent.is_none())
            .map(|(_, n)| *n)
            .collect();
        if options.mesh == MeshKind::Sticks {
            if scene_nodes.len() != 1 {
                return Err(Kind::SkinNeedsOneRoot(scene_nodes.len()).into());
            }
            scene_nodes.push(builder.sticks(clip.skeleton(), scale, &nodes));
        }
        builder.root.push(json::Scene {
            extensions: None,
            extras: Default::default(),
            name: Some(String::from("scene")),
            nodes: scene_nodes,
        });
        builder.root.scene = Some(Index::new(0));
        Ok(builder.finish())
    }

    /// Only the animation of `clip`, in file units, its channels aimed at the nodes `nodes`
    /// (one per joint) of another document: what [`super::write_onto`] merges into a
    /// character's file.
    pub(super) fn animation_for(
        clip: &Clip,
        nodes: &[usize],
        name: &str,
    ) -> Result<Export, GltfError> {
        let mut builder = Builder::new();
        let nodes: Vec<_> = nodes
            .iter()
            .map(|&n| Index::new(u32::try_from(n).unwrap_or(u32::MAX)))
            .collect();
        builder.animation(clip, 1.0, &nodes, name)?;
        Ok(builder.finish())
    }

    /// The glTF document (its buffer has no URI: it is the .glb's BIN chunk).
    #[must_use]
    pub fn document(&self) -> &json::Root {
        &self.root
    }

    /// The binary buffer: keys, values and geometry.
    #[must_use]
    pub fn bin(&self) -> &[u8] {
        &self.bin
    }

    /// The whole file as binary glTF (`.glb`).
    pub fn to_glb(&self) -> Result<Vec<u8>, GltfError> {
        let json = self.root.to_vec().map_err(Kind::WriteJson)?;
        let total = 12 + 8 + json.len().next_multiple_of(4) + 8 + self.bin.len();
        let length = u32::try_from(total).map_err(|_| Kind::TooLarge(total))?;
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length,
            },
            json: Cow::Owned(json),
            bin: Some(Cow::Borrowed(&self.bin)),
        };
        glb.to_vec().map_err(|e| Kind::Glb(e).into())
    }

    /// The JSON of a `.gltf` whose buffer is the external file at `bin_uri` (a relative URI,
    /// e.g. the `.bin` file's name, percent-encoded here). Write [`Export::bin`] to that file.
    pub fn to_gltf(&self, bin_uri: &str) -> Result<Vec<u8>, GltfError> {
        let mut root = self.root.clone();
        let encoded = percent_encoding::utf8_percent_encode(bin_uri, URI_RESERVED).to_string();
        root.buffers[0].uri = Some(encoded);
        Ok(root.to_vec_pretty().map_err(Kind::WriteJson)?)
    }
}

/// Characters that must be escaped in a relative URI path segment.
const URI_RESERVED: &percent_encoding::AsciiSet = &percent_encoding::NON_ALPHANUMERIC
    .remove(b'-')
    .remove(b'_')
    .remove(b'.')
    .remove(b'~');

/// Accumulates the document and its buffer; every buffer view starts 4-byte aligned.
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

/// Element data of an accessor.
enum Data<'a> {
    F32(&'a [f32]),
    U16(&'a [u16]),
    U32(&'a [u32]),
}

impl Builder {
    fn new() -> Builder {
        let mut root = json::Root::default();
        root.asset.generator = Some(format!("motionenc {}", env!("CARGO_PKG_VERSION")));
        root.push(json::Buffer {
            byte_length: USize64(0),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        Builder {
            root,
            bin: Vec::new(),
        }
    }

    fn finish(mut self) -> Export {
        self.root.buffers[0].byte_length = USize64::from(self.bin.len());
        Export {
            root: self.root,
            bin: self.bin,
        }
    }

    /// Appends `data` as its own buffer view and returns an accessor of `count` elements of
    /// type `type_` over it, with per-component min/max when `bounds` (float data only).
    fn accessor(
        &mut self,
        data: Data<'_>,
        type_: Type,
        target: Option<Target>,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let offset = self.bin.len();
        let (component, values) = match data {
            Data::F32(v) => {
                self.bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
                (ComponentType::F32, v.len())
            }
            Data::U16(v) => {
                self.bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
                (ComponentType::U16, v.len())
            }
            Data::U32(v) => {
                self.bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
                (ComponentType::U32, v.len())
            }
        };
        let byte_length = self.bin.len() - offset;
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let width = type_.multiplicity();
        let (min, max) = match (&data, bounds) {
            (Data::F32(v), true) => {
                let mut lo = vec![f32::INFINITY; width];
                let mut hi = vec![f32::NEG_INFINITY; width];
                for element in v.chunks_exact(width) {
                    for (c, x) in element.iter().enumerate() {
                        lo[c] = lo[c].min(*x);
                        hi[c] = hi[c].max(*x);
                    }
                }
                (Some(json::Value::from(lo)), Some(json::Value::from(hi)))
            }
            _ => (None, None),
        };
        let view = self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(byte_length),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        });
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(values / width),
            component_type: Valid(GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// One node per joint, named as the joint, at its rest offset, children linked.
    fn nodes(&mut self, skeleton: &Skeleton, scale: f64) -> Vec<Index<json::Node>> {
        let first = self.root.nodes.len();
        let index = |j: usize| Index::new(u32::try_from(first + j).unwrap_or(u32::MAX));
        for (j, joint) in skeleton.joints().iter().enumerate() {
            let children: Vec<_> = skeleton
                .joints()
                .iter()
                .enumerate()
                .filter(|(_, c)| c.parent == Some(j))
                .map(|(c, _)| index(c))
                .collect();
            self.root.push(json::Node {
                name: Some(joint.name.clone()),
                translation: Some((joint.offset * scale).as_vec3().to_array()),
                children: (!children.is_empty()).then_some(children),
                ..Default::default()
            });
        }
        (0..skeleton.len()).map(index).collect()
    }

    /// The clip's animation: shared key times, a rotation channel per joint, a translation
    /// channel per joint with position channels.
    fn animation(
        &mut self,
        clip: &Clip,
        scale: f64,
        nodes: &[Index<json::Node>],
        name: &str,
    ) -> Result<(), GltfError> {
        let timeline = clip.timeline();
        let start = timeline.time(0);
        let times: Vec<f32> = (0..clip.frames())
            .map(|i| (timeline.time(i) - start) as f32)
            .collect();
        if let Some(frame) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Kind::TimesCollapse {
                frame,
                time: timeline.time(frame + 1),
            }
            .into());
        }
        let input = self.accessor(Data::F32(&times), Type::Scalar, None, true);

        let joints = clip.skeleton().joints();
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut keys = Vec::with_capacity(clip.frames());
        let mut values: Vec<f32> = Vec::with_capacity(clip.frames() * 4);
        for (j, joint) in joints.iter().enumerate() {
            keys.clear();
            keys.extend((0..clip.frames()).map(|f| clip.rotations(f)[j]));
            make_sign_consistent(&mut keys);
            values.clear();
            values.extend(keys.iter().flat_map(|q| q.as_quat().normalize().to_array()));
            let output = self.accessor(Data::F32(&values), Type::Vec4, None, false);
            self.channel(
                &mut samplers,
                &mut channels,
                input,
                output,
                nodes[j],
                Property::Rotation,
            );

            if joint.has_position() {
                values.clear();
                values.extend(
                    (0..clip.frames())
                        .flat_map(|f| (clip.translations(f)[j] * scale).as_vec3().to_array()),
                );
                let output = self.accessor(Data::F32(&values), Type::Vec3, None, false);
                self.channel(
                    &mut samplers,
                    &mut channels,
                    input,
                    output,
                    nodes[j],
                    Property::Translation,
                );
            }
        }
        self.root.push(json::Animation {
            name: Some(String::from(name)),
            channels,
            samplers,
            extensions: None,
            extras: Default::default(),
        });
        Ok(())
    }

    fn channel(
        &mut self,
        samplers: &mut Vec<json::animation::Sampler>,
        channels: &mut Vec<json::animation::Channel>,
        input: Index<json::Accessor>,
        output: Index<json::Accessor>,
        node: Index<json::Node>,
        path: Property,
    ) {
        let sampler = Index::push(
            samplers,
            json::animation::Sampler {
                input,
                output,
                interpolation: Valid(Interpolation::Linear),
                extensions: None,
                extras: Default::default(),
            },
        );
        channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                node,
                path: Valid(path),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        });
    }

    /// A skinned mesh of one box per bone (parent joint to child joint, joint to end site),
    /// each bound rigidly to the joint it hangs from, in the rest pose. Returns its node.
    fn sticks(
        &mut self,
        skeleton: &Skeleton,
        scale: f64,
        nodes: &[Index<json::Node>],
    ) -> Index<json::Node> {
        let world: Vec<Vec3> = rest_positions(skeleton)
            .iter()
            .map(|p| (*p * scale).as_vec3())
            .collect();
        let mut bones: Vec<(usize, Vec3, Vec3)> = Vec::new();
        for (j, joint) in skeleton.joints().iter().enumerate() {
            if let Some(p) = joint.parent {
                bones.push((p, world[p], world[j]));
            }
            if let Some(end) = joint.end_site {
                bones.push((j, world[j], world[j] + (end * scale).as_vec3()));
            }
        }
        let thickness = 0.02 * (figure_size(skeleton) * scale) as f32;
        let mut mesh = StickMesh::default();
        for (joint, a, b) in bones {
            mesh.push_box(joint, a, b, thickness);
        }

        let positions = self.accessor(
            Data::F32(&mesh.positions),
            Type::Vec3,
            Some(Target::ArrayBuffer),
            true,
        );
        let normals = self.accessor(
            Data::F32(&mesh.normals),
            Type::Vec3,
            Some(Target::ArrayBuffer),
            false,
        );
        let joints = self.accessor(
            Data::U16(&mesh.joints),
            Type::Vec4,
            Some(Target::ArrayBuffer),
            false,
        );
        let weights = self.accessor(
            Data::F32(&mesh.weights),
            Type::Vec4,
            Some(Target::ArrayBuffer),
            false,
        );
        let indices = self.accessor(
            Data::U32(&mesh.indices),
            Type::Scalar,
            Some(Target::ElementArrayBuffer),
            false,
        );
        // Bind pose = rest pose: every joint unrotated at its rest position.
        let inverse_bind: Vec<f32> = world
            .iter()
            .flat_map(|p| Mat4::from_translation(-*p).to_cols_array())
            .collect();
        let inverse_bind = self.accessor(Data::F32(&inverse_bind), Type::Mat4, None, false);

        let material = self.root.push(json::Material {
            name: Some(String::from("stick")),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([0.8, 0.55, 0.3, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.7),
                ..Default::default()
            },
            ..Default::default()
        });
        let attributes = BTreeMap::from([
            (Valid(json::mesh::Semantic::Positions), positions),
            (Valid(json::mesh::Semantic::Normals), normals),
            (Valid(json::mesh::Semantic::Joints(0)), joints),
            (Valid(json::mesh::Semantic::Weights(0)), weights),
        ]);
        let mesh_index = self.root.push(json::Mesh {
            name: Some(String::from("sticks")),
            primitives: vec![json::mesh::Primitive {
                attributes,
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
                extensions: None,
                extras: Default::default(),
            }],
            weights: None,
            extensions: None,
            extras: Default::default(),
        });
        let root_joint = skeleton
            .joints()
            .iter()
            .position(|j| j.parent.is_none())
            .map(|r| nodes[r]);
        let skin = self.root.push(json::Skin {
            name: Some(String::from("skeleton")),
            inverse_bind_matrices: Some(inverse_bind),
            joints: nodes.to_vec(),
            skeleton: root_joint,
            extensions: None,
            extras: Default::default(),
        });
        self.root.push(json::Node {
            name: Some(String::from("sticks")),
            mesh: Some(mesh_index),
            skin: Some(skin),
            ..Default::default()
        })
    }
}

/// Triangles of the stick figure in the bind pose, four vertices per box face (flat normals).
#[derive(Default)]
struct StickMesh {
    positions: Vec<f32>,
    normals: Vec<f32>,
    joints: Vec<u16>,
    weights: Vec<f32>,
    indices: Vec<u32>,
}

impl StickMesh {
    /// A box from `a` to `b`, `thickness` wide (tapered to a quarter of the bone's length for
    /// short bones such as fingers), bound to `joint`. Zero-length bones are skipped.
    fn push_box(&mut self, joint: usize, a: Vec3, b: Vec3, thickness: f32) {
        let axis = b - a;
        let length = axis.length();
        if length <= f32::EPSILON * 16.0 {
            return;
        }
        let w = axis / length;
        let half = 0.5 * thickness.min(0.25 * length);
        let u = w.any_orthonormal_vector() * half;
        let v = w.cross(u.normalize()) * half;
        // The eight corners, bit 0: +u, bit 1: +v, bit 2: at b.
        let corner = |i: usize| {
            let base = if i & 4 == 0 { a } else { b };
            base + if i & 1 == 0 { -u } else { u } + if i & 2 == 0 { -v } else { v }
        };
        // Each face as four corners counter-clockwise seen from outside, and its normal.
        let un = u.normalize();
        let vn = v.normalize();
        let faces = [
            ([1, 3, 7, 5], un),
            ([0, 4, 6, 2], -un),
            ([2, 6, 7, 3], vn),
            ([0, 1, 5, 4], -vn),
            ([4, 5, 7, 6], w),
            ([0, 2, 3, 1], -w),
        ];
        let joint = u16::try_from(joint).unwrap_or(u16::MAX);
        for (quad, normal) in faces {
            let first = u32::try_from(self.positions.len() / 3).unwrap_or(u32::MAX);
            for c in quad {
                self.positions.extend(corner(c).to_array());
                self.normals.extend(normal.to_array());
                self.joints.extend([joint, 0, 0, 0]);
                self.weights.extend([1.0, 0.0, 0.0, 0.0]);
            }
            self.indices
                .extend([first, first + 1, first + 2, first, first + 2, first + 3]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fk;
    use crate::skeleton::{Channel, Joint};
    use crate::timeline::Timeline;
    use glam::{DQuat, DVec3};

    const SIX: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Zrotation,
        Channel::Xrotation,
        Channel::Yrotation,
    ];

    /// A small figure in centimetres, Mixamo-style names, the root and one arm joint with
    /// position channels; keys with flipped signs every other frame.
    fn figure(frames: usize) -> Clip {
        let joint = |name: &str, parent, offset: [f64; 3], six: bool| Joint {
            name: String::from(name),
            parent,
            offset: DVec3::from_array(offset),
            channels: if six { SIX.to_vec() } else { SIX[3..].to_vec() },
            end_site: None,
        };
        let mut joints = vec![
            joint("mixamorig:Hips", None, [0.0, 95.0, 0.0], true),
            joint("mixamorig:Spine", Some(0), [0.0, 30.0, 0.0], false),
            joint("mixamorig:Head", Some(1), [0.0, 40.0, 0.0], false),
            joint("mixamorig:LeftArm", Some(1), [20.0, 25.0, 0.0], true),
            joint("mixamorig:LeftLeg", Some(0), [10.0, -5.0, 0.0], false),
            joint("mixamorig:LeftFoot", Some(4), [0.0, -85.0, 0.0], false),
        ];
        joints[2].end_site = Some(DVec3::new(0.0, 15.0, 0.0));
        joints[5].end_site = Some(DVec3::new(0.0, -5.0, 12.0));
        let skeleton = Skeleton::new(joints).unwrap();
        let n = skeleton.len();
        let mut rotations = Vec::new();
        let mut translations = Vec::new();
        for f in 0..frames {
            let t = f as f64 / 30.0;
            for (j, joint) in skeleton.joints().iter().enumerate() {
                let q = DQuat::from_euler(
                    glam::EulerRot::ZXY,
                    0.3 * (2.0 * t + j as f64).sin(),
                    0.8 * (3.0 * t).cos(),
                    0.2 * j as f64 * t,
                );
                rotations.push(if (f + j) % 2 == 0 { q } else { -q });
                translations.push(if joint.has_position() {
                    joint.offset + DVec3::new(50.0 * t, 3.0 * (5.0 * t).sin(), -10.0 * t)
                } else {
                    joint.offset
                });
            }
        }
        assert_eq!(rotations.len(), frames * n);
        let timeline = Timeline::uniform(0.5, 1.0 / 30.0, frames).unwrap();
        Clip::new(skeleton, timeline, rotations, translations).unwrap()
    }

    fn export_glb(clip: &Clip, options: &ExportOptions) -> (gltf::Document, Vec<u8>) {
        let glb = Export::new(clip, options).unwrap().to_glb().unwrap();
        let file = gltf::Gltf::from_slice(&glb).unwrap();
        let blob = file.blob.clone().unwrap();
        (file.document, blob)
    }

    /// Evaluates the exported animation at key `k` (LINEAR keys are the frames themselves) with
    /// the glTF node transforms and returns world positions of the joint nodes.
    fn gltf_world_positions(doc: &gltf::Document, blob: &[u8], k: usize, n: usize) -> Vec<DVec3> {
        let mut translation: Vec<Vec3> = Vec::new();
        let mut rotation: Vec<glam::Quat> = Vec::new();
        for node in doc.nodes().take(n) {
            let (t, r, _) = node.transform().decomposed();
            translation.push(Vec3::from_array(t));
            rotation.push(glam::Quat::from_array(r));
        }
        let animation = doc.animations().next().unwrap();
        for channel in animation.channels() {
            let reader = channel.reader(|_| Some(blob));
            let j = channel.target().node().index();
            match reader.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Rotations(r) => {
                    rotation[j] = glam::Quat::from_array(r.into_f32().nth(k).unwrap());
                }
                gltf::animation::util::ReadOutputs::Translations(t) => {
                    translation[j] = Vec3::from_array(t.into_iter().nth(k).unwrap());
                }
                _ => panic!("unexpected channel"),
            }
        }
        let mut world_pos = vec![Vec3::ZERO; n];
        let mut world_rot = vec![glam::Quat::IDENTITY; n];
        for node in doc.nodes().take(n) {
            let j = node.index();
            for child in node.children() {
                let c = child.index();
                world_pos[c] = world_pos[j] + world_rot[j] * translation[c];
                world_rot[c] = world_rot[j] * rotation[c];
            }
            // Roots come first (parents-first order), so they are set before their children.
            if doc.scenes().next().unwrap().nodes().any(|r| r.index() == j) {
                world_pos[j] = translation[j];
                world_rot[j] = rotation[j];
                for child in node.children() {
                    let c = child.index();
                    world_pos[c] = world_pos[j] + world_rot[j] * translation[c];
                    world_rot[c] = world_rot[j] * rotation[c];
                }
            }
        }
        world_pos.iter().map(|p| p.as_dvec3()).collect()
    }

    #[test]
    fn nodes_keep_names_hierarchy_and_scaled_offsets() {
        let clip = figure(10);
        let (doc, _) = export_glb(&clip, &ExportOptions::default());
        let names: Vec<_> = doc.nodes().map(|n| n.name().unwrap().to_owned()).collect();
        let joints: Vec<_> = clip
            .skeleton()
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect();
        assert_eq!(names, joints);
        let spine = doc.nodes().nth(1).unwrap();
        let children: Vec<_> = spine.children().map(|c| c.index()).collect();
        assert_eq!(children, [2, 3]);
        // Centimetres detected: offsets in metres.
        let (t, r, s) = doc.nodes().nth(3).unwrap().transform().decomposed();
        assert_eq!(t, [0.2, 0.25, 0.0]);
        assert_eq!((r, s), ([0.0, 0.0, 0.0, 1.0], [1.0; 3]));
        let scene = doc.default_scene().unwrap();
        assert_eq!(scene.nodes().map(|n| n.index()).collect::<Vec<_>>(), [0]);
    }

    #[test]
    fn one_linear_rotation_channel_per_joint_and_translations_where_positions() {
        let frames = 17;
        let clip = figure(frames);
        let (doc, blob) = export_glb(&clip, &ExportOptions::default());
        let animation = doc.animations().next().unwrap();
        assert_eq!(animation.name(), Some("motion"));
        let mut rotated = Vec::new();
        let mut translated = Vec::new();
        for channel in animation.channels() {
            assert_eq!(
                channel.sampler().interpolation(),
                gltf::animation::Interpolation::Linear
            );
            let input = channel.sampler().input();
            assert_eq!(input.count(), frames);
            let max = input.max().unwrap()[0].as_f64().unwrap();
            assert!((max - 16.0 / 30.0).abs() < 1e-6, "{max}");
            assert_eq!(input.min().unwrap()[0].as_f64(), Some(0.0));
            let reader = channel.reader(|_| Some(&blob));
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            assert!((times[5] - 5.0 / 30.0).abs() < 1e-6);
            let j = channel.target().node().index();
            match channel.target().property() {
                gltf::animation::Property::Rotation => rotated.push(j),
                gltf::animation::Property::Translation => translated.push(j),
                other => panic!("unexpected {other:?}"),
            }
        }
        assert_eq!(rotated, (0..6).collect::<Vec<_>>());
        assert_eq!(translated, [0, 3]);
    }

    #[test]
    fn rotation_keys_are_the_clip_rotations_sign_consistent() {
        let clip = figure(12);
        let (doc, blob) = export_glb(&clip, &ExportOptions::default());
        let animation = doc.animations().next().unwrap();
        for channel in animation.channels() {
            let j = channel.target().node().index();
            let reader = channel.reader(|_| Some(&blob));
            if let gltf::animation::util::ReadOutputs::Rotations(r) = reader.read_outputs().unwrap()
            {
                let keys: Vec<glam::Quat> = r.into_f32().map(glam::Quat::from_array).collect();
                assert_eq!(keys.len(), 12);
                for (f, key) in keys.iter().enumerate() {
                    let q = clip.rotations(f)[j].as_quat();
                    assert!(key.dot(q).abs() > 1.0 - 1e-6, "joint {j} frame {f}");
                    assert!((key.length() - 1.0).abs() < 1e-6);
                }
                // The source flips sign every frame; the keys do not.
                assert!(keys.windows(2).all(|w| w[0].dot(w[1]) >= 0.0));
            }
        }
    }

    #[test]
    fn keys_reproduce_forward_kinematics_in_metres() {
        let clip = figure(9);
        let n = clip.skeleton().len();
        let expected = fk::clip_world_positions(&clip);
        for (options, scale) in [
            (ExportOptions::default(), 0.01),
            (
                ExportOptions {
                    scale: Some(1.0),
                    mesh: MeshKind::Sticks,
                    ..ExportOptions::default()
                },
                1.0,
            ),
        ] {
            let (doc, blob) = export_glb(&clip, &options);
            for k in [0, 4, 8] {
                let got = gltf_world_positions(&doc, &blob, k, n);
                for (j, p) in got.iter().enumerate() {
                    let want = expected[k * n + j] * scale;
                    assert!(
                        p.distance(want) < 1e-5 * (1.0 + 200.0 * scale),
                        "frame {k} joint {j}: {p} vs {want}"
                    );
                }
            }
        }
    }

    /// Every fixture, bundled clip and a few Bandai clips: the keys read back with `gltf`
    /// give the clip's own FK (in metres) at the first, middle and last frame.
    #[cfg(feature = "bvh")] // reads real clips
    #[test]
    fn real_clips_read_back_to_their_forward_kinematics() {
        let mut files = motionenc_testdata::bundled_bvhs();
        if let Some(fixtures) =
            motionenc_testdata::skip_unless(motionenc_testdata::fixture_bvhs(), "fixtures")
        {
            files.extend(fixtures);
        }
        if let Some(bandai) =
            motionenc_testdata::skip_unless(motionenc_testdata::bandai_sample(3), "Bandai set")
        {
            files.extend(bandai);
        }
        assert!(files.len() >= 3);
        for path in &files {
            let clip = crate::formats::bvh::read(path).unwrap();
            let scale = metres_per_unit(clip.skeleton());
            let (doc, blob) = export_glb(&clip, &ExportOptions::default());
            let n = clip.skeleton().len();
            let names: Vec<_> = doc
                .nodes()
                .take(n)
                .map(|n| n.name().unwrap().to_owned())
                .collect();
            let joints: Vec<_> = clip
                .skeleton()
                .joints()
                .iter()
                .map(|j| j.name.clone())
                .collect();
            assert_eq!(names, joints, "{}", path.display());
            let size = figure_size(clip.skeleton()) * scale;
            assert!(
                (1.2..2.0).contains(&size),
                "{}: {size} m tall",
                path.display()
            );
            let expected = fk::clip_world_positions(&clip);
            for k in [0, clip.frames() / 2, clip.frames() - 1] {
                let got = gltf_world_positions(&doc, &blob, k, n);
                let want: Vec<DVec3> = expected[k * n..(k + 1) * n]
                    .iter()
                    .map(|p| *p * scale)
                    .collect();
                let (_, max) = fk::position_error(&got, &want);
                assert!(max < 1e-4 * size, "{} frame {k}: {max} m", path.display());
            }
        }
    }

    #[test]
    fn sticks_are_a_skinned_mesh_bound_in_the_rest_pose() {
        let clip = figure(4);
        let (doc, blob) = export_glb(
            &clip,
            &ExportOptions {
                mesh: MeshKind::Sticks,
                ..ExportOptions::default()
            },
        );
        let scene = doc.default_scene().unwrap();
        let roots: Vec<_> = scene
            .nodes()
            .map(|n| n.name().unwrap().to_owned())
            .collect();
        assert_eq!(roots, ["mixamorig:Hips", "sticks"]);
        let node = scene.nodes().nth(1).unwrap();
        let skin = node.skin().unwrap();
        assert_eq!(skin.joints().count(), 6);
        assert_eq!(skin.skeleton().map(|s| s.index()), Some(0));
        let reader = skin.reader(|_| Some(&blob));
        let ibm: Vec<[[f32; 4]; 4]> = reader.read_inverse_bind_matrices().unwrap().collect();
        // LeftFoot rests at hips + leg + foot = (0.1, 0.05, 0) m: its inverse bind undoes that.
        let foot = Mat4::from_cols_array_2d(&ibm[5]);
        assert!(foot.transform_point3(Vec3::new(0.1, 0.05, 0.0)).length() < 1e-6);

        let primitive = node.mesh().unwrap().primitives().next().unwrap();
        let reader = primitive.reader(|_| Some(&blob));
        // 5 bones + 2 end sites, 24 vertices each.
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(positions.len(), 7 * 24);
        let joints: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
        let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
        assert!(weights.iter().all(|w| *w == [1.0, 0.0, 0.0, 0.0]));
        // The bone from Spine to Head is bound to Spine and ends at y = 1.65 m (its top face and
        // the four side faces' top corners).
        let spine_head: Vec<_> = positions
            .iter()
            .zip(&joints)
            .filter(|(p, j)| j[0] == 1 && p[1] > 1.6)
            .collect();
        assert_eq!(spine_head.len(), 12);
        assert!(spine_head.iter().all(|(p, _)| (p[1] - 1.65).abs() < 1e-5));
        let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
        assert!(normals
            .iter()
            .all(|n| (Vec3::from_array(*n).length() - 1.0).abs() < 1e-5));
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(indices.len(), 7 * 36);
    }

    #[test]
    fn buffer_views_are_four_byte_aligned() {
        let clip = figure(5);
        let export = Export::new(
            &clip,
            &ExportOptions {
                mesh: MeshKind::Sticks,
                ..ExportOptions::default()
            },
        )
        .unwrap();
        let root = export.document();
        assert_eq!(root.buffers[0].byte_length.0 as usize, export.bin().len());
        for view in &root.buffer_views {
            assert_eq!(view.byte_offset.unwrap().0 % 4, 0);
        }
        assert_eq!(export.bin().len() % 4, 0);
    }

    #[test]
    fn gltf_text_points_at_the_external_buffer() {
        let clip = figure(3);
        let export = Export::new(&clip, &ExportOptions::default()).unwrap();
        let text = export.to_gltf("my clip.bin").unwrap();
        let root = json::Root::from_slice(&text).unwrap();
        assert_eq!(root.buffers[0].uri.as_deref(), Some("my%20clip.bin"));
        let file = gltf::Gltf::from_slice(&text).unwrap();
        assert_eq!(file.nodes().count(), 6);
    }

    #[cfg(feature = "bvh")] // reads real clips
    #[test]
    fn unit_guess_follows_the_skeleton_height() {
        let clip = figure(2);
        assert_eq!(metres_per_unit(clip.skeleton()), 0.01);
        let metres: Vec<Joint> = clip
            .skeleton()
            .joints()
            .iter()
            .map(|j| Joint {
                offset: j.offset * 0.01,
                end_site: j.end_site.map(|e| e * 0.01),
                ..j.clone()
            })
            .collect();
        assert_eq!(metres_per_unit(&Skeleton::new(metres).unwrap()), 1.0);
        let cmu = crate::formats::bvh::read(
            motionenc_testdata::workspace_root().join("examples/data/cmu-131_01.bvh"),
        )
        .unwrap();
        assert!((metres_per_unit(cmu.skeleton()) - 0.056_444).abs() < 1e-6);
        let bad = Export::new(
            &clip,
            &ExportOptions {
                scale: Some(-1.0),
                ..ExportOptions::default()
            },
        );
        assert!(matches!(bad.map_err(|e| e.kind), Err(Kind::BadScale(_))));
    }

    #[test]
    fn colliding_float_times_are_an_error() {
        let clip = figure(3);
        let skeleton = clip.skeleton().clone();
        let timeline = Timeline::variable(vec![0.0, 4000.0, 4000.0001]).unwrap();
        let clip = Clip::new(
            skeleton,
            timeline,
            clip.all_rotations().to_vec(),
            clip.all_translations().to_vec(),
        )
        .unwrap();
        let err = Export::new(&clip, &ExportOptions::default()).unwrap_err();
        assert!(
            matches!(err.kind, Kind::TimesCollapse { frame: 1, .. }),
            "{err}"
        );
    }
}
