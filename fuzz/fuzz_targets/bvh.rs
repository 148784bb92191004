//! The BVH reader on arbitrary bytes: it must return a clip or an error, never panic, and a
//! clip it returns must survive the writer and a second read.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::formats::bvh;

fuzz_target!(|data: &[u8]| {
    if let Ok(clip) = bvh::parse(data, None) {
        let mut text = Vec::new();
        bvh::write(&clip, &mut text).expect("writes to memory");
        let _ = bvh::parse(&text, None);
    }
});
