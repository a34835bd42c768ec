//! # estimator_core
//!
//! The pure core of hand_orientation: everything between a depth image with a rough hand
//! position and a hand orientation, with no ROS, no Python and no file formats.
//!
//! ```text
//!  tracker guess (3D, camera frame)
//!        │ PinholeCamera::project            (thesis eq. 4.2)
//!        ▼
//!  pixel ──► CropBox (fixed px | metric) ──► crop_into: 64×64 metres, NaN invalid
//!                                                  │ mirror_crop (right hands)
//!                                                  │ DepthWindow (pose stage: 0.27 m ± window)
//!                                                  ▼
//!                                          pose network ──► rotation (or joints → palm fit)
//!                                                  │ mirror_rotation, camera_from_hand (ray)
//!                                                  ▼
//!                                          camera_from_hand: Rotation3
//! ```
//!
//! Frames: the camera frame is the ROS optical frame (x right, y down, z forward). The hand
//! frame `R = [x y z]` maps hand → camera (see [`geometry::HandKeypoints::frame`]). Units are
//! metres and radians; degrees only in reports.

pub mod check;
pub mod crop;
pub mod depth;
pub mod detect;
mod error;
pub mod files;
pub mod frame;
pub mod geometry;
pub mod hand_shape;
pub mod metrics;
pub mod model;
pub mod normalize;
pub mod pipeline;
pub mod preprocess;
#[cfg(test)]
mod test_rng;
pub mod tracking;

pub use crop::{crop, crop_into, mirror_crop, CropBox, CROP_LEN, CROP_SIZE};
pub use depth::{DepthData, DepthImage, DepthPixels, DepthView, Encoding};
pub use error::{Error, Result};
pub use geometry::joints::{JOINTS, JOINT_NAMES, JOINT_PARENTS};
pub use geometry::{HandKeypoints, PinholeCamera, Side, MIN_DEPTH_M};
pub use model::Stage;
pub use normalize::DepthWindow;
