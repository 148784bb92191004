//! Binary FBX records read, changed and written again (binary, or FBX text), so that tests can
//! make a real file into the damaged or unusual one they need. Written from the format as
//! Autodesk's SDK writes it: a 27-byte header, then records of an end offset, a property
//! count, the properties' length, a name and typed properties (arrays raw or zlib-deflated),
//! nested records closed by a record of zeros, and a footer this keeps as it was.

use std::fmt::Write as _;

/// One property of a record.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Value {
    I16(i16),
    Bool(u8),
    I32(i32),
    F32(f32),
    F64(f64),
    I64(i64),
    F32s(Vec<f32>),
    F64s(Vec<f64>),
    I64s(Vec<i64>),
    I32s(Vec<i32>),
    Bools(Vec<u8>),
    Str(Vec<u8>),
    Raw(Vec<u8>),
}

/// A record: its name, properties and nested records.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Record {
    pub name: String,
    pub values: Vec<Value>,
    pub children: Vec<Record>,
}

impl Record {
    /// The first nested record called `name`.
    pub(super) fn child_mut(&mut self, name: &str) -> &mut Record {
        self.children
            .iter_mut()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no record `{name}`"))
    }
}

/// A binary FBX file as records.
#[derive(Clone, Debug)]
pub(crate) struct Document {
    pub version: u32,
    pub records: Vec<Record>,
    footer: Vec<u8>,
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    wide: bool,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn offset(&mut self) -> u64 {
        if self.wide {
            u64::from_le_bytes(self.take(8).try_into().unwrap())
        } else {
            u64::from(self.u32())
        }
    }

    fn array<T>(&mut self, size: usize, from: impl Fn(&[u8]) -> T) -> Vec<T> {
        let (count, encoding, length) = (self.u32() as usize, self.u32(), self.u32() as usize);
        let data = self.take(length).to_vec();
        let raw = match encoding {
            0 => data,
            1 => miniz_oxide::inflate::decompress_to_vec_zlib(&data).expect("zlib array"),
            e => panic!("array encoding {e}"),
        };
        assert_eq!(raw.len(), count * size);
        raw.chunks_exact(size).map(from).collect()
    }

    fn value(&mut self) -> Value {
        let code = self.u8();
        let le8 = |b: &[u8]| <[u8; 8]>::try_from(b).unwrap();
        let le4 = |b: &[u8]| <[u8; 4]>::try_from(b).unwrap();
        match code {
            b'Y' => Value::I16(i16::from_le_bytes(self.take(2).try_into().unwrap())),
            b'C' => Value::Bool(self.u8()),
            b'I' => Value::I32(i32::from_le_bytes(le4(self.take(4)))),
            b'F' => Value::F32(f32::from_le_bytes(le4(self.take(4)))),
            b'D' => Value::F64(f64::from_le_bytes(le8(self.take(8)))),
            b'L' => Value::I64(i64::from_le_bytes(le8(self.take(8)))),
            b'f' => Value::F32s(self.array(4, |b| f32::from_le_bytes(le4(b)))),
            b'd' => Value::F64s(self.array(8, |b| f64::from_le_bytes(le8(b)))),
            b'l' => Value::I64s(self.array(8, |b| i64::from_le_bytes(le8(b)))),
            b'i' => Value::I32s(self.array(4, |b| i32::from_le_bytes(le4(b)))),
            b'b' => Value::Bools(self.array(1, |b| b[0])),
            b'S' | b'R' => {
                let n = self.u32() as usize;
                let data = self.take(n).to_vec();
                if code == b'S' {
                    Value::Str(data)
                } else {
                    Value::Raw(data)
                }
            }
            c => panic!("property type {:?}", c as char),
        }
    }

    /// The record here, or `None` at a record of zeros (which it steps over).
    fn record(&mut self) -> Option<Record> {
        let end = self.offset();
        let count = self.offset();
        let _length = self.offset();
        let name_len = self.u8() as usize;
        if end == 0 {
            return None;
        }
        let name = String::from_utf8(self.take(name_len).to_vec()).unwrap();
        let values = (0..count).map(|_| self.value()).collect();
        let mut children = Vec::new();
        while (self.pos as u64) < end {
            match self.record() {
                Some(r) => children.push(r),
                None => break,
            }
        }
        self.pos = end as usize;
        Some(Record {
            name,
            values,
            children,
        })
    }
}

impl Document {
    /// The records of a binary FBX file.
    pub(super) fn parse(bytes: &[u8]) -> Document {
        assert!(bytes.starts_with(b"Kaydara FBX Binary  \0"));
        let version = u32::from_le_bytes(bytes[23..27].try_into().unwrap());
        let mut r = Reader {
            bytes,
            pos: 27,
            wide: version >= 7500,
        };
        let mut records = Vec::new();
        while let Some(record) = r.record() {
            records.push(record);
        }
        Document {
            version,
            records,
            footer: bytes[r.pos..].to_vec(),
        }
    }

    /// The top-level record called `name`.
    pub(super) fn record_mut(&mut self, name: &str) -> &mut Record {
        self.records
            .iter_mut()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no record `{name}`"))
    }

    /// Binary FBX again (arrays raw).
    pub(super) fn to_binary(&self) -> Vec<u8> {
        let wide = self.version >= 7500;
        let mut out = b"Kaydara FBX Binary  \0\x1a\0".to_vec();
        out.extend(self.version.to_le_bytes());
        for r in &self.records {
            write_record(&mut out, r, wide);
        }
        out.extend(std::iter::repeat_n(0u8, if wide { 25 } else { 13 }));
        out.extend(&self.footer);
        out
    }

    /// The same records as FBX text, as the SDK writes ASCII files.
    pub(super) fn to_ascii(&self) -> String {
        let (major, minor) = (self.version / 1000, self.version / 100 % 10);
        let mut out =
            format!("; FBX {major}.{minor}.0 project file\n; written by motionenc's tests\n\n");
        for r in &self.records {
            ascii_record(&mut out, r, 0);
        }
        out
    }
}

fn put_offset(out: &mut [u8], at: usize, value: u64, wide: bool) {
    if wide {
        out[at..at + 8].copy_from_slice(&value.to_le_bytes());
    } else {
        let v = u32::try_from(value).expect("offset fits 32 bits");
        out[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }
}

fn write_record(out: &mut Vec<u8>, r: &Record, wide: bool) {
    let w = if wide { 8 } else { 4 };
    let start = out.len();
    out.extend(std::iter::repeat_n(0u8, 3 * w));
    out.push(r.name.len() as u8);
    out.extend(r.name.as_bytes());
    let props = out.len();
    for v in &r.values {
        write_value(out, v);
    }
    let props_len = (out.len() - props) as u64;
    for c in &r.children {
        write_record(out, c, wide);
    }
    if !r.children.is_empty() {
        out.extend(std::iter::repeat_n(0u8, 3 * w + 1));
    }
    let end = out.len() as u64;
    put_offset(out, start, end, wide);
    put_offset(out, start + w, r.values.len() as u64, wide);
    put_offset(out, start + 2 * w, props_len, wide);
}

fn write_array<T>(out: &mut Vec<u8>, code: u8, items: &[T], bytes: impl Fn(&T) -> Vec<u8>) {
    out.push(code);
    let data: Vec<u8> = items.iter().flat_map(bytes).collect();
    out.extend((items.len() as u32).to_le_bytes());
    out.extend(0u32.to_le_bytes());
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
}

fn write_value(out: &mut Vec<u8>, v: &Value) {
    match v {
        Value::I16(x) => {
            out.push(b'Y');
            out.extend(x.to_le_bytes());
        }
        Value::Bool(x) => out.extend([b'C', *x]),
        Value::I32(x) => {
            out.push(b'I');
            out.extend(x.to_le_bytes());
        }
        Value::F32(x) => {
            out.push(b'F');
            out.extend(x.to_le_bytes());
        }
        Value::F64(x) => {
            out.push(b'D');
            out.extend(x.to_le_bytes());
        }
        Value::I64(x) => {
            out.push(b'L');
            out.extend(x.to_le_bytes());
        }
        Value::F32s(a) => write_array(out, b'f', a, |x| x.to_le_bytes().to_vec()),
        Value::F64s(a) => write_array(out, b'd', a, |x| x.to_le_bytes().to_vec()),
        Value::I64s(a) => write_array(out, b'l', a, |x| x.to_le_bytes().to_vec()),
        Value::I32s(a) => write_array(out, b'i', a, |x| x.to_le_bytes().to_vec()),
        Value::Bools(a) => write_array(out, b'b', a, |x| vec![*x]),
        Value::Str(s) | Value::Raw(s) => {
            out.push(if matches!(v, Value::Str(_)) {
                b'S'
            } else {
                b'R'
            });
            out.extend((s.len() as u32).to_le_bytes());
            out.extend(s);
        }
    }
}

/// A number as text that reads back as the same `f64` (single precision values widened).
fn number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else if x.is_nan() {
        String::from("nan")
    } else if x > 0.0 {
        String::from("inf")
    } else {
        String::from("-inf")
    }
}

fn ascii_value(v: &Value, indent: &str) -> String {
    let list = |items: Vec<String>| {
        format!(
            "*{} {{\n{indent}\ta: {}\n{indent}}}",
            items.len(),
            items.join(",")
        )
    };
    match v {
        Value::I16(x) => x.to_string(),
        Value::Bool(x) => match *x {
            b'T' | b'Y' | b'F' | b'N' | b'W' => (*x as char).to_string(),
            x => x.to_string(),
        },
        Value::I32(x) => x.to_string(),
        Value::I64(x) => x.to_string(),
        Value::F32(x) => number(f64::from(*x)),
        Value::F64(x) => number(*x),
        Value::F32s(a) => list(a.iter().map(|x| number(f64::from(*x))).collect()),
        Value::F64s(a) => list(a.iter().map(|x| number(*x)).collect()),
        Value::I64s(a) => list(a.iter().map(i64::to_string).collect()),
        Value::I32s(a) => list(a.iter().map(i32::to_string).collect()),
        Value::Bools(a) => list(a.iter().map(u8::to_string).collect()),
        Value::Str(s) => {
            let s = String::from_utf8_lossy(s);
            // Binary names are `name\0\x01class`, text ones `class::name`.
            let s = match s.split_once("\0\x01") {
                Some((name, class)) => format!("{class}::{name}"),
                None => s.into_owned(),
            };
            format!("\"{}\"", s.replace('"', "&quot;"))
        }
        Value::Raw(b) => {
            let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
            format!("\"{hex}\"")
        }
    }
}

fn ascii_record(out: &mut String, r: &Record, depth: usize) {
    let indent = "\t".repeat(depth);
    let values: Vec<String> = r.values.iter().map(|v| ascii_value(v, &indent)).collect();
    let values = values.join(", ");
    let _ = write!(out, "{indent}{}: {values}", r.name);
    if r.children.is_empty() {
        out.push('\n');
    } else {
        out.push_str(" {\n");
        for c in &r.children {
            ascii_record(out, c, depth + 1);
        }
        let _ = writeln!(out, "{indent}}}");
    }
}
