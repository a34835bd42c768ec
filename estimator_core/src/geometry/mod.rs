//! Camera, hand frame, rotations, ray-relative orientation.

mod camera;
pub mod distortion;
mod hand_frame;
pub mod joints;
mod ray;
mod rotation;

pub use camera::{PinholeCamera, MIN_DEPTH_M};
pub use distortion::{Distortion, Undistorter};
pub use hand_frame::{angle_between, HandGuess, HandKeypoints, Side};
pub use ray::{camera_from_hand, camera_from_ray, ray_from_hand, rotation_from_optical_axis};
pub use rotation::{
    chordal_mean, matrix_from_quaternion, mirror_matrix, mirror_point, mirror_quaternion,
    mirror_rotation, quaternion_from_matrix, quaternion_from_xyzw, quaternion_to_xyzw,
};

#[cfg(test)]
pub(crate) mod tests {
    //! Generators shared by the geometry property tests.
    use super::HandKeypoints;
    use nalgebra::{Point3, Rotation3, UnitQuaternion, Vector3, Vector4};
    use proptest::prelude::*;

    /// Rotations uniform over SO(3): a normalised 4-D Gaussian-ish sample (rejection of tiny norms).
    pub fn arb_rotation() -> impl Strategy<Value = Rotation3<f64>> {
        proptest::array::uniform4(-1.0..1.0f64)
            .prop_filter("non-degenerate", |a| Vector4::from(*a).norm() > 0.1)
            .prop_map(|a| {
                let q = nalgebra::Quaternion::new(a[0], a[1], a[2], a[3]);
                UnitQuaternion::from_quaternion(q).to_rotation_matrix()
            })
    }

    /// Anatomically sized keypoints of a hand at a random pose in front of the camera.
    pub fn arb_keypoints() -> impl Strategy<Value = HandKeypoints> {
        (
            arb_rotation(),
            proptest::array::uniform3(-0.5..0.5f64),
            0.5..3.5f64,
            0.8..1.2f64,
        )
            .prop_map(|(r, t, z, scale)| {
                let at = Vector3::new(t[0], t[1], z);
                let place = |x: f64, y: f64| Point3::from(r * Vector3::new(x, y, 0.0) * scale + at);
                HandKeypoints {
                    wrist: place(0.0, 0.0),
                    index_root: place(-0.04, 0.09),
                    pinkie_root: place(0.035, 0.08),
                }
            })
    }
}
