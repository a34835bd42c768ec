//! The one error type of `estimator_core`.

/// Everything that can go wrong in the core, with the values that made it go wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error(
        "point ({x:.3}, {y:.3}, {z:.3}) m is at or behind the camera (z must be > {min_z_m} m)"
    )]
    BehindCamera {
        x: f64,
        y: f64,
        z: f64,
        min_z_m: f64,
    },

    #[error("invalid camera intrinsics: {reason}")]
    BadIntrinsics { reason: String },

    #[error("depth image of {width}×{height} needs {expected} values, got {actual}")]
    WrongLength {
        width: u32,
        height: u32,
        expected: usize,
        actual: usize,
    },

    #[error("depth image has zero size ({width}×{height})")]
    ZeroSize { width: u32, height: u32 },

    #[error("a frame of {width}×{height} would give the detector a grid of {pixels} pixels, more than {limit}")]
    FrameTooLarge {
        width: u32,
        height: u32,
        pixels: usize,
        limit: usize,
    },

    #[error("crop size {size_px:.1} px is not positive and finite")]
    BadCropSize { size_px: f64 },

    #[error("crop centre ({u:.1}, {v:.1}) px lies outside the {width}×{height} image")]
    CropOutsideImage {
        u: f64,
        v: f64,
        width: u32,
        height: u32,
    },

    #[error("depth {depth_m} m at the crop centre is not a valid depth")]
    BadDepth { depth_m: f64 },

    #[error("degenerate hand keypoints: {reason}")]
    DegenerateKeypoints { reason: &'static str },
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The variant's name, for grouping errors (logs are throttled per kind of problem).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::BehindCamera { .. } => "behind_camera",
            Self::BadIntrinsics { .. } => "bad_intrinsics",
            Self::WrongLength { .. } => "wrong_length",
            Self::ZeroSize { .. } => "zero_size",
            Self::FrameTooLarge { .. } => "frame_too_large",
            Self::BadCropSize { .. } => "bad_crop_size",
            Self::CropOutsideImage { .. } => "outside_image",
            Self::BadDepth { .. } => "bad_depth",
            Self::DegenerateKeypoints { .. } => "degenerate_keypoints",
        }
    }
}
