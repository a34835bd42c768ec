//! The rviz markers of a frame's hands.

use estimator_core::Side;

use super::FrameProcessor;
use crate::msg::geometry_msgs::{Point, Quaternion};
use crate::msg::hand_orientation_msgs::HandOrientation;
use crate::msg::std_msgs::{ColorRGBA, Header};
use crate::msg::visualization_msgs::{Marker, MarkerArray};
use crate::{point, point_msg, unit_quaternion};

impl FrameProcessor {
    /// Axes arrows (x red, y green, z blue, 10 cm) per hand, the keypoints as spheres and the
    /// dense head's skeleton as lines.
    pub(super) fn markers(&self, header: &Header, hands: &[HandOrientation]) -> MarkerArray {
        let colours = [(1.0, 0.15, 0.15), (0.15, 0.9, 0.15), (0.25, 0.35, 1.0)];
        let lifetime = rosrust::Duration::from_nanos((self.config.marker_lifetime_s * 1e9) as i64);
        let mut markers = Vec::new();
        for h in hands {
            let q = unit_quaternion(&h.orientation);
            let c = point(&h.center);
            let id_base =
                i32::from(h.user_id) * 20 + if h.side == Side::Left.as_str() { 0 } else { 10 };
            for (k, (r, g, b)) in colours.iter().enumerate() {
                let axis = q * nalgebra::Vector3::ith(k, 1.0);
                markers.push(Marker {
                    header: header.clone(),
                    ns: "hand_axes".into(),
                    id: id_base + k as i32,
                    type_: i32::from(Marker::ARROW),
                    action: i32::from(Marker::ADD),
                    points: vec![point_msg(&c), point_msg(&(c + axis * 0.1))],
                    scale: crate::msg::geometry_msgs::Vector3 {
                        x: 0.01,
                        y: 0.02,
                        z: 0.0,
                    },
                    color: ColorRGBA {
                        r: *r,
                        g: *g,
                        b: *b,
                        a: 1.0,
                    },
                    lifetime,
                    pose: identity_pose(),
                    ..Default::default()
                });
            }
            if !h.keypoints.is_empty() {
                markers.push(Marker {
                    header: header.clone(),
                    ns: "hand_keypoints".into(),
                    id: id_base,
                    type_: i32::from(Marker::SPHERE_LIST),
                    action: i32::from(Marker::ADD),
                    points: h.keypoints.clone(),
                    scale: crate::msg::geometry_msgs::Vector3 {
                        x: 0.015,
                        y: 0.015,
                        z: 0.015,
                    },
                    color: ColorRGBA {
                        r: 1.0,
                        g: 1.0,
                        b: 1.0,
                        a: 1.0,
                    },
                    lifetime,
                    pose: identity_pose(),
                    ..Default::default()
                });
            }
            if !h.joints.is_empty() {
                let bones = estimator_core::JOINT_PARENTS
                    .iter()
                    .enumerate()
                    .filter_map(|(j, parent)| Some((h.joints.get(j)?, h.joints.get((*parent)?)?)))
                    .flat_map(|(a, b)| [a.clone(), b.clone()])
                    .collect();
                markers.push(Marker {
                    header: header.clone(),
                    ns: "hand_skeleton".into(),
                    id: id_base,
                    type_: i32::from(Marker::LINE_LIST),
                    action: i32::from(Marker::ADD),
                    points: bones,
                    scale: crate::msg::geometry_msgs::Vector3 {
                        x: 0.006,
                        y: 0.0,
                        z: 0.0,
                    },
                    color: ColorRGBA {
                        r: 1.0,
                        g: 0.8,
                        b: 0.2,
                        a: 1.0,
                    },
                    lifetime,
                    pose: identity_pose(),
                    ..Default::default()
                });
            }
        }
        MarkerArray { markers }
    }
}

fn identity_pose() -> crate::msg::geometry_msgs::Pose {
    crate::msg::geometry_msgs::Pose {
        position: Point::default(),
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
    }
}
