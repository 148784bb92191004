//! What can be wrong with a glTF file being read, and where.

use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

use crate::formats::nodes::NodesError;
use crate::timeline::TimelineError;

/// What is wrong with a glTF file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GltfReadErrorKind {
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
}

/// A [`GltfReadErrorKind`] with the file it is about (when known) and the line of the JSON
/// (0 when the error is not about one).
#[derive(Debug)]
pub struct GltfReadError {
    pub path: Option<PathBuf>,
    pub line: usize,
    pub kind: GltfReadErrorKind,
}

impl fmt::Display for GltfReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::formats::write_located(f, self.path.as_deref(), self.line, &self.kind)
    }
}

impl std::error::Error for GltfReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.kind.source()
    }
}

impl From<GltfReadErrorKind> for GltfReadError {
    fn from(kind: GltfReadErrorKind) -> Self {
        let line = match &kind {
            GltfReadErrorKind::Json(e) => e.line(),
            _ => 0,
        };
        GltfReadError {
            path: None,
            line,
            kind,
        }
    }
}
