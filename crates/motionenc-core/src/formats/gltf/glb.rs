//! The binary glTF container: a 12-byte header, a JSON chunk and an optional BIN chunk. Read
//! here rather than by `gltf::binary`, whose header check subtracts before it compares (a
//! declared length under 12 bytes overflows).

/// The chunks of a `.glb` file.
#[derive(Debug)]
pub(super) struct Glb<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

const HEADER: usize = 12;
const CHUNK_HEADER: usize = 8;
const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;

/// Splits `bytes` (starting with `glTF`) into its chunks; unknown chunks after the first are
/// skipped, as the specification asks.
pub(super) fn split(bytes: &[u8]) -> Result<Glb<'_>, String> {
    let word = |at: usize| -> Option<u32> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!(
            "truncated .glb: {} bytes, shorter than its 12-byte header",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!("glTF version {version} (only 2 is read)"));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(format!(
            "truncated .glb: its header says {length} bytes, the file has {}",
            bytes.len()
        ));
    }
    let mut at = HEADER;
    let mut json = None;
    let mut bin = None;
    while at + CHUNK_HEADER <= length {
        let (Some(size), Some(kind)) = (word(at), word(at + 4)) else {
            break;
        };
        let start = at + CHUNK_HEADER;
        let end = start
            .checked_add(size as usize)
            .filter(|&end| end <= length)
            .ok_or_else(|| {
                format!(
                    "truncated .glb: a chunk at byte {at} says {size} bytes, {} are left",
                    length - start
                )
            })?;
        match (kind, json.is_none()) {
            (JSON, true) => json = Some(&bytes[start..end]),
            (_, true) => return Err(String::from("the first chunk of a .glb must be JSON")),
            (BIN, false) if bin.is_none() => bin = Some(&bytes[start..end]),
            _ => {}
        }
        at = end.next_multiple_of(4);
    }
    let json = json.ok_or_else(|| String::from("a .glb without its JSON chunk"))?;
    Ok(Glb { json, bin })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(chunks: &[(u32, &[u8])], declared: Option<u32>) -> Vec<u8> {
        let mut body = Vec::new();
        for (kind, data) in chunks {
            body.extend((data.len() as u32).to_le_bytes());
            body.extend(kind.to_le_bytes());
            body.extend(*data);
            body.resize(body.len().next_multiple_of(4), 0x20);
        }
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend(declared.unwrap_or(12 + body.len() as u32).to_le_bytes());
        out.extend(body);
        out
    }

    #[test]
    fn splits_json_and_bin_and_refuses_what_does_not_add_up() {
        let file = glb(&[(JSON, b"{}"), (BIN, &[1, 2, 3])], None);
        let g = split(&file).unwrap();
        assert_eq!(g.json, b"{}");
        assert_eq!(g.bin, Some(&[1u8, 2, 3][..]));
        assert!(split(&file[..10]).unwrap_err().contains("12-byte header"));
        let long = glb(&[(JSON, b"{}")], Some(1000));
        assert!(split(&long).unwrap_err().contains("says 1000 bytes"));
        let short = glb(&[(JSON, b"{}")], Some(3));
        assert!(split(&short).unwrap_err().contains("without its JSON"));
        let bin_first = glb(&[(BIN, b"x")], None);
        assert!(split(&bin_first).unwrap_err().contains("must be JSON"));
        let mut overrun = glb(&[(JSON, b"{}")], None);
        overrun[12] = 200;
        assert!(split(&overrun).unwrap_err().contains("chunk at byte 12"));
    }
}
