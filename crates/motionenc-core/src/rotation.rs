//! Rotation conventions: Euler angles (all six Tait-Bryan orders, degrees), quaternions,
//! the continuous 6D representation of Zhou et al. (2019) and axis-angle. Public: the
//! coordinate [`Axis`] (a mirror plane's normal, a file's up axis).
//!
//! BVH lists rotation channels in the order they are applied to a joint's local frame:
//! `Zrotation Xrotation Yrotation` means `R = Rz(a) * Rx(b) * Ry(c)`. [`EulerOrder`] names
//! that order.

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// A coordinate axis of a joint's local frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// The unit vector along this axis.
    #[must_use]
    #[inline]
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// Rotation by `degrees` about this axis.
    #[must_use]
    #[inline]
    pub fn rotation(self, degrees: f64) -> DQuat {
        DQuat::from_axis_angle(self.unit(), degrees.to_radians())
    }
}

/// The order in which three Euler rotations are applied, first axis outermost:
/// `XYZ` means `R = Rx(a) * Ry(b) * Rz(c)` (intrinsic rotations, as BVH lists them).
// Euler angles are BVH's (feature `bvh`).
#[cfg_attr(not(feature = "bvh"), allow(dead_code))]
#[allow(
    clippy::upper_case_acronyms,
    reason = "the orders as BVH files and the literature name them"
)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub(crate) enum EulerOrder {
    XYZ,
    XZY,
    YXZ,
    YZX,
    ZXY,
    ZYX,
}

#[cfg_attr(not(feature = "bvh"), allow(dead_code))]
impl EulerOrder {
    /// All six orders.
    pub(crate) const ALL: [EulerOrder; 6] = [
        EulerOrder::XYZ,
        EulerOrder::XZY,
        EulerOrder::YXZ,
        EulerOrder::YZX,
        EulerOrder::ZXY,
        EulerOrder::ZYX,
    ];

    /// The three axes in application order.
    #[must_use]
    pub(crate) fn axes(self) -> [Axis; 3] {
        use Axis::*;
        match self {
            EulerOrder::XYZ => [X, Y, Z],
            EulerOrder::XZY => [X, Z, Y],
            EulerOrder::YXZ => [Y, X, Z],
            EulerOrder::YZX => [Y, Z, X],
            EulerOrder::ZXY => [Z, X, Y],
            EulerOrder::ZYX => [Z, Y, X],
        }
    }

    /// The order whose axes are `axes`, if they are a permutation of X, Y, Z.
    #[must_use]
    pub(crate) fn from_axes(axes: [Axis; 3]) -> Option<EulerOrder> {
        EulerOrder::ALL.into_iter().find(|o| o.axes() == axes)
    }

    /// The rotation `R(a0) * R(a1) * R(a2)` for angles in degrees, one per axis in order.
    #[cfg(test)]
    #[must_use]
    pub(crate) fn to_quat(self, degrees: [f64; 3]) -> DQuat {
        let [a, b, c] = self.axes();
        a.rotation(degrees[0]) * b.rotation(degrees[1]) * c.rotation(degrees[2])
    }

    /// One Euler triple (degrees) of `q` in this order, the middle angle in [-90, 90].
    #[must_use]
    pub(crate) fn angles(self, q: DQuat) -> [f64; 3] {
        let m = DMat3::from_quat(q.normalize());
        let at = |row: usize, col: usize| m.col(col)[row];
        let [i, j, k] = self.axes().map(|a| a as usize);
        // Even permutations of XYZ (XYZ, YZX, ZXY) have sign +1, odd ones -1.
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let cos_b = at(i, i).hypot(at(i, j));
        let b = (s * at(i, k)).atan2(cos_b);
        let (a, c) = if cos_b > 1e-12 {
            (
                (-s * at(j, k)).atan2(at(k, k)),
                (-s * at(i, j)).atan2(at(i, i)),
            )
        } else {
            // Gimbal lock: only a +- c is determined; put it all in a.
            ((s * at(k, j)).atan2(at(j, j)), 0.0)
        };
        [a.to_degrees(), b.to_degrees(), c.to_degrees()]
    }

    /// The Euler triple of `q` closest to `previous`: of the two equivalent triples
    /// `(a, b, c)` and `(a+180, 180-b, c+180)`, each angle shifted by whole turns, the one
    /// nearest in the sum of squared differences. Writing successive frames with it keeps
    /// the curves continuous (no 360-degree jumps).
    #[must_use]
    pub(crate) fn angles_near(self, q: DQuat, previous: [f64; 3]) -> [f64; 3] {
        let [a, b, c] = self.angles(q);
        let candidates = [[a, b, c], [a + 180.0, 180.0 - b, c + 180.0]];
        let mut best = candidates[0];
        let mut best_cost = f64::INFINITY;
        for cand in candidates {
            let unwrapped = [
                unwrap_near(cand[0], previous[0]),
                unwrap_near(cand[1], previous[1]),
                unwrap_near(cand[2], previous[2]),
            ];
            let cost: f64 = (0..3).map(|i| (unwrapped[i] - previous[i]).powi(2)).sum();
            if cost < best_cost {
                best_cost = cost;
                best = unwrapped;
            }
        }
        best
    }
}

/// `angle` (degrees) shifted by whole turns to lie within 180 degrees of `reference`.
#[cfg_attr(not(feature = "bvh"), allow(dead_code))]
#[must_use]
#[inline]
pub(crate) fn unwrap_near(angle: f64, reference: f64) -> f64 {
    angle - 360.0 * ((angle - reference) / 360.0).round()
}

/// The angle in degrees of the rotation taking `a` to `b` (0 when they are the same rotation,
/// whatever the quaternion signs).
#[must_use]
pub(crate) fn rotation_angle_deg(a: DQuat, b: DQuat) -> f64 {
    let a = a.normalize();
    let b = b.normalize();
    let b = if a.dot(b) < 0.0 { -b } else { b };
    // The 4D angle between the unit quaternions is half the rotation angle; atan2 of the
    // difference and sum stays accurate near zero, where acos of the dot product does not.
    4.0 * (a - b).length().atan2((a + b).length()).to_degrees()
}

/// The 6D representation of Zhou et al. (2019): the first two columns of the rotation matrix,
/// `[m00, m10, m20, m01, m11, m21]`. Continuous, unlike Euler angles and quaternions, which is
/// why curves and networks are fitted to it.
#[must_use]
pub(crate) fn quat_to_6d(q: DQuat) -> [f64; 6] {
    let m = DMat3::from_quat(q.normalize());
    [
        m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z,
    ]
}

/// The rotation nearest to a (possibly not orthonormal) 6D vector, by Gram-Schmidt: the first
/// column is normalised, the second made orthogonal to it and normalised, the third is their
/// cross product. Degenerate input (zero or parallel columns) falls back to the identity
/// along the missing directions rather than producing NaN.
#[must_use]
pub(crate) fn quat_from_6d(v: [f64; 6]) -> DQuat {
    let a = DVec3::new(v[0], v[1], v[2]);
    let b = DVec3::new(v[3], v[4], v[5]);
    let x = a.try_normalize().unwrap_or(DVec3::X);
    let b_orth = b - x * x.dot(b);
    let y = b_orth
        .try_normalize()
        .unwrap_or_else(|| x.any_orthonormal_vector());
    let z = x.cross(y);
    DQuat::from_mat3(&DMat3::from_cols(x, y, z)).normalize()
}

/// Axis-angle (rotation vector: axis times angle in radians), as SMPL and AMASS store poses.
#[cfg_attr(not(feature = "npz"), allow(dead_code))]
#[must_use]
#[inline]
pub(crate) fn quat_from_axis_angle(v: DVec3) -> DQuat {
    DQuat::from_scaled_axis(v)
}

/// The rotation vector of `q` (angle in radians, in [0, pi]).
#[cfg_attr(not(any(feature = "npz", feature = "model")), allow(dead_code))]
#[must_use]
#[inline]
pub(crate) fn quat_to_axis_angle(q: DQuat) -> DVec3 {
    let q = q.normalize();
    let q = if q.w < 0.0 { -q } else { q };
    q.to_scaled_axis()
}

/// Flips quaternion signs so each is in the same hemisphere as its predecessor, which makes
/// linear interpolation (and slerp along the short arc) of neighbouring keys well defined.
#[cfg_attr(not(feature = "gltf"), allow(dead_code))]
pub(crate) fn make_sign_consistent(quats: &mut [DQuat]) {
    for i in 1..quats.len() {
        if quats[i].dot(quats[i - 1]) < 0.0 {
            quats[i] = -quats[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_angles_come_back() {
        let order = EulerOrder::ZXY;
        let q = order.to_quat([30.0, -20.0, 75.0]);
        let back = order.angles(q);
        assert!(rotation_angle_deg(q, order.to_quat(back)) < 1e-9);
    }

    fn matrix_product(order: EulerOrder, deg: [f64; 3]) -> DMat3 {
        let axes = order.axes();
        let m = |axis: Axis, d: f64| {
            let r = d.to_radians();
            match axis {
                Axis::X => DMat3::from_rotation_x(r),
                Axis::Y => DMat3::from_rotation_y(r),
                Axis::Z => DMat3::from_rotation_z(r),
            }
        };
        m(axes[0], deg[0]) * m(axes[1], deg[1]) * m(axes[2], deg[2])
    }

    const ANGLES: [[f64; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [30.0, -20.0, 75.0],
        [-170.0, 80.0, 10.0],
        [120.0, -89.0, -45.0],
        [5.0, 45.0, 179.0],
        [-60.0, 10.0, -120.0],
    ];

    #[test]
    fn euler_matches_matrix_product_for_every_order() {
        for order in EulerOrder::ALL {
            for deg in ANGLES {
                let q = order.to_quat(deg);
                let expect = matrix_product(order, deg);
                let got = DMat3::from_quat(q);
                assert!(
                    (got - expect)
                        .to_cols_array()
                        .iter()
                        .all(|d| d.abs() < 1e-12),
                    "{order:?} {deg:?}"
                );
            }
        }
    }

    #[test]
    fn euler_round_trip_for_every_order() {
        for order in EulerOrder::ALL {
            for deg in ANGLES {
                let q = order.to_quat(deg);
                let back = order.angles(q);
                assert!(rotation_angle_deg(q, order.to_quat(back)) < 1e-7);
            }
        }
    }

    #[test]
    fn alternative_triple_is_the_same_rotation() {
        for order in EulerOrder::ALL {
            for [a, b, c] in ANGLES {
                let q = order.to_quat([a, b, c]);
                let alt = order.to_quat([a + 180.0, 180.0 - b, c + 180.0]);
                assert!(rotation_angle_deg(q, alt) < 1e-9, "{order:?}");
            }
        }
    }

    #[test]
    fn near_decomposition_stays_continuous() {
        // A joint spinning past 180 degrees: the written angles must keep increasing.
        let order = EulerOrder::ZXY;
        let mut prev = [0.0; 3];
        for step in 0..100 {
            let z = step as f64 * 7.0;
            let q = order.to_quat([z, 10.0, -5.0]);
            let e = order.angles_near(q, prev);
            assert!((e[0] - z).abs() < 1e-6, "step {step}: {e:?}");
            prev = e;
        }
    }

    #[test]
    fn six_d_round_trip_and_gram_schmidt() {
        for order in EulerOrder::ALL {
            for deg in ANGLES {
                let q = order.to_quat(deg);
                let v = quat_to_6d(q);
                assert!(rotation_angle_deg(q, quat_from_6d(v)) < 1e-9);
                // Scaled and perturbed columns still decode to (nearly) the same rotation.
                let mut w = v;
                for x in &mut w[..3] {
                    *x *= 2.5;
                }
                w[3] += 0.3 * v[0];
                w[4] += 0.3 * v[1];
                w[5] += 0.3 * v[2];
                assert!(rotation_angle_deg(q, quat_from_6d(w)) < 1e-9);
            }
        }
        assert!(quat_from_6d([0.0; 6]).is_finite());
    }

    #[test]
    fn axis_angle_round_trip() {
        let v = DVec3::new(0.3, -1.2, 0.7);
        let q = quat_from_axis_angle(v);
        assert!((quat_to_axis_angle(q) - v).length() < 1e-12);
        assert!((quat_to_axis_angle(-q) - v).length() < 1e-12);
    }

    #[test]
    fn rotation_angle_is_sign_blind_and_accurate() {
        let q = EulerOrder::XYZ.to_quat([10.0, 20.0, 30.0]);
        assert!(rotation_angle_deg(q, -q) < 1e-12);
        let r = q * Axis::Y.rotation(1e-5);
        assert!((rotation_angle_deg(q, r) - 1e-5).abs() < 1e-10);
    }
}
