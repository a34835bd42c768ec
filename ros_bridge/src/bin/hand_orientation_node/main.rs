//! `hand_orientation_node`: hand orientations from depth images, next to openni_tracker or
//! from the depth alone (the hand detector).
//!
//! ```text
//!  <cam>/depth/image_raw ─┐                          ┌─► /tf  <tracker frame>_orientation
//!  <cam>/depth/camera_info┼─► FrameProcessor ────────┼─► ~hands       HandOrientationArray
//!  /tf, /tf_static ───────┘   (one model, shared)    ├─► ~markers     MarkerArray
//!                                                    └─► ~debug_image (only while subscribed)
//! ```
//! Private parameters (defaults). For the whole process, since its cameras share one model:
//! `~models` (the shipped models), `~head` (dense: the dense head's rotation; dense:16+rot6d, the mean of the
//! two heads' rotations with the dense one weighted sixteen times, is a little more accurate
//! for twice the network work),
//! `~extra_heads` ("none" beside the published ones; "all": the holistic heads), `~detector` (the
//! hand detector's weights; default `detector.ot` in `~models`), `~threads` (1), `~views`
//! (1; up to 16 test-time in-plane views per crop, averaged: more accurate for as many network
//! passes), `~second_view_above_deg` (30; with one view, a hand whose heads disagree by more
//! also gets its pose crop turned by 180°; negative: never), `~refine` (true; false centres the pose crop on the tracker's positions themselves,
//! for trackers that are exact), `~camera_kind` (auto: frames of the RealSense D400 image
//! sizes, 848×480, 1280×720 and below, go through the model folder's stereo variant where it
//! has one, and those of the Azure Kinect, Femto and Kinect v2 depth modes through its tof
//! variant; stereo or tof: every frame through that family's; other: none), `~cameras` ([""]: the node's own namespace; several namespaces
//! share one model, each with its own topics under `~<ns>/`).
//!
//! Per camera: `~hands_from` (tracker: the tracker's hand frames; detector: the hand detector on
//! the depth alone, frames `~detector_frame_pattern` ("{side}_hand_{id}"), an id per hand while it
//! stays in view; both: the tracker's hands, and the detector's, "{side}_hand_detected_{id}",
//! where the tracker has none), `~tolerance` (0.1 s), `~queue_size` (1, at most 8: a slow frame drops the older ones),
//! `~min_confidence` (0; a detected hand of a lower confidence is not published, a tracker's
//! always is), `~smoothing` (0 = off), `~tracker_parent` (openni_depth_frame), `~hand_frame_pattern`
//! ("{side}_hand_{user}"), `~hand_frames` ([]), `~max_users` (15), `~swap_sides` (false; auto:
//! the detector compares its sides with the tracker's over the first 30 hands and exchanges the
//! tracker's where it names them mirrored, logged once),
//! `~frame_suffix` ("_orientation"), `~joint_frames` (false; true adds a tf frame per joint of
//! the dense head, `<hand's frame>_<joint name>`, e.g.
//! `left_hand_1_orientation_index_finger_tip`). Each is
//! `~<ns>/<name>` where set, else `~<name>` (e.g. a `~<ns>/frame_suffix` of its own, so that two
//! cameras estimating the same tracker's hands publish different frames).
//!
//! Messages arrive as bytes and are checked against their type's definition before they are
//! decoded ([`ros_bridge::wire`]): a length or count that does not fit in its message drops
//! the message, where rosrust's own decoder would size a buffer by it. A connection that
//! announces a message beyond `~max_message_mb` (128 MiB), or a connection header beyond
//! 1 MiB, is closed before anything is allocated for it (the patched rosrust in `vendor/`).
//! The XML-RPC server and each topic serve at most `~max_connections` (16) connections at once
//! and close one idle for `~idle_timeout` (10 s); the excess is closed at once (patched
//! tiny_http and rosrust in `vendor/`).
//!
//! A bad frame (wrong encoding, size not matching camera_info, no valid depth) or a hand that
//! cannot be estimated (missing or stale tf, out of view, behind the camera) is logged at most
//! every few seconds and dropped; the node keeps running.

mod camera;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Result;
use estimator_core::model::default_threads;
use estimator_core::pipeline::{
    CameraKind, ConfigError, Estimator, EstimatorSettings, SetupError, DEFAULT_HEADS,
    DEFAULT_PUBLISHED, DEFAULT_SECOND_VIEW_ABOVE_DEG,
};
use ros_bridge::limits::PeerLimits;
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::params::{camera_param, join, private, swap_sides_param};
use ros_bridge::processor::{
    FrameProcessor, HandsFrom, ProcessorConfig, TrackerConfig, DETECTOR_PATTERN,
    DETECTOR_PATTERN_BESIDE_TRACKER,
};
use ros_bridge::startup;
use ros_bridge::tf::{TfBuffer, MAX_FRAME_ID_BYTES};
use ros_bridge::wire::decode_checked;
use ros_bridge::{param, ros_error};
use rosrust::RawMessage;
use rosrust::{ros_info, ros_warn, ros_warn_throttle};

use camera::{handle_image, Camera, Throttle};

/// A camera that sends no depth image for this long gets a warning naming its topic (s).
const SILENCE_WARN_S: u64 = 5;

/// Milliseconds since the node started.
fn since_start_ms() -> u64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    let ms = START.get_or_init(Instant::now).elapsed().as_millis();
    u64::try_from(ms).unwrap_or(u64::MAX)
}

/// `topic` as the node resolves it: its namespace and the remappings of the command line.
fn resolved(topic: &str) -> String {
    // rosrust resolves a parameter's name as it does a topic's (namespace, remappings)
    rosrust::param(topic).map_or_else(|| topic.to_string(), |p| p.name().to_string())
}

/// Warns, every [`SILENCE_WARN_S`] seconds while it lasts, about each camera that has sent no
/// depth image for that long: a node listening on the wrong topic says so; and, at most every
/// 10 s, about connections refused beyond `~max_connections`. Ends with the node.
fn watch_silence(cameras: Vec<Arc<Camera>>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut warned_ms = vec![0u64; cameras.len()];
        let mut refused = ros_bridge::limits::refused_connections();
        while rosrust::is_ok() {
            std::thread::sleep(Duration::from_millis(200));
            let now_refused = ros_bridge::limits::refused_connections();
            if now_refused > refused {
                ros_warn_throttle!(
                    10.0,
                    "refused {} connection(s) beyond ~max_connections ({} at once); is a peer leaking sockets?",
                    now_refused - refused,
                    ros_bridge::limits::max_connections()
                );
                refused = now_refused;
            }
            let now = since_start_ms();
            for (camera, warned) in cameras.iter().zip(&mut warned_ms) {
                let last = camera.last_frame_ms.load(Ordering::Relaxed);
                let quiet = now.saturating_sub(last.max(*warned));
                if quiet >= SILENCE_WARN_S * 1000 {
                    *warned = now;
                    let what = if last == 0 {
                        "no depth image yet".to_string()
                    } else {
                        format!("no depth image for {} s", now.saturating_sub(last) / 1000)
                    };
                    ros_warn!(
                        "{}: {what} on {} (is the camera running, and publishing on that topic?)",
                        camera.name,
                        camera.image_topic
                    );
                }
            }
        }
    })
}

/// What a peer may announce and hold open ([`PeerLimits::from_params`]; [`watch_silence`]
/// warns about refused connections), and the largest tf message.
fn set_peer_limits() {
    PeerLimits::from_params().apply();
    // tf messages are small (openni_tracker sends one transform each, tf2 a few dozen): a
    // larger one ends its publisher's connection, and the queue holds at most TF_QUEUE of them
    for topic in ["/tf", "/tf_static"] {
        rosrust::set_max_message_len_for(topic, MAX_TF_MESSAGE_BYTES);
    }
}

/// The most cameras one process serves (each holds its queue of frames).
const MAX_CAMERAS: usize = 16;
/// The most frames a camera's queue holds (each up to ~max_message_mb).
const MAX_QUEUE: usize = 8;

/// The largest tf message taken (12 000 transforms of short names).
const MAX_TF_MESSAGE_BYTES: usize = 1 << 20;
/// tf messages waiting for the buffer: with [`MAX_TF_MESSAGE_BYTES`], at most 64 MiB.
const TF_QUEUE: usize = 64;

#[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
fn run() -> Result<()> {
    if !startup::connect("hand_orientation_node") {
        return Ok(());
    }
    since_start_ms(); // the silence watch counts from here
    set_peer_limits();
    let head_name: String = param("~head", DEFAULT_PUBLISHED.to_string());
    if rosrust::param("~heads").is_some_and(|p| p.exists().unwrap_or(false)) {
        anyhow::bail!(
            "~heads is now called ~extra_heads (the heads run beside the published ones)"
        );
    }
    let setup = EstimatorSettings {
        models: param(
            "~models",
            ros_bridge::shipped_models_dir().display().to_string(),
        )
        .into(),
        threads: param("~threads", i64::from(default_threads())),
        views: param("~views", 1usize),
        refine: param("~refine", true),
        camera_kind: param("~camera_kind", CameraKind::Auto.name().to_string())
            .parse()
            .map_err(|e| anyhow::anyhow!("~camera_kind: {e}"))?,
        ..EstimatorSettings::with_heads(
            Some(&head_name),
            &param("~extra_heads", DEFAULT_HEADS.to_string()),
        )
        .map_err(|e| anyhow::anyhow!("~head / ~extra_heads: {e}"))?
    }
    .second_view_above_or_never(param(
        "~second_view_above_deg",
        DEFAULT_SECOND_VIEW_ABOVE_DEG.unwrap_or(-1.0),
    ));
    let head = setup.published.clone();
    // every default is the processor's own (ProcessorConfig::default), so the node and the
    // replay agree by construction
    let camera_config = |ns: &str| -> Result<ProcessorConfig> {
        let d = ProcessorConfig::default();
        let hands_from = HandsFrom::parse(&camera_param(ns, "hands_from", "tracker".to_string()))
            .map_err(|e| anyhow::anyhow!("~hands_from: {e}"))?;
        let swap = swap_sides_param(ns)?;
        let pattern = match hands_from {
            HandsFrom::Both => DETECTOR_PATTERN_BESIDE_TRACKER,
            _ => DETECTOR_PATTERN,
        };
        Ok(ProcessorConfig {
            tracker: TrackerConfig {
                parent: camera_param(ns, "tracker_parent", d.tracker.parent),
                pattern: camera_param(ns, "hand_frame_pattern", d.tracker.pattern),
                max_users: camera_param(ns, "max_users", d.tracker.max_users),
                frames: camera_param(ns, "hand_frames", d.tracker.frames),
                swap_sides: swap.unwrap_or(false),
                tolerance_s: camera_param(ns, "tolerance", d.tracker.tolerance_s),
            },
            head: head.clone(),
            frame_suffix: camera_param(ns, "frame_suffix", d.frame_suffix),
            smoothing: camera_param(ns, "smoothing", d.smoothing).clamp(0.0, 0.99),
            joint_frames: camera_param(ns, "joint_frames", d.joint_frames),
            marker_lifetime_s: d.marker_lifetime_s,
            hands_from,
            detector_pattern: camera_param(ns, "detector_frame_pattern", pattern.to_string()),
            check_sides: swap.is_none() && hands_from != HandsFrom::Detector,
            tracking: d.tracking,
            min_confidence: camera_param(ns, "min_confidence", d.min_confidence),
        })
    };
    let cameras: Vec<String> = param("~cameras", vec![String::new()]);
    if cameras.len() > MAX_CAMERAS || cameras.iter().any(|c| c.len() > 256) {
        anyhow::bail!(
            "~cameras: at most {MAX_CAMERAS} namespaces of at most 256 bytes, not {}",
            cameras.len()
        );
    }
    let configs = cameras
        .iter()
        .map(|ns| camera_config(ns))
        .collect::<Result<Vec<_>>>()?;
    for c in &configs {
        if c.detector_pattern.len() > 200 || !c.detector_pattern.contains("{id}") {
            anyhow::bail!("~detector_frame_pattern must hold {{id}} and be at most 200 bytes");
        }
    }
    // one detector for every camera that needs it
    let detector_file: String = param("~detector", String::new());
    let setup = EstimatorSettings {
        detector_file: (!detector_file.is_empty()).then(|| detector_file.into()),
        detector: configs
            .iter()
            .any(|c| c.hands_from != HandsFrom::Tracker || c.check_sides),
        ..setup
    };
    let estimator = setup.build().map_err(|e| setup_error(e, &setup))?;
    let settings = setup.describe(&estimator);
    let (heads, models) = (setup.heads(), setup.models.display());
    let estimator = Arc::new(Mutex::new(estimator));

    let tf = Arc::new(Mutex::new(TfBuffer::default()));
    let tf_subscribers = [("/tf", false), ("/tf_static", true)]
        .into_iter()
        .map(|(topic, is_static)| {
            let tf = Arc::clone(&tf);
            rosrust::subscribe(topic, TF_QUEUE, move |raw: RawMessage| {
                match decode_checked::<TFMessage>(&raw.0) {
                    Ok(m) => {
                        let refused = tf.lock().map_or(0, |mut tf| tf.insert_all(&m, is_static));
                        if refused > 0 {
                            ros_warn_throttle!(
                                5.0,
                                "ignored {refused} transform(s) of a {topic} message: a frame id empty, its own parent or longer than {MAX_FRAME_ID_BYTES} bytes"
                            );
                        }
                    }
                    Err(e) => {
                        ros_warn_throttle!(5.0, "dropped a malformed tf message: {e}");
                    }
                }
            })
            .map_err(ros_error)
        })
        .collect::<Result<Vec<_>, ros_bridge::RosError>>()?;
    let tf_pub = Arc::new(rosrust::publish::<TFMessage>("/tf", 100).map_err(ros_error)?);

    let mut keep = Vec::new();
    let mut counted = Vec::new();
    for (ns, config) in cameras.iter().zip(configs) {
        let hands_from = config.hands_from;
        let queue: usize = camera_param(ns, "queue_size", 1usize);
        if !(1..=MAX_QUEUE).contains(&queue) {
            anyhow::bail!("~queue_size of camera {ns:?}: 1 to {MAX_QUEUE} frames, not {queue}");
        }
        let info = Arc::new(Mutex::new(None));
        let camera = Arc::new(Camera {
            name: (if ns.is_empty() { "camera" } else { ns }).to_string(),
            info: Arc::clone(&info),
            processor: Mutex::new(FrameProcessor::new(config)?),
            hands: rosrust::publish(&private(ns, "hands"), 10).map_err(ros_error)?,
            markers: rosrust::publish(&private(ns, "markers"), 10).map_err(ros_error)?,
            debug: rosrust::publish(&private(ns, "debug_image"), 2).map_err(ros_error)?,
            frames: AtomicU64::new(0),
            answered: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            capped: AtomicU64::new(0),
            throttle: Throttle::default(),
            image_topic: resolved(&join(ns, "depth/image_raw")),
            last_frame_ms: AtomicU64::new(0),
        });
        let cam = Arc::clone(&camera);
        keep.push(
            rosrust::subscribe(&join(ns, "depth/camera_info"), 1, move |raw: RawMessage| {
                match decode_checked::<CameraInfo>(&raw.0) {
                    Ok(m) => {
                        if let Ok(mut i) = info.lock() {
                            *i = Some(m);
                        }
                    }
                    Err(e) => cam.malformed("camera_info", &e),
                }
            })
            .map_err(ros_error)?,
        );
        let (estimator, tf, tf_pub, cam) = (
            Arc::clone(&estimator),
            Arc::clone(&tf),
            Arc::clone(&tf_pub),
            Arc::clone(&camera),
        );
        keep.push(
            rosrust::subscribe(
                &join(ns, "depth/image_raw"),
                queue,
                move |raw: RawMessage| match decode_checked::<Image>(&raw.0) {
                    Ok(m) => handle_image(&cam, &estimator, &tf, &tf_pub, &m),
                    Err(e) => cam.malformed("depth image", &e),
                },
            )
            .map_err(ros_error)?,
        );
        ros_info!(
            "{}: depth from {} (queue {queue}), hands from {}, head {} (of {:?}), {settings}, models {models}",
            camera.name,
            camera.image_topic,
            hands_from.name(),
            head,
            heads.iter().map(|h| h.name()).collect::<Vec<_>>()
        );
        counted.push(camera);
    }
    let watch = watch_silence(counted.clone());
    rosrust::spin();
    exit_when_idle(watch, &estimator, &counted, (tf_subscribers, keep))
}

/// After shutdown (SIGINT, SIGTERM, rosnode kill): waits for the frame in the networks, prints
/// each camera's counts and ends the process with status 0, the networks still locked.
/// libtorch and oneDNN tear their statics down while the process exits, and a frame that a
/// subscriber's thread started then crashed the node (a segmentation fault after the counts, in
/// 3 of 12 stops of a camera-only node at 30 Hz); with the lock held no frame can start.
fn exit_when_idle<T>(
    watch: std::thread::JoinHandle<()>,
    estimator: &Mutex<Estimator>,
    cameras: &[Arc<Camera>],
    subscribers: T,
) -> ! {
    watch.join().ok();
    // poisoned or not, the guard is held until the process ends
    let _networks = estimator.lock();
    for camera in cameras {
        // after shutdown rosout is gone: the final count goes to stdout (the soak test reads it)
        println!("hand_orientation_node: {}", camera.counts());
    }
    drop(subscribers);
    std::process::exit(0)
}

/// A setup error with the parameter it comes from.
fn setup_error(e: SetupError, setup: &EstimatorSettings) -> anyhow::Error {
    match e {
        SetupError::Threads(m) => anyhow::anyhow!("~threads: {m}"),
        SetupError::Config(c @ ConfigError::Views(_)) => anyhow::anyhow!("~views: {c}"),
        SetupError::Config(c @ ConfigError::SecondView(_)) => {
            anyhow::anyhow!("~second_view_above_deg: {c}")
        }
        SetupError::Config(c) => anyhow::anyhow!("~head / ~extra_heads: {c}"),
        SetupError::Model(m) => anyhow::Error::new(m).context(format!(
            "loading the models from {}",
            setup.models.display()
        )),
    }
}

fn main() {
    startup::handle_stop_signals("hand_orientation_node");
    if let Err(e) = ros_bridge::openmp::restart_with_passive_openmp() {
        eprintln!("hand_orientation_node: restarting with OMP_WAIT_POLICY=PASSIVE: {e}");
        std::process::exit(1);
    }
    if let Err(e) = run() {
        if startup::stopped() {
            // stopped while it set up (a publisher refused after shutdown): a stop, not a failure
            std::process::exit(0);
        }
        eprintln!("hand_orientation_node: {e:#}");
        std::process::exit(1);
    }
}
