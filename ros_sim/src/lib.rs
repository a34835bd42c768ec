//! # ros_sim
//!
//! What a Kinect + openni driver + openni_tracker would publish for a simulated world: the
//! messages of one frame, shared by the simulator node (`hand_orientation_sim`) and the bag
//! writer (`hand_orientation sim-bag`). The estimator's node does not link it.
//!
//! ```text
//!  camera_link ─(0, −0.02, 0)─► camera_depth_frame ─(rpy −π/2, 0, −π/2)─► camera_depth_optical_frame
//!                                  └─identity─► openni_depth_frame ─► left_hand_1, right_hand_1, …
//! ```
//! The static values are rgbd_launch's (`kinect_frames.launch`). openni_tracker publishes its
//! joints under `openni_depth_frame` (x forward, y left, z up) with a constant rotation
//! (`setEulerZYX(π/2, 0, π/2)` applied to NiTE's identity hand orientation: hand z forward, y up)
//! and `now()` stamps.

use estimator_core::geometry::Distortion;
use estimator_core::PinholeCamera;
use hand_synth::{HandModel, SensorProfile, SimHand, SimWorld};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use ros_bridge::msg::geometry_msgs::TransformStamped;
use ros_bridge::msg::hand_orientation_msgs::{HandOrientation, HandOrientationArray};
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image, RegionOfInterest};
use ros_bridge::msg::std_msgs::Header;
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::tf::{ros_time, transform_msg, Nanos};
use ros_bridge::{point_msg, quaternion_msg};

pub const CAMERA_LINK: &str = "camera_link";
pub const DEPTH_FRAME: &str = "camera_depth_frame";
pub const OPTICAL_FRAME: &str = "camera_depth_optical_frame";
pub const TRACKER_FRAME: &str = "openni_depth_frame";

/// Topics, as the openni driver and our simulator name them (relative to the namespace).
pub const IMAGE_TOPIC: &str = "camera/depth/image_raw";
pub const INFO_TOPIC: &str = "camera/depth/camera_info";
pub const TRUTH_TOPIC: &str = "hand_orientation_sim/ground_truth";

/// How a camera's ROS driver publishes its depth: topics (relative to the namespace), the
/// image's frame id and the distortion its camera_info reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Driver {
    /// The ROS package whose conventions these are.
    pub package: &'static str,
    pub image_topic: &'static str,
    pub info_topic: &'static str,
    pub optical_frame: &'static str,
    /// `(distortion_model, D)`; `None`: a rectified image (plumb_bob, zero coefficients).
    pub distortion: Option<(&'static str, [f64; 8])>,
}

/// A strongly distorting lens of the form the Azure Kinect driver reports for its raw depth
/// (rational_polynomial, `[k1, k2, p1, p2, k3, k4, k5, k6]`); not a measured unit's values.
pub const AZURE_LIKE_DISTORTION: [f64; 8] =
    [0.54, -0.06, 0.0001, -0.0001, -0.003, 0.88, 0.08, -0.02];

/// The driver a profile's camera is used with, by its defaults.
pub fn driver(profile: SensorProfile) -> Driver {
    let openni = Driver {
        package: "openni2_camera",
        image_topic: IMAGE_TOPIC,
        info_topic: INFO_TOPIC,
        optical_frame: OPTICAL_FRAME,
        distortion: None,
    };
    match profile {
        SensorProfile::Kinect => openni,
        SensorProfile::Astra => Driver {
            package: "ros_astra_camera",
            ..openni
        },
        SensorProfile::D415 | SensorProfile::D435 | SensorProfile::D455 | SensorProfile::Sr305 => {
            Driver {
                package: "realsense2_camera",
                image_topic: "camera/depth/image_rect_raw",
                ..openni
            }
        }
        SensorProfile::AzureNfov | SensorProfile::AzureWfov => Driver {
            package: "azure_kinect_ros_driver",
            image_topic: "depth/image_raw",
            info_topic: "depth/camera_info",
            optical_frame: "depth_camera_link",
            distortion: Some(("rational_polynomial", AZURE_LIKE_DISTORTION)),
        },
        SensorProfile::KinectV2 => Driver {
            package: "iai_kinect2",
            image_topic: "kinect2/sd/image_depth",
            info_topic: "kinect2/sd/camera_info",
            optical_frame: "kinect2_ir_optical_frame",
            distortion: None,
        },
    }
}

/// What a distorting lens makes of a pinhole image: each distorted pixel reads the pinhole
/// pixel its ray hits (nearest neighbour), `0` where none. The map from distorted to pinhole
/// pixels is made once per camera and lens (inverting the lens per pixel costs about 200 ms for
/// an Azure Kinect frame; reading the map, a millisecond).
pub fn distort_image(millimetres: &[u16], camera: &PinholeCamera, d: &Distortion) -> Vec<u16> {
    let map = distort_map(camera, d);
    map.iter()
        .map(|&i| millimetres.get(i as usize).copied().unwrap_or(0))
        .collect()
}

/// For each distorted pixel the pinhole pixel it reads (`u32::MAX`: none), kept for the last
/// camera and lens asked for.
fn distort_map(camera: &PinholeCamera, d: &Distortion) -> std::sync::Arc<Vec<u32>> {
    use std::sync::{Arc, Mutex, OnceLock};
    type Cached = Option<(PinholeCamera, Distortion, Arc<Vec<u32>>)>;
    static LAST: OnceLock<Mutex<Cached>> = OnceLock::new();
    let mut last = LAST
        .get_or_init(|| Mutex::new(None))
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((c, l, map)) = last.as_ref() {
        if c == camera && l == d {
            return Arc::clone(map);
        }
    }
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut map = vec![u32::MAX; w * h];
    for v in 0..h {
        for u in 0..w {
            let (xd, yd) = (
                (u as f64 - camera.cx) / camera.fx,
                (v as f64 - camera.cy) / camera.fy,
            );
            if let Some((x, y)) = d.undistort(xd, yd) {
                let (up, vp) = (
                    (camera.fx * x + camera.cx).round(),
                    (camera.fy * y + camera.cy).round(),
                );
                if up >= 0.0 && vp >= 0.0 && up < w as f64 && vp < h as f64 {
                    map[v * w + u] = (vp as usize * w + up as usize) as u32;
                }
            }
        }
    }
    let map = Arc::new(map);
    *last = Some((*camera, *d, Arc::clone(&map)));
    map
}

/// `camera_depth_frame` from `camera_depth_optical_frame`.
pub fn depth_from_optical() -> UnitQuaternion<f64> {
    // static_transform_publisher yaw −π/2, pitch 0, roll −π/2
    UnitQuaternion::from_euler_angles(
        -std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
    )
}

/// The constant rotation openni_tracker gives every hand frame.
pub fn tracker_hand_rotation() -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(
        std::f64::consts::FRAC_PI_2,
        0.0,
        std::f64::consts::FRAC_PI_2,
    )
}

fn stamped(parent: &str, child: &str, stamp: Nanos, iso: &Isometry3<f64>) -> TransformStamped {
    TransformStamped {
        header: Header {
            seq: 0,
            stamp: ros_time(stamp),
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        transform: transform_msg(iso),
    }
}

/// The static camera and tracker frames (for `/tf_static`).
pub fn static_transforms(stamp: Nanos, driver: &Driver) -> TFMessage {
    TFMessage {
        transforms: vec![
            stamped(
                CAMERA_LINK,
                DEPTH_FRAME,
                stamp,
                &Isometry3::from_parts(
                    Translation3::new(0.0, -0.02, 0.0),
                    UnitQuaternion::identity(),
                ),
            ),
            stamped(
                DEPTH_FRAME,
                driver.optical_frame,
                stamp,
                &Isometry3::from_parts(Translation3::identity(), depth_from_optical()),
            ),
            stamped(DEPTH_FRAME, TRACKER_FRAME, stamp, &Isometry3::identity()),
        ],
    }
}

/// `sensor_msgs/CameraInfo` of a distortion-free pinhole camera.
pub fn camera_info(camera: &PinholeCamera, header: Header) -> CameraInfo {
    CameraInfo {
        header,
        height: camera.height,
        width: camera.width,
        distortion_model: "plumb_bob".into(),
        D: vec![0.0; 5],
        K: [
            camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0,
        ],
        R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P: [
            camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

/// A 16UC1 image (millimetres, 0 = no reading), little-endian.
pub fn depth_image_16uc1(millimetres: &[u16], width: u32, height: u32, header: Header) -> Image {
    Image {
        header,
        height,
        width,
        encoding: "16UC1".into(),
        is_bigendian: 0,
        step: width * 2,
        data: millimetres.iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

/// One simulated frame, as ROS messages.
#[derive(Debug)]
pub struct SimFrame {
    pub image: Image,
    pub info: CameraInfo,
    /// The tracker's hand frames (and, if asked for, `<frame>_truth` frames).
    pub tracker: TFMessage,
    pub truth: HandOrientationArray,
    pub hands: Vec<SimHand>,
}

/// How the simulator stamps what it publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimTiming {
    /// Image stamp (capture time).
    pub image_stamp: Nanos,
    /// Tracker tf stamp: openni_tracker stamps `now()` when it publishes, after the capture.
    pub tracker_stamp: Nanos,
}

/// The tracker's frame name of a simulated hand.
pub fn tracker_frame_name(hand: &SimHand) -> String {
    format!("{}_hand_{}", hand.label.side.as_str(), hand.user)
}

/// A tracker frame's name with left and right exchanged (`left_hand_1` → `right_hand_1`), as
/// a tracker that names sides from the camera's view would publish it.
pub fn other_side_name(name: &str) -> String {
    if let Some(rest) = name.strip_prefix("left") {
        format!("right{rest}")
    } else if let Some(rest) = name.strip_prefix("right") {
        format!("left{rest}")
    } else {
        name.to_string()
    }
}

/// Renders `world` at `t` and wraps it as the driver and the tracker would.
pub fn sim_frame(
    world: &SimWorld,
    model: &HandModel,
    t: f64,
    frame: u64,
    timing: SimTiming,
    truth_frames: bool,
    driver: &Driver,
) -> SimFrame {
    let camera = world.config.camera;
    let (depth, hands) = world.frame(t, frame, model);
    let header = Header {
        seq: frame as u32,
        stamp: ros_time(timing.image_stamp),
        frame_id: driver.optical_frame.into(),
    };
    let mut millimetres = depth.to_millimetres();
    let mut info = camera_info(&camera, header.clone());
    if let Some((model_name, d)) = driver.distortion {
        let lens = Distortion::from_camera_info(model_name, &d)
            .unwrap_or_else(|_| unreachable!("the drivers' coefficients are valid"));
        millimetres = distort_image(&millimetres, &camera, &lens);
        info.distortion_model = model_name.into();
        info.D = d.to_vec();
    }
    let image = depth_image_16uc1(&millimetres, camera.width, camera.height, header.clone());
    let depth_from_optical = depth_from_optical();
    let mut transforms = Vec::new();
    let mut truth = Vec::new();
    for h in &hands {
        let name = tracker_frame_name(h);
        // openni_depth_frame coincides with camera_depth_frame (x forward, y left, z up)
        let p = depth_from_optical * h.label.tracker_guess;
        transforms.push(stamped(
            TRACKER_FRAME,
            &name,
            timing.tracker_stamp,
            &Isometry3::from_parts(Translation3::from(p.coords), tracker_hand_rotation()),
        ));
        let q = UnitQuaternion::from_rotation_matrix(&h.label.camera_from_hand);
        if truth_frames {
            transforms.push(stamped(
                driver.optical_frame,
                &format!("{name}_truth"),
                timing.image_stamp,
                &Isometry3::from_parts(Translation3::from(h.label.center.coords), q),
            ));
        }
        let k = &h.label.keypoints;
        let px = camera
            .project(&h.label.center)
            .unwrap_or_else(|_| nalgebra::Point2::new(f64::NAN, f64::NAN));
        truth.push(HandOrientation {
            side: h.label.side.as_str().into(),
            user_id: h.user,
            tracker_frame: name.clone(),
            frame: format!("{name}_orientation"),
            tracker_position: point_msg(&h.label.tracker_guess),
            center: point_msg(&h.label.center),
            center_u: px.x,
            center_v: px.y,
            orientation: quaternion_msg(&q),
            head: "truth".into(),
            keypoints: vec![
                point_msg(&k.wrist),
                point_msg(&k.index_root),
                point_msg(&k.pinkie_root),
            ],
            joints: h.label.joints.iter().map(point_msg).collect(),
            joint_spread: vec![0.0; h.label.joints.len()],
            heads: Vec::new(),
            disagreement_deg: 0.0,
            confidence: 1.0,
        });
    }
    let truth = HandOrientationArray {
        header,
        hands: truth,
        latency_ms: 0.0,
    };
    SimFrame {
        image,
        info,
        tracker: TFMessage { transforms },
        truth,
        hands,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hand_synth::SimConfig;
    use nalgebra::{Point3, Vector3};
    use ros_bridge::tf::TfBuffer;

    #[test]
    fn the_distortion_map_is_the_lens_pixel_by_pixel_and_follows_a_new_lens() {
        let camera = PinholeCamera::new(120.0, 110.0, 40.0, 30.0, 80, 60).unwrap();
        let pinhole: Vec<u16> = (0..80 * 60).map(|i| 500 + i as u16).collect();
        for k1 in [0.5, -0.2, 0.5] {
            let lens = Distortion::from_camera_info(
                "rational_polynomial",
                &[k1, -0.05, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0],
            )
            .unwrap();
            let got = distort_image(&pinhole, &camera, &lens);
            for (i, &mm) in got.iter().enumerate() {
                let (u, v) = ((i % 80) as f64, (i / 80) as f64);
                let want = lens
                    .undistort((u - 40.0) / 120.0, (v - 30.0) / 110.0)
                    .map(|(x, y)| ((120.0 * x + 40.0).round(), (110.0 * y + 30.0).round()))
                    .filter(|&(x, y)| (0.0..80.0).contains(&x) && (0.0..60.0).contains(&y))
                    .map_or(0, |(x, y)| pinhole[y as usize * 80 + x as usize]);
                assert_eq!(mm, want, "k1 {k1}, pixel {i}");
            }
        }
    }

    #[test]
    fn the_tracker_frames_come_back_to_the_guess_in_the_optical_frame() {
        let model = HandModel::embedded().unwrap();
        let world = SimWorld::new(1, SimConfig::default());
        let timing = SimTiming {
            image_stamp: 10_000_000_000,
            tracker_stamp: 10_020_000_000,
        };
        let f = sim_frame(
            &world,
            &model,
            0.5,
            15,
            timing,
            true,
            &driver(SensorProfile::Kinect),
        );
        let mut tf = TfBuffer::default();
        tf.insert_all(&static_transforms(0, &driver(SensorProfile::Kinect)), true);
        tf.insert_all(&f.tracker, false);
        for h in &f.hands {
            let name = tracker_frame_name(h);
            let optical_from_hand = tf
                .lookup(OPTICAL_FRAME, &name, timing.image_stamp, 0.05)
                .unwrap();
            let p = optical_from_hand * Point3::origin();
            assert!((p - h.label.tracker_guess).norm() < 1e-9);
            // openni_tracker's constant hand axes are NiTE's: z forward, y up (x to the left)
            let z_in_optical = optical_from_hand.rotation * Vector3::z();
            let y_in_optical = optical_from_hand.rotation * Vector3::y();
            assert!(
                (z_in_optical - Vector3::z()).norm() < 1e-9,
                "{z_in_optical}"
            );
            assert!(
                (y_in_optical + Vector3::y()).norm() < 1e-9,
                "{y_in_optical}"
            );
        }
        assert_eq!(f.image.data.len(), 640 * 480 * 2);
        assert_eq!(f.truth.hands.len(), 4);
        assert_eq!(
            ros_bridge::camera_from_info(&f.info).unwrap(),
            world.config.camera
        );
    }
}
