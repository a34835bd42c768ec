//! `sensor_msgs` ↔ `estimator_core`.

use crate::depth::{image_from_bytes, RosDepth};
use estimator_core::geometry::Distortion;
use estimator_core::{DepthImage, PinholeCamera};
use nalgebra::{Point3, UnitQuaternion};

use crate::msg::geometry_msgs::{Point, Quaternion};
use crate::msg::sensor_msgs::{CameraInfo, Image};

/// `geometry_msgs/Point` → point.
pub fn point(p: &Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

/// Point → `geometry_msgs/Point`.
pub fn point_msg(p: &Point3<f64>) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// `geometry_msgs/Quaternion` (x, y, z, w) → unit quaternion; the all-zero quaternion of an
/// uninitialised message becomes the identity.
pub fn unit_quaternion(q: &Quaternion) -> UnitQuaternion<f64> {
    let q = nalgebra::Quaternion::new(q.w, q.x, q.y, q.z);
    if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    }
}

/// Unit quaternion → `geometry_msgs/Quaternion` (x, y, z, w).
pub fn quaternion_msg(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// What can be wrong with a message.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("camera_info of frame {frame_id:?}: {source}")]
    CameraInfo {
        frame_id: String,
        source: estimator_core::Error,
    },
    #[error("depth image of frame {frame_id:?}: {source}")]
    Image {
        frame_id: String,
        source: crate::depth::ImageError,
    },
}

/// Intrinsics from `K` (rectified images: the depth stream of openni / openni2 drivers).
pub fn camera_from_info(info: &CameraInfo) -> Result<PinholeCamera, Error> {
    PinholeCamera::from_camera_info_k(&info.K, info.width, info.height).map_err(|source| {
        Error::CameraInfo {
            frame_id: info.header.frame_id.clone(),
            source,
        }
    })
}

/// The lens distortion of a camera_info (`plumb_bob`, `rational_polynomial`; zero coefficients
/// are none): the Azure Kinect driver's raw depth is distorted, the other drivers' is not.
pub fn distortion_from_info(info: &CameraInfo) -> Result<Distortion, Error> {
    Distortion::from_camera_info(&info.distortion_model, &info.D).map_err(|source| {
        Error::CameraInfo {
            frame_id: info.header.frame_id.clone(),
            source,
        }
    })
}

/// A `16UC1` / `32FC1` image as depth, read in place when its bytes allow (see
/// [`RosDepth`]), converted (honouring `step` and endianness) otherwise.
pub fn depth_of_image(image: &Image) -> Result<RosDepth<'_>, Error> {
    RosDepth::from_bytes(
        &image.encoding,
        image.width,
        image.height,
        image.step as usize,
        image.is_bigendian != 0,
        &image.data,
    )
    .map_err(|source| Error::Image {
        frame_id: image.header.frame_id.clone(),
        source,
    })
}

/// A `16UC1` / `32FC1` image as an owned depth image (one copy, honouring `step` and endianness).
pub fn depth_from_image(image: &Image) -> Result<DepthImage, Error> {
    image_from_bytes(
        &image.encoding,
        image.width,
        image.height,
        image.step as usize,
        image.is_bigendian != 0,
        &image.data,
    )
    .map_err(|source| Error::Image {
        frame_id: image.header.frame_id.clone(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_msg(encoding: &str, width: u32, height: u32, step: u32, data: Vec<u8>) -> Image {
        let mut image = Image {
            encoding: encoding.into(),
            width,
            height,
            step,
            data,
            ..Default::default()
        };
        image.header.frame_id = "camera_depth_optical_frame".into();
        image
    }

    #[test]
    fn camera_info_k_gives_the_intrinsics() {
        let mut info = CameraInfo {
            width: 640,
            height: 480,
            ..Default::default()
        };
        info.K = [570.3, 0.0, 319.5, 0.0, 570.3, 239.5, 0.0, 0.0, 1.0];
        let cam = camera_from_info(&info).unwrap();
        assert_eq!(
            (cam.fx, cam.cx, cam.cy, cam.width),
            (570.3, 319.5, 239.5, 640)
        );
    }

    #[test]
    fn an_uncalibrated_camera_info_is_an_error_naming_the_frame() {
        let mut info = CameraInfo {
            width: 640,
            height: 480,
            ..Default::default()
        };
        info.header.frame_id = "cam".into();
        let err = camera_from_info(&info).unwrap_err();
        assert!(err.to_string().contains("\"cam\""), "{err}");
    }

    #[test]
    fn sixteen_bit_images_convert() {
        let data = [1000u16, 0, 2000, 3500]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let depth = depth_from_image(&depth_msg("16UC1", 2, 2, 4, data)).unwrap();
        assert_eq!(depth.view().depth_m(1, 1), Some(3.5));
        assert_eq!(depth.view().depth_m(1, 0), None);
    }

    #[test]
    fn colour_images_are_an_error_naming_the_encoding() {
        let err = depth_from_image(&depth_msg("rgb8", 1, 1, 3, vec![0, 0, 0])).unwrap_err();
        assert!(err.to_string().contains("rgb8"), "{err}");
    }
}
