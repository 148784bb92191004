//! The bundled `examples/data/m21-walk.mcurve`, which the crate's first page and
//! `examples/sample_pose.rs` open, is `m21-walk.bvh` encoded at the default bound: it must
//! still read with this version of the format and sample every frame of the walk within it.

use motionenc_core::encode::Bound;
use motionenc_core::formats::bvh;
use motionenc_core::metric::compare;
use motionenc_core::{Mcurve, Sampler};

#[test]
fn the_bundled_file_samples_the_walk_within_the_default_bound() {
    let data = motionenc_testdata::workspace_root().join("examples/data");
    let original = bvh::read(data.join("m21-walk.bvh")).unwrap();
    let path = data.join("m21-walk.mcurve");
    assert!(
        matches!(Mcurve::read(&path).unwrap(), Mcurve::Tracks(_)),
        "m21-walk.mcurve holds windows, not error-bounded tracks"
    );
    let sampler = Sampler::open(&path).unwrap();
    assert_eq!(sampler.skeleton().len(), original.skeleton().len());
    let decoded = sampler.clip(original.timeline()).unwrap();
    let cm = original.skeleton().cm_per_unit();
    let errors = compare(&original, &decoded, Bound::DEFAULT_SHELL_CM, Some(cm))
        .unwrap()
        .errors;
    let max_cm = errors.max_shell_error_cm;
    assert!(
        max_cm <= Bound::DEFAULT_MAX_ERROR_CM,
        "largest shell error {max_cm} cm"
    );
    // Not a file that happens to be close to rest: the walk moves the hips by a metre or more.
    let hips = original.skeleton().find("Hips").unwrap();
    let travel = decoded.translations(0)[hips]
        .distance(decoded.translations(decoded.frames() - 1)[hips])
        * cm;
    assert!(travel > 50.0, "hips travel {travel} cm");
}
