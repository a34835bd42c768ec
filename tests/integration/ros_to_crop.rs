//! A ROS depth message all the way to a normalised, mirrored network input.

use estimator_core::{crop, CropBox, DepthWindow, PinholeCamera, CROP_LEN};
use nalgebra::{Point2, Point3};
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};

/// A 32FC1 image of a 6 cm square at `center` in front of a wall, with a NaN hole in it.
fn scene(camera: &PinholeCamera, center: Point3<f64>) -> Image {
    let mut data = Vec::new();
    for y in 0..camera.height {
        for x in 0..camera.width {
            let p = camera.unproject(&Point2::new(f64::from(x), f64::from(y)), center.z);
            let d = p - center;
            let z = if d.x.abs() < 0.03 && d.y.abs() < 0.03 {
                center.z as f32
            } else {
                3.0
            };
            let z = if d.x.abs() < 0.005 && d.y.abs() < 0.005 {
                f32::NAN
            } else {
                z
            };
            data.extend_from_slice(&z.to_le_bytes());
        }
    }
    Image {
        encoding: "32FC1".into(),
        width: camera.width,
        height: camera.height,
        step: camera.width * 4,
        data,
        ..Default::default()
    }
}

#[test]
fn a_ros_image_becomes_a_normalised_crop_with_the_hand_in_the_window() {
    let mut info = CameraInfo {
        width: 640,
        height: 480,
        ..Default::default()
    };
    info.K = [570.3422, 0.0, 319.5, 0.0, 570.3422, 239.5, 0.0, 0.0, 1.0];
    let camera = ros_bridge::camera_from_info(&info).unwrap();
    let hand = Point3::new(-0.3, 0.1, 1.2);
    let depth = ros_bridge::depth_from_image(&scene(&camera, hand)).unwrap();

    let pixel = camera.project(&hand).unwrap();
    let mut input = crop(
        &depth.view(),
        &CropBox::metric(&camera, pixel, 0.24, hand.z).unwrap(),
    );
    DepthWindow::THESIS_POSE.apply(&mut input, hand.z as f32);

    let in_window = input.iter().filter(|&&v| (v - 0.27).abs() < 1e-4).count() as f64;
    let expected = ((0.06f64 / 0.24).powi(2) - (0.01f64 / 0.24).powi(2)) * CROP_LEN as f64;
    assert!(
        (in_window - expected).abs() < 0.1 * expected,
        "{in_window} vs {expected}"
    );
    let background = DepthWindow::THESIS_POSE.background;
    assert!(
        input
            .iter()
            .all(|&v| (v - 0.27).abs() < 1e-4 || v.to_bits() == background.to_bits()),
        "only hand and background"
    );
}
