//! An engine samples a pose every frame: after the first call, [`Sampler::sample_into`] must
//! not allocate. A counting global allocator checks it on the bundled file (lean build: this
//! test needs no feature).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use motionenc_core::{mcurve, LocalPose, Mcurve, Sampler};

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

#[test]
fn sampling_allocates_nothing_after_the_first_pose() {
    let path = motionenc_testdata::workspace_root().join("examples/data/m21-walk.mcurve");
    let Mcurve::Tracks(file) = mcurve::read(&path).unwrap() else {
        panic!("m21-walk.mcurve holds windows, not tracks");
    };
    let sampler = Sampler::new(&file);
    let mut pose = LocalPose::new(sampler.skeleton().len());
    sampler.sample_into(0.0, &mut pose);
    let times: Vec<f64> = (0..1000)
        .map(|i| sampler.duration() * f64::from(i) / 999.0)
        .collect();
    let before = ALLOCATIONS.with(Cell::get);
    let mut moved = 0.0f32;
    for &t in &times {
        sampler.sample_into(t, &mut pose);
        moved += pose.translations[0].length();
    }
    let allocated = ALLOCATIONS.with(Cell::get) - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 1000 samples");
    // The poses were really sampled (the walk's hips are away from the origin).
    assert!(moved > 0.0);
}
