//! # motionenc-core
//!
//! Human motion as continuous-time curves (after Du, Rybkin, Zhang and Shi, "Toward
//! Continuous-Time Representations of Human Motion"). A clip is read from a file into a
//! [`Clip`], turned into per-frame feature vectors ([`features`]), fitted window by window
//! with curves ([`fit`], [`curve`]), stored compactly ([`formats::mcurve`]) and sampled back at
//! any time into poses.
//!
//! ```text
//! file -> Clip -> features -> (latent) -> curves -> .mcurve -> samples -> Clip -> file
//! ```
//!
//! This crate has no deep-learning dependency: engines embed it to read curve files and
//! sample poses at any time.
//!
//! Start here: compress a clip within 1 cm ([`compress`]), read the file back and sample a
//! pose at any time ([`sample::Sampler`]):
//!
//! ```
//! use motionenc_core::compress::{self, Bound};
//! use motionenc_core::formats::{bvh, mcurve::{self, Mcurve}};
//! use motionenc_core::sample::{LocalPose, Sampler};
//!
//! let clip = bvh::read("../../examples/data/bandai-raise-up-both-hands_active_033.bvh")?;
//! let encoded = compress::encode(&clip, &Bound::default())?;
//! assert!(encoded.report.max_shell_error_cm <= 1.0);
//!
//! let Mcurve::Tracks(file) = mcurve::from_bytes(&encoded.bytes)? else { unreachable!() };
//! let sampler = Sampler::new(&file);
//! let mut pose = LocalPose::new(sampler.skeleton().len());
//! sampler.sample_into(0.5 * sampler.duration(), &mut pose); // seconds from the first frame
//! println!("hips at {}", pose.translations[1]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod clip;
#[cfg(feature = "encode")]
pub mod codec;
#[cfg(feature = "encode")]
pub mod compress;
pub mod curve;
pub mod features;
#[cfg(feature = "encode")]
pub mod fit;
pub mod fk;
pub mod formats;
#[cfg(feature = "encode")]
pub mod irregular;
#[cfg(feature = "encode")]
pub mod metric;
#[cfg(feature = "model")]
pub mod model;
pub mod rotation;
pub mod sample;
pub mod skeleton;
#[cfg(feature = "npz")]
pub mod smpl;
pub mod takes;
pub mod timeline;
#[cfg(feature = "encode")]
pub mod units;

pub use clip::{Clip, Pose};
pub use skeleton::{Channel, Joint, Skeleton};
pub use timeline::Timeline;
