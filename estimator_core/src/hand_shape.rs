//! The hand mesh ([`hand_mesh`]) posed, mirrored for a right hand, scaled and placed in the
//! camera frame with a given hand frame: how the simulator places its hands and how the depth
//! check ([`crate::check`]) places each hypothesis it renders.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::geometry::{mirror_point, HandKeypoints, Side};
use hand_mesh::{HandModel, JointAngles, Mesh, PosedHand};

impl From<&crate::PinholeCamera> for hand_mesh::Intrinsics {
    fn from(c: &crate::PinholeCamera) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
        }
    }
}

impl From<crate::PinholeCamera> for hand_mesh::Intrinsics {
    fn from(c: crate::PinholeCamera) -> Self {
        Self::from(&c)
    }
}

/// Wrist, index root and pinkie root of `posed` (the product's keypoints: points inside the
/// hand, docs/method.md), from its skeleton.
pub fn keypoints(posed: &PosedHand, model: &HandModel) -> HandKeypoints {
    let at = |name: &str| posed.joint(model, name).unwrap_or_else(Point3::origin);
    HandKeypoints {
        wrist: at("wrist"),
        index_root: at("index-finger-phalanx-proximal"),
        pinkie_root: at("pinky-finger-phalanx-proximal"),
    }
}

/// Every joint of the unarticulated hand, scale 1, in its own (left) hand frame: the
/// canonical hand the dense pose network's palm is aligned with.
pub fn canonical_joints(model: &HandModel) -> Vec<Point3<f64>> {
    let flat = JointAngles::default();
    let origin = Point3::origin();
    PlacedHand::new(model, &flat, Side::Left, 1.0, origin, Rotation3::identity()).joints
}

/// A skinned hand posed and placed in the camera frame, with its exact labels.
#[derive(Debug, Clone)]
pub struct PlacedHand {
    pub mesh: Mesh,
    pub keypoints: HandKeypoints,
    pub center: Point3<f64>,
    /// The hand frame of the placed keypoints (equal to the requested rotation up to rounding).
    pub camera_from_hand: Rotation3<f64>,
    /// Every joint, in [`crate::JOINT_NAMES`] order.
    pub joints: Vec<Point3<f64>>,
}

impl PlacedHand {
    /// Poses `model` with `angles`, mirrors it for a right hand, scales it and puts its centre
    /// at `center` with the hand frame turned to `camera_from_hand`.
    pub fn new(
        model: &HandModel,
        angles: &JointAngles,
        side: Side,
        scale: f64,
        center: Point3<f64>,
        camera_from_hand: Rotation3<f64>,
    ) -> Self {
        let posed = model.pose(angles);
        let mirror = |p: &Point3<f64>| {
            if side == Side::Right {
                mirror_point(p)
            } else {
                *p
            }
        };
        let model_keypoints = keypoints(&posed, model).map(mirror);
        let model_center = mirror(&posed.center(model));
        let model_from_hand = model_keypoints
            .frame(side)
            .unwrap_or_else(|_| Rotation3::identity());
        let rotation = camera_from_hand * model_from_hand.inverse();
        let camera_from_model = Isometry3::from_parts(
            Translation3::from(center.coords - rotation * model_center.coords * scale),
            UnitQuaternion::from_rotation_matrix(&rotation),
        );
        let place = |p: &Point3<f64>| camera_from_model * Point3::from(p.coords * scale);
        let keypoints = model_keypoints.map(place);
        let mut mesh = Mesh {
            vertices: posed.vertices.iter().map(|v| place(&mirror(v))).collect(),
            triangles: model.triangles().to_vec(),
        };
        if side == Side::Right {
            // a mirror turns the winding inside out; keep normals pointing out of the skin
            mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        let camera_from_hand = keypoints.frame(side).unwrap_or(camera_from_hand);
        let joints = model
            .joints_in_order(&posed)
            .iter()
            .map(|p| place(&mirror(p)))
            .collect();
        Self {
            mesh,
            keypoints,
            center,
            camera_from_hand,
            joints,
        }
    }

    /// Moves the hand by `v`.
    pub fn translate(&mut self, v: &Vector3<f64>) {
        self.mesh.vertices.iter_mut().for_each(|p| *p += v);
        self.keypoints = self.keypoints.map(|p| p + v);
        self.joints.iter_mut().for_each(|p| *p += v);
        self.center += v;
    }
}
