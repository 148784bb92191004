//! Replays the committed fuzzing corpora (`fuzz/corpus/<target>/`) and regression inputs
//! (`fuzz/regressions/<target>/`) through the readers the fuzz targets exercise, so a change
//! that makes any of them panic fails the normal test suite without a fuzzer. Each reader
//! must return `Ok` or `Err`; which one is not the point.

use std::path::PathBuf;

use motionenc_core::formats::npz::AmassMotion;
use motionenc_core::formats::{bvh, npy};
use motionenc_core::Mcurve;
use motionenc_core::Timeline;

/// Every file of the corpus and regression folders of `target`.
fn inputs(target: &str) -> Vec<PathBuf> {
    let fuzz = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut files = Vec::new();
    for folder in ["corpus", "regressions", "seeds"] {
        if let Ok(entries) = std::fs::read_dir(fuzz.join(folder).join(target)) {
            files.extend(entries.flatten().map(|e| e.path()).filter(|p| p.is_file()));
        }
    }
    files.sort();
    files
}

fn replay(target: &str, read: fn(&[u8])) {
    let files = inputs(target);
    assert!(!files.is_empty(), "no corpus for `{target}`");
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        let outcome = std::panic::catch_unwind(|| read(&bytes));
        assert!(
            outcome.is_ok(),
            "{} panicked the {target} reader",
            file.display()
        );
    }
}

#[test]
fn bvh_corpus_never_panics() {
    replay("bvh", |data| {
        if let Ok(clip) = bvh::parse(data, None) {
            let mut text = Vec::new();
            bvh::write(&clip, &mut text).expect("writes to memory");
            let _ = bvh::parse(text, None);
        }
    });
}

#[test]
fn npy_corpus_never_panics() {
    replay("npy", |data| {
        let _ = npy::FloatArray::from_bytes(data);
    });
}

#[test]
fn npz_corpus_never_panics() {
    replay("npz", |data| {
        if let Ok(motion) = AmassMotion::parse(data, "corpus.npz") {
            let _ = motion.to_clip(None);
        }
    });
}

#[test]
fn mcurve_corpus_never_panics() {
    replay("mcurve", |data| {
        // As the fuzz target does: as given, then with the header's length and CRC repaired.
        let _ = Mcurve::from_bytes(data);
        if data.len() < 20 {
            return;
        }
        let mut fixed = data.to_vec();
        let payload = &data[20..];
        fixed[12..16].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        fixed[16..20].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
        if let Ok(file) = Mcurve::from_bytes(&fixed) {
            if let Ok(bytes) = file.to_bytes() {
                let again = Mcurve::from_bytes(&bytes).expect("a written file reads back");
                assert_eq!(again.to_bytes().ok(), Some(bytes));
            }
            let (start, end) = file.timeline().span();
            if let Ok(times) = Timeline::at_rate(start, (end - start).min(2.0), 16.0) {
                if let Ok(sampler) = motionenc_core::Sampler::from_bytes(&fixed) {
                    let _ = sampler.clip(&times);
                }
            }
        }
    });
}

#[test]
fn gltf_corpus_never_panics() {
    replay("gltf", |data| {
        if let Ok(file) = motionenc_core::formats::gltf::GltfFile::from_slice(data, None) {
            let _ = file.animations();
            for i in 0..file.animation_count().min(4) {
                let _ = file.clip(Some(i));
            }
            let _ = file.clip(None);
        }
    });
}

#[cfg(feature = "fbx")]
#[test]
fn fbx_corpus_never_panics() {
    use motionenc_core::formats::fbx::FbxFile;
    replay("fbx", |data| {
        // As the fuzz target does: every stack (at most four), or the rest pose.
        if let Ok(file) = FbxFile::from_slice(data) {
            let _ = file.animations();
            file.clips().take(4).for_each(drop);
        }
    });
}
