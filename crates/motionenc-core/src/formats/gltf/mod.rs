//! glTF 2.0, the file engines and the web exchange characters in: reading an animation into a
//! clip, exporting a clip, and writing a clip onto a character's own file.
//!
//! ## Reading
//!
//! [`GltfFile::open`] reads a `.glb`, or a `.gltf` with embedded or external buffers, and
//! [`GltfFile::clip`] one of its animations: the skeleton is the skin's joints (or, without a
//! skin, the animated nodes) with the nodes between them, the rest pose is the nodes' own
//! transforms, and every channel on those nodes is sampled at the union of the channels' key
//! times (LINEAR, STEP and CUBICSPLINE; sparse accessors, normalized integers as
//! `KHR_mesh_quantization` allows, and `EXT_meshopt_compression` buffers, as gltfpack writes).
//! Key times on one even grid make a clip at that frame rate, any others a variable-rate clip.
//! Joints are turned into the BVH convention of every clip (identity rotation at rest; see
//! `nodes`), so world positions are the file's and a BVH clip that went through an exporter
//! reads back with its own rotations. Uniform scale is folded into the translations; animated
//! or non-uniform scale is an error naming the node, morph-target weights are ignored with a
//! note. Every problem is a [`GltfError`] naming the file and where in it.
//!
//! ```
//! use motionenc_core::formats::gltf::GltfFile;
//! let file = GltfFile::open("../../examples/data/m21-walk.glb")?;
//! let read = file.clip(None)?;
//! assert_eq!(read.clip.skeleton().len(), 21);
//! assert_eq!(read.clip.timeline().fps().map(f64::round), Some(60.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Writing
//!
//! [`Export`] makes a file of a clip, so that engines and viewers (Blender, three.js, Godot,
//! ...) can play it. The skeleton becomes a node hierarchy with the joints' names; each node's rest translation
//! is the joint's offset. One animation carries a LINEAR rotation channel for every joint
//! (quaternions x,y,z,w, neighbouring keys in the same hemisphere so LINEAR's slerp takes the
//! short arc) and a translation channel for every joint with position channels. Animation time
//! 0 is the clip's first frame. The document is built with `gltf-json`'s types and written as
//! `.glb` ([`Export::to_glb`]) or `.gltf` + external `.bin` ([`Export::to_gltf`]).
//!
//! Units: glTF is in metres. [`Skeleton::metres_per_unit`](crate::Skeleton::metres_per_unit) guesses the file's unit from the height of
//! the rest skeleton, as every other part of the library does; pass [`ExportOptions::scale`]
//! to override it.
//!
//! With [`MeshKind::Sticks`] the file also gets a skinned mesh, a thin box along every bone
//! bound rigidly to the bone's parent joint, so viewers show a moving figure instead of empty
//! nodes.
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use motionenc_core::formats::gltf::{Export, ExportOptions};
//! use motionenc_core::{Channel, Clip, Joint, Skeleton, Timeline};
//!
//! let joint = |name: &str, parent, offset| Joint {
//!     name: String::from(name),
//!     parent,
//!     offset,
//!     channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
//!     end_site: None,
//! };
//! let skeleton = Skeleton::new(vec![
//!     joint("hip", None, DVec3::ZERO),
//!     joint("knee", Some(0), DVec3::new(0.0, -45.0, 0.0)),
//! ])?;
//! let frames = 3;
//! let rotations = (0..frames * 2).map(|i| DQuat::from_rotation_x(0.1 * i as f64)).collect();
//! let translations = (0..frames).flat_map(|_| [DVec3::ZERO, DVec3::new(0.0, -45.0, 0.0)]).collect();
//! let clip = Clip::new(skeleton, Timeline::uniform(0.0, 1.0 / 30.0, frames)?, rotations, translations)?;
//!
//! let glb = Export::new(&clip, &ExportOptions::default())?.to_glb()?;
//! assert_eq!(&glb[..4], b"glTF");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod accessor;
mod buffers;
mod error;
mod glb;
mod keys;
mod meshopt;
mod onto;
mod read;
mod write;

pub use error::{GltfError, GltfErrorKind};
pub use onto::write_onto;
pub use read::GltfFile;
pub use write::{Export, ExportOptions, MeshKind};

#[cfg(test)]
mod tests;
