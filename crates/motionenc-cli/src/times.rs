//! The times a command samples at: a frame rate, or a file of timestamps.

use std::path::Path;

use anyhow::bail;
use motionenc_core::Timeline;

/// Output clips larger than this many joint-frames are refused rather than allocated.
const MAX_JOINT_FRAMES: f64 = (1u64 << 28) as f64;

/// Warns that BVH cannot keep uneven timestamps.
pub fn warn_if_uneven(times: &[f64]) {
    if !evenly_spaced(times) {
        eprintln!(
            "warning: BVH stores one frame time; the {} uneven timestamps are written at their median spacing",
            times.len()
        );
    }
}

/// `floor(duration * fps) + 1` frames at `fps` from the first timestamp of `timeline`, for a
/// skeleton of `joints` joints.
pub fn at_rate(timeline: &Timeline, joints: usize, fps: f64) -> anyhow::Result<Timeline> {
    if !(fps.is_finite() && fps > 0.0) {
        bail!("--fps must be a positive number of frames per second, got {fps}");
    }
    let (start, _) = timeline.span();
    let duration = timeline.duration();
    let frames = (duration * fps).floor() + 1.0;
    if frames * joints as f64 > MAX_JOINT_FRAMES {
        bail!("{fps} fps over {duration} s would make {frames} frames, too many");
    }
    Ok(Timeline::at_rate(start, duration, fps)?)
}

/// Reads a times file with the library's parser (one timestamp in seconds per line, strictly
/// increasing; blank lines and `#` comments skipped), naming a missing file as every input does.
pub fn read_times(path: &Path) -> anyhow::Result<Vec<f64>> {
    crate::files::check_file(path)?;
    Ok(Timeline::read(path)?.times())
}

/// Whether consecutive timestamps are equally spaced (to a part in a million).
fn evenly_spaced(times: &[f64]) -> bool {
    let Some(first_gap) = times.windows(2).next().map(|w| w[1] - w[0]) else {
        return true;
    };
    times
        .windows(2)
        .all(|w| ((w[1] - w[0]) - first_gap).abs() <= 1e-6 * first_gap)
}
