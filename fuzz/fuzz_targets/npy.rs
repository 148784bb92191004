//! The `.npy` reader (the array format of `motionenc fit` and of `.npz` members) on arbitrary
//! bytes: numbers or an error, never a panic or an allocation the bytes do not back (text
//! members are read through the `npz` target).
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::formats::npy;

fuzz_target!(|data: &[u8]| {
    let _ = npy::FloatArray::from_bytes(data);
});
