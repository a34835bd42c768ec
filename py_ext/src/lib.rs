//! `hand_orientation._native`: the pyo3 adapter over `estimator_core`.
//!
//! Thin on purpose: convert arguments, call the core, convert the result. The Python package
//! in `python/hand_orientation` re-exports what users call.

#![allow(unsafe_code)] // pyo3's macros expand to unsafe FFI glue

use estimator_core::PinholeCamera;
use nalgebra::{Point2, Point3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn camera(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> PyResult<PinholeCamera> {
    PinholeCamera::new(fx, fy, cx, cy, width, height).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Pixel (u, v) of a camera-frame point (thesis eq. 4.2); ValueError at or behind the camera.
#[pyfunction]
#[pyo3(signature = (point, *, fx, fy, cx, cy, width = 640, height = 480))]
#[allow(clippy::too_many_arguments)]
fn project(point: [f64; 3], fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> PyResult<(f64, f64)> {
    let px = camera(fx, fy, cx, cy, width, height)?
        .project(&Point3::from(point))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((px.x, px.y))
}

/// Camera-frame point of pixel (u, v) at depth z (metres along the optical axis).
#[pyfunction]
#[pyo3(signature = (pixel, depth_m, *, fx, fy, cx, cy, width = 640, height = 480))]
#[allow(clippy::too_many_arguments)]
fn unproject(
    pixel: (f64, f64),
    depth_m: f64,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
) -> PyResult<(f64, f64, f64)> {
    let p = camera(fx, fy, cx, cy, width, height)?.unproject(&Point2::new(pixel.0, pixel.1), depth_m);
    Ok((p.x, p.y, p.z))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(project, m)?)?;
    m.add_function(wrap_pyfunction!(unproject, m)?)?;
    Ok(())
}
