//! One module per subcommand; none imports another (what they share lives beside
//! `commands/`, in a module named for its job).

pub mod compare;
pub mod decode;
pub mod encode;
pub mod eval;
pub mod export;
pub mod fit;
pub mod inbetween;
pub mod info;
pub mod latents;
pub mod plot;
pub mod render;
pub mod resample;
#[cfg(feature = "train")]
pub mod train;
