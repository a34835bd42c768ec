//! Pose networks for one family of cameras beside the one model for every camera.
//!
//! A model folder may hold, beside `pose_<head>.ot`, a variant of a head trained for one
//! [`CameraFamily`] alone: `pose_<head>.stereo.ot` for the active-stereo cameras,
//! `pose_<head>.tof.ot` for the time-of-flight ones (its metadata beside it, as every model's).
//! Which net a frame goes through is decided by its camera ([`CameraKind`]): by default from
//! the image size, each family's depth modes being sizes that no other supported camera's
//! driver publishes.

use std::path::Path;

use super::*;

/// The camera families a model folder can hold pose variants for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CameraFamily {
    /// RealSense D415, D435, D455.
    Stereo,
    /// Azure Kinect, Orbbec Femto Bolt and Mega, Kinect v2.
    TimeOfFlight,
}

/// The depth image sizes of the RealSense D400 series (width, height) that no other supported
/// camera's driver publishes: [`CameraKind::Auto`] takes them for active stereo.
pub const STEREO_SIZES: [(u32, u32); 5] =
    [(1280, 720), (848, 480), (640, 360), (480, 270), (424, 240)];

/// The depth modes of the Azure Kinect and the Orbbec Femto Bolt and Mega (NFOV unbinned and
/// binned, WFOV binned and unbinned) and the Kinect v2's depth (iai_kinect2's `sd`):
/// [`CameraKind::Auto`] takes them for time of flight.
pub const TOF_SIZES: [(u32, u32); 5] =
    [(640, 576), (320, 288), (512, 512), (1024, 1024), (512, 424)];

impl CameraFamily {
    pub const ALL: [CameraFamily; 2] = [CameraFamily::Stereo, CameraFamily::TimeOfFlight];

    /// The mark of its variants' files: `pose_dense.ot` → `pose_dense.<suffix>.ot`; also the
    /// name of its [`CameraKind`].
    pub fn suffix(self) -> &'static str {
        match self {
            CameraFamily::Stereo => "stereo",
            CameraFamily::TimeOfFlight => "tof",
        }
    }

    /// The depth image sizes [`CameraKind::Auto`] takes for the family.
    pub fn sizes(self) -> &'static [(u32, u32)] {
        match self {
            CameraFamily::Stereo => &STEREO_SIZES,
            CameraFamily::TimeOfFlight => &TOF_SIZES,
        }
    }

    /// Its cameras' kind, in words: "active-stereo" as in "the active-stereo cameras".
    pub fn cameras_in_words(self) -> &'static str {
        match self {
            CameraFamily::Stereo => "active-stereo",
            CameraFamily::TimeOfFlight => "time-of-flight",
        }
    }

    /// Its cameras' image sizes, in words (for log lines).
    pub fn sizes_in_words(self) -> &'static str {
        match self {
            CameraFamily::Stereo => "the RealSense D400 image sizes",
            CameraFamily::TimeOfFlight => "the Azure Kinect, Femto and Kinect v2 image sizes",
        }
    }

    /// The camera kind that sends every frame through the family's variants.
    pub fn kind(self) -> CameraKind {
        match self {
            CameraFamily::Stereo => CameraKind::Stereo,
            CameraFamily::TimeOfFlight => CameraKind::TimeOfFlight,
        }
    }

    /// Its index in [`Self::ALL`].
    pub(super) fn index(self) -> usize {
        self as usize
    }
}

/// Which family a camera's frames belong to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CameraKind {
    /// From the depth image's size: [`STEREO_SIZES`] are active stereo, [`TOF_SIZES`] time of
    /// flight, every other size neither. A D400 run at 640×480 (`rs_aligned_depth.launch`,
    /// USB 2) or an Azure Kinect's depth registered to its colour camera (`depth_to_rgb`, at
    /// the colour resolution) is taken for another camera: name its kind.
    #[default]
    Auto,
    /// Active stereo (RealSense D415, D435, D455): the `.stereo` variants where the folder has
    /// them.
    Stereo,
    /// Time of flight (Azure Kinect, Orbbec Femto, Kinect v2): the `.tof` variants where the
    /// folder has them.
    TimeOfFlight,
    /// Any other camera (structured light, coded light): the one model.
    Other,
}

impl CameraKind {
    pub const NAMES: &'static str = "auto, stereo, tof, other";

    pub fn name(self) -> &'static str {
        match self {
            CameraKind::Auto => "auto",
            CameraKind::Stereo => CameraFamily::Stereo.suffix(),
            CameraKind::TimeOfFlight => CameraFamily::TimeOfFlight.suffix(),
            CameraKind::Other => "other",
        }
    }

    /// The family of frames of `camera`, if any.
    pub fn family(self, camera: &PinholeCamera) -> Option<CameraFamily> {
        match self {
            CameraKind::Auto => CameraFamily::ALL
                .into_iter()
                .find(|f| f.sizes().contains(&(camera.width, camera.height))),
            CameraKind::Stereo => Some(CameraFamily::Stereo),
            CameraKind::TimeOfFlight => Some(CameraFamily::TimeOfFlight),
            CameraKind::Other => None,
        }
    }
}

impl std::str::FromStr for CameraKind {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let kinds = [
            CameraKind::Auto,
            CameraKind::Stereo,
            CameraKind::TimeOfFlight,
            CameraKind::Other,
        ];
        kinds
            .into_iter()
            .find(|k| k.name() == s.trim())
            .ok_or_else(|| ConfigError::UnknownCameraKind(s.to_string()))
    }
}

/// The file of `head`'s variant for `family` in a model folder.
pub fn variant_model_file(head: Head, family: CameraFamily) -> String {
    format!("pose_{}.{}.ot", head.name(), family.suffix())
}

/// Each of `heads`' variant for `family` in `dir`, where the folder has one (its weights file
/// exists); one that exists and does not load is an error.
pub(super) fn load_variants(
    dir: &Path,
    heads: &[Head],
    family: CameraFamily,
) -> Result<Vec<Option<StageNet>>, ModelError> {
    heads
        .iter()
        .map(|&h| {
            let path = dir.join(variant_model_file(h, family));
            if std::fs::symlink_metadata(&path).is_err() {
                return Ok(None);
            }
            StageNet::load(&path, Stage::Pose, Some(h)).map(Some)
        })
        .collect()
}
