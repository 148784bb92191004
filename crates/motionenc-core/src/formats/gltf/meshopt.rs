//! `EXT_meshopt_compression` (and its ratified twin `KHR_meshopt_compression`): buffer views
//! stored compressed by meshoptimizer's codecs, as `gltfpack -c` writes them, decoded by the
//! `meshopt` crate's decoder and filters. Every precondition of the C decoder is checked here
//! first, so a malformed file is an error and never reaches one of its assertions.

use serde_json::Value;

/// The extensions a buffer view may be compressed with.
pub(super) const EXTENSIONS: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// At most this many decoded bytes per compressed byte: meshoptimizer's vertex codec spends at
/// least a 2-bit header on every 16 bytes of a channel, so no real file comes near it, and a
/// forged count cannot make the reader allocate more than this multiple of its input.
const MAX_EXPANSION: usize = 256;

/// How a compressed view is stored, from its extension object.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Compressed {
    pub buffer: usize,
    pub offset: usize,
    pub length: usize,
    pub stride: usize,
    pub count: usize,
    mode: Mode,
    filter: Filter,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
    Color,
}

/// The compression of a buffer view, if its `extensions` object has one.
pub(super) fn compressed(
    extensions: &serde_json::Map<String, Value>,
) -> Result<Option<Compressed>, String> {
    let Some(ext) = EXTENSIONS.iter().find_map(|name| extensions.get(*name)) else {
        return Ok(None);
    };
    let field = |name: &str| -> Result<usize, String> {
        ext.get(name)
            .and_then(Value::as_u64)
            .and_then(|v| usize::try_from(v).ok())
            .ok_or_else(|| format!("meshopt compression without a valid `{name}`"))
    };
    let mode = match ext.get("mode").and_then(Value::as_str) {
        Some("ATTRIBUTES") => Mode::Attributes,
        Some("TRIANGLES") => Mode::Triangles,
        Some("INDICES") => Mode::Indices,
        other => return Err(format!("unknown meshopt mode {other:?}")),
    };
    let filter = match ext.get("filter").and_then(Value::as_str) {
        None | Some("NONE") => Filter::None,
        Some("OCTAHEDRAL") => Filter::Octahedral,
        Some("QUATERNION") => Filter::Quaternion,
        Some("EXPONENTIAL") => Filter::Exponential,
        Some("COLOR") => Filter::Color,
        Some(other) => return Err(format!("unknown meshopt filter `{other}`")),
    };
    Ok(Some(Compressed {
        buffer: field("buffer")?,
        offset: ext
            .get("byteOffset")
            .map_or(Ok(0), |_| field("byteOffset"))?,
        length: field("byteLength")?,
        stride: field("byteStride")?,
        count: field("count")?,
        mode,
        filter,
    }))
}

impl Compressed {
    /// Decodes `source` (the extension's `byteLength` bytes of its buffer) into the view's
    /// `count * byteStride` bytes.
    pub(super) fn decode(&self, source: &[u8]) -> Result<Vec<u8>, String> {
        let (count, stride) = (self.count, self.stride);
        let size = count
            .checked_mul(stride)
            .filter(|&s| s <= source.len().saturating_mul(MAX_EXPANSION).max(4096))
            .ok_or_else(|| {
                format!(
                    "meshopt data of {} bytes cannot hold {count} elements of {stride} bytes",
                    source.len()
                )
            })?;
        let stride_ok = match (self.mode, self.filter) {
            (Mode::Attributes, Filter::None | Filter::Exponential) => {
                stride % 4 == 0 && stride <= 256
            }
            (Mode::Attributes, Filter::Octahedral | Filter::Color) => stride == 4 || stride == 8,
            (Mode::Attributes, Filter::Quaternion) => stride == 8,
            (Mode::Triangles | Mode::Indices, Filter::None) => stride == 2 || stride == 4,
            _ => false,
        };
        if !stride_ok || stride == 0 {
            return Err(format!(
                "meshopt {:?} data with filter {:?} cannot have a stride of {stride} bytes",
                self.mode, self.filter
            ));
        }
        if self.mode == Mode::Triangles && count % 3 != 0 {
            return Err(format!(
                "meshopt triangles of {count} indices (not a multiple of 3)"
            ));
        }
        let mut out = vec![0u8; size];
        if count == 0 {
            return Ok(out);
        }
        // SAFETY: `out` holds exactly `count * stride` bytes, which is what each decoder writes,
        // `source` is a live slice of its length, and the stride and count preconditions the
        // decoders assert are checked above. The decoders are written for untrusted input: on
        // malformed data they return non-zero without reading past `source`.
        let status = unsafe {
            let (dst, src, len) = (out.as_mut_ptr().cast(), source.as_ptr(), source.len());
            match self.mode {
                Mode::Attributes => {
                    meshopt::ffi::meshopt_decodeVertexBuffer(dst, count, stride, src, len)
                }
                Mode::Triangles => {
                    meshopt::ffi::meshopt_decodeIndexBuffer(dst, count, stride, src, len)
                }
                Mode::Indices => {
                    meshopt::ffi::meshopt_decodeIndexSequence(dst, count, stride, src, len)
                }
            }
        };
        if status != 0 {
            return Err(format!("meshopt data does not decode (status {status})"));
        }
        // SAFETY: as above; each filter rewrites `count` elements of `stride` bytes in place,
        // with the stride it asserts checked above.
        unsafe {
            let (data, n, s) = (out.as_mut_ptr().cast(), count, stride);
            match self.filter {
                Filter::None => {}
                Filter::Octahedral => meshopt::ffi::meshopt_decodeFilterOct(data, n, s),
                Filter::Quaternion => meshopt::ffi::meshopt_decodeFilterQuat(data, n, s),
                Filter::Exponential => meshopt::ffi::meshopt_decodeFilterExp(data, n, s),
                Filter::Color => meshopt::ffi::meshopt_decodeFilterColor(data, n, s),
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ext(json: &str) -> Result<Option<Compressed>, String> {
        let v: serde_json::Map<String, Value> = serde_json::from_str(json).unwrap();
        compressed(&v)
    }

    #[test]
    fn decodes_what_meshoptimizer_encoded_and_refuses_bad_shapes() {
        let values: Vec<[f32; 3]> = (0..100).map(|i| [i as f32, 0.5 * i as f32, -1.0]).collect();
        let encoded = meshopt::encode_vertex_buffer(&values).unwrap();
        let c = ext(&format!(
            r#"{{"EXT_meshopt_compression": {{"buffer": 0, "byteLength": {}, "byteStride": 12, "count": 100, "mode": "ATTRIBUTES"}}}}"#,
            encoded.len()
        ))
        .unwrap()
        .unwrap();
        let bytes = c.decode(&encoded).unwrap();
        let back: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(back, values.concat());
        // A count the data cannot hold, a stride the filter does not take, garbage data.
        let huge = Compressed {
            count: 1 << 40,
            ..c.clone()
        };
        assert!(huge.decode(&encoded).unwrap_err().contains("cannot hold"));
        let odd = Compressed {
            stride: 6,
            ..c.clone()
        };
        assert!(odd.decode(&encoded).unwrap_err().contains("stride of 6"));
        assert!(c
            .decode(&encoded[..encoded.len() / 2])
            .unwrap_err()
            .contains("does not decode"));
        assert_eq!(ext("{}"), Ok(None));
        assert!(ext(r#"{"EXT_meshopt_compression": {"mode": "FOO"}}"#)
            .unwrap_err()
            .contains("mode"));
    }

    #[test]
    fn the_quaternion_filter_gives_unit_quaternions() {
        let quats: Vec<[f32; 4]> = (0..16)
            .map(|i| {
                let q = glam::Quat::from_rotation_y(0.1 * i as f32);
                q.to_array()
            })
            .collect();
        let filtered = meshopt::encode_filter_quat(&quats, 12);
        let encoded = meshopt::encode_vertex_buffer(&filtered).unwrap();
        let c = Compressed {
            buffer: 0,
            offset: 0,
            length: encoded.len(),
            stride: 8,
            count: 16,
            mode: Mode::Attributes,
            filter: Filter::Quaternion,
        };
        let bytes = c.decode(&encoded).unwrap();
        for (q, b) in quats.iter().zip(bytes.chunks_exact(8)) {
            let c: Vec<f32> = b
                .chunks_exact(2)
                .map(|x| f32::from(i16::from_le_bytes([x[0], x[1]])) / 32767.0)
                .collect();
            let dot: f32 = q.iter().zip(&c).map(|(a, b)| a * b).sum();
            assert!(dot.abs() > 0.9999, "{q:?} {c:?}");
        }
    }
}
