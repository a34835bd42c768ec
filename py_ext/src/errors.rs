//! The module's errors: the Python exception classes, and [`Failure`], which every call
//! returns and which the one conversion to `PyErr` raises as its class.

use estimator_core::detect::DetectError;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    hand_orientation,
    Error,
    PyException,
    "Base class of every hand_orientation error."
);
create_exception!(
    hand_orientation,
    InputError,
    Error,
    "A depth array of the wrong dtype, ndim or shape, or a bad hand guess."
);
create_exception!(
    hand_orientation,
    CameraError,
    Error,
    "Camera intrinsics that are not a valid pinhole camera."
);
create_exception!(
    hand_orientation,
    ModelError,
    Error,
    "A missing, corrupt or mismatched model file."
);

/// Every failure of this module, raised as its Python class by the one conversion below: the
/// core's errors keep their type up to here.
#[derive(Debug, thiserror::Error)]
pub(crate) enum Failure {
    /// Bad intrinsics (CameraError).
    #[error("{0}")]
    Camera(estimator_core::Error),
    /// Bad input: arrays, guesses, points, options (InputError).
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Model(#[from] estimator_core::model::ModelError),
    /// Anything else (Error).
    #[error("{0}")]
    Other(String),
}

impl From<estimator_core::Error> for Failure {
    fn from(e: estimator_core::Error) -> Self {
        match e {
            estimator_core::Error::BadIntrinsics { .. } => Self::Camera(e),
            other => Self::Input(other.to_string()),
        }
    }
}

impl From<estimator_core::pipeline::ConfigError> for Failure {
    fn from(e: estimator_core::pipeline::ConfigError) -> Self {
        Self::Input(e.to_string())
    }
}

impl From<estimator_core::pipeline::SetupError> for Failure {
    fn from(e: estimator_core::pipeline::SetupError) -> Self {
        use estimator_core::pipeline::SetupError;
        match e {
            SetupError::Config(c) => c.into(),
            SetupError::Threads(t) => Self::Input(t.to_string()),
            SetupError::Model(m) => m.into(),
        }
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> Self {
        let text = f.to_string();
        match f {
            Failure::Camera(_) => CameraError::new_err(text),
            Failure::Input(_) => InputError::new_err(text),
            Failure::Model(_) => ModelError::new_err(text),
            Failure::Other(_) => Error::new_err(text),
        }
    }
}

/// A detector failure as its Python class.
fn detect_failure(e: DetectError) -> Failure {
    match e {
        DetectError::Input(e) => Failure::from(e),
        DetectError::Model(m) => Failure::Model(m),
        DetectError::NotLoaded => Failure::Other(
            "no hand detector is loaded: give hands, or models with a detector.ot".into(),
        ),
        other => Failure::Other(other.to_string()),
    }
}

/// Why the frame path refused a frame, as Python's errors say it.
pub(crate) fn frame_failure(e: estimator_core::frame::FrameError) -> Failure {
    match e {
        estimator_core::frame::FrameError::Detector(d) => detect_failure(d),
        estimator_core::frame::FrameError::Undistort(e) => Failure::from(e),
    }
}
