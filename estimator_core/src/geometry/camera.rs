//! Pinhole camera of a ROS `sensor_msgs/CameraInfo` (rectified depth: no distortion).
//!
//! ```text
//!        z (forward, optical axis)
//!       ↗
//!  ────●────→ x (right)        u = fx·x/z + cx      (thesis eq. 4.2)
//!      │                       v = fy·y/z + cy
//!      ↓ y (down)
//! ```

use nalgebra::{Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Points closer than this to the image plane cannot be projected.
pub const MIN_DEPTH_M: f64 = 1e-3;

/// The longest focal length accepted, per pixel of the image's longer side (a field of view of
/// about 0.6°; depth cameras have 0.8–1.2).
pub const MAX_FOCAL_PER_PIXEL: f64 = 100.0;
/// The shortest, per pixel of the longer side (a field of view of about 170°).
pub const MIN_FOCAL_PER_PIXEL: f64 = 0.05;

/// Intrinsics of a pinhole camera in the ROS optical frame (x right, y down, z forward).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PinholeCamera {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl PinholeCamera {
    /// Checked constructor: focal lengths positive and finite, image non-empty.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Result<Self> {
        let bad = |reason: String| Err(Error::BadIntrinsics { reason });
        if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
            return bad(format!(
                "focal lengths fx={fx}, fy={fy} must be positive and finite"
            ));
        }
        if !(cx.is_finite() && cy.is_finite()) {
            return bad(format!("principal point ({cx}, {cy}) must be finite"));
        }
        if width == 0 || height == 0 {
            return bad(format!("image size {width}×{height} must be non-zero"));
        }
        // A lens this long sees less than a degree across the image: no depth camera has one,
        // and the metric boxes it asks for would be far larger than the image.
        let longest = f64::from(width.max(height));
        if fx > MAX_FOCAL_PER_PIXEL * longest || fy > MAX_FOCAL_PER_PIXEL * longest {
            return bad(format!(
                "focal lengths fx={fx}, fy={fy} exceed {MAX_FOCAL_PER_PIXEL}× the image's {longest} px (a field of view under a degree)"
            ));
        }
        if fx < MIN_FOCAL_PER_PIXEL * longest || fy < MIN_FOCAL_PER_PIXEL * longest {
            return bad(format!(
                "focal lengths fx={fx}, fy={fy} are under {MIN_FOCAL_PER_PIXEL}× the image's {longest} px (a field of view near 180°)"
            ));
        }
        if cx.abs() > longest * 2.0 || cy.abs() > longest * 2.0 {
            return bad(format!(
                "principal point ({cx}, {cy}) lies far outside the {width}×{height} image"
            ));
        }
        Ok(Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        })
    }

    /// From the row-major 3×3 `K` of a `sensor_msgs/CameraInfo` (`K[0]=fx, K[2]=cx, K[4]=fy, K[5]=cy`).
    pub fn from_camera_info_k(k: &[f64; 9], width: u32, height: u32) -> Result<Self> {
        Self::new(k[0], k[4], k[2], k[5], width, height)
    }

    /// The Asus Xtion / Kinect v1 VGA depth camera as openni_launch reports it by default.
    pub fn xtion_vga() -> Self {
        Self {
            fx: 570.3422,
            fy: 570.3422,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
        }
    }

    /// Mean focal length, for sizes in pixels of metric lengths (`side_px = f·side_m/z`).
    pub fn focal_px(&self) -> f64 {
        0.5 * (self.fx + self.fy)
    }

    /// Thesis eq. 4.2: camera-frame point → pixel. Points at or behind the camera are an error.
    pub fn project(&self, p_in_camera: &Point3<f64>) -> Result<Point2<f64>> {
        let (x, y, z) = (p_in_camera.x, p_in_camera.y, p_in_camera.z);
        let in_front = z.is_finite() && z > MIN_DEPTH_M;
        if !in_front || !x.is_finite() || !y.is_finite() {
            return Err(Error::BehindCamera {
                x,
                y,
                z,
                min_z_m: MIN_DEPTH_M,
            });
        }
        Ok(Point2::new(
            self.fx * x / z + self.cx,
            self.fy * y / z + self.cy,
        ))
    }

    /// Pixel and depth along the optical axis (not along the ray) → camera-frame point.
    pub fn unproject(&self, pixel: &Point2<f64>, depth_m: f64) -> Point3<f64> {
        Point3::new(
            (pixel.x - self.cx) * depth_m / self.fx,
            (pixel.y - self.cy) * depth_m / self.fy,
            depth_m,
        )
    }

    /// Unit vector of the ray through a pixel.
    pub fn ray(&self, pixel: &Point2<f64>) -> Vector3<f64> {
        self.unproject(pixel, 1.0).coords.normalize()
    }

    /// Whether a pixel position lies on the image (pixel centres at integer coordinates).
    pub fn contains(&self, pixel: &Point2<f64>) -> bool {
        pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x < f64::from(self.width) - 0.5
            && pixel.y < f64::from(self.height) - 0.5
    }

    /// The centre of the image's pixel nearest to `pixel` (`pixel` itself inside the image).
    pub fn nearest_inside(&self, pixel: &Point2<f64>) -> Point2<f64> {
        Point2::new(
            pixel.x.clamp(0.0, f64::from(self.width) - 1.0),
            pixel.y.clamp(0.0, f64::from(self.height) - 1.0),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn principal_point_projects_from_the_optical_axis() {
        let cam = PinholeCamera::xtion_vga();
        let px = cam.project(&Point3::new(0.0, 0.0, 2.0)).unwrap();
        assert_relative_eq!(px, Point2::new(319.5, 239.5));
    }

    #[test]
    fn points_at_or_behind_the_camera_are_an_error() {
        let cam = PinholeCamera::xtion_vga();
        for z in [0.0, -1.0, f64::NAN] {
            let err = cam.project(&Point3::new(0.1, 0.2, z)).unwrap_err();
            assert!(matches!(err, Error::BehindCamera { .. }), "{err}");
        }
    }

    #[test]
    fn bad_intrinsics_are_rejected() {
        assert!(PinholeCamera::new(0.0, 570.0, 319.5, 239.5, 640, 480).is_err());
        assert!(PinholeCamera::new(570.0, f64::NAN, 319.5, 239.5, 640, 480).is_err());
        assert!(PinholeCamera::new(570.0, 570.0, 319.5, 239.5, 0, 480).is_err());
        // focal lengths far beyond any depth camera's, both ways, and a principal point far off
        for (fx, fy) in [
            (1e7, 570.0),
            (570.0, 1e5),
            (65_000.0, 65_000.0),
            (1e-3, 570.0),
            (570.0, 30.0),
        ] {
            let err = PinholeCamera::new(fx, fy, 319.5, 239.5, 640, 480).unwrap_err();
            assert!(
                matches!(err, Error::BadIntrinsics { .. })
                    && err.to_string().contains("field of view"),
                "{fx} {fy}: {err}"
            );
        }
        assert!(PinholeCamera::new(570.0, 570.0, 1e6, 239.5, 640, 480).is_err());
        assert!(
            PinholeCamera::new(63_000.0, 40.0, 319.5, 239.5, 640, 480).is_ok(),
            "the bounds themselves are accepted"
        );
        let k = [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0];
        let cam = PinholeCamera::from_camera_info_k(&k, 640, 480).unwrap();
        assert_relative_eq!(cam.fx, 525.0);
        assert_relative_eq!(cam.cy, 239.5);
    }

    proptest! {
        #[test]
        fn project_after_unproject_is_identity(u in -100.0..740.0f64, v in -100.0..580.0f64,
                                               z in 0.3..8.0f64) {
            let cam = PinholeCamera::xtion_vga();
            let pixel = Point2::new(u, v);
            let back = cam.project(&cam.unproject(&pixel, z)).unwrap();
            assert_relative_eq!(back, pixel, epsilon = 1e-9);
        }

        #[test]
        fn unproject_after_project_is_identity(x in -3.0..3.0f64, y in -3.0..3.0f64,
                                               z in 0.3..8.0f64) {
            let cam = PinholeCamera::xtion_vga();
            let p = Point3::new(x, y, z);
            let back = cam.unproject(&cam.project(&p).unwrap(), z);
            assert_relative_eq!(back, p, epsilon = 1e-9);
        }

        #[test]
        fn the_ray_through_a_projection_points_at_the_point(x in -3.0..3.0f64, y in -3.0..3.0f64,
                                                            z in 0.3..8.0f64) {
            let cam = PinholeCamera::xtion_vga();
            let p = Point3::new(x, y, z);
            let ray = cam.ray(&cam.project(&p).unwrap());
            assert_relative_eq!(ray, p.coords.normalize(), epsilon = 1e-9);
        }
    }
}
