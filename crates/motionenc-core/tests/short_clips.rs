//! Short clips: a one-frame and a ten-frame cut of the bundled Bandai clip, encoded at ACL's
//! four thresholds, cost fewer bytes than their raw float32 channels and fewer than ACL 2.1
//! compresses them to, the skeleton aside (ACL's compressed tracks hold no names or offsets).
//!
//! ACL's sizes were measured as `../shared/anchors/` measured ACL: the cuts written by
//! `motionenc resample examples/data/bandai-raise-up-both-hands_active_033.bvh --times T
//! --method slerp -o cutN.bvh` (T: the first 1 or 10 frame times), converted by
//! `../shared/tools/bvh2acl.py --precision CM cutN.bvh cutN.acl.sjson`, and compressed by ACL
//! 2.1.0's `acl_compressor -acl=cutN.acl.sjson -stats=stats.sjson` (its `compressed_size`:
//! without metadata, compression level automatic, shell distance 3 cm).

use motionenc_core::encode::{encode, Bound, EncodeSpec};
use motionenc_core::formats::bvh;

/// `(frames, threshold cm, ACL 2.1's compressed bytes)`.
const ACL: [(usize, f64, usize); 8] = [
    (1, 0.01, 395),
    (1, 0.1, 395),
    (1, 1.0, 323),
    (1, 5.0, 323),
    (10, 0.01, 1451),
    (10, 0.1, 1184),
    (10, 1.0, 956),
    (10, 5.0, 608),
];

#[test]
fn short_clips_cost_less_than_acl_and_their_raw_channels() {
    let path = motionenc_testdata::workspace_root()
        .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
    let clip = bvh::read(&path).unwrap();
    for (frames, bound_cm, acl) in ACL {
        let spec = EncodeSpec {
            bound: Bound {
                max_error_cm: bound_cm,
                ..Bound::default()
            },
            ..EncodeSpec::default()
        };
        let report = encode(&clip.slice(0..frames), &spec).unwrap().report;
        assert!(report.errors.max_shell_error_cm <= bound_cm);
        let own = report.encoded_bytes - report.skeleton_bytes;
        println!(
            "{frames} frames at {bound_cm} cm: {} bytes, {own} without the skeleton; \
             ACL {acl}; raw {}",
            report.encoded_bytes, report.raw_bytes
        );
        assert!(own <= report.raw_bytes, "{frames} frames at {bound_cm} cm");
        assert!(
            own <= acl,
            "{frames} frames at {bound_cm} cm: {own} > ACL's {acl}"
        );
    }
}
