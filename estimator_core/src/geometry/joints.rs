//! All joints of the hand, and the rotation that aligns a canonical palm with observed joints.
//!
//! The joints are the 25 of the WebXR hand skeleton, in [`JOINT_NAMES`] order. The palm
//! ([`PALM_JOINTS`]: the wrist, and the metacarpal and proximal joints of the four long
//! fingers) is nearly rigid, so the hand's orientation is the rotation of the best similarity
//! transform from the palm of a canonical hand (in its own hand frame) onto the observed palm
//! joints: weighted Umeyama (Kabsch with scale).

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

use super::Side;

pub use hand_mesh::JOINT_NAMES;

/// Number of joints.
pub const JOINTS: usize = JOINT_NAMES.len();

/// The parent of each joint in the skeleton (the wrist has none): each finger's chain starts
/// at the wrist. The bones are the pairs (joint, parent).
pub const JOINT_PARENTS: [Option<usize>; JOINTS] = {
    let mut parents = [None; JOINTS];
    let mut j = 1;
    while j < JOINTS {
        // a finger's first joint (1, 5, 10, 15, 20) hangs from the wrist, the rest from the last
        parents[j] = Some(if j == 1 || (j >= 5 && j % 5 == 0) {
            0
        } else {
            j - 1
        });
        j += 1;
    }
    parents
};

/// Indices (into [`JOINT_NAMES`]) of the rigid palm: the wrist and the metacarpal and proximal
/// joints of index, middle, ring and little finger.
pub const PALM_JOINTS: [usize; 9] = [0, 5, 6, 10, 11, 15, 16, 20, 21];

/// The wrist, index root and pinkie root: the keypoints of the hand frame.
pub const WRIST: usize = 0;
pub const INDEX_ROOT: usize = 6;
pub const PINKIE_ROOT: usize = 21;
/// The middle and ring fingers' roots (proximal joints): the hand centre is their midpoint.
pub const MIDDLE_ROOT: usize = 11;
pub const RING_ROOT: usize = 16;

/// A left hand's joint in its own hand frame as the same joint of a right hand (the frames of
/// the two sides are mirror images: x points away from the thumb on a left hand, towards it on
/// a right one).
pub fn canonical_for_side(left: &Point3<f64>, side: Side) -> Point3<f64> {
    match side {
        Side::Left => *left,
        Side::Right => Point3::new(-left.x, left.y, left.z),
    }
}

/// The rotation `R` of the weighted similarity transform `q ≈ s·R·p + t` that best maps the
/// points `from` onto `to` (Umeyama 1991). `None` when the points are too few or collinear.
pub fn align_rotation(
    from: &[Point3<f64>],
    to: &[Point3<f64>],
    weights: &[f64],
) -> Option<Rotation3<f64>> {
    let total: f64 = weights.iter().sum();
    if from.len() < 3
        || from.len() != to.len()
        || from.len() != weights.len()
        || !total.is_finite()
        || total <= 0.0
    {
        return None;
    }
    let mean = |points: &[Point3<f64>]| {
        points
            .iter()
            .zip(weights)
            .map(|(p, w)| p.coords * *w)
            .sum::<Vector3<f64>>()
            / total
    };
    let (mf, mt) = (mean(from), mean(to));
    let mut cov = Matrix3::zeros();
    for ((p, q), w) in from.iter().zip(to).zip(weights) {
        cov += (q.coords - mt) * (p.coords - mf).transpose() * *w;
    }
    if !cov.iter().all(|v| v.is_finite()) {
        return None;
    }
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let sv = svd.singular_values;
    // nalgebra does not promise an order: find the smallest and largest singular values
    let (mut smallest, mut largest) = (0, 0);
    for i in 1..3 {
        if sv[i] < sv[smallest] {
            smallest = i;
        }
        if sv[i] > sv[largest] {
            largest = i;
        }
    }
    // collinear points: a rotation about their line is undetermined
    let middle = 3 - smallest - largest;
    if sv[largest] <= 0.0 || sv[middle] < 1e-9 * sv[largest] {
        return None;
    }
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(smallest, smallest)] = -1.0;
    }
    Some(Rotation3::from_matrix_unchecked(u * d * v_t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::arb_rotation;
    use proptest::prelude::*;

    fn palm() -> Vec<Point3<f64>> {
        vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(-0.02, 0.03, 0.0),
            Point3::new(-0.03, 0.09, 0.005),
            Point3::new(0.0, 0.03, 0.0),
            Point3::new(0.0, 0.095, 0.004),
            Point3::new(0.015, 0.03, 0.002),
            Point3::new(0.02, 0.09, 0.0),
            Point3::new(0.025, 0.03, -0.004),
            Point3::new(0.035, 0.08, 0.0),
        ]
    }

    #[test]
    fn every_bone_joins_a_joint_to_the_previous_one_of_its_finger_or_to_the_wrist() {
        let finger = |name: &str| name.split('-').next().unwrap_or_default().to_string();
        assert_eq!(JOINT_PARENTS[WRIST], None);
        for (j, parent) in JOINT_PARENTS.iter().enumerate().skip(1) {
            let p = parent.expect("every joint but the wrist has a parent");
            let name = JOINT_NAMES[j];
            if name.ends_with("metacarpal") {
                assert_eq!(p, WRIST, "{name}");
            } else {
                assert_eq!(p, j - 1, "{name}");
                assert_eq!(finger(JOINT_NAMES[p]), finger(name), "{name}");
            }
        }
    }

    proptest! {
        #[test]
        fn recovers_the_rotation_of_a_scaled_moved_palm(r in arb_rotation(), s in 0.7..1.4f64, t in proptest::array::uniform3(-2.0..2.0f64)) {
            let from = palm();
            let to: Vec<Point3<f64>> = from.iter().map(|p| Point3::from(r * p.coords * s + Vector3::from(t))).collect();
            let got = align_rotation(&from, &to, &[1.0; 9]).unwrap();
            let off = (got.matrix() - r.matrix()).norm();
            prop_assert!(off < 1e-6, "{off}");
            prop_assert!((got.matrix().determinant() - 1.0).abs() < 1e-9, "a rotation, not a reflection");
        }
    }

    #[test]
    fn weights_ignore_outliers_and_degenerate_inputs_give_none() {
        let from = palm();
        let r = Rotation3::from_euler_angles(0.3, -0.8, 1.9);
        let mut to: Vec<Point3<f64>> = from.iter().map(|p| r * p).collect();
        to[3] = Point3::new(5.0, 5.0, 5.0);
        let mut w = [1.0; 9];
        w[3] = 0.0;
        assert!(align_rotation(&from, &to, &w).unwrap().angle_to(&r) < 1e-9);
        assert!(
            align_rotation(&from, &to, &[1.0; 9]).unwrap().angle_to(&r) > 1e-3,
            "the outlier counts at weight 1"
        );
        let line: Vec<Point3<f64>> = (0..5)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert!(align_rotation(&line, &line, &[1.0; 5]).is_none());
        assert!(align_rotation(&from[..2], &to[..2], &[1.0; 2]).is_none());
        assert!(align_rotation(&from, &to, &[0.0; 9]).is_none());
        let nan = vec![Point3::new(f64::NAN, 0.0, 0.0); 9];
        assert!(align_rotation(&from, &nan, &[1.0; 9]).is_none());
    }

    #[test]
    fn palm_and_keypoint_indices_name_the_right_joints() {
        assert_eq!(JOINT_NAMES[WRIST], "wrist");
        assert_eq!(JOINT_NAMES[INDEX_ROOT], "index-finger-phalanx-proximal");
        assert_eq!(JOINT_NAMES[PINKIE_ROOT], "pinky-finger-phalanx-proximal");
        for &j in &PALM_JOINTS {
            let name = JOINT_NAMES[j];
            assert!(
                name == "wrist"
                    || (!name.starts_with("thumb")
                        && (name.ends_with("metacarpal") || name.ends_with("proximal"))),
                "{name}"
            );
        }
    }
}
