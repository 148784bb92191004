//! The `.mcurve` container (header, checksum, the kind of body); its bodies are
//! `formats::tracks` and `formats::windows`, the byte layout `docs/mcurve.md`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::formats::sniff;
use crate::formats::tracks::{TrackFile, TrackWire, MAX_FRAMES};
use crate::formats::windows::WindowFile;
use crate::skeleton::{Skeleton, SkeletonError};
use crate::timeline::{Timeline, TimelineError};

/// [`Mcurve::MAGIC`].
pub(crate) const MAGIC: [u8; 8] = *b"\x89MCURVE\n";
/// [`Mcurve::FORMAT_VERSION`].
pub(crate) const FORMAT_VERSION: u32 = 3;
/// The format versions this crate reads: 1 (fixed-shape windows only), 2 and 3 (which stores
/// constant rotations in fixed point).
pub(crate) const READ_VERSIONS: [u32; 3] = [1, 2, 3];
/// [`Mcurve::HEADER_LEN`].
pub(crate) const HEADER_LEN: usize = 20;

/// A `.mcurve` file: a clip stored as the curves fitted to it, with everything needed
/// to sample poses back at any time. The byte layout is specified in `docs/mcurve.md`.
///
/// A file is a fixed 20-byte header (magic, format version, payload length, CRC-32 of the
/// payload) followed by its body encoded with postcard, whose wire format is stable and
/// documented: error-bounded tracks ([`TrackFile`], `formats::tracks`) or fixed-shape windows
/// ([`WindowFile`], `formats::windows`). Reading checks everything before anything is trusted:
/// a claimed length is compared with the bytes really present before any allocation, the
/// checksum before decoding, and the decoded model (skeleton, layout, timeline, windows,
/// finite parameters) before it is returned. Writing is deterministic: the same file gives the same bytes.
///
/// ```
/// use motionenc_core::curve::{Encoding, Interval};
/// use motionenc_core::Mcurve;
/// use motionenc_core::{WindowFile, Precision, Space, TimeInversion};
/// use motionenc_core::features::FeatureLayout;
/// use motionenc_core::{Joint, Pose, Skeleton, Timeline};
/// use glam::{DQuat, DVec3};
///
/// let root = Joint { name: "Hips".into(), parent: None, offset: DVec3::ZERO,
///                    channels: vec![], end_site: Some(DVec3::Y) };
/// let skeleton = Skeleton::new(vec![root]).unwrap();
/// let layout = FeatureLayout {
///     skeleton, rotation_joints: vec![], translation_joints: vec![], scale: 1.0,
///     static_pose: Pose { rotations: vec![DQuat::IDENTITY], translations: vec![DVec3::ZERO] },
/// };
/// let timeline = Timeline::uniform(0.0, 0.5, 3).unwrap();
/// let mut file = WindowFile {
///     space: Space::Joint, layout, timeline, encoding: Encoding::Lerp,
///     window_frames: 30, inversion: TimeInversion::Exact, windows: vec![],
/// };
/// file.push_window(Interval { start: 0.0, end: 1.0 }, &[], Precision::F32).unwrap();
/// let bytes = file.to_bytes().unwrap();
/// assert_eq!(Mcurve::from_bytes(&bytes).unwrap().into_windows(), Some(file));
/// assert!(Mcurve::from_bytes(&bytes[..bytes.len() - 1]).is_err());
/// ```
///
/// What a file holds: fixed-shape windows (the paper's encodings) or error-bounded tracks
/// (what `motionenc encode` writes).
#[derive(Clone, Debug, PartialEq)]
pub enum Mcurve {
    Windows(WindowFile),
    Tracks(TrackFile),
}

/// A borrowed [`Mcurve`], what [`to_bytes`] writes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum McurveRef<'a> {
    Windows(&'a WindowFile),
    Tracks(&'a TrackFile),
}

impl<'a> From<&'a WindowFile> for McurveRef<'a> {
    fn from(file: &'a WindowFile) -> Self {
        McurveRef::Windows(file)
    }
}

impl<'a> From<&'a TrackFile> for McurveRef<'a> {
    fn from(file: &'a TrackFile) -> Self {
        McurveRef::Tracks(file)
    }
}

impl<'a> From<&'a Mcurve> for McurveRef<'a> {
    fn from(file: &'a Mcurve) -> Self {
        match file {
            Mcurve::Windows(w) => McurveRef::Windows(w),
            Mcurve::Tracks(t) => McurveRef::Tracks(t),
        }
    }
}

impl Mcurve {
    /// The first 8 bytes of every `.mcurve` file. The high first byte and the line feed catch
    /// files mangled by text-mode transfers (as PNG's signature does).
    pub const MAGIC: [u8; 8] = MAGIC;
    /// The format version this crate writes (it reads versions 1 to 3).
    pub const FORMAT_VERSION: u32 = FORMAT_VERSION;
    /// Bytes before the payload: magic, version, payload length, CRC-32.
    pub const HEADER_LEN: usize = HEADER_LEN;

    /// Reads and validates a `.mcurve` file.
    pub fn read(path: impl AsRef<Path>) -> Result<Mcurve, McurveError> {
        read(path.as_ref())
    }

    /// Parses and validates a file's bytes (format version 1, 2 or 3).
    pub fn from_bytes(bytes: &[u8]) -> Result<Mcurve, McurveError> {
        from_bytes(bytes)
    }

    /// The file's bytes (the newest format version), validated first. Writing is deterministic.
    pub fn to_bytes(&self) -> Result<Vec<u8>, McurveError> {
        to_bytes(self)
    }

    /// The skeleton the file animates.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        match self {
            Mcurve::Windows(w) => w.skeleton(),
            Mcurve::Tracks(t) => &t.skeleton,
        }
    }

    /// The timestamps of the clip that was encoded.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        match self {
            Mcurve::Windows(w) => &w.timeline,
            Mcurve::Tracks(t) => &t.timeline,
        }
    }

    /// Bytes of the file that hold the skeleton (joint names, parents, offsets, channels):
    /// what a format that keeps the skeleton elsewhere does not store, for a fair comparison.
    #[must_use]
    pub fn skeleton_bytes(&self) -> usize {
        match self {
            Mcurve::Windows(w) => w.skeleton_bytes(),
            Mcurve::Tracks(t) => t.skeleton_bytes(),
        }
    }

    /// The fixed-shape windows, if the file holds them.
    #[must_use]
    pub fn into_windows(self) -> Option<WindowFile> {
        match self {
            Mcurve::Windows(w) => Some(w),
            Mcurve::Tracks(_) => None,
        }
    }
}

impl TrackFile {
    /// The `.mcurve` file's bytes (the newest format version), validated first.
    pub fn to_bytes(&self) -> Result<Vec<u8>, McurveError> {
        to_bytes(self)
    }
}

impl WindowFile {
    /// The `.mcurve` file's bytes (the newest format version), validated first.
    pub fn to_bytes(&self) -> Result<Vec<u8>, McurveError> {
        to_bytes(self)
    }
}

/// The payload of versions 2 and 3: which kind of file, then its record.
#[derive(Serialize)]
enum PayloadOut<'a> {
    Windows(&'a WindowFile),
    Tracks(TrackWire),
}

#[derive(Deserialize)]
pub(super) enum PayloadIn {
    Windows(WindowFile),
    Tracks(TrackWire),
}

/// What is wrong with `.mcurve` bytes (or with a curve file to be written).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum McurveError {
    #[error("empty file, not a .mcurve file")]
    Empty,
    #[error("not a .mcurve file: {}", describe_start(.start))]
    NotMcurve { start: Vec<u8> },
    #[error("unsupported .mcurve format version {found} (this build reads versions 1 to 3)")]
    UnsupportedVersion { found: u32 },
    #[error("truncated .mcurve file: {got} bytes, expected {expected}")]
    Truncated { expected: u64, got: u64 },
    #[error("{extra} unexpected bytes after the .mcurve payload")]
    TrailingBytes { extra: u64 },
    #[error(
        "corrupt .mcurve file: checksum {computed:08x} does not match the stored {stored:08x}"
    )]
    Checksum { stored: u32, computed: u32 },
    #[error("malformed .mcurve payload: {0}")]
    Malformed(postcard::Error),
    #[error("invalid .mcurve contents: {0}")]
    Invalid(String),
    #[error("invalid .mcurve contents: skeleton: {0}")]
    Skeleton(#[from] SkeletonError),
    #[error("invalid .mcurve contents: timeline: {0}")]
    Timeline(#[from] TimelineError),
    #[error("window {window}: parameter {index} is not finite")]
    NonFiniteParameter { window: usize, index: usize },
    #[error("window {window}: parameter {index} = {value} does not fit in {precision}")]
    OutOfRange {
        window: usize,
        index: usize,
        value: f64,
        precision: &'static str,
    },
    #[error("{0} bytes is too large for a .mcurve file")]
    TooLarge(u64),
    #[error("invalid .mcurve tracks: the track bits end early")]
    TracksTruncated,
    #[error("invalid .mcurve tracks: joint {joint} (`{name}`): {what}")]
    InvalidTrack {
        joint: usize,
        name: String,
        what: String,
    },
    #[error("invalid .mcurve tracks: {0} bytes after the last track")]
    TracksTrailing(usize),
    #[error("invalid .mcurve tracks: skeleton: {0}")]
    TracksSkeleton(String),
    #[error("invalid .mcurve tracks: skeleton: {0}")]
    TracksSkeletonPayload(#[source] postcard::Error),
    #[error("invalid .mcurve tracks: skeleton: {0}")]
    TracksSkeletonInvalid(#[source] SkeletonError),
    #[error("invalid .mcurve tracks: the timeline claims {0} frames (at most {MAX_FRAMES})")]
    TooManyFrames(usize),
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// One of the errors above, with the file it is about (from [`Mcurve::read`]).
    #[error("{}: {source}", path.display())]
    InFile {
        path: PathBuf,
        source: Box<McurveError>,
    },
}

/// Names what a non-`.mcurve` file looks like, for the error message.
fn describe_start(start: &[u8]) -> String {
    let hex: Vec<String> = start.iter().map(|b| format!("{b:02x}")).collect();
    match sniff::kind(start) {
        Some(kind) => format!("this is {kind} (it starts with bytes {})", hex.join(" ")),
        None => format!("it starts with bytes {}", hex.join(" ")),
    }
}

/// The file's bytes (the newest format version): header then postcard payload. Validates first.
pub(crate) fn to_bytes<'a>(file: impl Into<McurveRef<'a>>) -> Result<Vec<u8>, McurveError> {
    let payload = match file.into() {
        McurveRef::Windows(w) => {
            w.validate()?;
            PayloadOut::Windows(w)
        }
        McurveRef::Tracks(t) => {
            t.validate()?;
            PayloadOut::Tracks(t.to_wire())
        }
    };
    let payload = postcard::to_allocvec(&payload).map_err(McurveError::Malformed)?;
    let len =
        u32::try_from(payload.len()).map_err(|_| McurveError::TooLarge(payload.len() as u64))?;
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&len.to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// Reads a word of the header (the caller has checked the length).
fn le_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

/// Parses and validates a file's bytes (format version 1, 2 or 3).
pub(crate) fn from_bytes(bytes: &[u8]) -> Result<Mcurve, McurveError> {
    if bytes.is_empty() {
        return Err(McurveError::Empty);
    }
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(McurveError::NotMcurve {
            start: bytes[..magic_len].to_vec(),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(McurveError::Truncated {
            expected: HEADER_LEN as u64,
            got: bytes.len() as u64,
        });
    }
    let version = le_u32(bytes, 8);
    if !READ_VERSIONS.contains(&version) {
        return Err(McurveError::UnsupportedVersion { found: version });
    }
    let expected = HEADER_LEN as u64 + u64::from(le_u32(bytes, 12));
    let got = bytes.len() as u64;
    if got < expected {
        return Err(McurveError::Truncated { expected, got });
    }
    if got > expected {
        return Err(McurveError::TrailingBytes {
            extra: got - expected,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    let stored = le_u32(bytes, 16);
    let computed = crc32fast::hash(payload);
    if stored != computed {
        return Err(McurveError::Checksum { stored, computed });
    }
    // postcard never preallocates more than the remaining bytes can hold, so a corrupt
    // length inside the payload fails as end-of-input instead of allocating.
    if version == 1 {
        let file: WindowFile = take_all(payload)?;
        file.validate()?;
        return Ok(Mcurve::Windows(file));
    }
    match take_all(payload)? {
        PayloadIn::Windows(file) => {
            file.validate()?;
            Ok(Mcurve::Windows(file))
        }
        PayloadIn::Tracks(wire) => {
            validate_timeline(&wire.timeline)?;
            Ok(Mcurve::Tracks(TrackFile::from_wire(wire, version)?))
        }
    }
}

/// The record `payload` holds, refusing bytes after it.
pub(super) fn take_all<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T, McurveError> {
    let (value, rest): (T, &[u8]) =
        postcard::take_from_bytes(payload).map_err(McurveError::Malformed)?;
    if !rest.is_empty() {
        return Err(McurveError::TrailingBytes {
            extra: rest.len() as u64,
        });
    }
    Ok(value)
}

/// Checks a decoded timeline as its constructors would.
pub(crate) fn validate_timeline(timeline: &Timeline) -> Result<Timeline, McurveError> {
    match timeline {
        Timeline::Uniform { start, step, len } => Timeline::uniform(*start, *step, *len),
        Timeline::Variable(times) => Timeline::variable(times.clone()),
    }
    .map_err(McurveError::from)
}

/// Reads and validates a `.mcurve` file.
pub(crate) fn read(path: &Path) -> Result<Mcurve, McurveError> {
    let io = |source| McurveError::Io {
        path: path.to_owned(),
        source,
    };
    let format = |source| McurveError::InFile {
        path: path.to_owned(),
        source: Box::new(source),
    };
    // Never read more than a header can declare, whatever the file's size.
    let size = std::fs::metadata(path).map_err(io)?.len();
    let limit = HEADER_LEN as u64 + u64::from(u32::MAX);
    if size > limit {
        return Err(format(McurveError::TooLarge(size)));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    from_bytes(&bytes).map_err(format)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::formats::windows::tests::{tiny, LERP};
    use crate::formats::windows::Precision;

    /// A version-1 file: header plus `payload` (a bare [`WindowFile`], as version 1 stores
    /// it), with a correct length and checksum.
    pub(crate) fn framed(payload: &[u8]) -> Vec<u8> {
        framed_as(1, payload)
    }

    /// Header of format `version` plus `payload`, with a correct length and checksum.
    pub(crate) fn framed_as(version: u32, payload: &[u8]) -> Vec<u8> {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        bytes.extend_from_slice(payload);
        bytes
    }

    pub(crate) fn hex(bytes: &[u8]) -> String {
        bytes.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The payload of [`tiny`] in F16 (the record of a version-1 file, and of a version-2
    /// file after its `00` Windows tag), annotated: hex bytes, `#` comments.
    macro_rules! tiny_f16_record {
        () => {
            "
        00                                           # space: Joint
        01                                           # skeleton: 1 joint
        04 48697073 00                               #   name \"Hips\", parent None
        0000000000000000 0000000000805640 0000000000000000 # offset (0, 90, 0)
        06 00 01 02 05 03 04                         #   6 channels: Xp Yp Zp Zr Xr Yr
        01 0000000000000000 0000000000002440 0000000000000000 # end site Some((0, 10, 0))
        00                                           # rotation joints []
        01 00                                        # translation joints [0]
        0000000000005940                             # scale 100.0
        01 0000000000000000 0000000000000000 0000000000000000 000000000000f03f # static rotations
        01 0000000000000000 0000000000805640 0000000000000000 # static translations
        00 0000000000000000 000000000000e03f 03      # timeline: Uniform, start 0, step 0.5, len 3
        02                                           # encoding: Lerp
        03 00                                        # window frames 3, inversion Exact
        01                                           # 1 window
        0000000000000000 000000000000f03f            #   domain [0, 1]
        01 06 0000 003b 0000 0034 003b 00b8          #   F16, 6 params: 0 .875 0 .25 .875 -.5
            "
        };
    }

    /// The example file of `docs/mcurve.md` as this crate writes it (version 3).
    const TINY_F16_HEX: &str = concat!(
        "894d43555256450a 03000000 ba000000 cf32fc21  # magic, version 3, length 186, CRC-32
         00                                           # payload: Windows",
        tiny_f16_record!()
    );

    /// The same file as version 1 wrote it (no payload tag): still read.
    const TINY_F16_V1_HEX: &str = concat!(
        "894d43555256450a 01000000 b9000000 68c089c4  # magic, version 1, length 185, CRC-32",
        tiny_f16_record!()
    );

    /// The bytes of an annotated hex dump (`#` starts a comment).
    pub(crate) fn unhex(annotated: &str) -> Vec<u8> {
        let digits: String = annotated
            .lines()
            .flat_map(|line| line.split('#').next())
            .flat_map(str::split_whitespace)
            .collect();
        (0..digits.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&digits[i..i + 2], 16).unwrap())
            .collect()
    }

    /// Pins the wire format: any change to the data model shows here and must bump
    /// `FORMAT_VERSION` (and update the hexdump in `docs/mcurve.md`).
    #[test]
    fn bytes_are_pinned() {
        let bytes = to_bytes(&tiny(Precision::F16)).unwrap();
        assert_eq!(hex(&bytes), hex(&unhex(TINY_F16_HEX)));
    }

    /// A version-1 file (payload without the kind tag) reads as the same windows.
    #[test]
    fn version_1_files_still_read() {
        let v1 = unhex(TINY_F16_V1_HEX);
        assert_eq!(
            hex(&v1),
            hex(&framed(
                &postcard::to_allocvec(&tiny(Precision::F16)).unwrap()
            ))
        );
        let file = from_bytes(&v1).unwrap().into_windows().unwrap();
        assert_eq!(file, tiny(Precision::F16));
        assert_eq!(file.window_params(0), LERP);
        // Writing it again gives the newest version's bytes.
        assert_eq!(hex(&to_bytes(&file).unwrap()), hex(&unhex(TINY_F16_HEX)));
        // A version-1 payload is a bare record: the later versions' tag in a version-1 file is
        // not.
        let v2 = unhex(TINY_F16_HEX);
        assert!(from_bytes(&framed(&v2[HEADER_LEN..])).is_err());
        // Nor is a bare record in a version-2 file.
        assert!(from_bytes(&framed_as(2, &v1[HEADER_LEN..])).is_err());
    }

    #[test]
    fn empty_and_foreign_files() {
        assert!(matches!(from_bytes(b""), Err(McurveError::Empty)));
        let bvh = b"HIERARCHY\nROOT Hips\n{\n";
        let e = from_bytes(bvh).unwrap_err();
        assert!(matches!(e, McurveError::NotMcurve { .. }));
        assert!(e.to_string().contains("BVH"), "{e}");
        let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";
        let e = from_bytes(png).unwrap_err();
        assert!(e.to_string().contains("PNG"), "{e}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for len in 1..bytes.len() {
            match from_bytes(&bytes[..len]) {
                Err(McurveError::Truncated { got, .. }) => assert_eq!(got, len as u64),
                other => panic!("{len} bytes: {other:?}"),
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            from_bytes(&longer),
            Err(McurveError::TrailingBytes { extra: 1 })
        ));
    }

    #[test]
    fn every_flipped_byte_is_an_error() {
        let bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            let e = from_bytes(&bad).unwrap_err();
            let fitting = match i {
                0..8 => matches!(e, McurveError::NotMcurve { .. }),
                8..12 => matches!(e, McurveError::UnsupportedVersion { .. }),
                12..16 => matches!(
                    e,
                    McurveError::Truncated { .. } | McurveError::TrailingBytes { .. }
                ),
                _ => matches!(e, McurveError::Checksum { .. }),
            };
            assert!(fitting, "byte {i}: {e}");
        }
    }

    #[test]
    fn rejects_other_versions() {
        let mut bytes = to_bytes(&tiny(Precision::F32)).unwrap();
        for version in [0, 4, u32::MAX] {
            bytes[8..12].copy_from_slice(&version.to_le_bytes());
            let e = from_bytes(&bytes).unwrap_err();
            assert!(
                matches!(e, McurveError::UnsupportedVersion { found } if found == version),
                "{e}"
            );
            assert!(
                e.to_string().contains(&format!("version {version} ")),
                "{e}"
            );
        }
    }

    #[test]
    fn absurd_lengths_fail_without_allocating() {
        // Space::Joint, then a skeleton claiming 2^64 - 1 joints, then nothing.
        let mut payload = vec![0x00];
        payload.extend_from_slice(&[0xff; 9]);
        payload.push(0x01);
        assert!(matches!(
            from_bytes(&framed(&payload)),
            Err(McurveError::Malformed(_))
        ));
        // A valid file whose parameter vector claims 2^32 entries.
        let file = tiny(Precision::F32);
        let mut payload = postcard::to_allocvec(&file).unwrap();
        let n = payload.len();
        // The payload ends with: variant F32 (00), count 6 (06), six f32.
        assert_eq!(&payload[n - 26..n - 24], &[0x00, 0x06]);
        payload.splice(n - 25..n - 24, [0x80, 0x80, 0x80, 0x80, 0x10]);
        assert!(matches!(
            from_bytes(&framed(&payload)),
            Err(McurveError::Malformed(_))
        ));
    }

    #[test]
    fn read_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.mcurve");
        std::fs::write(&path, b"").unwrap();
        let e = read(&path).unwrap_err();
        assert!(e.to_string().contains("x.mcurve: empty file"), "{e}");
        let missing = read(&dir.path().join("missing.mcurve")).unwrap_err();
        assert!(matches!(missing, McurveError::Io { .. }));
    }
}
