//! File units: BVH files do not say whether they are in centimetres, metres or inches, so
//! errors in centimetres and glTF's metres need a guess from the skeleton's size, one guess
//! for every part of the library ([`Skeleton::metres_per_unit`], [`Skeleton::cm_per_unit`],
//! [`Skeleton::figure_size`]).

use glam::DVec3;

use crate::skeleton::Skeleton;

/// Centimetres per file unit: [`metres_per_unit`] in centimetres.
#[must_use]
pub(crate) fn cm_per_unit(skeleton: &Skeleton) -> f64 {
    100.0 * metres_per_unit(skeleton)
}

/// A person is about this tall, in metres: the unit guess aims for it.
const PERSON_HEIGHT_M: f64 = 1.7;

/// The units motion-capture files come in, in metres: metres, centimetres, millimetres, inches
/// and the CMU database's (1/0.45 inch, from its ASF skeletons' `length 0.45`).
const FILE_UNITS_M: [f64; 5] = [1.0, 0.01, 0.001, 0.0254, 0.0254 / 0.45];

/// Metres per file unit, guessed from the size of the rest figure: the unit of
/// `FILE_UNITS_M` that makes it closest to a person's 1.7 m on a log scale. A figure of under
/// 7.2 units is taken as metres, 7.2 to 45 as CMU units, 45 to 107 as inches, 107 to 537 as
/// centimetres and more as millimetres (so a figure in centimetres shorter than 107 cm, a
/// child, needs `scale`). The size is the largest side of the bounding box of the rest pose
/// from the first branching joint (the hips) down, end sites included: exporters often put the
/// hips far from a static root, which says nothing about the unit.
#[must_use]
pub(crate) fn metres_per_unit(skeleton: &Skeleton) -> f64 {
    let size = figure_size(skeleton);
    if size <= 0.0 || !size.is_finite() {
        return 1.0;
    }
    let distance = |unit: f64| (size * unit / PERSON_HEIGHT_M).ln().abs();
    FILE_UNITS_M
        .into_iter()
        .min_by(|a, b| distance(*a).total_cmp(&distance(*b)))
        .unwrap_or(1.0)
}

/// World positions of the joints in the rest pose (offsets only, no rotation).
pub(crate) fn rest_positions(skeleton: &Skeleton) -> Vec<DVec3> {
    let mut world: Vec<DVec3> = Vec::with_capacity(skeleton.len());
    for joint in skeleton.joints() {
        let base = joint.parent.map_or(DVec3::ZERO, |p| world[p]);
        world.push(base + joint.offset);
    }
    world
}

/// The size of the figure in file units: the largest side of the bounding box of the rest
/// pose of the first joint with two or more children (the hips) and everything below it (the
/// whole skeleton if it never branches), end sites included. About the height of a person.
#[must_use]
pub(crate) fn figure_size(skeleton: &Skeleton) -> f64 {
    let joints = skeleton.joints();
    let children = |j: usize| joints.iter().filter(|c| c.parent == Some(j)).count();
    let top = (0..joints.len()).find(|&j| children(j) >= 2).unwrap_or(0);
    // Parents come first, so one pass marks the subtree.
    let mut inside = vec![false; joints.len()];
    inside[top] = true;
    for (j, joint) in joints.iter().enumerate().skip(top + 1) {
        inside[j] = joint.parent.is_some_and(|p| inside[p]);
    }
    let world = rest_positions(skeleton);
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for ((joint, w), _) in joints.iter().zip(&world).zip(&inside).filter(|(_, i)| **i) {
        for p in std::iter::once(*w).chain(joint.end_site.map(|e| *w + e)) {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (hi - lo).max_element().max(0.0)
}

impl Skeleton {
    /// Metres per file unit, guessed from the size of the rest figure
    /// ([`Skeleton::figure_size`]): of metres, centimetres, millimetres, inches and the CMU
    /// database's unit (1/0.45 inch), the one that makes the figure closest to a person's
    /// 1.7 m on a log scale. A figure in centimetres shorter than 107 cm (a child) reads as
    /// inches, and needs an explicit scale.
    #[must_use]
    pub fn metres_per_unit(&self) -> f64 {
        metres_per_unit(self)
    }

    /// Centimetres per file unit: [`Skeleton::metres_per_unit`] in centimetres.
    #[must_use]
    pub fn cm_per_unit(&self) -> f64 {
        cm_per_unit(self)
    }

    /// The size of the figure in file units, about the height of a person: the largest side
    /// of the bounding box of the rest pose from the first joint with two or more children
    /// (the hips) down, end sites included.
    #[must_use]
    pub fn figure_size(&self) -> f64 {
        figure_size(self)
    }
}

// The tests run on real clips, read from BVH.
#[cfg(all(test, feature = "bvh"))]
mod tests {
    use motionenc_testdata::{bandai_sample, fixture_bvhs, skip_unless};

    use super::*;
    use crate::formats::bvh;

    /// The skeleton of the fixture `name`, or `None` (said on stderr) without `../shared`.
    fn fixture(name: &str) -> Option<Skeleton> {
        let files = skip_unless(fixture_bvhs(), "fixtures")?;
        let path = files
            .iter()
            .find(|p| p.file_name().is_some_and(|n| n == name))
            .unwrap_or_else(|| panic!("no fixture {name}"));
        Some(bvh::read(path).unwrap().skeleton().clone())
    }

    #[test]
    fn units_follow_the_skeleton_size() {
        let (Some(cmu), Some(metres), Some(cm)) = (
            fixture("131_01.bvh"),
            fixture("scaled_131_01.bvh"),
            fixture("walk.bvh"),
        ) else {
            return;
        };
        assert_eq!(cm_per_unit(&metres), 100.0);
        assert_eq!(cm_per_unit(&cm), 1.0);
        // CMU's own unit is 0.056444 m (mocap.cs.cmu.edu FAQ).
        let cmu_unit = cm_per_unit(&cmu);
        assert!((cmu_unit - 254.0 / 45.0).abs() < 1e-9, "{cmu_unit}");
        if let Some(inches) = fixture("AV_8Walk_Meredith_HVHA_Rep1.bvh") {
            assert!((cm_per_unit(&inches) - 2.54).abs() < 1e-12);
        }
        let Some(bandai) = skip_unless(bandai_sample(1), "Bandai set") else {
            return;
        };
        assert_eq!(cm_per_unit(bvh::read(&bandai[0]).unwrap().skeleton()), 1.0);
    }
}
