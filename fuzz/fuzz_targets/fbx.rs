//! The FBX reader (ufbx, C, underneath) on arbitrary bytes: loading must return a file or an
//! error, never crash, leak or take memory out of proportion to the input; every animation
//! stack of a file it accepts (or its rest pose, without one) must read into a clip or an
//! error (a clip's values are finite: `Clip::new` checks).
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::formats::fbx::FbxFile;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = FbxFile::from_slice(data) else {
        return;
    };
    let _ = file.animations();
    file.clips().take(4).for_each(drop);
});
