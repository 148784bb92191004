//! # motionenc-core
//!
//! Human motion as continuous-time curves (after Du, Rybkin, Zhang and Shi, "Toward
//! Continuous-Time Representations of Human Motion"). A motion-capture [`Clip`] is stored as
//! curves in a compact `.mcurve` file, and the curves are sampled back into poses at any time:
//! at any frame rate, or at the frame times of a game loop.
//!
//! ## Start here: sample a pose from a file
//!
//! An engine opens a file once and samples a pose each frame, at seconds from the clip's
//! start, into a [`LocalPose`] it reuses (no allocation per sample). Any `.mcurve` file:
//! error-bounded tracks, the paper's windows, or latent windows (through the pose VAE's
//! decoder, feature `model`).
//!
//! ```
//! use motionenc_core::{LocalPose, Sampler};
//!
//! let path = "../../examples/data/m21-walk.mcurve"; // made by `motionenc encode m21-walk.bvh`
//! let sampler = Sampler::open(path)?;
//! let mut pose = LocalPose::new(sampler.skeleton().len());
//! sampler.sample_into(0.5 * sampler.duration(), &mut pose);
//! let hips = sampler.skeleton().find("Hips").ok_or("no hips")?;
//! println!("hips at {} turned {}", pose.translations[hips], pose.rotations[hips]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The same as a program: `cargo run -p motionenc-core --no-default-features --example
//! sample_pose -- FILE.mcurve` (`examples/sample_pose.rs`).
//!
//! ## Where each task lives
//!
//! | task | where | feature |
//! |---|---|---|
//! | **an engine** | | |
//! | open any `.mcurve` file, sample a pose at any time or a whole timeline | [`Sampler`] (`open`, `from_bytes`, `with_model`), [`LocalPose`] | always (latent files: `model`) |
//! | what a file holds: tracks or windows | [`Mcurve::read`], [`Mcurve`], [`TrackFile`], [`WindowFile`] | always |
//! | the motion model: joints, timestamps, poses, curves | [`Skeleton`] (forward kinematics: `world_positions`), [`Timeline`], [`Clip`], [`Axis`], [`curve`] | always |
//! | **a tool**, in the order a clip passes | | |
//! | read a clip: BVH, glTF, FBX, AMASS/SMPL `.npz`, at its own timestamps or a times file's | `formats::read_clip` (`ReadOptions`), `formats::clip_files`; `formats::{bvh, gltf, fbx, npz, smpl}` | `bvh`, `gltf`, `fbx`, `npz` |
//! | encode it as `motionenc encode` does, with one report | `encode::encode` (`EncodeSpec`, `Report`) | `encode` |
//! | the two encodings: error-bounded tracks, the paper's fixed-shape windows | `encode::Bound`, `encode::EncodeSpec::windows` (`encode::WindowsSpec`; fitting: `fit`) | `encode` |
//! | write the file | [`Mcurve::to_bytes`], [`TrackFile::to_bytes`], [`WindowFile::to_bytes`] (the bodies' wire order: `docs/mcurve.md`) | always |
//! | measure what an encoding cost | `metric` | `encode` |
//! | pose VAE, curve generators, in-betweening, the paper's evaluation | `model` | `model` |
//! | write a clip out: BVH, glTF (onto a character too), `.npz` | `formats::bvh`, `formats::gltf`, `formats::npz` | `bvh`, `gltf`, `npz` |
//!
//! ## Features
//!
//! The default turns every feature on. An engine that only reads and samples files depends on
//! `motionenc-core = { version = "0.1", default-features = false }`: glam, serde with postcard,
//! and a few small crates, without the fitter, the model or the other formats. A clip flows
//! `file -> Clip -> curves -> .mcurve -> samples -> Clip -> file`; the repository's README
//! follows it through the modules.

// A `pub` item no path outside the crate reaches is `pub(crate)`, so `pub` means public API.
#![warn(unreachable_pub)]

mod clip;
pub mod curve;
#[cfg(feature = "encode")]
pub mod encode;
pub mod features;
#[cfg(feature = "encode")]
pub mod fit;
mod fk;
pub mod formats;
#[cfg(feature = "encode")]
mod irregular;
#[cfg(feature = "encode")]
pub mod metric;
#[cfg(feature = "model")]
pub mod model;
mod rotation;
mod sample;
mod skeleton;
mod timeline;
mod units;

pub use clip::{Clip, ClipError, Pose};
pub use formats::mcurve::{Mcurve, McurveError};
pub use formats::tracks::{TrackFile, TrackKind};
pub use formats::windows::{Precision, Space, TimeInversion, Window, WindowFile};
pub use rotation::Axis;
#[cfg(feature = "model")]
pub use sample::WithModel;
pub use sample::{Frames, LocalPose, Sampler, SamplerError};
pub use skeleton::{Channel, Joint, Skeleton, SkeletonError};
pub use timeline::{Timeline, TimelineError};
