//! NumPy `.npy` arrays read from bytes with memory bounded by the bytes, never by the shape
//! a header claims; the member format of `.npz` archives and the input of `motionenc fit`.
//!
//! Parsing and decoding are `ndarray-npy`'s; this module only checks, before anything is
//! allocated, that the header length fits in the input, that the header is not nested deeper
//! than any real dtype (its Python-literal parser recurses), and that the shape times the item
//! size is exactly the number of data bytes present. Numbers come out as `f64` whatever the
//! float or integer dtype; text (NumPy `U` or `S` strings, as AMASS stores `gender`) as a
//! `String`.
//!
//! ```
//! use motionenc_core::formats::npy::FloatArray;
//!
//! let two_rows = FloatArray { shape: vec![2, 3], data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0] };
//! let array = FloatArray::from_bytes(&two_rows.to_bytes().unwrap()).unwrap();
//! assert_eq!(array.shape, [2, 3]);
//! assert_eq!(array.data[4], 5.0);
//!
//! // A header claiming more rows than the data holds is refused before anything is allocated.
//! let one_row = FloatArray { shape: vec![1, 3], data: vec![0.0; 3] }.to_bytes().unwrap();
//! let lying = String::from_utf8_lossy(&one_row).replace("(1, 3)", "(9, 3)");
//! assert!(FloatArray::from_bytes(lying.as_bytes()).is_err());
//! ```

use ndarray::{ArrayD, IxDyn};
use ndarray_npy::npy::header::{Header, Layout};
use ndarray_npy::{ReadNpyExt, ReadableElement, WriteNpyExt};
use py_literal::Value;
use thiserror::Error;

/// What is wrong with an `.npy` array.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum NpyError {
    #[error("not a NumPy array: {0}")]
    Malformed(String),
    /// The bytes are a file of another kind (a BVH, an image), named.
    #[error("not a NumPy array (.npy): this is {0}")]
    OtherKind(&'static str),
    #[error("the header is nested {0} levels deep, more than any NumPy dtype")]
    TooDeep(usize),
    #[error("dtype `{got}` where {expected} was expected")]
    WrongDtype { got: String, expected: &'static str },
    #[error("shape {shape:?} of `{dtype}` needs {needed} data bytes, the array has {present}")]
    SizeMismatch {
        shape: Vec<usize>,
        dtype: String,
        needed: String,
        present: usize,
    },
}

/// A numeric array as `f64`, in C (row-major) order whatever the file's order.
#[derive(Clone, Debug, PartialEq)]
pub struct FloatArray {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

impl FloatArray {
    /// Reads a numeric array (float32/64, int8..32, uint8..32) from `.npy` bytes as `f64`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, NpyError> {
        read_floats(bytes)
    }

    /// The array as `.npy` bytes (`<f8`, C order), the way `numpy.save` writes it; an error
    /// when `shape` does not hold `data`'s length.
    pub fn to_bytes(&self) -> Result<Vec<u8>, NpyError> {
        float_bytes(&self.shape, &self.data)
    }
}

/// Deepest bracket nesting accepted in a header: a plain dtype needs 2 (a dict holding the
/// shape tuple), structured dtypes a few more.
const MAX_HEADER_DEPTH: usize = 16;

/// The checked header of `bytes` and its dtype string.
fn checked_header(bytes: &[u8]) -> Result<(Header, String), NpyError> {
    const MAGIC: &[u8] = b"\x93NUMPY";
    if !bytes.starts_with(MAGIC) {
        if let Some(kind) = crate::formats::sniff::kind(bytes) {
            return Err(NpyError::OtherKind(kind));
        }
    }
    if bytes.len() < 10 || !bytes.starts_with(MAGIC) {
        return Err(NpyError::Malformed(
            "it does not start with the NPY magic".into(),
        ));
    }
    let (prefix, header_len): (usize, usize) = match bytes[6] {
        1 => (10, u16::from_le_bytes([bytes[8], bytes[9]]) as usize),
        2 | 3 if bytes.len() >= 12 => (
            12,
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
        ),
        v => return Err(NpyError::Malformed(format!("unsupported NPY version {v}"))),
    };
    let text = bytes
        .get(prefix..prefix.saturating_add(header_len))
        .ok_or_else(|| {
            NpyError::Malformed(format!(
                "the header claims {header_len} bytes, the array has {}",
                bytes.len() - prefix
            ))
        })?;
    let depth = nesting_depth(text);
    if depth > MAX_HEADER_DEPTH {
        return Err(NpyError::TooDeep(depth));
    }
    let mut reader = bytes;
    let header =
        Header::from_reader(&mut reader).map_err(|e| NpyError::Malformed(e.to_string()))?;
    let dtype = match &header.type_descriptor {
        Value::String(s) => s.clone(),
        other => {
            return Err(NpyError::WrongDtype {
                got: other.to_string(),
                expected: "a plain numeric or string dtype",
            })
        }
    };
    let item = item_size(&dtype).ok_or_else(|| NpyError::WrongDtype {
        got: dtype.clone(),
        expected: "a plain numeric or string dtype",
    })?;
    let needed = header
        .shape
        .iter()
        .try_fold(item, |acc, &n| acc.checked_mul(n));
    let present = reader.len();
    if needed != Some(present) {
        return Err(NpyError::SizeMismatch {
            shape: header.shape.clone(),
            dtype,
            needed: needed.map_or_else(|| "more than 2^64".into(), |n| n.to_string()),
            present,
        });
    }
    Ok((header, dtype))
}

/// The deepest nesting of brackets in `text`.
#[must_use]
fn nesting_depth(text: &[u8]) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    for &c in text {
        match c {
            b'(' | b'[' | b'{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// Bytes per item of a dtype string such as `<f8`, `|u1` or `<U6`.
#[must_use]
fn item_size(dtype: &str) -> Option<usize> {
    let mut chars = dtype.chars();
    if !matches!(chars.next()?, '<' | '>' | '|' | '=') {
        return None;
    }
    let kind = chars.next()?;
    let count: usize = chars.as_str().parse().ok()?;
    match kind {
        'f' | 'i' | 'u' | 'b' | 'S' => Some(count),
        'U' => count.checked_mul(4),
        _ => None,
    }
}

/// Reads a whole array of element type `T`, once its size is known to match the data.
fn read_as<T: ReadableElement + Copy + Into<f64>>(
    bytes: &[u8],
    shape: Vec<usize>,
) -> Result<FloatArray, NpyError> {
    let array = ArrayD::<T>::read_npy(bytes).map_err(|e| NpyError::Malformed(e.to_string()))?;
    Ok(FloatArray {
        shape,
        data: array.iter().map(|&v| v.into()).collect(),
    })
}

/// [`FloatArray::from_bytes`].
pub(crate) fn read_floats(bytes: &[u8]) -> Result<FloatArray, NpyError> {
    let (header, dtype) = checked_header(bytes)?;
    let shape = header.shape;
    match &dtype[1..] {
        "f8" => read_as::<f64>(bytes, shape),
        "f4" => read_as::<f32>(bytes, shape),
        "i4" => read_as::<i32>(bytes, shape),
        "i2" => read_as::<i16>(bytes, shape),
        "i1" => read_as::<i8>(bytes, shape),
        "u4" => read_as::<u32>(bytes, shape),
        "u2" => read_as::<u16>(bytes, shape),
        "u1" => read_as::<u8>(bytes, shape),
        // 64-bit integers are exact in f64 up to 2^53, ample for counts and rates.
        "i8" => {
            let array =
                ArrayD::<i64>::read_npy(bytes).map_err(|e| NpyError::Malformed(e.to_string()))?;
            Ok(FloatArray {
                shape,
                data: array.iter().map(|&v| v as f64).collect(),
            })
        }
        _ => Err(NpyError::WrongDtype {
            got: dtype,
            expected: "a float or integer dtype",
        }),
    }
}

/// Reads a string scalar (or one-element array): NumPy `U` (UTF-32) or `S` (bytes, read as
/// UTF-8), trailing NULs removed.
pub(crate) fn read_text(bytes: &[u8]) -> Result<String, NpyError> {
    let (header, dtype) = checked_header(bytes)?;
    let elements: usize = header.shape.iter().product();
    let wrong = || NpyError::WrongDtype {
        got: dtype.clone(),
        expected: "one string",
    };
    if elements != 1 {
        return Err(wrong());
    }
    let data = &bytes[bytes.len() - item_size(&dtype).ok_or_else(wrong)?..];
    let text = match dtype.as_bytes()[1] {
        b'S' => String::from_utf8_lossy(data).into_owned(),
        b'U' => {
            let big = dtype.starts_with('>');
            data.chunks_exact(4)
                .map(|c| {
                    let c = [c[0], c[1], c[2], c[3]];
                    let code = if big {
                        u32::from_be_bytes(c)
                    } else {
                        u32::from_le_bytes(c)
                    };
                    char::from_u32(code).unwrap_or(char::REPLACEMENT_CHARACTER)
                })
                .collect()
        }
        _ => return Err(wrong()),
    };
    Ok(text.trim_end_matches('\0').to_string())
}

/// [`FloatArray::to_bytes`], from borrowed parts.
pub(crate) fn float_bytes(shape: &[usize], data: &[f64]) -> Result<Vec<u8>, NpyError> {
    let array = ArrayD::from_shape_vec(IxDyn(shape), data.to_vec())
        .map_err(|e| NpyError::Malformed(e.to_string()))?;
    let mut out = Vec::new();
    array
        .write_npy(&mut out)
        .map_err(|e| NpyError::Malformed(e.to_string()))?;
    Ok(out)
}

/// A string scalar as `.npy` bytes (`<U{n}`), as `numpy.save(np.array("male"))` writes it.
pub(crate) fn text_bytes(text: &str) -> Result<Vec<u8>, NpyError> {
    let chars = text.chars().count().max(1);
    let header = Header {
        type_descriptor: Value::String(format!("<U{chars}")),
        layout: Layout::Standard,
        shape: vec![],
    };
    let mut out = Vec::new();
    header
        .write(&mut out)
        .map_err(|e| NpyError::Malformed(e.to_string()))?;
    let mut data: Vec<u32> = text.chars().map(u32::from).collect();
    data.resize(chars, 0);
    out.extend(data.iter().flat_map(|c| c.to_le_bytes()));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_floats_and_text() {
        let data: Vec<f64> = (0..12).map(|i| f64::from(i) * 0.5 - 1.0).collect();
        let bytes = float_bytes(&[4, 3], &data).unwrap();
        let back = read_floats(&bytes).unwrap();
        assert_eq!(
            back,
            FloatArray {
                shape: vec![4, 3],
                data
            }
        );
        let scalar = read_floats(&float_bytes(&[], &[120.0]).unwrap()).unwrap();
        assert_eq!((scalar.shape.len(), scalar.data[0]), (0, 120.0));
        for text in ["male", "female", "neutral", ""] {
            assert_eq!(read_text(&text_bytes(text).unwrap()).unwrap(), text);
        }
    }

    #[test]
    fn reads_float32_and_fortran_order() {
        // numpy.save(np.asfortranarray(np.array([[1, 2, 3], [4, 5, 6]], np.float32)))
        let header = Header {
            type_descriptor: Value::String("<f4".into()),
            layout: Layout::Fortran,
            shape: vec![2, 3],
        };
        let mut bytes = Vec::new();
        header.write(&mut bytes).unwrap();
        for v in [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0] {
            bytes.extend(v.to_le_bytes());
        }
        let array = read_floats(&bytes).unwrap();
        assert_eq!(array.data, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    /// A version-1 `.npy` with `header` (a Python dict literal) and `data`.
    fn raw_npy(header: &str, data: &[u8]) -> Vec<u8> {
        let mut text = header.to_string();
        while !(10 + text.len() + 1).is_multiple_of(64) {
            text.push(' ');
        }
        text.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((text.len() as u16).to_le_bytes());
        out.extend(text.as_bytes());
        out.extend(data);
        out
    }

    fn f8_header(shape: &str) -> String {
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}}}")
    }

    #[test]
    fn refuses_what_would_allocate_more_than_the_input() {
        let good = float_bytes(&[2, 2], &[1.0; 4]).unwrap();
        assert_eq!(
            good,
            raw_npy(&f8_header("(2, 2)"), &good[good.len() - 32..])
        );
        // Truncated data, extra data, absurd shapes, an overflowing shape.
        assert!(matches!(
            read_floats(&good[..good.len() - 1]),
            Err(NpyError::SizeMismatch { .. })
        ));
        let data = [0u8; 32];
        for shape in [
            "(2, 3)",
            "(1,)",
            "(4611686018427387904, 4)",
            "(99999999999, 99999999999)",
        ] {
            let err = read_floats(&raw_npy(&f8_header(shape), &data)).unwrap_err();
            assert!(
                matches!(err, NpyError::SizeMismatch { .. }),
                "{shape}: {err}"
            );
        }
        // A version-2 header claiming 4 GiB.
        let mut v2 = good.clone();
        v2[6] = 2;
        v2.splice(8..10, [0xff, 0xff, 0xff, 0xff]);
        assert!(matches!(read_floats(&v2), Err(NpyError::Malformed(_))));
        // Deep nesting in the header is refused before the recursive parser sees it.
        let deep = f8_header(&format!("{}2,{}", "(".repeat(40), ")".repeat(40)));
        assert_eq!(
            read_floats(&raw_npy(&deep, &data)),
            Err(NpyError::TooDeep(41))
        );
        // Not an array at all, and the wrong dtype.
        assert!(read_floats(b"PK\x03\x04 not npy").is_err());
        assert!(matches!(
            read_floats(&text_bytes("male").unwrap()),
            Err(NpyError::WrongDtype { .. })
        ));
        assert!(matches!(read_text(&good), Err(NpyError::WrongDtype { .. })));
    }
}
