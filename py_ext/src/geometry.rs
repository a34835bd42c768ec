//! The geometry the Python module offers beside the estimator: projection, the hand frame of
//! three keypoints, the thesis's error measures; and the conversions the rest of the module
//! shares (intrinsics, sides, rotations as rows and quaternions).

use estimator_core::metrics::{geodesic_angle_rad, localization_error_px, orientation_error_rad};
use estimator_core::{HandKeypoints, PinholeCamera, Side};
use nalgebra::{Matrix3, Point2, Point3, Rotation3, UnitQuaternion};
use pyo3::prelude::*;

use crate::errors::Failure;

/// Intrinsics as the Python layer passes them: (fx, fy, cx, cy, width, height).
pub(crate) type Intrinsics = (f64, f64, f64, f64, u32, u32);

pub(crate) fn camera(k: Intrinsics) -> Result<PinholeCamera, Failure> {
    Ok(PinholeCamera::new(k.0, k.1, k.2, k.3, k.4, k.5)?)
}

pub(crate) fn side(name: &str) -> Result<Side, Failure> {
    name.parse().map_err(Failure::Input)
}

pub(crate) fn xyzw(r: &Rotation3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(r);
    [q.i, q.j, q.k, q.w]
}

pub(crate) fn rows(r: &Rotation3<f64>) -> [[f64; 3]; 3] {
    let m = r.matrix();
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

pub(crate) fn rotation_from_rows(m: [[f64; 3]; 3]) -> Result<Rotation3<f64>, Failure> {
    let m = Matrix3::from_fn(|i, j| m[i][j]);
    let orthonormal = (m.transpose() * m - Matrix3::identity()).norm() < 1e-4
        && (m.determinant() - 1.0).abs() < 1e-4;
    if !orthonormal {
        return Err(Failure::Input(
            "not a rotation matrix (orthonormal, determinant 1)".into(),
        ));
    }
    Ok(Rotation3::from_matrix_unchecked(m))
}

/// Pixel (u, v) of a camera-frame point (thesis eq. 4.2); InputError at or behind the camera.
#[pyfunction]
#[pyo3(signature = (point, *, fx, fy, cx, cy, width = 640, height = 480))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn project(
    point: [f64; 3],
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
) -> Result<(f64, f64), Failure> {
    let px = camera((fx, fy, cx, cy, width, height))?.project(&Point3::from(point))?;
    Ok((px.x, px.y))
}

/// Camera-frame point of pixel (u, v) at depth z (metres along the optical axis).
#[pyfunction]
#[pyo3(signature = (pixel, depth_m, *, fx, fy, cx, cy, width = 640, height = 480))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn unproject(
    pixel: (f64, f64),
    depth_m: f64,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
) -> Result<(f64, f64, f64), Failure> {
    let p =
        camera((fx, fy, cx, cy, width, height))?.unproject(&Point2::new(pixel.0, pixel.1), depth_m);
    Ok((p.x, p.y, p.z))
}

/// The thesis's orientation error (mean of the three axis angles, eq. 5.2–5.5), degrees.
#[pyfunction]
pub(crate) fn orientation_error_deg(
    predicted: [[f64; 3]; 3],
    truth: [[f64; 3]; 3],
) -> Result<f64, Failure> {
    Ok(
        orientation_error_rad(&rotation_from_rows(predicted)?, &rotation_from_rows(truth)?)
            .to_degrees(),
    )
}

/// The geodesic angle between two rotations, degrees.
#[pyfunction]
pub(crate) fn geodesic_deg(predicted: [[f64; 3]; 3], truth: [[f64; 3]; 3]) -> Result<f64, Failure> {
    Ok(
        geodesic_angle_rad(&rotation_from_rows(predicted)?, &rotation_from_rows(truth)?)
            .to_degrees(),
    )
}

/// The method's hand frame `R = [x y z]` (hand → camera; rows of a 3×3 list) of the wrist and
/// the index- and little-finger roots (camera-frame points, metres) of a left or right hand;
/// InputError where a point is not finite or the points give no frame (they coincide, or lie on
/// one line).
#[pyfunction]
pub(crate) fn hand_frame(
    wrist: [f64; 3],
    index_root: [f64; 3],
    pinkie_root: [f64; 3],
    side: &str,
) -> Result<[[f64; 3]; 3], Failure> {
    let keypoints = HandKeypoints {
        wrist: Point3::from(wrist),
        index_root: Point3::from(index_root),
        pinkie_root: Point3::from(pinkie_root),
    };
    Ok(rows(&keypoints.frame(self::side(side)?)?))
}

/// The thesis's localization error (|Δu| + |Δv|) / 2, pixels.
#[pyfunction]
pub(crate) fn localization_error(predicted: (f64, f64), truth: (f64, f64)) -> f64 {
    localization_error_px(
        &Point2::new(predicted.0, predicted.1),
        &Point2::new(truth.0, truth.1),
    )
}
