//! What shapes a camera's output besides the networks.

use estimator_core::pipeline::Published;

use super::hands::{HandsFrom, TrackerConfig, DETECTOR_PATTERN};

/// Everything that shapes the output besides the networks.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessorConfig {
    pub tracker: TrackerConfig,
    /// Whose rotation is published: one head's or the mean of several (each must be loaded).
    pub head: Published,
    /// Appended to the tracker frame's name for the published frame.
    pub frame_suffix: String,
    /// Temporal filter on SO(3) and the centre: 0 = off; `s` in (0, 1) keeps `s` of the previous
    /// estimate each frame (exponential smoothing by slerp).
    pub smoothing: f64,
    /// Marker lifetime (s): markers of a lost hand disappear after it.
    pub marker_lifetime_s: f64,
    /// Also publish a tf frame per joint of the dense head (`<hand's frame>_<joint name>` with
    /// `_` for `-`, e.g. `left_hand_1_orientation_index_finger_tip`), oriented like the hand.
    pub joint_frames: bool,
    pub hands_from: HandsFrom,
    /// Names of the detector's hands, with `{side}` and `{id}`.
    pub detector_pattern: String,
    /// Compare the tracker's sides with the detector's and exchange them where the tracker names
    /// them mirrored (`~swap_sides: auto`; needs the detector).
    pub check_sides: bool,
    pub tracking: estimator_core::tracking::TrackerSettings,
    /// A detected hand answered with a lower confidence is not published (0 to 1; a
    /// tracker's hand always is, with its confidence).
    pub min_confidence: f64,
}

impl Default for ProcessorConfig {
    fn default() -> Self {
        Self {
            tracker: TrackerConfig::default(),
            head: Published::default(),
            frame_suffix: "_orientation".into(),
            smoothing: 0.0,
            marker_lifetime_s: 0.25,
            joint_frames: false,
            hands_from: HandsFrom::Tracker,
            detector_pattern: DETECTOR_PATTERN.into(),
            check_sides: false,
            tracking: estimator_core::tracking::TrackerSettings::default(),
            min_confidence: 0.0,
        }
    }
}
