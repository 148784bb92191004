//! What can be wrong with a glTF file being read or written, and where.

use std::fmt;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::formats::nodes::NodesError;
use crate::timeline::TimelineError;

/// What is wrong with a glTF file being read, or a clip being written as one.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GltfErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[source] std::io::Error),
    #[error("not a glTF file: this is {0}")]
    NotGltf(&'static str),
    #[error("not a glTF file (neither a binary .glb nor glTF JSON)")]
    Unrecognised,
    #[error("{0}")]
    Container(String),
    #[error("not valid glTF JSON: {0}")]
    Json(#[source] serde_json::Error),
    #[error("`{at}`: {problem}")]
    Invalid { at: String, problem: &'static str },
    #[error("buffer {buffer}: {problem}")]
    Buffer { buffer: usize, problem: String },
    #[error("buffer view {view} has no data: buffer {buffer} has none (a meshopt fallback?)")]
    NoBufferData { view: usize, buffer: usize },
    #[error(
        "buffer view {view} spans bytes {start}..{} of buffer {buffer}, which has {has}",
        start + length
    )]
    ViewOutOfRange {
        view: usize,
        buffer: usize,
        start: u64,
        length: u64,
        has: usize,
    },
    #[error("buffer view {view}: {problem}")]
    Meshopt { view: usize, problem: String },
    #[error("accessor {accessor} needs {needs} bytes of buffer view {view}, which has {has}")]
    AccessorOutOfRange {
        accessor: usize,
        view: usize,
        needs: u64,
        has: usize,
    },
    #[error("accessor {accessor} has no buffer view and no sparse values for its elements")]
    AccessorNoData { accessor: usize },
    #[error("accessor {accessor}: count {count} is more than this machine can address")]
    AccessorCount { accessor: usize, count: u64 },
    #[error("accessor {accessor} is {found}, expected {expected}")]
    AccessorType {
        accessor: usize,
        found: String,
        expected: String,
    },
    #[error("accessor {accessor}: {problem}")]
    Values { accessor: usize, problem: String },
    #[error("animation {animation}, sampler {sampler}: {problem}")]
    Sampler {
        animation: String,
        sampler: usize,
        problem: String,
    },
    #[error("animation {animation}: {problem}")]
    Animation { animation: String, problem: String },
    #[error("no animation {wanted}: the file has {available}")]
    NoSuchAnimation { wanted: String, available: String },
    #[error("no skeleton: the file has no skin and no animated node")]
    NoSkeleton,
    #[error("{0}")]
    Nodes(#[from] NodesError),
    #[error("{0}")]
    Timeline(#[from] TimelineError),

    // Writing: an export, or a clip onto a character (`write_onto`).
    #[error("scale must be a positive finite number, got {0}")]
    BadScale(f64),
    #[error(
        "frames {frame} and {} ({time} s) fall on the same 32-bit float time in glTF; \
         resample the clip to a lower frame rate",
        frame + 1
    )]
    TimesCollapse { frame: usize, time: f64 },
    #[error("a skinned mesh needs one root joint, the skeleton has {0}")]
    SkinNeedsOneRoot(usize),
    #[error("the export is {0} bytes, more than the 4 GiB a .glb can hold")]
    TooLarge(usize),
    #[error("writing the glTF JSON: {0}")]
    WriteJson(#[source] gltf_json::Error),
    #[error("writing the .glb: {0}")]
    Glb(#[source] gltf::Error),
    #[error("the character has no joint `{joint}`, which the clip animates")]
    MissingJoint { joint: String },
    #[error(
        "a different skeleton: joint `{joint}` hangs from `{theirs}` in the character, \
         from `{ours}` in the clip"
    )]
    Parent {
        joint: String,
        ours: String,
        theirs: String,
    },
    #[error(
        "a different skeleton or rest pose: the bone to `{joint}` points {angle:.1} degrees \
         away from the clip's"
    )]
    RestPose { joint: String, angle: f64 },
    #[error("its buffer is in another file; write the character as a .glb first")]
    NotSelfContained,
    /// Writing onto the character (the error's file) failed as an export would.
    #[error("{0}")]
    Onto(#[source] Box<GltfError>),
}

/// A [`GltfErrorKind`] with the file it is about (when known) and the line of the JSON
/// (0 when the error is not about one).
#[derive(Debug)]
pub struct GltfError {
    pub path: Option<PathBuf>,
    pub line: usize,
    pub kind: GltfErrorKind,
}

impl GltfError {
    /// `kind`, about the file at `path`.
    pub(super) fn at(path: &Path, kind: GltfErrorKind) -> GltfError {
        GltfError {
            path: Some(path.to_path_buf()),
            ..kind.into()
        }
    }
}

impl fmt::Display for GltfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::formats::write_located(f, self.path.as_deref(), self.line, &self.kind)
    }
}

impl std::error::Error for GltfError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.kind.source()
    }
}

impl From<GltfErrorKind> for GltfError {
    fn from(kind: GltfErrorKind) -> Self {
        let line = match &kind {
            GltfErrorKind::Json(e) => e.line(),
            _ => 0,
        };
        GltfError {
            path: None,
            line,
            kind,
        }
    }
}
