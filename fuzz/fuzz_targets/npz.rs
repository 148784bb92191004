//! The AMASS `.npz` reader on arbitrary bytes, through to a clip on the built-in skeleton.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::formats::npz::AmassMotion;

fuzz_target!(|data: &[u8]| {
    if let Ok(motion) = AmassMotion::parse(data, "fuzz.npz") {
        let _ = motion.to_clip(None);
    }
});
