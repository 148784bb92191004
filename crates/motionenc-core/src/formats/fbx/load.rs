//! Loading a file through ufbx: what is checked before, the options every load uses, the
//! fast load that reads the keys by `binary`, and ufbx's errors as this reader's.

use std::path::Path;

use super::binary::{self, ReadAt};
use super::curve::Curves;
use super::evaluate;
use super::FbxErrorKind as Kind;
use crate::formats::sniff;

/// Node hierarchies deeper than this are refused by ufbx (a real skeleton is a few dozen
/// levels deep; walks up the hierarchy stay short).
pub(super) const DEPTH_LIMIT: u32 = 4096;

/// The memory each of ufbx's two allocators (its working memory and the scene it returns) may
/// take: this much, plus [`MEMORY_PER_BYTE`] for each byte of the file. A real file needs a
/// few times its size (a key, 12 bytes in a binary file, is 40 in the scene; deflated arrays
/// of constant keys expand more); a file whose counts or compressed arrays claim far more is
/// refused before it exhausts the machine.
const MEMORY_BASE: usize = 256 << 20;
const MEMORY_PER_BYTE: usize = 64;

/// How much of a file [`check_head`] looks at.
pub(super) const HEAD: usize = 64;

/// Whether a file starting with `head` may be FBX: not empty, and not a file of another kind.
pub(super) fn check_head(head: &[u8]) -> Result<(), Kind> {
    if head.is_empty() {
        return Err(Kind::Empty);
    }
    match sniff::kind(head) {
        Some(k) if k != sniff::FBX && k != sniff::FBX_TEXT => Err(Kind::NotFbx(k)),
        _ => Ok(()),
    }
}

/// The options this reader loads a file of `size` bytes with, and its memory limit.
pub(super) fn options(size: usize) -> (ufbx::LoadOpts<'static>, usize) {
    let limit = MEMORY_BASE.saturating_add(size.saturating_mul(MEMORY_PER_BYTE));
    let allocator = || ufbx::AllocatorOpts {
        allocator: ufbx::Allocator::Libc,
        memory_limit: limit,
        ..Default::default()
    };
    let opts = ufbx::LoadOpts {
        temp_allocator: allocator(),
        result_allocator: allocator(),
        ignore_geometry: true,
        ignore_embedded: true,
        load_external_files: false,
        file_format: ufbx::FileFormat::Fbx,
        // Y up, right-handed, as BVH; the turn goes into the root node. No unit conversion.
        target_axes: ufbx::axes_right_handed_y_up(),
        space_conversion: ufbx::SpaceConversion::TransformRoot,
        // A child that ignores its parent's (constant, uniform) scale gets local transforms
        // that compose as usual; any other parent scale is an error of `nodes` anyway.
        inherit_mode_handling: ufbx::InheritModeHandling::CompensateNoFallback,
        node_depth_limit: DEPTH_LIMIT,
        ..Default::default()
    };
    (opts, limit)
}

/// Whether a file starting with `head` is binary FBX of version 7000 or more.
pub(super) fn binary_v7(head: &[u8]) -> bool {
    head.starts_with(b"Kaydara FBX Binary")
        && head
            .get(23..27)
            .is_some_and(|v| u32::from_le_bytes([v[0], v[1], v[2], v[3]]) >= 7000)
}

/// A scene loaded by `load` without its keys, and the keys read by `binary` from the file
/// `source` opens: `None` where that is not exactly what ufbx alone would read (the caller then
/// loads it so, and reports what ufbx reports).
pub(super) fn load_fast<R: ReadAt + Send>(
    load: impl FnOnce(ufbx::LoadOpts<'static>) -> Option<ufbx::SceneRoot>,
    open: impl Fn() -> Option<R> + Sync,
    size: usize,
) -> Option<(ufbx::SceneRoot, Curves)> {
    let (mut opts, limit) = options(size);
    opts.ignore_animation = true;
    let scene = load(opts)?;
    let metadata = &scene.metadata;
    if metadata.ascii || metadata.version < 7000 || metadata.ktime_second <= 0 {
        return None;
    }
    let ktime = metadata.ktime_second as f64;
    let keys = binary::read_keys(open, size as u64, ktime, limit)?;
    if keys.len() != scene.anim_curves.len() {
        return None;
    }
    let curves = Curves(Some(keys));
    evaluate::walks_every_node(&scene, &curves).then_some((scene, curves))
}

/// Loads a scene from FBX bytes.
pub(super) fn load(bytes: &[u8]) -> Result<ufbx::SceneRoot, Kind> {
    check_head(&bytes[..bytes.len().min(HEAD)])?;
    let (opts, limit) = options(bytes.len());
    ufbx::load_memory(bytes, opts)
        .map_err(|e| load_error(&e, limit, bytes.len(), || bytes_cut_short(bytes)))
}

/// What a ufbx loading error means for the user.
pub(super) fn load_error(
    error: &ufbx::Error,
    limit: usize,
    bytes: usize,
    cut_short: impl FnOnce() -> bool,
) -> Kind {
    use ufbx::ErrorType as E;
    // ufbx's own text: `ufbx v0.x.y error: DESCRIPTION (INFO)` on the first line.
    let mut buffer = [0u8; 1024];
    let n = ufbx::format_error(&mut buffer, error).min(buffer.len());
    let text = String::from_utf8_lossy(&buffer[..n]);
    let line = text.lines().next().unwrap_or("");
    let message = line.split_once("error: ").map_or(line, |(_, m)| m).trim();
    let info = message
        .strip_suffix(')')
        .and_then(|m| m.rsplit_once(" ("))
        .map_or("", |(_, info)| info);
    match error.type_ {
        // ufbx calls a file of a header and nothing else empty.
        E::EmptyFile if bytes > 0 => Kind::Truncated,
        E::EmptyFile => Kind::Empty,
        E::TruncatedFile => Kind::Truncated,
        E::UnrecognizedFileFormat => Kind::Unrecognised,
        E::UnsupportedVersion => Kind::UnsupportedVersion(info.to_string()),
        E::MemoryLimit | E::AllocationLimit | E::OutOfMemory => Kind::MemoryLimit {
            limit_mb: limit >> 20,
            bytes,
        },
        E::NodeDepthLimit => Kind::DepthLimit(DEPTH_LIMIT),
        // A binary file cut short often fails inside the data it lost (a deflated array, a
        // record): say what happened to it.
        _ if cut_short() => Kind::Truncated,
        _ if message.eq_ignore_ascii_case("not an fbx file") => Kind::Unrecognised,
        // Most of ufbx's checks carry no text.
        _ if message.is_empty() || message.eq_ignore_ascii_case("unknown error") => {
            Kind::Malformed(String::from("ufbx cannot parse it (and says no more)"))
        }
        _ => Kind::Malformed(lowercase_first(message)),
    }
}

/// Whether a binary FBX file of `len` bytes has top-level records that run past its end, with
/// its bytes read from `source`. Each record starts with the offset of its end (4 bytes before
/// version 7500, 8 from it), and the list ends with a record of zeros.
pub(super) fn binary_cut_short(len: u64, mut source: impl ReadAt) -> bool {
    let mut read_at = |pos, buf: &mut [u8]| source.read_at(pos, buf);
    const HEADER: u64 = 27;
    let mut head = [0u8; HEADER as usize];
    if !read_at(0, &mut head) {
        return len >= 18 && read_at(0, &mut head[..18]) && head.starts_with(b"Kaydara FBX Binary");
    }
    if !head.starts_with(b"Kaydara FBX Binary") {
        return false;
    }
    let version = u32::from_le_bytes([head[23], head[24], head[25], head[26]]);
    let width = if version >= 7500 { 8 } else { 4 };
    let mut pos = HEADER;
    loop {
        let mut field = [0u8; 8];
        if pos + width as u64 > len || !read_at(pos, &mut field[..width]) {
            return true;
        }
        let end = u64::from_le_bytes(field);
        if end == 0 {
            return false;
        }
        if end > len {
            return true;
        }
        if end <= pos {
            return false;
        }
        pos = end;
    }
}

/// [`binary_cut_short`] of bytes in memory.
pub(super) fn bytes_cut_short(bytes: &[u8]) -> bool {
    binary_cut_short(bytes.len() as u64, bytes)
}

/// [`binary_cut_short`] of the file at `path`.
pub(super) fn file_cut_short(path: &Path) -> bool {
    let Ok(file) = std::fs::File::open(path) else {
        return false;
    };
    let Ok(len) = file.metadata().map(|m| m.len()) else {
        return false;
    };
    binary_cut_short(len, file)
}

fn lowercase_first(s: &str) -> String {
    let mut chars = s.chars();
    chars
        .next()
        .map_or_else(String::new, |c| c.to_lowercase().chain(chars).collect())
}
