//! File formats, one module each, reading and writing side by side.

pub mod bvh;
pub mod gltf;
pub mod mcurve;
pub mod npy;
pub mod npz;
pub mod sniff;
pub mod tracks;
