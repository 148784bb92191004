//! The `.mcurve` reader on arbitrary bytes: a file it accepts must rebuild its curves, decode
//! to poses at a bounded number of times, and write back to bytes that read the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::Mcurve;
use motionenc_core::Timeline;
use motionenc_core::Sampler;

/// Bytes of the header before the payload: magic, version, payload length, CRC-32.
const HEADER_LEN: usize = 20;

fuzz_target!(|data: &[u8]| {
    // As given, for the header checks; then with the length and checksum made to match, so
    // mutated payloads reach the decoder instead of stopping at the CRC.
    let _ = Mcurve::from_bytes(data);
    if data.len() < HEADER_LEN {
        return;
    }
    let mut fixed = data.to_vec();
    let payload = &data[HEADER_LEN..];
    fixed[12..16].copy_from_slice(&(payload.len() as u32).to_le_bytes());
    fixed[16..20].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
    let Ok(file) = Mcurve::from_bytes(&fixed) else {
        return;
    };
    // Compared as bytes: parameters may be NaN, which `==` on the file would not match.
    if let Ok(bytes) = file.to_bytes() {
        let again = Mcurve::from_bytes(&bytes).expect("written file reads back");
        assert_eq!(again.to_bytes().ok(), Some(bytes));
    }
    let (start, end) = file.timeline().span();
    if let Ok(times) = Timeline::at_rate(start, (end - start).min(2.0), 16.0) {
        if let Ok(sampler) = Sampler::from_bytes(&fixed) {
            let _ = sampler.clip(&times);
        }
    }
});
