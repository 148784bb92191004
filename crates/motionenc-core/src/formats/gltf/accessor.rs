//! Accessors: typed views of a glTF file's bytes. Read here, with every offset, stride and
//! count checked in integer arithmetic that cannot overflow, rather than by the `gltf` crate's
//! readers, which return `None` for data out of range (no way to say what was wrong) and
//! assume the checks of its validation beyond those gltf-json makes.

use std::collections::HashMap;

use gltf_json as json;
use json::accessor::{ComponentType, Type};
use json::validation::Checked;

use super::error::GltfErrorKind as Kind;

/// The bytes behind a file's buffer views: each buffer's data (`None` when it has none, such
/// as a meshopt fallback buffer) and the views decoded from meshopt compression.
pub(super) struct Views<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [Option<Vec<u8>>],
    pub decoded: &'a HashMap<usize, Vec<u8>>,
}

/// An accessor's elements as `f32`, `width` components each.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Floats {
    pub data: Vec<f32>,
    pub width: usize,
}

impl Floats {
    /// Number of elements.
    pub(super) fn len(&self) -> usize {
        self.data.len() / self.width
    }

    /// Element `i`.
    pub(super) fn get(&self, i: usize) -> &[f32] {
        &self.data[i * self.width..(i + 1) * self.width]
    }
}

impl Views<'_> {
    /// The bytes of buffer view `index`.
    pub(super) fn view(&self, index: usize) -> Result<&[u8], Kind> {
        if let Some(bytes) = self.decoded.get(&index) {
            return Ok(bytes);
        }
        let view = &self.root.buffer_views[index];
        let buffer = view.buffer.value();
        let Some(data) = &self.buffers[buffer] else {
            return Err(Kind::NoBufferData {
                view: index,
                buffer,
            });
        };
        let start = view.byte_offset.map_or(0, |o| o.0);
        let range = start
            .checked_add(view.byte_length.0)
            .filter(|&end| end <= data.len() as u64)
            .map(|end| start as usize..end as usize);
        range.map(|r| &data[r]).ok_or(Kind::ViewOutOfRange {
            view: index,
            buffer,
            start,
            length: view.byte_length.0,
            has: data.len(),
        })
    }

    /// Accessor `index` as floats, checked to be of one of the `types`: integer components are
    /// converted as glTF says (normalized ones to [0, 1] or [-1, 1]). An accessor with no
    /// buffer view (zeros but for its sparse elements) may have at most `zeros` elements, so
    /// that a count in the JSON alone cannot make the reader allocate.
    pub(super) fn floats(
        &self,
        index: usize,
        types: &[Type],
        zeros: usize,
    ) -> Result<Floats, Kind> {
        let accessor = &self.root.accessors[index];
        let (Checked::Valid(component), Checked::Valid(type_)) =
            (&accessor.component_type, &accessor.type_)
        else {
            return Err(Kind::AccessorType {
                accessor: index,
                found: String::from("an unknown type"),
                expected: names(types),
            });
        };
        let component = component.0;
        if !types.contains(type_) {
            return Err(Kind::AccessorType {
                accessor: index,
                found: format!("{type_:?}"),
                expected: names(types),
            });
        }
        let width = type_.multiplicity();
        let count = usize::try_from(accessor.count.0).map_err(|_| Kind::AccessorCount {
            accessor: index,
            count: accessor.count.0,
        })?;
        let size = component.size() * width;
        let normalized = accessor.normalized;
        let mut data = match accessor.buffer_view {
            Some(view) => {
                let bytes = self.view(view.value())?;
                let stride = self.root.buffer_views[view.value()]
                    .byte_stride
                    .map_or(size, |s| s.0);
                let offset = accessor.byte_offset.map_or(0, |o| o.0) as usize;
                let elements =
                    slice(bytes, offset, stride, size, count).ok_or(Kind::AccessorOutOfRange {
                        accessor: index,
                        view: view.value(),
                        needs: needs(offset, stride, size, count),
                        has: bytes.len(),
                    })?;
                convert(elements, stride, size, count, width, component, normalized)
            }
            None if accessor.sparse.is_none() => {
                return Err(Kind::AccessorNoData { accessor: index });
            }
            None => {
                let sparse = accessor.sparse.as_ref().map_or(0, |s| s.count.0);
                if count > zeros.max(sparse as usize) {
                    return Err(Kind::AccessorNoData { accessor: index });
                }
                vec![0.0; count * width]
            }
        };
        if let Some(sparse) = &accessor.sparse {
            self.apply_sparse(
                index, sparse, &mut data, count, width, component, normalized,
            )?;
        }
        Ok(Floats { data, width })
    }

    #[allow(clippy::too_many_arguments)]
    fn apply_sparse(
        &self,
        index: usize,
        sparse: &json::accessor::sparse::Sparse,
        data: &mut [f32],
        count: usize,
        width: usize,
        component: ComponentType,
        normalized: bool,
    ) -> Result<(), Kind> {
        let n = usize::try_from(sparse.count.0).unwrap_or(usize::MAX);
        let Checked::Valid(index_type) = &sparse.indices.component_type else {
            return Err(Kind::Values {
                accessor: index,
                problem: String::from("unknown index type"),
            });
        };
        let index_size = index_type.0.size();
        let view = sparse.indices.buffer_view.value();
        let bytes = self.view(view)?;
        let offset = sparse.indices.byte_offset.0 as usize;
        let indices =
            slice(bytes, offset, index_size, index_size, n).ok_or(Kind::AccessorOutOfRange {
                accessor: index,
                view,
                needs: needs(offset, index_size, index_size, n),
                has: bytes.len(),
            })?;
        let size = component.size() * width;
        let view = sparse.values.buffer_view.value();
        let bytes = self.view(view)?;
        let offset = sparse.values.byte_offset.0 as usize;
        let values = slice(bytes, offset, size, size, n).ok_or(Kind::AccessorOutOfRange {
            accessor: index,
            view,
            needs: needs(offset, size, size, n),
            has: bytes.len(),
        })?;
        let values = convert(values, size, size, n, width, component, normalized);
        let mut previous = None;
        for k in 0..n {
            let at = &indices[k * index_size..(k + 1) * index_size];
            let i = match index_size {
                1 => usize::from(at[0]),
                2 => usize::from(u16::from_le_bytes([at[0], at[1]])),
                _ => u32::from_le_bytes([at[0], at[1], at[2], at[3]]) as usize,
            };
            if i >= count || previous.is_some_and(|p| i <= p) {
                return Err(Kind::Values {
                    accessor: index,
                    problem: format!(
                        "sparse index {i} (number {k}) is out of range or not increasing"
                    ),
                });
            }
            previous = Some(i);
            data[i * width..(i + 1) * width].copy_from_slice(&values[k * width..(k + 1) * width]);
        }
        Ok(())
    }
}

/// Bytes needed to hold `count` elements of `size` bytes, `stride` apart, from `offset`
/// (saturating: a count no file can hold reads as more than any file has).
fn needs(offset: usize, stride: usize, size: usize, count: usize) -> u64 {
    if count == 0 {
        return offset as u64;
    }
    (count as u64 - 1)
        .saturating_mul(stride as u64)
        .saturating_add(size as u64)
        .saturating_add(offset as u64)
}

/// The bytes of `count` elements, or `None` when they do not fit in `bytes`.
fn slice(bytes: &[u8], offset: usize, stride: usize, size: usize, count: usize) -> Option<&[u8]> {
    if stride < size {
        return None;
    }
    let end = needs(offset, stride, size, count);
    (end <= bytes.len() as u64).then(|| &bytes[offset.min(bytes.len())..end as usize])
}

/// Decodes `count` elements of `width` components, `stride` bytes apart.
fn convert(
    bytes: &[u8],
    stride: usize,
    size: usize,
    count: usize,
    width: usize,
    component: ComponentType,
    normalized: bool,
) -> Vec<f32> {
    let mut out = Vec::with_capacity(count * width);
    let c = component.size();
    for e in 0..count {
        let element = &bytes[e * stride..e * stride + size];
        for x in element.chunks_exact(c) {
            out.push(match component {
                ComponentType::F32 => f32::from_le_bytes([x[0], x[1], x[2], x[3]]),
                ComponentType::I8 => signed(f32::from(x[0] as i8), 127.0, normalized),
                ComponentType::U8 => unsigned(f32::from(x[0]), 255.0, normalized),
                ComponentType::I16 => signed(
                    f32::from(i16::from_le_bytes([x[0], x[1]])),
                    32767.0,
                    normalized,
                ),
                ComponentType::U16 => unsigned(
                    f32::from(u16::from_le_bytes([x[0], x[1]])),
                    65535.0,
                    normalized,
                ),
                ComponentType::U32 => u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f32,
            });
        }
    }
    out
}

/// A signed integer as glTF reads it: `max(c / max, -1)` when normalized.
#[inline]
fn signed(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized {
        (c / max).max(-1.0)
    } else {
        c
    }
}

/// An unsigned integer as glTF reads it: `c / max` when normalized.
#[inline]
fn unsigned(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized {
        c / max
    } else {
        c
    }
}

fn names(types: &[Type]) -> String {
    let names: Vec<String> = types.iter().map(|t| format!("{t:?}")).collect();
    names.join(" or ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_convert_as_gltf_says_and_out_of_range_is_none() {
        let bytes = [0x01, 0x80, 0xff, 0x7f];
        // Two i16: 0x8001 = -32767 and 0x7fff = 32767.
        assert_eq!(
            convert(&bytes, 2, 2, 2, 1, ComponentType::I16, true),
            [-1.0, 1.0]
        );
        assert_eq!(
            convert(&bytes, 1, 1, 4, 1, ComponentType::U8, true),
            [1.0 / 255.0, 128.0 / 255.0, 1.0, 127.0 / 255.0]
        );
        assert_eq!(
            convert(&[0x80], 1, 1, 1, 1, ComponentType::I8, true),
            [-1.0]
        );
        assert!(slice(&bytes, 0, 2, 2, 3).is_none());
        assert!(slice(&bytes, 2, 2, 2, 1).is_some());
        assert!(
            slice(&bytes, 0, 1, 2, 1).is_none(),
            "stride under the element size"
        );
        assert_eq!(needs(8, 4, 4, usize::MAX), u64::MAX);
    }
}
