//! Pose networks for one kind of camera beside the one model for every camera.
//!
//! A model folder may hold, beside `pose_<head>.ot`, a variant of a head trained for the
//! active-stereo cameras alone, `pose_<head>.stereo.ot` (its metadata beside it, as every
//! model's). Which of the two a frame goes through is decided by its camera
//! ([`CameraKind`]): by default from the image size, the depth modes of the RealSense D400
//! series being sizes no other supported camera publishes.

use std::path::Path;

use super::*;

/// The kinds of camera a model folder can hold pose variants for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CameraKind {
    /// From the depth image's size: [`STEREO_SIZES`] (the RealSense D400 depth modes) are
    /// active stereo, every other size is not. A D400 run at 640×480 (`rs_aligned_depth.launch`,
    /// USB 2) is taken for another camera: name it [`CameraKind::Stereo`].
    #[default]
    Auto,
    /// Active stereo (RealSense D415, D435, D455): the `.stereo` variants where the folder has
    /// them.
    Stereo,
    /// Any other camera (structured light, time of flight, coded light): the one model.
    Other,
}

/// The depth image sizes of the RealSense D400 series (width, height) that no other supported
/// camera's driver publishes: [`CameraKind::Auto`] takes them for active stereo.
pub const STEREO_SIZES: [(u32, u32); 5] =
    [(1280, 720), (848, 480), (640, 360), (480, 270), (424, 240)];

/// The file name that marks a stereo variant: `pose_dense.ot` → `pose_dense.stereo.ot`.
pub const STEREO_SUFFIX: &str = "stereo";

impl CameraKind {
    pub const NAMES: &'static str = "auto, stereo, other";

    pub fn name(self) -> &'static str {
        match self {
            CameraKind::Auto => "auto",
            CameraKind::Stereo => "stereo",
            CameraKind::Other => "other",
        }
    }

    /// Whether frames of `camera` are an active-stereo camera's.
    pub fn is_stereo(self, camera: &PinholeCamera) -> bool {
        match self {
            CameraKind::Auto => STEREO_SIZES.contains(&(camera.width, camera.height)),
            CameraKind::Stereo => true,
            CameraKind::Other => false,
        }
    }
}

impl std::str::FromStr for CameraKind {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "auto" => Ok(CameraKind::Auto),
            "stereo" => Ok(CameraKind::Stereo),
            "other" => Ok(CameraKind::Other),
            _ => Err(ConfigError::UnknownCameraKind(s.to_string())),
        }
    }
}

/// The file of `head`'s stereo variant in a model folder.
pub fn stereo_model_file(head: Head) -> String {
    format!("pose_{}.{STEREO_SUFFIX}.ot", head.name())
}

/// Each of `heads`' stereo variant in `dir`, where the folder has one (its weights file
/// exists); one that exists and does not load is an error.
pub(super) fn load_stereo_variants(
    dir: &Path,
    heads: &[Head],
) -> Result<Vec<Option<StageNet>>, ModelError> {
    heads
        .iter()
        .map(|&h| {
            let path = dir.join(stereo_model_file(h));
            if std::fs::symlink_metadata(&path).is_err() {
                return Ok(None);
            }
            StageNet::load(&path, Stage::Pose, Some(h)).map(Some)
        })
        .collect()
}
