//! The hand coordinate frame of thesis fig. 4.4, for left and right hands (docs/method.md, conventions).
//!
//! ```text
//!          y (towards the fingers)           left hand, palm towards the viewer:
//!          ↑                                   x points away from the thumb,
//!    i ●   │   ● p                             z = x × y out of the palm.
//!       ╲  │  ╱                              right hand: x points towards the thumb,
//!        ╲ │ ╱                                 z = x × y out of the palm.
//!          ● w ──→ x                         R = [x y z] maps hand → camera.
//! ```

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::mirror_point;
use crate::{Error, Result};

/// Which hand. Networks are trained on left hands; right hands are mirrored in and out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The other hand, as seen in a mirror.
    pub fn mirrored(self) -> Self {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// A rough hand position with its side: a tracker's hand frame, or a detection, in the camera
/// frame; what the localization stage starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandGuess {
    pub side: Side,
    pub position_in_camera: Point3<f64>,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Side {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "left" => Ok(Side::Left),
            "right" => Ok(Side::Right),
            other => Err(format!(
                "hand side must be 'left' or 'right', got {other:?}"
            )),
        }
    }
}

/// The three keypoints the orientation is defined by, in one frame (usually the camera's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandKeypoints {
    /// Centre of the wrist `w`.
    pub wrist: Point3<f64>,
    /// Index-finger root (MCP joint) `i`.
    pub index_root: Point3<f64>,
    /// Little-finger root (MCP joint) `p`.
    pub pinkie_root: Point3<f64>,
}

/// Keypoints closer together than this give no usable frame.
const MIN_KEYPOINT_SPREAD_M: f64 = 1e-6;

impl HandKeypoints {
    /// The hand frame `R = [x y z]` (hand → this frame) of docs/method.md; an error where a
    /// keypoint is not a finite number or the keypoints give no frame.
    pub fn frame(&self, side: Side) -> Result<Rotation3<f64>> {
        if !self.to_array().iter().all(|v| v.is_finite()) {
            return Err(Error::DegenerateKeypoints {
                reason: "a keypoint is not a finite number",
            });
        }
        let Self {
            wrist: w,
            index_root: i,
            pinkie_root: p,
        } = *self;
        let along = (i.coords + p.coords) * 0.5 - w.coords;
        if along.norm() < MIN_KEYPOINT_SPREAD_M {
            return Err(Error::DegenerateKeypoints {
                reason: "wrist coincides with the knuckles",
            });
        }
        let y = along.normalize();
        let across = match side {
            Side::Left => p - i,
            Side::Right => i - p,
        };
        let x = across - y * across.dot(&y);
        if x.norm() < MIN_KEYPOINT_SPREAD_M {
            return Err(Error::DegenerateKeypoints {
                reason: "index and pinkie roots lie on the wrist–knuckle line",
            });
        }
        let x = x.normalize();
        let z = x.cross(&y);
        Ok(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            x, y, z,
        ])))
    }

    /// Each keypoint mapped by `f` (a transform, a projection into a crop, …).
    pub fn map(&self, f: impl Fn(&Point3<f64>) -> Point3<f64>) -> Self {
        Self {
            wrist: f(&self.wrist),
            index_root: f(&self.index_root),
            pinkie_root: f(&self.pinkie_root),
        }
    }

    /// Mirror image through the plane x = 0 (`x → −x`): a left hand's keypoints become a right's.
    pub fn mirrored(&self) -> Self {
        self.map(mirror_point)
    }

    /// As a flat `[w, i, p]` array of 9 values (network label layout, thesis eq. 4.3).
    pub fn to_array(&self) -> [f64; 9] {
        let [w, i, p] = [self.wrist, self.index_root, self.pinkie_root];
        [w.x, w.y, w.z, i.x, i.y, i.z, p.x, p.y, p.z]
    }

    pub fn from_array(a: &[f64; 9]) -> Self {
        Self {
            wrist: Point3::new(a[0], a[1], a[2]),
            index_root: Point3::new(a[3], a[4], a[5]),
            pinkie_root: Point3::new(a[6], a[7], a[8]),
        }
    }
}

/// Angle in radians between two directions (robust near 0 and π).
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{mirror_rotation, tests::arb_keypoints};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// A left hand held up in front of the camera (fingers up = −y in the optical frame), 1 m away.
    /// `palm_towards_camera` chooses which side of the hand the camera sees.
    fn upright_left_hand(palm_towards_camera: bool) -> HandKeypoints {
        // Seen with the palm towards the viewer (fingers up), a left hand's thumb is on the
        // viewer's left (−x in the camera image); seen from the back, on the right.
        let thumb_side = if palm_towards_camera { -1.0 } else { 1.0 };
        HandKeypoints {
            wrist: Point3::new(0.0, 0.0, 1.0),
            index_root: Point3::new(0.04 * thumb_side, -0.09, 1.0),
            pinkie_root: Point3::new(-0.035 * thumb_side, -0.08, 1.0),
        }
    }

    /// Angle (degrees) between the hand's z and the camera's z, for both sides.
    fn palm_angles_deg(palm_towards_camera: bool) -> [f64; 2] {
        [Side::Left, Side::Right].map(|side| {
            let kp = upright_left_hand(palm_towards_camera);
            let kp = if side == Side::Right {
                kp.mirrored()
            } else {
                kp
            };
            let z_hand = kp.frame(side).unwrap().matrix().column(2).into_owned();
            angle_between(&z_hand, &Vector3::z()).to_degrees()
        })
    }

    #[test]
    fn palm_facing_the_camera_points_z_at_the_camera() {
        for deg in palm_angles_deg(true) {
            assert_relative_eq!(deg, 180.0, epsilon = 1e-6);
        }
    }

    #[test]
    fn back_of_the_hand_facing_the_camera_points_z_along_the_view() {
        for deg in palm_angles_deg(false) {
            assert_relative_eq!(deg, 0.0, epsilon = 1e-6);
        }
    }

    #[test]
    fn right_hand_x_points_towards_the_thumb() {
        // Right hand, palm to the camera: thumb on the viewer's right (+x), index root there too.
        let kp = upright_left_hand(true).mirrored();
        let r = kp.frame(Side::Right).unwrap();
        assert!(
            r.matrix()[(0, 0)] > 0.9,
            "x axis {:?}",
            r.matrix().column(0)
        );
        // And y towards the fingers (up in the image = −y).
        assert!(r.matrix()[(1, 1)] < -0.9);
    }

    #[test]
    fn degenerate_keypoints_are_an_error() {
        let w = Point3::new(0.0, 0.0, 1.0);
        let same = HandKeypoints {
            wrist: w,
            index_root: w,
            pinkie_root: w,
        };
        assert!(same.frame(Side::Left).is_err());
        let collinear = HandKeypoints {
            wrist: w,
            index_root: Point3::new(0.0, -0.1, 1.0),
            pinkie_root: Point3::new(0.0, -0.08, 1.0),
        };
        assert!(collinear.frame(Side::Left).is_err());
        // a point that is not a number gives no frame, where it would pass the spread checks
        for bad in [f64::NAN, f64::INFINITY] {
            let mut kp = HandKeypoints {
                wrist: w,
                index_root: Point3::new(-0.04, -0.1, 1.0),
                pinkie_root: Point3::new(0.04, -0.1, 1.0),
            };
            assert!(kp.frame(Side::Left).is_ok());
            kp.pinkie_root.z = bad;
            let e = kp.frame(Side::Right).unwrap_err();
            assert!(e.to_string().contains("not a finite number"), "{e}");
        }
    }

    proptest! {
        #[test]
        fn frame_is_a_proper_rotation(kp in arb_keypoints(), right in any::<bool>()) {
            let side = if right { Side::Right } else { Side::Left };
            let r = kp.frame(side).unwrap();
            let m = r.matrix();
            assert_relative_eq!(m.transpose() * m, Matrix3::identity(), epsilon = 1e-9);
            assert_relative_eq!(m.determinant(), 1.0, epsilon = 1e-9);
        }

        #[test]
        fn mirrored_keypoints_give_the_mirrored_frame(kp in arb_keypoints()) {
            let left = kp.frame(Side::Left).unwrap();
            let right = kp.mirrored().frame(Side::Right).unwrap();
            assert_relative_eq!(right, mirror_rotation(&left), epsilon = 1e-9);
        }

        #[test]
        fn mirroring_keypoints_twice_is_identity(kp in arb_keypoints()) {
            let back = kp.mirrored().mirrored();
            assert_relative_eq!(back.wrist, kp.wrist);
            assert_relative_eq!(back.index_root, kp.index_root);
            assert_relative_eq!(back.pinkie_root, kp.pinkie_root);
        }
    }
}
