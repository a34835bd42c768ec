//! Rotations of the hand frame: matrix ↔ quaternion (thesis eq. 4.4–4.7) and mirroring.
//!
//! Mirroring a right hand into a left one flips the image left–right, `S = diag(−1, 1, 1)`:
//! points `p → S·p`, rotations `R → S·R·S`, quaternions `(w, x, y, z) → (w, x, −y, −z)`.

use nalgebra::{Matrix3, Matrix4, Point3, Quaternion, Rotation3, SymmetricEigen, UnitQuaternion};

/// The reflection `S = diag(−1, 1, 1)` of a left–right image flip.
pub fn mirror_matrix() -> Matrix3<f64> {
    Matrix3::from_diagonal(&nalgebra::Vector3::new(-1.0, 1.0, 1.0))
}

/// `p → S·p`.
pub fn mirror_point(p: &Point3<f64>) -> Point3<f64> {
    Point3::new(-p.x, p.y, p.z)
}

/// `R → S·R·S`: the orientation of the mirror image of a hand (a left hand's becomes a right's).
pub fn mirror_rotation(r: &Rotation3<f64>) -> Rotation3<f64> {
    let s = mirror_matrix();
    Rotation3::from_matrix_unchecked(s * r.matrix() * s)
}

/// `(w, x, y, z) → (w, x, −y, −z)`, the quaternion form of [`mirror_rotation`].
pub fn mirror_quaternion(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let q = q.quaternion();
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.i, -q.j, -q.k))
}

/// Thesis eq. 4.5–4.7: the unit quaternion of a rotation matrix `M = [x y z]` as the
/// eigenvector of the largest eigenvalue of the symmetric matrix `K/3` (Bar-Itzhack's method;
/// it also gives the nearest rotation when `M` is only approximately orthonormal, as a
/// matrix made from noisy network keypoints is). Sign: `w ≥ 0`.
pub fn quaternion_from_matrix(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let (x1, x2, x3) = (m[(0, 0)], m[(1, 0)], m[(2, 0)]);
    let (y1, y2, y3) = (m[(0, 1)], m[(1, 1)], m[(2, 1)]);
    let (z1, z2, z3) = (m[(0, 2)], m[(1, 2)], m[(2, 2)]);
    // Eq. 4.5 gives the lower triangle; K is symmetric. Eigenvector layout (x, y, z, w).
    let lower = Matrix4::new(
        x1 - y2 - z3,
        0.0,
        0.0,
        0.0,
        x2 + y1,
        y2 - x1 - z3,
        0.0,
        0.0,
        x3 + z1,
        y3 + z2,
        z3 - x1 - y2,
        0.0,
        y3 - z2,
        z1 - x3,
        x2 - y1,
        x1 + y2 + z3,
    );
    let k = (lower + lower.transpose() - Matrix4::from_diagonal(&lower.diagonal())) / 3.0;
    let eigen = SymmetricEigen::new(k);
    let best = eigen.eigenvalues.imax();
    let v = eigen.eigenvectors.column(best);
    let q = Quaternion::new(v[3], v[0], v[1], v[2]);
    let q = if q.w < 0.0 { -q } else { q };
    UnitQuaternion::from_quaternion(q)
}

/// The chordal L2 mean of rotations: the rotation nearest (Frobenius) to the weighted mean of
/// their matrices ([`quaternion_from_matrix`] projects it). Rotations a few tens of degrees
/// apart average as expected; two half a turn apart have no meaningful mean. `None` for no
/// rotations or weights that do not sum to a positive number.
pub fn chordal_mean<'a>(
    rotations: impl IntoIterator<Item = (&'a Rotation3<f64>, f64)>,
) -> Option<Rotation3<f64>> {
    let (mut sum, mut total) = (Matrix3::zeros(), 0.0);
    for (r, w) in rotations {
        sum += r.matrix() * w;
        total += w;
    }
    (total > 0.0 && total.is_finite())
        .then(|| matrix_from_quaternion(&quaternion_from_matrix(&(sum / total))))
}

/// Quaternion → rotation matrix (the columns are the hand axes x, y, z in the camera frame).
pub fn matrix_from_quaternion(q: &UnitQuaternion<f64>) -> Rotation3<f64> {
    q.to_rotation_matrix()
}

/// ROS order `[x, y, z, w]` (geometry_msgs/Quaternion, tf).
pub fn quaternion_to_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q.quaternion();
    [q.i, q.j, q.k, q.w]
}

/// From ROS order `[x, y, z, w]`; normalised, `None` if the norm is zero or not finite.
pub fn quaternion_from_xyzw(xyzw: [f64; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
    let norm = q.norm();
    (norm.is_finite() && norm > 1e-12).then(|| UnitQuaternion::from_quaternion(q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::arb_rotation;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Equal as rotations: q and −q are the same orientation.
    fn assert_same_rotation(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) {
        let dot = a.coords.dot(&b.coords).abs();
        assert_relative_eq!(dot, 1.0, epsilon = 1e-9);
    }

    #[test]
    fn identity_matrix_gives_the_identity_quaternion() {
        let q = quaternion_from_matrix(&Matrix3::identity());
        assert_relative_eq!(q, UnitQuaternion::identity(), epsilon = 1e-12);
    }

    #[test]
    fn half_turns_are_handled() {
        // w = 0: the sign convention is ambiguous, the rotation is not.
        for axis in [
            nalgebra::Vector3::x_axis(),
            nalgebra::Vector3::y_axis(),
            nalgebra::Vector3::z_axis(),
        ] {
            let q = UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI);
            let m = q.to_rotation_matrix();
            assert_same_rotation(&quaternion_from_matrix(m.matrix()), &q);
        }
    }

    #[test]
    fn the_chordal_mean_of_two_rotations_about_one_axis_is_halfway() {
        let axis = nalgebra::Vector3::y_axis();
        let a = Rotation3::from_axis_angle(&axis, 0.2);
        let b = Rotation3::from_axis_angle(&axis, 0.8);
        let mean = chordal_mean([(&a, 1.0), (&b, 1.0)]).unwrap();
        assert_relative_eq!(mean, Rotation3::from_axis_angle(&axis, 0.5), epsilon = 1e-9);
        // weights pull it: three times the weight on b, nearer b
        let pulled = chordal_mean([(&a, 1.0), (&b, 3.0)]).unwrap();
        assert!(pulled.angle_to(&b) < mean.angle_to(&b));
        assert!(chordal_mean(std::iter::empty()).is_none());
        assert!(chordal_mean([(&a, 0.0)]).is_none());
    }

    #[test]
    fn xyzw_round_trip_and_zero_norm() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let back = quaternion_from_xyzw(quaternion_to_xyzw(&q)).unwrap();
        assert_relative_eq!(back, q, epsilon = 1e-12);
        assert!(quaternion_from_xyzw([0.0; 4]).is_none());
        assert!(quaternion_from_xyzw([f64::NAN, 0.0, 0.0, 1.0]).is_none());
    }

    proptest! {
        #[test]
        fn eigenvector_method_matches_nalgebra_up_to_sign(r in arb_rotation()) {
            let ours = quaternion_from_matrix(r.matrix());
            let theirs = UnitQuaternion::from_rotation_matrix(&r);
            assert_same_rotation(&ours, &theirs);
            prop_assert!(ours.w >= 0.0);
        }

        #[test]
        fn quaternion_to_matrix_round_trip(r in arb_rotation()) {
            let back = matrix_from_quaternion(&quaternion_from_matrix(r.matrix()));
            assert_relative_eq!(back, r, epsilon = 1e-9);
        }

        #[test]
        fn eigenvector_method_projects_noisy_matrices_onto_rotations(r in arb_rotation(),
                noise in proptest::array::uniform9(-0.02..0.02f64)) {
            let noisy = r.matrix() + Matrix3::from_row_slice(&noise);
            let q = quaternion_from_matrix(&noisy);
            // Close to the clean rotation: the perturbation is small.
            prop_assert!(q.angle_to(&UnitQuaternion::from_rotation_matrix(&r)) < 0.1);
        }

        #[test]
        fn mirroring_twice_is_identity(r in arb_rotation()) {
            assert_relative_eq!(mirror_rotation(&mirror_rotation(&r)), r, epsilon = 1e-12);
            let q = UnitQuaternion::from_rotation_matrix(&r);
            assert_relative_eq!(mirror_quaternion(&mirror_quaternion(&q)), q, epsilon = 1e-12);
            let p = Point3::from(r * nalgebra::Vector3::new(0.1, -0.2, 1.3));
            assert_relative_eq!(mirror_point(&mirror_point(&p)), p);
        }

        #[test]
        fn quaternion_mirroring_agrees_with_matrix_mirroring(r in arb_rotation()) {
            let q = UnitQuaternion::from_rotation_matrix(&r);
            let via_q = mirror_quaternion(&q).to_rotation_matrix();
            assert_relative_eq!(via_q, mirror_rotation(&r), epsilon = 1e-9);
        }

        #[test]
        fn mirrored_rotation_acts_on_mirrored_points(r in arb_rotation(),
                v in proptest::array::uniform3(-1.0..1.0f64)) {
            // (S R S)(S v) = S (R v): the mirror image of a rotated point.
            let p = Point3::from(nalgebra::Vector3::from(v));
            let lhs = mirror_rotation(&r) * mirror_point(&p);
            let rhs = mirror_point(&(r * p));
            assert_relative_eq!(lhs, rhs, epsilon = 1e-12);
        }
    }
}
