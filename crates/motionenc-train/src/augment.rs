//! Training data augmentation: left/right mirroring with the skeleton's joint pairs.
//!
//! A mirrored clip is the motion reflected in a vertical plane, played by the same skeleton:
//! each joint takes the world pose of its partner (`Hand_L` of `Hand_R`, a centre joint its
//! own), reflected. The reflection of a world orientation `W` is `M W S`, with `M` the world
//! reflection and `S` the reflection that maps the partner's local axes onto the joint's own
//! (skeletons exported with mirrored joint axes have a different one per side), so that the
//! result is a rotation and every bone lands where the reflected bone was. `S` of each joint
//! is read off near-symmetric poses (the first frames of the clips) and snapped to the
//! nearest signed permutation of the axes.
//!
//! Random heading is not an augmentation here: the body features have the heading removed
//! (see `motionenc_core::model::BodyLayout`), so a turned clip gives the very same features.

use glam::{DMat3, DQuat, DVec3};
use motionenc_core::Axis;
use motionenc_core::{Clip, Skeleton};
use thiserror::Error;

/// Why a skeleton cannot be mirrored.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MirrorError {
    #[error("joint `{0}` has no partner on the other side (names ending _L/_R, or Left/Right)")]
    NoPartner(String),
    #[error("the skeleton has no left/right joint pairs")]
    NoPairs,
    #[error("joints `{0}` and its partner do not mirror onto each other")]
    NotSymmetric(String),
    #[error("no clips to read the skeleton's symmetry from")]
    NoClips,
}

/// The other side's name of a joint, if its name says it has a side.
#[must_use]
pub fn partner_name(name: &str) -> Option<String> {
    let swaps = [
        ("_L", "_R"),
        ("_R", "_L"),
        ("_l", "_r"),
        ("_r", "_l"),
        (".L", ".R"),
        (".R", ".L"),
    ];
    for (a, b) in swaps {
        if let Some(stem) = name.strip_suffix(a) {
            return Some(format!("{stem}{b}"));
        }
    }
    for (a, b) in [
        ("Left", "Right"),
        ("Right", "Left"),
        ("left", "right"),
        ("right", "left"),
    ] {
        if name.contains(a) {
            return Some(name.replacen(a, b, 1));
        }
    }
    None
}

/// How to mirror clips of one skeleton.
#[derive(Clone, Debug)]
pub struct Mirror {
    /// Each joint's partner (itself for a centre joint).
    partner: Vec<usize>,
    /// The world reflection.
    reflect: DMat3,
    /// Per joint, the local reflection `S` (see the module documentation).
    local: Vec<DMat3>,
}

/// The nearest signed permutation matrix of `a` (greedy by the largest entries).
fn snap(a: DMat3) -> DMat3 {
    let cols = [a.x_axis, a.y_axis, a.z_axis];
    let entry = |r: usize, c: usize| cols[c][r];
    let mut cells: Vec<(usize, usize)> = (0..3).flat_map(|r| (0..3).map(move |c| (r, c))).collect();
    cells.sort_by(|&(r1, c1), &(r2, c2)| entry(r2, c2).abs().total_cmp(&entry(r1, c1).abs()));
    let mut out = [[0.0; 3]; 3];
    let (mut rows, mut used) = ([false; 3], [false; 3]);
    for (r, c) in cells {
        if !rows[r] && !used[c] {
            out[c][r] = entry(r, c).signum();
            rows[r] = true;
            used[c] = true;
        }
    }
    DMat3::from_cols_array_2d(&out)
}

impl Mirror {
    /// The pairs of a skeleton and the local reflections read off the first frame of each
    /// clip (their mean, snapped).
    pub fn new(clips: &[&Clip], up: Axis) -> Result<Mirror, MirrorError> {
        let first = clips.first().ok_or(MirrorError::NoClips)?;
        let skeleton = first.skeleton();
        let partner = partners(skeleton)?;
        let n = skeleton.len();
        let (mut orient, mut pos) = (vec![DQuat::IDENTITY; n], vec![DVec3::ZERO; n]);
        let mut sums = vec![DMat3::ZERO; n];
        for clip in clips {
            skeleton.world_transforms(
                clip.rotations(0),
                clip.translations(0),
                &mut orient,
                &mut pos,
            );
            // The body's own mirror plane in this pose: across the line between partners.
            // (Each pair's difference turned to agree with the first pair's: the plane is the
            // same whichever side comes first in a pair.)
            let mut lateral = DVec3::ZERO;
            for (j, &p) in partner.iter().enumerate() {
                if p > j {
                    let d = pos[j] - pos[p];
                    lateral += if d.dot(lateral) < 0.0 { -d } else { d };
                }
            }
            let lateral = lateral - up.unit() * lateral.dot(up.unit());
            let Some(lateral) = lateral.try_normalize() else {
                continue;
            };
            let m = reflection(lateral);
            for (j, sum) in sums.iter_mut().enumerate() {
                let w = DMat3::from_quat(orient[j]);
                let wp = DMat3::from_quat(orient[partner[j]]);
                *sum += w.transpose() * m * wp;
            }
        }
        let local: Vec<DMat3> = sums.into_iter().map(snap).collect();
        for (j, s) in local.iter().enumerate() {
            // A reflection, and its partner's the inverse of it (mirroring twice is nothing).
            let back = *s * local[partner[j]];
            if (s.determinant() + 1.0).abs() > 1e-9 || !back.abs_diff_eq(DMat3::IDENTITY, 1e-9) {
                return Err(MirrorError::NotSymmetric(skeleton.joints()[j].name.clone()));
            }
        }
        Ok(Mirror {
            partner,
            reflect: reflection(DVec3::X),
            local,
        })
    }

    /// The clip mirrored (same skeleton, timeline and joint order).
    #[must_use]
    pub fn apply(&self, clip: &Clip) -> Clip {
        let skeleton = clip.skeleton();
        let n = skeleton.len();
        let (mut orient, mut pos) = (vec![DQuat::IDENTITY; n], vec![DVec3::ZERO; n]);
        let (mut w, mut p) = (vec![DQuat::IDENTITY; n], vec![DVec3::ZERO; n]);
        let mut rotations = Vec::with_capacity(clip.frames() * n);
        let mut translations = Vec::with_capacity(clip.frames() * n);
        for f in 0..clip.frames() {
            skeleton.world_transforms(
                clip.rotations(f),
                clip.translations(f),
                &mut orient,
                &mut pos,
            );
            for ((wj, pj), &other) in w.iter_mut().zip(p.iter_mut()).zip(&self.partner) {
                let m = self.reflect * DMat3::from_quat(orient[other]) * self.local[other];
                *wj = DQuat::from_mat3(&m).normalize();
                *pj = self.reflect * pos[other];
            }
            for (j, joint) in skeleton.joints().iter().enumerate() {
                match joint.parent {
                    None => {
                        rotations.push(w[j]);
                        translations.push(p[j]);
                    }
                    Some(parent) => {
                        let inv = w[parent].inverse();
                        rotations.push((inv * w[j]).normalize());
                        translations.push(inv * (p[j] - p[parent]));
                    }
                }
            }
        }
        Clip::new(
            skeleton.clone(),
            clip.timeline().clone(),
            rotations,
            translations,
        )
        .expect("mirrored rotations and positions of a valid clip are finite")
    }
}

/// The reflection across the plane through the origin perpendicular to `normal` (unit).
fn reflection(normal: DVec3) -> DMat3 {
    DMat3::IDENTITY
        - DMat3::from_cols(normal * normal.x, normal * normal.y, normal * normal.z) * 2.0
}

/// Each joint's partner by name; a joint whose name has no side is its own.
fn partners(skeleton: &Skeleton) -> Result<Vec<usize>, MirrorError> {
    let joints = skeleton.joints();
    let partner = joints
        .iter()
        .enumerate()
        .map(|(j, joint)| match partner_name(&joint.name) {
            None => Ok(j),
            Some(other) => joints
                .iter()
                .position(|o| o.name == other)
                .ok_or_else(|| MirrorError::NoPartner(joint.name.clone())),
        })
        .collect::<Result<Vec<_>, _>>()?;
    if partner.iter().enumerate().all(|(j, &p)| j == p) {
        return Err(MirrorError::NoPairs);
    }
    Ok(partner)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motionenc_core::formats::bvh;
    use motionenc_core::model::BodyLayout;

    fn bandai() -> Clip {
        bvh::read(
            motionenc_testdata::workspace_root()
                .join("examples/data/bandai-raise-up-both-hands_active_033.bvh"),
        )
        .unwrap()
    }

    #[test]
    fn names_pair_left_and_right() {
        assert_eq!(partner_name("Hand_L").as_deref(), Some("Hand_R"));
        assert_eq!(partner_name("LeftUpLeg").as_deref(), Some("RightUpLeg"));
        assert_eq!(partner_name("Spine"), None);
    }

    /// Every joint of the mirrored clip is where its partner was, reflected; mirroring twice
    /// gives the clip back.
    #[test]
    fn a_mirrored_bandai_clip_is_the_reflected_motion() {
        let clip = bandai();
        let mirror = Mirror::new(&[&clip], Axis::Y).unwrap();
        let mirrored = mirror.apply(&clip);
        let m = reflection(DVec3::X);
        for f in [0, clip.frames() / 2, clip.frames() - 1] {
            let a = clip
                .skeleton()
                .world_positions(clip.rotations(f), clip.translations(f));
            let b = clip
                .skeleton()
                .world_positions(mirrored.rotations(f), mirrored.translations(f));
            for (j, q) in b.iter().enumerate() {
                let d = q.distance(m * a[mirror.partner[j]]);
                assert!(d < 1e-6, "frame {f} joint {j}: {d}");
            }
        }
        let back = mirror.apply(&mirrored);
        for (a, b) in clip.all_rotations().iter().zip(back.all_rotations()) {
            assert!(a.dot(*b).abs() > 1.0 - 1e-9);
        }
        for (a, b) in clip.all_translations().iter().zip(back.all_translations()) {
            assert!(a.distance(*b) < 1e-6);
        }
        // The mirrored pose is a new training pose: the raised arms swap sides.
        let layout = BodyLayout::for_clips(&[&clip], Axis::Y).unwrap();
        let (_, body) = layout.split_clip(&clip);
        let (_, flipped) = layout.split_clip(&mirrored);
        let diff: f64 = body.iter().zip(&flipped).map(|(a, b)| (a - b).abs()).sum();
        assert!(diff > 1.0, "{diff}");
    }

    #[test]
    fn a_turned_clip_has_the_same_body_features() {
        let clip = bandai();
        let layout = BodyLayout::for_clips(&[&clip], Axis::Y).unwrap();
        let turn = DQuat::from_rotation_y(1.3);
        let (n, root) = (clip.skeleton().len(), layout.root);
        let mut rotations = clip.all_rotations().to_vec();
        let mut translations = clip.all_translations().to_vec();
        for f in 0..clip.frames() {
            rotations[f * n + root] = turn * rotations[f * n + root];
            translations[f * n + root] = turn * translations[f * n + root];
        }
        let turned = Clip::new(
            clip.skeleton().clone(),
            clip.timeline().clone(),
            rotations,
            translations,
        )
        .unwrap();
        let (_, a) = layout.split_clip(&clip);
        let (_, b) = layout.split_clip(&turned);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9);
        }
    }
}
