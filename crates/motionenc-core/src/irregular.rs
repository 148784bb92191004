//! Clips thinned at random, to study how the curve fits cope with uneven sampling.

use thiserror::Error;

use crate::clip::{Clip, ClipError};
use crate::timeline::{Timeline, TimelineError};

/// What stops frames from being dropped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub(crate) enum DropFramesError {
    #[error("the fraction of frames to drop must be in [0, 1), got {0}")]
    BadFraction(f64),
    #[error(transparent)]
    Timeline(#[from] TimelineError),
    #[error(transparent)]
    Clip(#[from] ClipError),
}

/// The frames (sorted indices into `frames`) that remain after dropping `fraction` of them
/// at random, always keeping the first and the last so the clip's span is unchanged.
/// `round(fraction * (frames - 2))` interior frames go; the same `seed` drops the same ones.
pub(crate) fn drop_frames(
    frames: usize,
    fraction: f64,
    seed: u64,
) -> Result<Vec<usize>, DropFramesError> {
    if !(0.0..1.0).contains(&fraction) {
        return Err(DropFramesError::BadFraction(fraction));
    }
    if frames <= 2 {
        return Ok((0..frames).collect());
    }
    let mut interior: Vec<usize> = (1..frames - 1).collect();
    let dropped = (fraction * interior.len() as f64).round() as usize;
    fastrand::Rng::with_seed(seed).shuffle(&mut interior);
    let mut kept = interior.split_off(dropped);
    kept.push(0);
    kept.push(frames - 1);
    kept.sort_unstable();
    Ok(kept)
}

/// The frames `kept` of `clip` (sorted indices), at their original timestamps.
pub(crate) fn keep_frames(clip: &Clip, kept: &[usize]) -> Result<Clip, DropFramesError> {
    let joints = clip.skeleton().len();
    let mut rotations = Vec::with_capacity(kept.len() * joints);
    let mut translations = Vec::with_capacity(kept.len() * joints);
    for &f in kept {
        rotations.extend_from_slice(clip.rotations(f));
        translations.extend_from_slice(clip.translations(f));
    }
    let times = kept.iter().map(|&f| clip.timeline().time(f)).collect();
    Ok(Clip::new(
        clip.skeleton().clone(),
        Timeline::variable(times)?,
        rotations,
        translations,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropping_keeps_the_ends_and_the_seed_decides() {
        let a = drop_frames(301, 0.3, 1).unwrap();
        // 299 interior frames, round(0.3 * 299) = 90 of them dropped.
        assert_eq!(a.len(), 211);
        assert_eq!((a[0], *a.last().unwrap()), (0, 300));
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        let kept = drop_frames(102, 0.3, 7).unwrap();
        assert_eq!(kept.len(), 72);
        assert_eq!((kept[0], kept[71]), (0, 101));
        assert_eq!(a, drop_frames(301, 0.3, 1).unwrap());
        assert_ne!(a, drop_frames(301, 0.3, 2).unwrap());
        assert_eq!(
            drop_frames(10, 0.0, 5).unwrap(),
            (0..10).collect::<Vec<_>>()
        );
        assert_eq!(drop_frames(2, 0.9, 5).unwrap(), [0, 1]);
        assert!(drop_frames(10, 1.0, 5).is_err());
        assert!(drop_frames(10, -0.1, 5).is_err());
        assert!(drop_frames(10, f64::NAN, 5).is_err());
    }

    #[cfg(feature = "npz")] // on the SMPL skeleton
    #[test]
    fn kept_frames_stay_at_their_times() {
        use crate::formats::smpl::SmplLayout;
        use glam::{DQuat, DVec3};

        let skeleton = SmplLayout::Body.rest_skeleton();
        let frames = 30;
        let offsets: Vec<DVec3> = skeleton.joints().iter().map(|j| j.offset).collect();
        let rotations = (0..frames * 22)
            .map(|i| DQuat::from_rotation_x(i as f64 * 0.001))
            .collect();
        let translations = (0..frames).flat_map(|_| offsets.clone()).collect();
        let clip = Clip::new(
            skeleton,
            Timeline::uniform(0.0, 1.0 / 30.0, frames).unwrap(),
            rotations,
            translations,
        )
        .unwrap();
        let kept = drop_frames(frames, 0.5, 3).unwrap();
        let thin = keep_frames(&clip, &kept).unwrap();
        assert_eq!(thin.frames(), kept.len());
        for (i, &f) in kept.iter().enumerate() {
            assert_eq!(thin.timeline().time(i), clip.timeline().time(f));
            let same = thin.rotations(i).iter().zip(clip.rotations(f));
            assert!(same.into_iter().all(|(a, b)| a.abs_diff_eq(*b, 1e-15)));
        }
    }
}
