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

pub mod clip;
pub mod codec;
pub mod compress;
pub mod curve;
pub mod features;
pub mod fit;
pub mod fk;
pub mod formats;
pub mod irregular;
pub mod metric;
pub mod model;
pub mod rotation;
pub mod sample;
pub mod skeleton;
pub mod smpl;
pub mod timeline;
pub mod units;

pub use clip::{Clip, Pose};
pub use skeleton::{Channel, Joint, Skeleton};
pub use timeline::Timeline;
