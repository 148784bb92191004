//! How much of the error bound each joint's tracks may spend.
//!
//! A rotation error of `e` radians at joint `j` moves every point of its subtree by at most
//! `e` times the point's distance from `j`: the joint's lever arm is the farthest its
//! subtree's joints reach from it in any frame, plus the shell distance (its own vertices and
//! its descendants'). A translation error moves the subtree by itself. The errors of the
//! tracks along one chain from the root to a leaf add up at the leaf, so each track gets the
//! bound divided by the number of moving tracks on the longest chain through it: every chain
//! then stays within the bound to first order.

use crate::clip::Clip;
use crate::fk;

/// Per-joint budgets of one clip.
#[derive(Clone, Debug)]
pub(crate) struct Budgets {
    lever: Vec<f64>,
    share: Vec<f64>,
}

impl Budgets {
    /// The budgets of `clip` with shell vertices at `shell` file units.
    #[must_use]
    pub(crate) fn new(clip: &Clip, shell: f64) -> Budgets {
        let joints = clip.skeleton().joints();
        let n = joints.len();
        let positions = fk::clip_world_positions(clip);
        let mut reach = vec![0.0f64; n];
        for frame in positions.chunks_exact(n) {
            for (d, joint) in joints.iter().enumerate() {
                let mut parent = joint.parent;
                while let Some(a) = parent {
                    reach[a] = reach[a].max(frame[d].distance(frame[a]));
                    parent = joints[a].parent;
                }
            }
        }
        let lever = reach.iter().map(|r| r + shell).collect();

        // Moving tracks per joint, then the longest chain of them through each joint.
        let moving: Vec<f64> = (0..n).map(|j| moving_tracks(clip, j)).collect();
        let mut up = vec![0.0; n];
        for (j, joint) in joints.iter().enumerate() {
            up[j] = moving[j] + joint.parent.map_or(0.0, |p| up[p]);
        }
        let mut down = moving.clone();
        for (j, joint) in joints.iter().enumerate().rev() {
            if let Some(p) = joint.parent {
                down[p] = down[p].max(moving[p] + down[j]);
            }
        }
        let share = (0..n)
            .map(|j| 1.0 / (up[j] + down[j] - moving[j]).max(1.0))
            .collect();
        Budgets { lever, share }
    }

    /// The lever arm of joint `j`'s rotation, in file units.
    #[must_use]
    pub(crate) fn lever(&self, j: usize) -> f64 {
        self.lever[j]
    }

    /// The fraction of the bound each track of joint `j` may spend.
    #[must_use]
    pub(crate) fn share(&self, j: usize) -> f64 {
        self.share[j]
    }
}

/// How many of joint `j`'s two tracks change over the clip (0, 1 or 2).
fn moving_tracks(clip: &Clip, j: usize) -> f64 {
    let n = clip.skeleton().len();
    let rotations = clip.all_rotations().iter().skip(j).step_by(n);
    let first_rotation = clip.rotations(0)[j];
    let turns = rotations
        .map(|q| q.dot(first_rotation).abs())
        .any(|d| d < 1.0 - 1e-12);
    let translations = clip.all_translations().iter().skip(j).step_by(n);
    let first_translation = clip.translations(0)[j];
    let moves = translations
        .map(|t| t.distance(first_translation))
        .any(|d| d > 1e-9 * (1.0 + first_translation.length()));
    f64::from(u8::from(turns) + u8::from(moves))
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::*;
    use crate::skeleton::{Channel, Joint, Skeleton};
    use crate::timeline::Timeline;

    #[test]
    fn levers_reach_the_subtree_and_chains_share_the_bound() {
        let joint = |name: &str, parent, x| Joint {
            name: String::from(name),
            parent,
            offset: DVec3::new(x, 0.0, 0.0),
            channels: vec![Channel::Zrotation],
            end_site: None,
        };
        // hip -> knee -> foot, and hip -> other (still).
        let skeleton = Skeleton::new(vec![
            joint("hip", None, 0.0),
            joint("knee", Some(0), 40.0),
            joint("foot", Some(1), 40.0),
            joint("other", Some(0), 10.0),
        ])
        .unwrap();
        let offsets: Vec<DVec3> = skeleton.joints().iter().map(|j| j.offset).collect();
        let turn = DQuat::from_rotation_z(0.3);
        let rotations = [
            vec![DQuat::IDENTITY; 4],
            vec![turn, turn, turn, DQuat::IDENTITY],
        ]
        .concat();
        let clip = Clip::new(
            skeleton,
            Timeline::uniform(0.0, 0.1, 2).unwrap(),
            rotations,
            [offsets.clone(), offsets].concat(),
        )
        .unwrap();
        let b = Budgets::new(&clip, 3.0);
        assert!((b.lever(0) - 83.0).abs() < 1e-9);
        assert!((b.lever(1) - 43.0).abs() < 1e-9);
        assert!((b.lever(2) - 3.0).abs() < 1e-9);
        // Three moving tracks on hip -> knee -> foot; "other" does not move but its chain
        // through the hip has one.
        assert!((b.share(2) - 1.0 / 3.0).abs() < 1e-12);
        assert!((b.share(0) - 1.0 / 3.0).abs() < 1e-12);
        assert!((b.share(3) - 1.0).abs() < 1e-12);
    }
}
