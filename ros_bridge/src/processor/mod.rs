//! One depth frame in, everything the node publishes out — shared by the live node and the
//! offline replay, so a bag replayed gives what the node would have published.
//!
//! ```text
//!  Image + CameraInfo ──check──► DepthImage, PinholeCamera
//!  TfBuffer ──tracker frames at the image stamp──► HandGuess per hand (in the image frame)
//!  and/or Detector ──detections──► HandTracker (ids) ──► HandGuess per hand
//!  Estimator::estimate (all hands batched) ──► [temporal filter] ──► HandOrientationArray,
//!                                                                    tf frames, markers
//! ```

use std::collections::HashMap;
use std::time::Instant;

use crate::depth::RosDepth;
use estimator_core::frame::{
    Detect, FrameError as CoreFrameError, FrameHand, FrameInput, FramePath, HandOrigin,
};
use estimator_core::pipeline::{
    ms_since, EstimateError, Estimator, HandEstimate, HandGuess, StageTimes,
};
use estimator_core::PinholeCamera;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

use crate::msg::geometry_msgs::TransformStamped;
use crate::msg::hand_orientation_msgs::{HandOrientation, HandOrientationArray, HeadResult};
use crate::msg::std_msgs::Header;
use crate::msg::visualization_msgs::MarkerArray;
use crate::tf::{frame_id, nanos, LookupError, Nanos, TfBuffer};
use crate::{camera_from_info, depth_of_image, distortion_from_info, point_msg, quaternion_msg};
use estimator_core::geometry::Distortion;

mod config;
mod hands;
mod markers;

pub use config::ProcessorConfig;

pub use hands::{
    HandsFrom, SideCheck, TrackerConfig, TrackerFrame, DETECTOR_PATTERN,
    DETECTOR_PATTERN_BESIDE_TRACKER, SAME_HAND_M, SIDE_CHECK_PAIRS,
};

/// A frame that could not be used at all.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error(transparent)]
    Image(#[from] crate::Error),
    #[error("no camera_info received yet")]
    NoCameraInfo,
    #[error("image is {image_w}×{image_h} but camera_info says {info_w}×{info_h}")]
    SizeMismatch {
        image_w: u32,
        image_h: u32,
        info_w: u32,
        info_h: u32,
    },
    #[error("the depth image has no valid pixel")]
    NoValidDepth,
    #[error("camera_info frame {info:?} differs from the image's {image:?}")]
    FrameMismatch { info: String, image: String },
    #[error("the hand detector failed: {0}")]
    Detector(#[from] estimator_core::detect::DetectError),
}

impl FrameError {
    /// The variant, for throttling logs per kind of problem.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Image(crate::Error::CameraInfo { .. }) => "camera_info",
            Self::Image(crate::Error::Image { .. }) => "image",
            Self::NoCameraInfo => "no_camera_info",
            Self::SizeMismatch { .. } => "size",
            Self::NoValidDepth => "no_depth",
            Self::FrameMismatch { .. } => "frame_id",
            Self::Detector(_) => "detector",
        }
    }
}

/// Why a hand got no estimate, as a kind of problem (the node throttles its logs per kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SkipKind {
    /// Its tracker frame could not be looked up: unknown, not connected or stale.
    Tf(TfProblem),
    /// Its crops could not be made (behind the camera, off the image, no depth): the core
    /// error's kind ([`estimator_core::Error::kind`]).
    Input(&'static str),
    /// A network failed.
    Model,
    /// The published head is not loaded.
    Head,
}

/// The kinds of [`LookupError`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TfProblem {
    Unknown,
    NotConnected,
    Stale,
}

impl From<&LookupError> for TfProblem {
    fn from(e: &LookupError) -> Self {
        match e {
            LookupError::Unknown(_) => Self::Unknown,
            LookupError::NotConnected { .. } => Self::NotConnected,
            LookupError::Stale { .. } => Self::Stale,
        }
    }
}

/// The kind of problem an estimate's error is.
fn skip_kind(e: &EstimateError) -> SkipKind {
    match e {
        EstimateError::Input(e) => SkipKind::Input(e.kind()),
        EstimateError::TooManyHands { .. } => SkipKind::Input("too_many_hands"),
        EstimateError::DegenerateFit { .. } => SkipKind::Input("degenerate_fit"),
        _ => SkipKind::Model,
    }
}

/// A hand of the tracker that got no estimate this frame, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    pub frame: String,
    /// What went wrong, for throttling logs per kind.
    pub kind: SkipKind,
    pub reason: String,
    /// Expected (a user who left: their frames are simply old) rather than a fault.
    pub expected: bool,
}

/// Wall time of each step of [`FrameProcessor::process`], in milliseconds.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FrameTimes {
    /// Image and camera_info checks, the image bytes as depth.
    pub decode_ms: f64,
    /// The tracker's hands from the tf buffer.
    pub tf_ms: f64,
    /// The hand detector and tracking (0 without).
    pub detect_ms: f64,
    /// The estimator's stages.
    pub estimate: StageTimes,
    /// Filter, messages, tf frames and markers.
    pub output_ms: f64,
}

/// What one frame produced.
#[derive(Debug)]
pub struct FrameOutput {
    pub array: HandOrientationArray,
    pub transforms: Vec<TransformStamped>,
    pub markers: MarkerArray,
    /// The estimates behind `array.hands`, in the same order (for the debug image).
    pub estimates: Vec<HandEstimate>,
    pub skipped: Vec<Skipped>,
    pub times: FrameTimes,
    /// What this frame decided that is worth one log line (the side check's verdict).
    pub notes: Vec<String>,
    /// Whether the hand detector reached its cap of hands in this frame.
    pub detections_capped: bool,
}

/// The most hands the temporal filter remembers.
const MAX_FILTERED: usize = 256;

#[derive(Debug, Clone, Copy)]
struct Filtered {
    stamp: Nanos,
    rotation: UnitQuaternion<f64>,
    center: Point3<f64>,
}

/// Frame processing state for one camera: the configuration and the temporal filter.
#[derive(Debug)]
pub struct FrameProcessor {
    pub config: ProcessorConfig,
    filtered: HashMap<String, Filtered>,
    /// The core's frame path: the undistortion map and the tracks of detected hands.
    path: FramePath,
    pub side_check: SideCheck,
}

impl FrameProcessor {
    /// A processor for one camera; a `min_confidence` outside 0 to 1 is refused.
    pub fn new(config: ProcessorConfig) -> Result<Self, estimator_core::pipeline::ConfigError> {
        let mut path = FramePath::new(config.tracking);
        path.set_min_confidence(config.min_confidence)?;
        Ok(Self {
            path,
            config,
            filtered: HashMap::new(),
            side_check: SideCheck::default(),
        })
    }

    /// Whether every current tracker frame has a transform at or after `stamp` — openni_tracker
    /// publishes a frame's hands after the frame, so the node waits (up to the tolerance) for
    /// them and interpolates instead of extrapolating. Frames older than the tolerance belong to
    /// users who are gone and are not waited for.
    pub fn tracker_ready(&self, tf: &TfBuffer, stamp: Nanos) -> bool {
        let t = &self.config.tracker;
        let tolerance = (t.tolerance_s * 1e9) as Nanos;
        t.candidates().iter().all(|f| match tf.latest(&f.name) {
            Some((parent, newest)) => {
                (!t.parent.is_empty() && parent != t.parent)
                    || newest >= stamp
                    || newest < stamp - tolerance
            }
            None => true,
        })
    }

    /// The tracker hands that have a transform into `image_frame` at `stamp`, as guesses.
    pub fn guesses(
        &self,
        tf: &TfBuffer,
        image_frame: &str,
        stamp: Nanos,
    ) -> (Vec<(TrackerFrame, HandGuess)>, Vec<Skipped>) {
        let t = &self.config.tracker;
        let mut found = Vec::new();
        let mut skipped = Vec::new();
        for frame in t.candidates() {
            let Some((parent, _)) = tf.latest(&frame.name) else {
                continue;
            };
            if !t.parent.is_empty() && parent != t.parent {
                continue;
            }
            match tf.lookup(image_frame, &frame.name, stamp, t.tolerance_s) {
                Ok(image_from_hand) => {
                    let p = image_from_hand * Point3::origin();
                    found.push((
                        frame.clone(),
                        HandGuess {
                            side: frame.side,
                            position_in_camera: p,
                        },
                    ));
                }
                Err(e) => {
                    // a stale tracker frame of its own is a user who is no longer tracked
                    let expected =
                        matches!(&e, LookupError::Stale { child, .. } if *child == frame.name);
                    skipped.push(Skipped {
                        frame: frame.name.clone(),
                        kind: SkipKind::Tf(TfProblem::from(&e)),
                        reason: e.to_string(),
                        expected,
                    });
                }
            }
        }
        (found, skipped)
    }

    /// Checks the image pair; the depth is read in place where the bytes allow.
    pub fn frame_inputs<'a>(
        image: &'a crate::msg::sensor_msgs::Image,
        info: Option<&crate::msg::sensor_msgs::CameraInfo>,
    ) -> Result<(RosDepth<'a>, PinholeCamera), FrameError> {
        let info = info.ok_or(FrameError::NoCameraInfo)?;
        let camera = camera_from_info(info)?;
        if camera.width != image.width || camera.height != image.height {
            return Err(FrameError::SizeMismatch {
                image_w: image.width,
                image_h: image.height,
                info_w: info.width,
                info_h: info.height,
            });
        }
        if !info.header.frame_id.is_empty()
            && !image.header.frame_id.is_empty()
            && frame_id(&info.header.frame_id) != frame_id(&image.header.frame_id)
        {
            return Err(FrameError::FrameMismatch {
                info: info.header.frame_id.clone(),
                image: image.header.frame_id.clone(),
            });
        }
        let depth = depth_of_image(image)?;
        if !depth.view().any_valid() {
            return Err(FrameError::NoValidDepth);
        }
        Ok((depth, camera))
    }

    /// Estimates every tracked hand of one frame. `received` is when the image arrived (for
    /// the latency field).
    pub fn process(
        &mut self,
        estimator: &Estimator,
        image: &crate::msg::sensor_msgs::Image,
        info: Option<&crate::msg::sensor_msgs::CameraInfo>,
        tf: &TfBuffer,
        received: Instant,
    ) -> Result<FrameOutput, FrameError> {
        let mut times = FrameTimes::default();
        let started = Instant::now();
        let (depth, camera) = Self::frame_inputs(image, info)?;
        let distortion = match info {
            Some(info) => distortion_from_info(info)?,
            None => Distortion::None,
        };
        times.decode_ms = ms_since(started);
        let started = Instant::now();
        let image_frame = frame_id(&image.header.frame_id).to_string();
        let stamp = nanos(&image.header.stamp);
        let (tracker, mut skipped) = if self.config.hands_from == HandsFrom::Detector {
            (Vec::new(), Vec::new())
        } else {
            self.guesses(tf, &image_frame, stamp)
        };
        times.tf_ms = ms_since(started);
        let checking = self.config.check_sides && self.side_check.decided.is_none();
        let detect = match self.config.hands_from {
            HandsFrom::Tracker if checking => Detect::Compare,
            HandsFrom::Tracker => Detect::Off,
            HandsFrom::Detector | HandsFrom::Both => Detect::Tracked,
        };
        let given: Vec<HandGuess> = tracker.iter().map(|(_, g)| *g).collect();
        let input = FrameInput {
            depth: depth.view(),
            camera,
            distortion,
            stamp_s: stamp as f64 * 1e-9,
            given: &given,
            detect,
        };
        let frame = self.path.process(estimator, &input).map_err(|e| match e {
            CoreFrameError::Undistort(source) => FrameError::Image(crate::Error::Image {
                frame_id: image.header.frame_id.clone(),
                source: source.into(),
            }),
            CoreFrameError::Detector(e) => FrameError::Detector(e),
        })?;
        times.decode_ms += frame.times.undistort_ms;
        times.detect_ms = frame.times.detect_ms;
        times.estimate = frame.times.estimate;
        let mut notes = Vec::new();
        if checking {
            notes.extend(self.check_sides(&tracker, &frame.detections));
        }
        let started = Instant::now();
        let header = Header {
            seq: 0,
            stamp: image.header.stamp,
            frame_id: image_frame,
        };
        let mut hands = Vec::new();
        let mut estimates = Vec::new();
        let mut transforms = Vec::new();
        for hand in frame.hands {
            let name = match hand.origin {
                HandOrigin::Given(i) => tracker[i].0.clone(),
                HandOrigin::Detected { track_id, .. } => self.detected_frame(track_id, &hand),
            };
            match self.published(&header, stamp, &name, &hand, &mut transforms) {
                Ok(h) => hands.push(h),
                Err(s) => {
                    skipped.push(s);
                    continue;
                }
            }
            if let Ok(e) = hand.estimate {
                estimates.push(e);
            }
        }
        let markers = self.markers(&header, &hands);
        let array = HandOrientationArray {
            header,
            hands,
            latency_ms: ms_since(received),
        };
        times.output_ms = ms_since(started);
        Ok(FrameOutput {
            array,
            transforms,
            markers,
            estimates,
            skipped,
            times,
            notes,
            detections_capped: frame.detections_capped,
        })
    }

    /// One hand's message and tf frames (pushed to `transforms`), or why it has none.
    fn published(
        &mut self,
        header: &Header,
        stamp: Nanos,
        frame: &TrackerFrame,
        hand: &FrameHand,
        transforms: &mut Vec<TransformStamped>,
    ) -> Result<HandOrientation, Skipped> {
        let skip = |kind, reason| Skipped {
            frame: frame.name.clone(),
            kind,
            reason,
            expected: false,
        };
        let estimate = match &hand.estimate {
            Ok(e) => e,
            Err(e) => return Err(skip(skip_kind(e), e.to_string())),
        };
        let Some(published) = self.config.head.rotation(estimate) else {
            return Err(skip(
                SkipKind::Head,
                format!("head {} is not loaded", self.config.head),
            ));
        };
        let raw_rotation = UnitQuaternion::from_rotation_matrix(&published);
        let (rotation, center) =
            self.filter(&frame.name, stamp, raw_rotation, estimate.center_in_camera);
        let child = format!("{}{}", frame.name, self.config.frame_suffix);
        let at = |p: &Point3<f64>| TransformStamped {
            header: header.clone(),
            child_frame_id: child.clone(),
            transform: crate::tf::transform_msg(&Isometry3::from_parts(
                Translation3::from(p.coords),
                rotation,
            )),
        };
        transforms.push(at(&center));
        let joints = estimate.joints().unwrap_or_default();
        if self.config.joint_frames {
            for ((p, _), name) in joints.iter().zip(estimator_core::JOINT_NAMES) {
                transforms.push(TransformStamped {
                    child_frame_id: format!("{child}_{}", name.replace('-', "_")),
                    ..at(p)
                });
            }
        }
        let keypoints = estimate
            .heads
            .iter()
            .find_map(|h| h.keypoints)
            .map(|k| {
                vec![
                    point_msg(&k.wrist),
                    point_msg(&k.index_root),
                    point_msg(&k.pinkie_root),
                ]
            })
            .unwrap_or_default();
        Ok(HandOrientation {
            side: frame.side.as_str().into(),
            user_id: frame.user,
            tracker_frame: frame.name.clone(),
            frame: child,
            tracker_position: point_msg(&hand.guess.position_in_camera),
            center: point_msg(&center),
            center_u: estimate.center_px.x,
            center_v: estimate.center_px.y,
            orientation: quaternion_msg(&rotation),
            head: self.config.head.name(),
            keypoints,
            joints: joints.iter().map(|(p, _)| point_msg(p)).collect(),
            joint_spread: joints.iter().map(|(_, s)| *s).collect(),
            heads: estimate
                .heads
                .iter()
                .map(|h| HeadResult {
                    head: h.head.name().into(),
                    orientation: quaternion_msg(&UnitQuaternion::from_rotation_matrix(
                        &h.camera_from_hand,
                    )),
                })
                .collect(),
            disagreement_deg: estimate.disagreement_rad.to_degrees(),
            confidence: estimate.confidence(),
        })
    }

    /// A detected hand's frame name, from its track's id.
    fn detected_frame(&self, track_id: u32, hand: &FrameHand) -> TrackerFrame {
        let side = hand.guess.side;
        TrackerFrame {
            name: self
                .config
                .detector_pattern
                .replace("{side}", side.as_str())
                .replace("{id}", &track_id.to_string()),
            side,
            user: u8::try_from(track_id).unwrap_or(u8::MAX),
        }
    }

    /// Counts the tracker hands that a detection lies near, by whether the two name the same
    /// side; once decided, exchanges the tracker's sides where they are mirrored and says so.
    fn check_sides(
        &mut self,
        tracker: &[(TrackerFrame, HandGuess)],
        detections: &[estimator_core::detect::Detection],
    ) -> Option<String> {
        for (frame, guess) in tracker {
            let near = detections
                .iter()
                .find(|d| (d.position_in_camera - guess.position_in_camera).norm() < SAME_HAND_M);
            if let Some(d) = near {
                if let Some(swapped) = self.side_check.count(d.side == frame.side) {
                    let c = self.side_check;
                    if swapped {
                        self.config.tracker.swap_sides = !self.config.tracker.swap_sides;
                    }
                    return Some(format!(
                        "side check: the detector named {} of {} tracker hands the other side: {}",
                        c.disagree,
                        c.agree + c.disagree,
                        if swapped {
                            "the tracker's left and right are exchanged from now on"
                        } else {
                            "the tracker's sides stand"
                        }
                    ));
                }
            }
        }
        None
    }

    /// Exponential smoothing on SO(3) (slerp) and of the centre, per tracker frame; restarts
    /// after a gap of more than half a second.
    fn filter(
        &mut self,
        key: &str,
        stamp: Nanos,
        rotation: UnitQuaternion<f64>,
        center: Point3<f64>,
    ) -> (UnitQuaternion<f64>, Point3<f64>) {
        let s = self.config.smoothing;
        if s <= 0.0 {
            return (rotation, center);
        }
        let next = match self.filtered.get(key) {
            Some(prev) if (stamp - prev.stamp).abs() < 500_000_000 => Filtered {
                stamp,
                rotation: prev
                    .rotation
                    .try_slerp(&rotation, 1.0 - s, 1e-9)
                    .unwrap_or(rotation),
                center: Point3::from(prev.center.coords * s + center.coords * (1.0 - s)),
            },
            _ => Filtered {
                stamp,
                rotation,
                center,
            },
        };
        self.filtered.insert(key.to_string(), next);
        if self.filtered.len() > MAX_FILTERED {
            // hands not seen for a second start afresh anyway: forget them (a tracker that
            // invents frame names cannot grow the map)
            self.filtered
                .retain(|_, f| (stamp - f.stamp).abs() < 1_000_000_000);
            if self.filtered.len() > MAX_FILTERED {
                self.filtered.clear();
                self.filtered.insert(key.to_string(), next);
            }
        }
        (next.rotation, next.center)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_temporal_filter_remembers_a_bounded_number_of_hands() {
        let mut p = FrameProcessor::new(ProcessorConfig {
            smoothing: 0.5,
            ..Default::default()
        })
        .unwrap();
        let r = UnitQuaternion::identity();
        for i in 0..100_000i64 {
            // the same instant: nothing is old, the bound alone keeps the map small
            p.filter(&format!("hand_{i}"), 1_000_000_000, r, Point3::origin());
            assert!(
                p.filtered.len() <= MAX_FILTERED,
                "{} after {i}",
                p.filtered.len()
            );
        }
        // a hand seen twice within half a second is smoothed: the filter still works
        let turned = UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0);
        p.filter("left_hand_1", 2_000_000_000, r, Point3::origin());
        let (q, _) = p.filter("left_hand_1", 2_100_000_000, turned, Point3::origin());
        assert!((q.angle() - 0.5).abs() < 1e-9, "{}", q.angle());
    }
}
