//! File units: BVH files do not say whether they are in centimetres, metres or inches, so
//! errors in centimetres need a guess from the skeleton's size.

use crate::skeleton::Skeleton;

/// Centimetres per file unit, judged from the size of the rest skeleton, since BVH files do
/// not state their unit. The size `D` is the skeleton's span: the longest path along the
/// bones between two of its ends (for a person, hand to foot, about 220 cm for an adult:
/// 197 to 258 on the cm fixtures and Bandai, 2.2 on CMU's metre files). `1 <= D < 4` is
/// metres (100 cm per unit), `150 <= D < 400` centimetres (1 cm per unit); any other unit
/// (CMU's own, about 5.6 cm, or inches) is scaled so that the span is 220 cm.
#[must_use]
pub fn cm_per_unit(skeleton: &Skeleton) -> f64 {
    /// The span of an adult, hand to foot along the bones.
    const ADULT_SPAN_CM: f64 = 220.0;
    let span = skeleton_span(skeleton);
    if (1.0..4.0).contains(&span) {
        100.0
    } else if (150.0..400.0).contains(&span) || span <= 0.0 {
        1.0
    } else {
        ADULT_SPAN_CM / span
    }
}

/// The longest path along the rest bones (joint and end-site offsets) between two ends of
/// the skeleton (the tree's diameter), in file units. Ends are end sites and joints without
/// children; a root with one child is not an end, so the offset of hips placed far from a
/// `Root` node does not count.
fn skeleton_span(skeleton: &Skeleton) -> f64 {
    let joints = skeleton.joints();
    // The two longest branches down from each joint to an end, children first (they come
    // after their parents).
    let mut branches = vec![Branches::default(); joints.len()];
    let mut span: Option<f64> = None;
    for (j, joint) in joints.iter().enumerate().rev() {
        if let Some(end) = joint.end_site {
            branches[j].push(end.length());
        }
        if branches[j].count == 0 {
            branches[j].push(0.0); // a leaf joint is an end itself
        }
        let b = branches[j];
        if b.count >= 2 {
            span = Some(span.map_or(b.first + b.second, |s| s.max(b.first + b.second)));
        }
        if let Some(p) = joint.parent {
            branches[p].push(b.first + joint.offset.length());
        }
    }
    span.unwrap_or(branches[0].first)
}

/// The two longest branches below a joint.
#[derive(Clone, Copy, Default)]
struct Branches {
    first: f64,
    second: f64,
    count: usize,
}

impl Branches {
    fn push(&mut self, length: f64) {
        self.count += 1;
        if length > self.first {
            self.second = self.first;
            self.first = length;
        } else if length > self.second {
            self.second = length;
        }
    }
}

#[cfg(test)]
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
        assert!((cmu_unit - 5.6444).abs() < 0.1, "{cmu_unit}");
        let Some(bandai) = skip_unless(bandai_sample(1), "Bandai set") else {
            return;
        };
        assert_eq!(cm_per_unit(bvh::read(&bandai[0]).unwrap().skeleton()), 1.0);
    }
}
