//! An engine samples a pose every frame: after the first call, [`Sampler::sample_into`] must
//! not allocate. A counting global allocator checks it on the bundled track file (lean build:
//! that test needs no feature) and, with the encoder, on window files in joint and latent
//! space made from the bundled Bandai clip.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use motionenc_core::{LocalPose, Mcurve, Sampler};

/// The system allocator, counting the allocations and reallocations of each thread (so the
/// test harness's own threads do not count).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is forwarded unchanged to `System`; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations while `sampler` samples 1000 poses after a first one, and how far the poses
/// turned from the first (to show that they were really sampled).
fn allocations_of_sampling(sampler: &Sampler) -> (usize, f32) {
    let mut pose = LocalPose::new(sampler.skeleton().len());
    sampler.sample_into(0.0, &mut pose);
    let first = pose.rotations.clone();
    let times: Vec<f64> = (0..1000)
        .map(|i| sampler.duration() * f64::from(i) / 999.0)
        .collect();
    let before = ALLOCATIONS.with(Cell::get);
    let mut moved = 0.0f32;
    for &t in &times {
        sampler.sample_into(t, &mut pose);
        for (q, q0) in pose.rotations.iter().zip(&first) {
            moved += q.angle_between(*q0);
        }
    }
    (ALLOCATIONS.with(Cell::get) - before, moved)
}

#[test]
fn sampling_allocates_nothing_after_the_first_pose() {
    let path = motionenc_testdata::workspace_root().join("examples/data/m21-walk.mcurve");
    assert!(
        matches!(Mcurve::read(&path).unwrap(), Mcurve::Tracks(_)),
        "m21-walk.mcurve holds windows, not tracks"
    );
    let (allocated, moved) = allocations_of_sampling(&Sampler::open(&path).unwrap());
    assert_eq!(allocated, 0, "{allocated} allocations in 1000 samples");
    assert!(moved > 0.0);
}

#[cfg(all(feature = "encode", feature = "bvh"))]
#[test]
fn window_files_sample_without_allocating_in_joint_and_latent_space() {
    use motionenc_core::encode::{encode, EncodeSpec, WindowsSpec};
    use motionenc_core::formats::bvh;
    use motionenc_core::model::PoseModel;

    let path = motionenc_testdata::workspace_root()
        .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
    let clip = bvh::read(&path).unwrap();
    let options = WindowsSpec::default();
    let joint = encode(&clip, &EncodeSpec::windows(options)).unwrap();
    let model = PoseModel::embedded().unwrap();
    let latent = encode(
        &clip,
        &EncodeSpec::windows(WindowsSpec {
            model: Some(model),
            ..options
        }),
    )
    .unwrap();
    assert!(latent.report.fallback.is_none(), "stored as latent windows");
    for (space, encoded) in [("joint", joint), ("latent", latent)] {
        let sampler = Sampler::from_bytes(&encoded.bytes).unwrap();
        let (allocated, moved) = allocations_of_sampling(&sampler);
        assert_eq!(
            allocated, 0,
            "{space}: {allocated} allocations in 1000 samples"
        );
        assert!(moved > 0.0, "{space}");
    }
}
