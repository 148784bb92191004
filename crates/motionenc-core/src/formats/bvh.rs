//! BVH (Biovision Hierarchy) motion capture files: reading into a [`Clip`](crate::Clip) and writing back.
//!
//! The reader takes what real exporters write: any Euler order per joint, position channels
//! on any joint (they REPLACE the joint's `OFFSET` as its local translation, which is what
//! files like Bandai-Namco's mean: their `Spine` position channels equal its `OFFSET`),
//! tabs, CRLF, exponents, a static root above the hips and `End Site`s (kept in
//! [`Joint::end_site`](crate::Joint) so a written file has them again). It parses the
//! hierarchy with an explicit stack, so thousands of nesting levels cannot overflow the
//! call stack, and never reserves memory from the `Frames:` number alone. Every problem is a
//! [`BvhError`] naming the file and line.
//!
//! The writer keeps each joint's channel layout and End Site, turns rotations back into the
//! Euler angles nearest the previous frame's (no 360-degree jumps) and prints the Frame Time
//! with the shortest text that parses back to the same `f64`.
//!
//! ```
//! use motionenc_core::formats::bvh;
//! let text = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 10 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 90 0 10 20 30\n1 90 0 12 20 30\n";
//! let clip = bvh::parse(text, None).unwrap();
//! assert_eq!(clip.frames(), 2);
//! assert_eq!(clip.timeline().step(), Some(0.0333333));
//! let mut written = Vec::new();
//! bvh::write(&clip, &mut written).unwrap();
//! let again = bvh::parse(&written, None).unwrap();
//! assert_eq!(again.skeleton(), clip.skeleton());
//! ```

use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

use crate::clip::ClipError;
use crate::skeleton::SkeletonError;

mod read;
mod write;

#[cfg(test)]
use read::parse_str;
pub use read::{parse, read};
pub use write::{write, write_frames};

/// What is wrong with a BVH file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BvhErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
    #[error("not a BVH file: this is {0}")]
    NotBvh(&'static str),
    #[error("not UTF-8 text (invalid byte 0x{byte:02x})")]
    NotUtf8 { byte: u8 },
    #[error("empty file (expected `HIERARCHY`)")]
    Empty,
    #[error("expected {expected}, found `{found}`")]
    Unexpected {
        expected: &'static str,
        found: String,
    },
    #[error("file ends where {expected} was expected (truncated?)")]
    Truncated { expected: &'static str },
    #[error("missing `}}`: joint `{joint}` opened at line {opened} is not closed")]
    MissingBrace { joint: String, opened: usize },
    #[error("unmatched `}}` (no joint is open here)")]
    ExtraBrace,
    #[error("`{0}` without a name")]
    MissingName(&'static str),
    #[error("duplicate joint name `{name}` (first at line {first})")]
    DuplicateJoint { name: String, first: usize },
    #[error("joint `{0}` has no OFFSET")]
    MissingOffset(String),
    #[error("second OFFSET in the same block")]
    RepeatedOffset,
    #[error("second CHANNELS for joint `{0}`")]
    RepeatedChannels(String),
    #[error("joint `{0}` has more than one End Site")]
    RepeatedEndSite(String),
    #[error("unknown channel name `{0}` (expected Xposition..Zrotation)")]
    UnknownChannel(String),
    #[error("CHANNELS declares {declared} channels but names {found}")]
    ChannelCount { declared: usize, found: usize },
    #[error("channel {0} listed twice")]
    RepeatedChannel(&'static str),
    #[error("`{found}` is not a number ({what})")]
    BadNumber { what: &'static str, found: String },
    #[error("`{found}` is not a finite number ({what})")]
    NotFinite { what: &'static str, found: String },
    #[error("Frame Time must be a positive finite number of seconds, got `{0}`")]
    BadFrameTime(String),
    #[error("`Frames: 0`: a clip needs at least one frame")]
    NoFrames,
    #[error("no joint has channels, so there is no motion to read")]
    NoChannels,
    #[error("motion row has {found} values, expected {expected} (one per channel)")]
    RowLength { expected: usize, found: usize },
    #[error("file ends after {found} motion rows, but `Frames:` declares {declared}")]
    TooFewRows { declared: u64, found: u64 },
    #[error("extra motion row: `Frames:` declares only {declared} (trailing rows are an error, not ignored)")]
    TooManyRows { declared: u64 },
    #[error("{0}")]
    Skeleton(#[from] SkeletonError),
    #[error("{0}")]
    Clip(#[from] ClipError),
}

/// A [`BvhErrorKind`] with where it happened: the file (when known) and the 1-based line
/// (0 when the error is not about a line, e.g. the file cannot be opened).
#[derive(Debug)]
pub struct BvhError {
    pub path: Option<PathBuf>,
    pub line: usize,
    pub kind: BvhErrorKind,
}

impl fmt::Display for BvhError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::formats::write_located(f, self.path.as_deref(), self.line, &self.kind)
    }
}

impl std::error::Error for BvhError {}

#[cfg(test)]
mod tests;
