//! The glTF reader on arbitrary bytes (`.glb` or `.gltf` JSON, no external files): every
//! animation read into a clip, and the rest pose that writing onto the file starts from.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motionenc_core::formats::gltf::GltfFile;

fuzz_target!(|data: &[u8]| {
    if let Ok(file) = GltfFile::from_slice(data, None) {
        let _ = file.animations();
        for i in 0..file.animation_count().min(4) {
            let _ = file.clip(Some(i));
        }
        let _ = file.clip(None);
        let _ = file.find_animation("walk");
    }
});
