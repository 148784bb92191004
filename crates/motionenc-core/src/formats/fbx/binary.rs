//! The keys of a binary FBX file's animation curves (version 7000 and up), read by a pass of
//! our own: what ufbx leaves unread when it loads a file with `ignore_animation`.
//!
//! ufbx builds a 40-byte keyframe of every key (an hour of a Blender clip: 21 million keys,
//! 850 MB) and inflates every deflated array with its own inflater. This pass walks the file's
//! records, reads only the `Objects` → `AnimationCurve` records' `KeyTime`, `KeyValueFloat`,
//! `KeyAttrFlags`, `KeyAttrDataFloat` and `KeyAttrRefCount` arrays, inflates them with ufbx's
//! own inflater (so a deflate stream reads here exactly when it would there), the curves
//! shared between two threads, and keeps each curve compact: times shared by every curve that has
//! the same ones (Blender keys every curve of a clip at the same frames), one value for a curve
//! whose keys hold one, the file's own `f32` values otherwise. A general FBX crate (`fbxcel`,
//! a pull parser) would do the record walk; it decodes every array it meets into its own
//! buffers, which is the cost this pass exists to avoid, and the walk is a few dozen lines.
//!
//! Anything this pass does not expect (an array of another type, cubic keys, a record that
//! runs past its parent, a count that does not match ufbx's curves, a damaged deflate stream)
//! makes it give up: the file is then loaded by ufbx alone, which reads it or reports what is
//! wrong with it, so the result is ufbx's either way.

use std::sync::Arc;

use super::curve::{Interpolations, Keys, Values};

/// Bytes of the file at a position, into a buffer: false where the file has no such bytes.
pub(super) trait ReadAt {
    fn read_at(&mut self, pos: u64, buf: &mut [u8]) -> bool;
}

impl ReadAt for &[u8] {
    fn read_at(&mut self, pos: u64, buf: &mut [u8]) -> bool {
        let at = usize::try_from(pos).ok();
        match at.and_then(|p| self.get(p..p.checked_add(buf.len())?)) {
            Some(src) => {
                buf.copy_from_slice(src);
                true
            }
            None => false,
        }
    }
}

impl ReadAt for std::fs::File {
    fn read_at(&mut self, pos: u64, buf: &mut [u8]) -> bool {
        use std::io::{Read, Seek, SeekFrom};
        self.seek(SeekFrom::Start(pos)).is_ok() && self.read_exact(buf).is_ok()
    }
}

/// `KeyAttrFlags` bits (ufbx's `UFBXI_KEY_*`).
const KEY_CONSTANT: u32 = 0x2;
const KEY_CUBIC: u32 = 0x8;
const KEY_CONSTANT_NEXT: u32 = 0x100;

/// Stored key bytes from which the curves are read on two threads.
const PARALLEL_BYTES: usize = 1 << 20;

/// The header of a binary FBX file: its magic and version.
const HEADER: u64 = 27;

/// The keys of every `AnimationCurve` object of the binary FBX file `source` of `len` bytes,
/// in file order (ufbx's order of its curves), with times in seconds of `ktime_second` ticks;
/// `None` where this pass cannot read them exactly as ufbx would (see the module's
/// documentation). The arrays may inflate to `budget` bytes in all.
pub(super) fn read_keys<R: ReadAt + Send>(
    open: impl Fn() -> Option<R> + Sync,
    len: u64,
    ktime_second: f64,
    budget: usize,
) -> Option<Vec<Keys>> {
    let mut source = open()?;
    let mut head = [0u8; HEADER as usize];
    if !source.read_at(0, &mut head) || !head.starts_with(b"Kaydara FBX Binary") {
        return None;
    }
    let version = u32::from_le_bytes([head[23], head[24], head[25], head[26]]);
    if version < 7000 {
        return None;
    }
    let mut walk = Records {
        source,
        wide: version >= 7500,
        budget,
    };
    // The top-level records: exactly one `Objects`.
    let mut objects = None;
    let mut pos = HEADER;
    while let Some(record) = walk.record(pos, len)? {
        pos = record.end;
        if record.name() == b"Objects" {
            if objects.is_some() {
                return None;
            }
            objects = Some(record);
        }
    }
    let objects = objects?;
    let mut located = Vec::new();
    let mut pos = objects.children;
    while pos < objects.end {
        let Some(record) = walk.record(pos, objects.end)? else {
            break;
        };
        if record.name() == b"AnimationCurve" {
            located.push(walk.curve(&record)?);
        }
        pos = record.end;
    }
    // Two halves of about the same bytes, one for each thread.
    let stored = |c: &[Array; 5]| c.iter().map(|a| a.stored).sum::<usize>();
    let total: usize = located.iter().map(&stored).sum();
    let mut half = 0;
    let mut split = located.len();
    for (i, c) in located.iter().enumerate() {
        if half >= total / 2 {
            split = i;
            break;
        }
        half += stored(c);
    }
    let (first, second) = located.split_at(split);
    let read = |curves: &[[Array; 5]]| -> Option<Vec<Keys>> {
        let mut source = open()?;
        let mut buf = Vec::new();
        let mut seen = Vec::new();
        let mut shared: Vec<Arc<[f64]>> = Vec::new();
        curves
            .iter()
            .map(|c| {
                let mut keys = keys(&mut source, c, ktime_second, &mut buf, &mut seen)?;
                share(&mut keys, &mut shared);
                Some(keys)
            })
            .collect()
    };
    // A small file is not worth a thread.
    let (first, second) = if total < PARALLEL_BYTES {
        (read(first), read(second))
    } else {
        std::thread::scope(|s| {
            let second = s.spawn(|| read(second));
            (read(first), second.join().ok().flatten())
        })
    };
    let mut curves = first?;
    let mut shared: Vec<Arc<[f64]>> = Vec::new();
    for keys in &mut curves {
        share(keys, &mut shared);
    }
    for mut keys in second? {
        share(&mut keys, &mut shared);
        curves.push(keys);
    }
    Some(curves)
}

/// Gives `keys` the times of one of `shared` that has the same, or adds its own there.
fn share(keys: &mut Keys, shared: &mut Vec<Arc<[f64]>>) {
    match shared
        .iter()
        .rev()
        .take(8)
        .find(|t| Arc::ptr_eq(t, &keys.times) || t[..] == keys.times[..])
    {
        Some(same) => keys.times = Arc::clone(same),
        None => shared.push(Arc::clone(&keys.times)),
    }
}

/// A record's header: where it ends, its properties, its name and where its children start.
struct Record {
    end: u64,
    properties: u64,
    properties_at: u64,
    name: [u8; 32],
    name_len: usize,
    children: u64,
}

impl Record {
    fn name(&self) -> &[u8] {
        &self.name[..self.name_len]
    }
}

/// What the key arrays of a curve are made of.
#[derive(Clone, Copy)]
enum Element {
    I32,
    I64,
    F32,
    F64,
}

impl Element {
    fn of(code: u8) -> Option<Element> {
        Some(match code {
            b'i' => Element::I32,
            b'l' => Element::I64,
            b'f' => Element::F32,
            b'd' => Element::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Element::I32 | Element::F32 => 4,
            Element::I64 | Element::F64 => 8,
        }
    }
}

/// The records of a file, read where asked.
struct Records<R> {
    source: R,
    /// Offsets and counts are 8 bytes wide from version 7500, 4 before.
    wide: bool,
    /// Bytes the arrays may still inflate to.
    budget: usize,
}

/// Where one key array is in the file, and what it holds.
#[derive(Clone, Copy)]
struct Array {
    element: Element,
    /// Bytes, inflated.
    size: usize,
    deflated: bool,
    at: u64,
    stored: usize,
}

impl<R: ReadAt> Records<R> {
    /// The record at `pos` that must end by `limit`; `Some(None)` for the null record that ends
    /// a list (or the end of the file); `None` if it is not a record.
    fn record(&mut self, pos: u64, limit: u64) -> Option<Option<Record>> {
        let width = if self.wide { 8 } else { 4 };
        let mut head = [0u8; 25];
        let head = &mut head[..3 * width + 1];
        if pos == limit {
            return Some(None);
        }
        if !self.source.read_at(pos, head) {
            return None;
        }
        let field = |i: usize| {
            let mut f = [0u8; 8];
            f[..width].copy_from_slice(&head[i * width..(i + 1) * width]);
            u64::from_le_bytes(f)
        };
        let (end, properties, properties_len) = (field(0), field(1), field(2));
        let name_len = usize::from(head[3 * width]);
        if end == 0 {
            return Some(None);
        }
        let properties_at = pos + head.len() as u64 + name_len as u64;
        let children = properties_at.checked_add(properties_len)?;
        if end > limit || children > end {
            return None;
        }
        let mut name = [0u8; 32];
        // Longer names are none this pass looks for.
        let name_len = if name_len <= name.len() {
            if !self
                .source
                .read_at(pos + head.len() as u64, &mut name[..name_len])
            {
                return None;
            }
            name_len
        } else {
            0
        };
        Some(Some(Record {
            end,
            properties,
            properties_at,
            name,
            name_len,
            children,
        }))
    }

    /// The key arrays of the `AnimationCurve` record `curve`, in the order of `KEY_ARRAYS`.
    fn curve(&mut self, curve: &Record) -> Option<[Array; 5]> {
        // ufbx takes an object of (id, name, class) and skips any other: this pass gives up.
        self.object_properties(curve)?;
        let mut arrays: [Option<Array>; 5] = [None; 5];
        let mut pos = curve.children;
        while pos < curve.end {
            let Some(record) = self.record(pos, curve.end)? else {
                break;
            };
            // ufbx reads the first of each.
            if let Some(i) = KEY_ARRAYS.iter().position(|n| *n == record.name()) {
                if arrays[i].is_none() {
                    arrays[i] = Some(self.array(&record)?);
                }
            }
            pos = record.end;
        }
        let [times, values, flags, attributes, refs] = arrays;
        let arrays = [times?, values?, flags?, attributes?, refs?];
        let [times, values, flags, attributes, refs] = arrays.map(|a| a.element);
        let types = matches!(times, Element::I64)
            && matches!(values, Element::F32 | Element::F64)
            && matches!(flags, Element::I32)
            && matches!(attributes, Element::F32)
            && matches!(refs, Element::I32);
        let [times, values, flags, attributes, refs] = arrays.map(|a| a.size / a.element.size());
        let counts = values == times && flags == refs && attributes == refs * 4;
        (types && counts).then_some(arrays)
    }

    /// Checks that `record`'s properties start with an id and two strings, as ufbx's objects.
    fn object_properties(&mut self, record: &Record) -> Option<()> {
        if record.properties < 3 {
            return None;
        }
        let mut pos = record.properties_at;
        for code in [b'L', b'S', b'S'] {
            let mut head = [0u8; 5];
            if !self.source.read_at(pos, &mut head) || head[0] != code {
                return None;
            }
            pos += match code {
                b'L' => 9,
                _ => 5 + u64::from(u32::from_le_bytes([head[1], head[2], head[3], head[4]])),
            };
        }
        (pos <= record.children).then_some(())
    }

    /// Where the array that is the one property of `record` is.
    fn array(&mut self, record: &Record) -> Option<Array> {
        let mut head = [0u8; 13];
        if record.properties != 1 || !self.source.read_at(record.properties_at, &mut head) {
            return None;
        }
        let element = Element::of(head[0])?;
        let word = |i: usize| u32::from_le_bytes([head[i], head[i + 1], head[i + 2], head[i + 3]]);
        let (count, encoding, stored) = (word(1), word(5), word(9));
        let at = record.properties_at + 13;
        if at + u64::from(stored) != record.children {
            return None;
        }
        let size = usize::try_from(count).ok()?.checked_mul(element.size())?;
        let stored = usize::try_from(stored).ok()?;
        // Deflate expands at most 1032 times; more is a damaged array.
        let deflated = match encoding {
            0 if stored == size => false,
            1 if size <= stored.saturating_mul(1032).saturating_add(64) => true,
            _ => return None,
        };
        self.budget = self.budget.checked_sub(size)?;
        Some(Array {
            element,
            size,
            deflated,
            at,
            stored,
        })
    }
}

/// The names of the key arrays of an `AnimationCurve` record.
const KEY_ARRAYS: [&[u8]; 5] = [
    b"KeyTime",
    b"KeyValueFloat",
    b"KeyAttrFlags",
    b"KeyAttrDataFloat",
    b"KeyAttrRefCount",
];

/// The keys of the curve whose arrays are `arrays` (as [`Records::curve`] found them) in
/// `source`, with `buf` to read into.
fn keys(
    source: &mut impl ReadAt,
    arrays: &[Array; 5],
    ktime_second: f64,
    buf: &mut Vec<u8>,
    seen: &mut Vec<(Vec<u8>, Arc<[f64]>)>,
) -> Option<Keys> {
    let [times, values, flags, _, refs] = arrays;
    // The same stored bytes as a `KeyTime` array before are the same times: Blender's curves
    // all have the same, and inflating them again would be most of the work.
    let mut stored = vec![0u8; times.stored];
    if !source.read_at(times.at, &mut stored) {
        return None;
    }
    let mut retain = Box::new(ufbx::InflateRetain {
        initialized: false,
        data: [0; 1024],
    });
    let n = times.size / 8;
    let times = match seen.iter().find(|(bytes, _)| *bytes == stored) {
        Some((_, same)) => Arc::clone(same),
        None => {
            let time_bytes = inflate(times, &stored, &mut retain)?;
            let t: Arc<[f64]> = time_bytes
                .chunks_exact(8)
                .map(|b| i64::from_le_bytes(b.try_into().unwrap_or_default()) as f64 / ktime_second)
                .collect();
            if seen.len() == 4 {
                seen.remove(0);
            }
            seen.push((stored, Arc::clone(&t)));
            t
        }
    };
    let mut read = |array: &Array| -> Option<Vec<u8>> {
        buf.resize(array.stored, 0);
        if !source.read_at(array.at, buf) {
            return None;
        }
        inflate(array, buf, &mut retain)
    };
    let values = values_of(values.element, &read(values)?);
    let interpolation = interpolations(&read(flags)?, &read(refs)?, n)?;
    Some(Keys {
        times,
        values,
        interpolation,
    })
}

/// The bytes of `array`, inflated if they are deflated, from its `stored` bytes, as ufbx
/// inflates its arrays (`retain`: ufbx's tables, kept between calls).
fn inflate(array: &Array, stored: &[u8], retain: &mut ufbx::InflateRetain) -> Option<Vec<u8>> {
    if !array.deflated {
        return Some(stored.to_vec());
    }
    let mut out = vec![0u8; array.size];
    let input = ufbx::InflateInput {
        total_size: stored.len(),
        data: stored.as_ptr().cast(),
        data_size: stored.len(),
        buffer: std::ptr::null_mut(),
        buffer_size: 0,
        read_fn: None,
        read_user: std::ptr::null_mut(),
        progress_cb: ufbx::RawProgressCb::default(),
        progress_interval_hint: 0,
        progress_size_before: 0,
        progress_size_after: 0,
        no_header: false,
        no_checksum: false,
        internal_fast_bits: 0,
    };
    // What ufbx asks of its arrays: exactly their size.
    let n = ufbx::inflate(&mut out, &input, retain);
    (usize::try_from(n).ok() == Some(array.size)).then_some(out)
}

fn f32s(b: &[u8]) -> impl Iterator<Item = f32> + '_ {
    b.chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap_or_default()))
}

fn f64s(b: &[u8]) -> impl Iterator<Item = f64> + '_ {
    b.chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap_or_default()))
}

/// Values of `element` from their bytes: one value when every key holds the same (bit for
/// bit).
fn values_of(element: Element, bytes: &[u8]) -> Values {
    let size = element.size();
    if let Some(first) = bytes.get(..size) {
        if bytes.chunks_exact(size).all(|b| b == first) {
            return Values::Same(match element {
                Element::F32 => f32s(first).map(f64::from).next().unwrap_or(0.0),
                _ => f64s(first).next().unwrap_or(0.0),
            });
        }
    }
    match element {
        Element::F32 => Values::F32(f32s(bytes).collect()),
        _ => Values::F64(f64s(bytes).collect()),
    }
}

/// Each of `n` keys' interpolation, as ufbx decodes the run-length flags: `None` for cubic
/// keys (this pass does not build their tangents) or runs that do not cover the keys as ufbx
/// requires.
fn interpolations(flags: &[u8], refs: &[u8], n: usize) -> Option<Interpolations> {
    let word = |b: &[u8]| i32::from_le_bytes(b.try_into().unwrap_or_default());
    let mut runs = Vec::new();
    let mut covered = 0usize;
    for (flag, count) in flags.chunks_exact(4).zip(refs.chunks_exact(4)) {
        if covered >= n {
            break;
        }
        let (flag, count) = (word(flag) as u32, word(count));
        // ufbx needs every run it reaches to cover a key.
        let count = usize::try_from(count).ok().filter(|&c| c > 0)?;
        let interpolation = if flag & KEY_CONSTANT != 0 {
            if flag & KEY_CONSTANT_NEXT != 0 {
                ufbx::Interpolation::ConstantNext
            } else {
                ufbx::Interpolation::ConstantPrev
            }
        } else if flag & KEY_CUBIC != 0 {
            return None;
        } else {
            ufbx::Interpolation::Linear
        };
        let take = count.min(n - covered);
        runs.push((interpolation, take));
        covered += take;
    }
    if covered < n {
        return None;
    }
    Some(match runs.as_slice() {
        [] => Interpolations::Same(ufbx::Interpolation::Linear),
        [(one, _)] => Interpolations::Same(*one),
        _ if runs.iter().all(|r| r.0 == runs[0].0) => Interpolations::Same(runs[0].0),
        _ => Interpolations::Each(
            runs.iter()
                .flat_map(|&(i, c)| std::iter::repeat_n(i, c))
                .collect(),
        ),
    })
}
