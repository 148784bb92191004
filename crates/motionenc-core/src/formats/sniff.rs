//! What kind of file some bytes are, from their first bytes: so that a reader given a file of
//! another kind (a PNG named `.bvh`, a BVH named `.mcurve`) can say what it was given instead
//! of reporting the first byte it could not parse. Every reader's errors say it (e.g.
//! [`NpyError::OtherKind`](crate::formats::npy::NpyError::OtherKind)).

/// What [`kind`] calls a BVH file (readers of BVH compare with it).
pub(crate) const BVH: &str = "a BVH file";
/// What [`kind`] calls a binary FBX file.
pub(crate) const FBX: &str = "a binary FBX file";
/// What [`kind`] calls an FBX text file (the header comment FBX SDKs write; a text file
/// without it may still be ASCII FBX).
pub(crate) const FBX_TEXT: &str = "an ASCII FBX file";

/// File signatures (the bytes a file starts with) and what they mean.
const SIGNATURES: &[(&[u8], &str)] = &[
    (b"\x89MCURVE\n", "a .mcurve curve file"),
    (b"HIERARCH", BVH),
    (b"Kaydara FBX Binary", FBX),
    (b"; FBX ", FBX_TEXT),
    (b"\x89PNG", "a PNG image"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"%PDF", "a PDF document"),
    (b"glTF", "a binary glTF (.glb) file"),
    (b"\x93NUMPY", "a NumPy .npy array"),
    (b"PK\x03\x04", "a zip archive (.npz?)"),
    (b"PK\x05\x06", "an empty zip archive"),
    (b"\x1f\x8b", "a gzip-compressed file"),
    (b"\xfd7zXZ\0", "an xz-compressed file"),
    (b"BZh", "a bzip2-compressed file"),
    (b"\x7fELF", "an executable (ELF)"),
    (b"<?xml", "an XML file"),
];

/// What the bytes `start` (a file's beginning) look like, if it is a kind of file this
/// module knows; `None` for anything else (including plain text that may be a damaged file
/// of the expected kind).
#[must_use]
pub(crate) fn kind(start: &[u8]) -> Option<&'static str> {
    if let Some(&(_, kind)) = SIGNATURES.iter().find(|(sig, _)| start.starts_with(sig)) {
        return Some(kind);
    }
    let text = start.strip_prefix(b"\xef\xbb\xbf").unwrap_or(start);
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Some("a JSON (or .gltf) file"),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_files_people_mix_up() {
        let bundled = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/data/m21-walk.bvh"
        ))
        .unwrap();
        assert_eq!(kind(&bundled), Some("a BVH file"));
        assert_eq!(
            kind(b"\x89MCURVE\n\x01\0\0\0"),
            Some("a .mcurve curve file")
        );
        assert_eq!(kind(b"PK\x03\x04\x14\0"), Some("a zip archive (.npz?)"));
        let fbx = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/data/m21-walk.fbx"
        ))
        .unwrap();
        assert_eq!(kind(&fbx), Some(FBX));
        assert_eq!(kind(b"; FBX 7.4.0 project file\n"), Some(FBX_TEXT));
        assert_eq!(kind(b"\x93NUMPY\x01\0"), Some("a NumPy .npy array"));
        assert_eq!(kind(b" \n{\"asset\":{}}"), Some("a JSON (or .gltf) file"));
        assert_eq!(kind(b""), None);
        assert_eq!(
            kind(b"\x89PN"),
            None,
            "a prefix of a signature is not a match"
        );
        assert_eq!(kind(b"ROOT Hips"), None);
    }
}
