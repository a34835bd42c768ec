//! One camera's frames: what the node counts and logs per camera, and a depth image taken from
//! its queue turned into hands, tf frames and markers.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use estimator_core::detect::MAX_DETECTIONS;
use estimator_core::pipeline::Estimator;
use ros_bridge::draw::{estimates_sheet, SheetHand};
use ros_bridge::msg::hand_orientation_msgs::HandOrientationArray;
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::msg::visualization_msgs::MarkerArray;
use ros_bridge::processor::{FrameProcessor, HandsFrom, SkipKind};
use ros_bridge::tf::TfBuffer;
use ros_bridge::{point, unit_quaternion};
use rosrust::{ros_err, ros_info, ros_info_throttle, ros_warn, ros_warn_throttle};

use crate::since_start_ms;

/// Logs each kind of problem at most once per period ([`ros_bridge::throttle`]).
pub(crate) type Throttle = ros_bridge::throttle::Throttle<LogKey>;

/// What a throttled log line is about: a closed set, whatever senders send (frame names and
/// numbers stay in the message, out of the key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum LogKey {
    /// A dropped depth frame, by its error's kind.
    Dropped(&'static str),
    /// A message whose bytes do not fit its type, by the kind of message.
    Malformed(&'static str),
    /// A hand without an estimate, by kind, expected (a user who left) or not.
    Skipped(SkipKind, bool),
    NoHands,
    /// A frame in which the detector reached its cap of hands.
    Capped,
}

#[allow(missing_debug_implementations)] // rosrust's publishers have no Debug
pub(crate) struct Camera {
    pub(crate) name: String,
    pub(crate) info: Arc<Mutex<Option<CameraInfo>>>,
    pub(crate) processor: Mutex<FrameProcessor>,
    pub(crate) hands: rosrust::Publisher<HandOrientationArray>,
    pub(crate) markers: rosrust::Publisher<MarkerArray>,
    pub(crate) debug: rosrust::Publisher<Image>,
    /// Frames taken from the subscriber queue, answered on `~hands`, and dropped as bad input.
    pub(crate) frames: AtomicU64,
    pub(crate) answered: AtomicU64,
    pub(crate) dropped: AtomicU64,
    /// Frames in which the detector reached its cap of hands.
    pub(crate) capped: AtomicU64,
    pub(crate) throttle: Throttle,
    /// The depth topic as the node resolved it (remappings applied), for the silence warning.
    pub(crate) image_topic: String,
    /// When the last depth image arrived (ms since the node started; 0: none yet).
    pub(crate) last_frame_ms: AtomicU64,
}

impl Camera {
    /// A message on this camera's topics whose bytes do not fit its type: counted (a depth
    /// image as a dropped frame) and logged at most every few seconds.
    pub(crate) fn malformed(&self, what: &'static str, e: &str) {
        if what == "depth image" {
            self.frames.fetch_add(1, Ordering::Relaxed);
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        if self.throttle.due(LogKey::Malformed(what), 5.0) {
            ros_warn!("{}: dropped a malformed {what} message: {e}", self.name);
        }
    }

    pub(crate) fn counts(&self) -> String {
        let load = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "{}: {} frames accepted, {} answered, {} dropped as bad input, {} with the detector at its cap",
            self.name,
            load(&self.frames),
            load(&self.answered),
            load(&self.dropped),
            load(&self.capped)
        )
    }
}

pub(crate) fn handle_image(
    camera: &Camera,
    estimator: &Mutex<Estimator>,
    tf: &Mutex<TfBuffer>,
    tf_pub: &rosrust::Publisher<TFMessage>,
    image: &Image,
) {
    let received = Instant::now();
    camera.frames.fetch_add(1, Ordering::Relaxed);
    camera
        .last_frame_ms
        .store(since_start_ms().max(1), Ordering::Relaxed);
    let info = camera.info.lock().map(|i| i.clone()).unwrap_or(None);
    // wait (at most the tolerance) for the tracker's answer to this frame
    let stamp = ros_bridge::tf::nanos(&image.header.stamp);
    let wait = camera
        .processor
        .lock()
        .map(|p| match p.config.hands_from {
            HandsFrom::Detector => 0.0,
            _ => p.config.tracker.tolerance_s,
        })
        .unwrap_or(0.0);
    while received.elapsed().as_secs_f64() < wait {
        let ready = match (tf.lock(), camera.processor.lock()) {
            (Ok(tf), Ok(p)) => p.tracker_ready(&tf, stamp),
            _ => true,
        };
        if ready {
            break;
        }
        std::thread::sleep(Duration::from_millis(3));
    }
    let output = {
        let (Ok(estimator), Ok(tf), Ok(mut processor)) =
            (estimator.lock(), tf.lock(), camera.processor.lock())
        else {
            ros_err!("a previous frame panicked; dropping this one");
            return;
        };
        processor.process(&estimator, image, info.as_ref(), &tf, received)
    };
    let output = match output {
        Ok(o) => o,
        Err(e) => {
            let dropped = camera.dropped.fetch_add(1, Ordering::Relaxed) + 1;
            if camera.throttle.due(LogKey::Dropped(e.kind()), 5.0) {
                ros_warn!(
                    "{}: dropped a depth frame: {e} ({dropped} dropped so far)",
                    camera.name
                );
            }
            return;
        }
    };
    if output.detections_capped {
        let capped = camera.capped.fetch_add(1, Ordering::Relaxed) + 1;
        if camera.throttle.due(LogKey::Capped, 10.0) {
            ros_warn!(
                "{}: the hand detector found more than {MAX_DETECTIONS} hands in a frame and kept the {MAX_DETECTIONS} strongest ({capped} frames so far); is the scene full of hand-like shapes?",
                camera.name
            );
        }
    }
    for note in &output.notes {
        ros_info!("{}: {note}", camera.name);
    }
    for s in &output.skipped {
        let key = LogKey::Skipped(s.kind, s.expected);
        if s.expected {
            // the stale frame of a user openni_tracker no longer tracks: normal, said quietly
            if camera.throttle.due(key, 30.0) {
                ros_info!(
                    "{}: skipping {} (user no longer tracked?): {}",
                    camera.name,
                    s.frame,
                    s.reason
                );
            }
        } else if camera.throttle.due(key, 5.0) {
            ros_warn!("{}: no estimate for {}: {}", camera.name, s.frame, s.reason);
        }
    }
    if output.array.hands.is_empty()
        && output.skipped.is_empty()
        && camera.throttle.due(LogKey::NoHands, 10.0)
    {
        let from = camera
            .processor
            .lock()
            .map_or(HandsFrom::Tracker, |p| p.config.hands_from);
        if from == HandsFrom::Tracker {
            ros_info!(
                "{}: no tracker hand frames on /tf (is openni_tracker running? ~hands_from: detector needs none)",
                camera.name
            );
        } else {
            ros_info!("{}: no hand in view", camera.name);
        }
    }
    if !output.transforms.is_empty() {
        if let Err(e) = tf_pub.send(TFMessage {
            transforms: output.transforms,
        }) {
            ros_warn_throttle!(5.0, "publishing tf failed: {e}");
        }
    }
    if camera.debug.subscriber_count() > 0 {
        if let Ok((depth, cam)) = FrameProcessor::frame_inputs(image, info.as_ref()) {
            let hands: Vec<_> = output
                .array
                .hands
                .iter()
                .zip(&output.estimates)
                .map(|(h, e)| SheetHand {
                    center: point(&h.center),
                    camera_from_hand: unit_quaternion(&h.orientation).to_rotation_matrix(),
                    tracker_guess: point(&h.tracker_position),
                    box_px: e.pose_input.crop_box.size_px.x,
                })
                .collect();
            let sheet = estimates_sheet(&depth.view(), &cam, &hands);
            let msg = Image {
                header: output.array.header.clone(),
                height: sheet.height(),
                width: sheet.width(),
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: sheet.width() * 3,
                data: sheet.into_raw(),
            };
            camera.debug.send(msg).ok();
        }
    }
    match camera.hands.send(output.array) {
        Ok(()) => {
            camera.answered.fetch_add(1, Ordering::Relaxed);
        }
        Err(e) => {
            ros_warn_throttle!(5.0, "publishing hands failed: {e}");
        }
    }
    camera.markers.send(output.markers).ok();
    ros_info_throttle!(60.0, "{}", camera.counts());
}
