//! An animation's keys: each channel's key times and values, the one timeline they are merged
//! onto, and their value at every frame of it by the channel's interpolation (LINEAR, STEP,
//! CUBICSPLINE), as glTF defines them.

use std::collections::HashMap;

use glam::{DQuat, DVec3};
use json::accessor::Type;

use super::accessor::{Floats, Views};
use super::error::GltfErrorKind as Kind;
use crate::formats::nodes::{Hierarchy, Motion, Trs};
use crate::timeline::{Timeline, TimelineError};
use gltf_json as json;

/// The key times of a sampler's input: finite, and never going back.
pub(super) fn key_times(views: &Views<'_>, input: usize) -> Result<Vec<f64>, Kind> {
    let times = views.floats(input, &[Type::Scalar], 0)?;
    let mut out: Vec<f64> = Vec::with_capacity(times.len());
    for (i, &t) in times.data.iter().enumerate() {
        let t = f64::from(t);
        if !t.is_finite() {
            return Err(Kind::Values {
                accessor: input,
                problem: format!("key time {i} is not finite"),
            });
        }
        if let Some(&previous) = out.last() {
            if t < previous {
                return Err(Kind::Values {
                    accessor: input,
                    problem: format!("key time {i} ({t} s) goes back from {previous} s"),
                });
            }
        }
        out.push(t);
    }
    Ok(out)
}

/// The animated properties of a node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Path3 {
    Translation = 0,
    Rotation = 1,
    Scale = 2,
}

impl Path3 {
    pub(super) fn name(self) -> &'static str {
        match self {
            Path3::Translation => "translation",
            Path3::Rotation => "rotation",
            Path3::Scale => "scale",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Interp {
    Linear,
    Step,
    Cubic,
}

/// One animated property: its key times (an index into [`Tracks::times`]), values and
/// interpolation.
#[derive(Debug)]
pub(super) struct Track {
    pub(super) times: usize,
    pub(super) values: Floats,
    pub(super) interpolation: Interp,
}

/// An animation's tracks by node, and the key times they share.
#[derive(Debug, Default)]
pub(super) struct Tracks {
    pub(super) times: Vec<Vec<f64>>,
    pub(super) by_node: HashMap<usize, [Option<Track>; 3]>,
}

/// Whether two key times are the same time written twice (in single precision, by different
/// samplers).
fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 2.0 * f64::from(f32::EPSILON) * a.abs().max(b.abs()).max(1e-3)
}

/// The union of key times, as a timeline: one frame rate when they lie on an even grid (to
/// within single precision), else the times themselves.
pub(super) fn union_timeline(times: &[Vec<f64>]) -> Result<Timeline, TimelineError> {
    let mut all: Vec<f64> = times.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    all.dedup_by(|b, a| same_time(*a, *b));
    match all.len() {
        0 => Timeline::uniform(0.0, 1.0 / 30.0, 1),
        1 => Timeline::uniform(all[0], 1.0 / 30.0, 1),
        n => {
            let (first, last) = (all[0], all[n - 1]);
            let on = |step: f64| {
                all.iter().enumerate().all(|(i, &t)| {
                    same_time(t, first + i as f64 * step)
                        || (t - first - i as f64 * step).abs() < 1e-9
                })
            };
            let step = (last - first) / (n - 1) as f64;
            // Frame rates are whole numbers (or 1000/1001 of one); keys in single precision
            // only say so to within its rounding.
            let fps = 1.0 / step;
            let snapped = [fps.round(), (fps * 1.001).round() / 1.001]
                .into_iter()
                .map(|f| 1.0 / f)
                .find(|&s| (s - step).abs() <= 1e-6 * step && on(s));
            match snapped {
                Some(step) => Timeline::uniform(first, step, n),
                None if on(step) => Timeline::uniform(first, step, n),
                None => Timeline::variable(all),
            }
        }
    }
}

/// Where each frame of the clip falls among a track's keys: the key at or before it and the
/// fraction of the way to the next (0 at a key, and before the first or after the last).
pub(super) fn cursors(keys: &[f64], timeline: &Timeline) -> Vec<(u32, f32)> {
    let mut out = Vec::with_capacity(timeline.len());
    let mut i = 0;
    for f in 0..timeline.len() {
        let t = timeline.time(f);
        while i + 1 < keys.len() && (keys[i + 1] <= t || same_time(keys[i + 1], t)) {
            i += 1;
        }
        let u = if i + 1 < keys.len() && !same_time(keys[i], t) && t > keys[i] {
            ((t - keys[i]) / (keys[i + 1] - keys[i])).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        out.push((i as u32, u));
    }
    out
}

/// An animation sampled at the clip's frames: each joint's tracks and where each frame falls
/// among their keys.
pub(super) struct Sampled<'a> {
    pub(super) timeline: Timeline,
    rest: Vec<Trs>,
    tracks: Vec<[Option<&'a Track>; 3]>,
    cursors: Vec<Vec<(u32, f32)>>,
    times: &'a [Vec<f64>],
}

impl<'a> Sampled<'a> {
    pub(super) fn new(
        hierarchy: &Hierarchy,
        joints: &[usize],
        tracks: &'a Tracks,
    ) -> Result<Sampled<'a>, Kind> {
        let used: Vec<[Option<&Track>; 3]> = joints
            .iter()
            .map(|i| match tracks.by_node.get(i) {
                Some([t, r, s]) => [t.as_ref(), r.as_ref(), s.as_ref()],
                None => [None, None, None],
            })
            .collect();
        let mut keys_used = vec![false; tracks.times.len()];
        for t in used.iter().flatten().flatten() {
            keys_used[t.times] = true;
        }
        let sets: Vec<Vec<f64>> = tracks
            .times
            .iter()
            .zip(&keys_used)
            .filter(|(_, u)| **u)
            .map(|(t, _)| t.clone())
            .collect();
        let timeline = union_timeline(&sets)?;
        let cursors = tracks
            .times
            .iter()
            .zip(&keys_used)
            .map(|(keys, &u)| {
                if u {
                    cursors(keys, &timeline)
                } else {
                    Vec::new()
                }
            })
            .collect();
        Ok(Sampled {
            timeline,
            rest: joints.iter().map(|&i| hierarchy.nodes()[i].rest).collect(),
            tracks: used,
            cursors,
            times: &tracks.times,
        })
    }

    fn eval3(&self, track: &Track, frame: usize) -> DVec3 {
        let (i, u) = self.cursors[track.times][frame];
        let (i, u) = (i as usize, f64::from(u));
        let v = |k: usize| {
            let c = track.values.get(k);
            DVec3::new(c[0].into(), c[1].into(), c[2].into())
        };
        match track.interpolation {
            Interp::Step => v(i),
            Interp::Linear if u == 0.0 => v(i),
            Interp::Linear => v(i).lerp(v(i + 1), u),
            Interp::Cubic if u == 0.0 => v(3 * i + 1),
            Interp::Cubic => {
                let dt = self.times[track.times][i + 1] - self.times[track.times][i];
                let [a, b, c, d] = hermite(u);
                v(3 * i + 1) * a
                    + v(3 * i + 2) * (b * dt)
                    + v(3 * (i + 1) + 1) * c
                    + v(3 * (i + 1)) * (d * dt)
            }
        }
    }

    fn eval_rotation(&self, track: &Track, frame: usize) -> DQuat {
        let (i, u) = self.cursors[track.times][frame];
        let (i, u) = (i as usize, f64::from(u));
        let q = |k: usize| {
            let c = track.values.get(k);
            DQuat::from_xyzw(c[0].into(), c[1].into(), c[2].into(), c[3].into())
        };
        let unit = |q: DQuat| {
            if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                DQuat::IDENTITY
            }
        };
        match track.interpolation {
            Interp::Step => unit(q(i)),
            Interp::Linear if u == 0.0 => unit(q(i)),
            Interp::Linear => unit(q(i)).slerp(unit(q(i + 1)), u),
            Interp::Cubic if u == 0.0 => unit(q(3 * i + 1)),
            Interp::Cubic => {
                let dt = self.times[track.times][i + 1] - self.times[track.times][i];
                let [a, b, c, d] = hermite(u);
                unit(
                    q(3 * i + 1) * a
                        + q(3 * i + 2) * (b * dt)
                        + q(3 * (i + 1) + 1) * c
                        + q(3 * (i + 1)) * (d * dt),
                )
            }
        }
    }
}

/// The cubic Hermite basis at `u`: weights of the first value, its out-tangent, the second
/// value and its in-tangent.
pub(super) fn hermite(u: f64) -> [f64; 4] {
    let (u2, u3) = (u * u, u * u * u);
    [
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    ]
}

impl Motion for Sampled<'_> {
    type Cursor = ();

    fn cursor(&self) {}

    fn local(&self, _: &mut (), frame: usize, k: usize) -> Trs {
        let [t, r, s] = self.tracks[k];
        let rest = self.rest[k];
        Trs {
            translation: t.map_or(rest.translation, |t| self.eval3(t, frame)),
            rotation: r.map_or(rest.rotation, |r| self.eval_rotation(r, frame)),
            scale: s.map_or(rest.scale, |s| self.eval3(s, frame)),
        }
    }

    fn fixed_scale(&self, k: usize) -> Option<DVec3> {
        self.tracks[k][2].is_none().then_some(self.rest[k].scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_times_on_a_grid_make_a_frame_rate_and_others_stay_as_they_are() {
        let sixty: Vec<f64> = (1..=162).map(|i| f64::from(i as f32 / 60.0)).collect();
        let t = union_timeline(std::slice::from_ref(&sixty)).unwrap();
        assert_eq!(t.len(), 162);
        assert_eq!(t.fps(), Some(60.0));
        // Another sampler's keys at the same times, written separately, merge into them.
        let again: Vec<f64> = sixty.iter().map(|t| t + 1e-9).collect();
        assert_eq!(union_timeline(&[sixty.clone(), again]).unwrap().len(), 162);
        // Keys at 30 fps and others at 24 fps: the union, as it is.
        let thirty: Vec<f64> = (0..31).map(|i| f64::from(i as f32 / 30.0)).collect();
        let film: Vec<f64> = (0..25).map(|i| f64::from(i as f32 / 24.0)).collect();
        let mixed = union_timeline(&[thirty, film]).unwrap();
        assert!(mixed.fps().is_none());
        assert_eq!(mixed.len(), 31 + 25 - 7);
    }

    #[test]
    fn cursors_hit_keys_exactly_and_clamp_outside() {
        let keys = [0.0, 1.0, 2.0];
        let t = Timeline::variable(vec![-1.0, 0.0, 0.5, 1.0, 2.0, 3.0]).unwrap();
        assert_eq!(
            cursors(&keys, &t),
            [(0, 0.0), (0, 0.0), (0, 0.5), (1, 0.0), (2, 0.0), (2, 0.0)]
        );
    }

    #[test]
    fn hermite_basis_meets_its_ends() {
        assert_eq!(hermite(0.0), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(hermite(1.0), [0.0, 0.0, 1.0, 0.0]);
    }
}
