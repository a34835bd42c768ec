//! `hand_orientation replay BAG`: the node's processing, offline — tf from the bag, no roscore.
//!
//! Every depth image is processed when it is reached in the bag, with the tf and camera_info
//! seen before it, exactly as the live node would have processed it. Where the bag carries
//! ground truth (`/hand_orientation_sim/ground_truth`), the accuracy is reported.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args as ClapArgs;
use estimator_core::metrics::{geodesic_angle_rad, localization_error_px, orientation_error_rad};
use estimator_core::pipeline::{
    CameraKind, EstimatorSettings, DEFAULT_HEADS, DEFAULT_PUBLISHED, DEFAULT_SECOND_VIEW_ABOVE_DEG,
};
use nalgebra::{Point2, Rotation3};
use ros_bridge::bag::{BagMessage, BagReader, BagWriter};
use ros_bridge::msg::geometry_msgs::Quaternion;
use ros_bridge::msg::hand_orientation_msgs::{HandOrientation, HandOrientationArray};
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::processor::{FrameProcessor, HandsFrom, ProcessorConfig, TrackerConfig};
use ros_bridge::tf::{nanos, TfBuffer};
use ros_bridge::{point, unit_quaternion};

use crate::stats::{mean, median, spearman};
use serde_json::json;

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    /// The bag to replay.
    pub bag: PathBuf,
    /// Model folder (default: the shipped models).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Whose rotation is published: a head, or heads joined by + for their mean.
    #[arg(long, default_value = DEFAULT_PUBLISHED)]
    pub head: String,
    /// Heads run beside the published ones: comma-separated, "all" (the holistic heads) or
    /// "none".
    #[arg(long, default_value = DEFAULT_HEADS)]
    pub extra_heads: String,
    /// Depth image topic (default: the bag's sensor_msgs/Image topic ending in depth/image_raw or depth/image).
    #[arg(long)]
    pub image_topic: Option<String>,
    /// CameraInfo topic (default: beside the image topic).
    #[arg(long)]
    pub info_topic: Option<String>,
    #[arg(long, default_value = "/hand_orientation_sim/ground_truth")]
    pub truth_topic: String,
    /// Tracker tf tolerance (s).
    #[arg(long, default_value_t = 0.1)]
    pub tolerance: f64,
    /// Temporal filter: fraction of the previous estimate kept (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub smoothing: f64,
    /// Write the summary (and per-frame results) as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the input plus our results (/hand_orientation/hands, /tf, markers) as a bag.
    #[arg(long)]
    pub out_bag: Option<PathBuf>,
    /// Print only the summary.
    #[arg(long)]
    pub quiet: bool,
    /// libtorch threads (default: the cores available, at most 2).
    #[arg(long, default_value_t = estimator_core::model::default_threads().into())]
    pub threads: i64,
    /// Test-time in-plane views per crop, 1 to 16 (`Estimator::set_views`; 1: the plain pipeline).
    #[arg(long, default_value_t = 1)]
    pub views: usize,
    /// With one view: a hand whose heads disagree by more (degrees) also gets its pose crop
    /// turned by 180° (`Estimator::set_second_view_above`); negative: never.
    #[arg(long, default_value_t = DEFAULT_SECOND_VIEW_ABOVE_DEG.unwrap_or(-1.0), allow_negative_numbers = true)]
    pub second_view_above: f64,
    /// Whether the localization stage refines the tracker's positions (`--refine false` centres
    /// the pose crop on them, for exact positions).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub refine: bool,
    /// Where the hands come from: the bag's tracker frames, the hand detector on the depth
    /// alone, or both (the detector's hands where the tracker has none). Detected hands are
    /// compared with the nearest ground-truth hand within 10 cm.
    #[arg(long, default_value = "tracker", value_parser = ["tracker", "detector", "both"])]
    pub hands_from: String,
    /// A detected hand answered with a lower confidence is not published (0 to 1; the node's
    /// `~min_confidence`).
    #[arg(long, default_value_t = 0.0)]
    pub min_confidence: f64,
    /// The detector's weights (default: `detector.ot` in the model folder).
    #[arg(long)]
    pub detector: Option<PathBuf>,
    /// Which frames go through the model folder's variants for a camera family, where it has
    /// them: auto (by the image size: the RealSense D400 modes are stereo; the Azure Kinect,
    /// Femto and Kinect v2 modes are tof), stereo or tof (every frame through that family's),
    /// other (none).
    #[arg(long, default_value = "auto")]
    pub camera_kind: CameraKind,
}

impl Args {
    /// The estimator these arguments ask for.
    pub fn settings(&self) -> Result<EstimatorSettings> {
        Ok(EstimatorSettings {
            models: self
                .models
                .clone()
                .unwrap_or_else(ros_bridge::shipped_models_dir),
            threads: self.threads,
            views: self.views,
            refine: self.refine,
            detector: self.hands_from != "tracker",
            detector_file: self.detector.clone(),
            camera_kind: self.camera_kind,
            ..EstimatorSettings::with_heads(Some(&self.head), &self.extra_heads)
                .map_err(|e| anyhow::anyhow!("--head / --extra-heads: {e}"))?
        }
        .second_view_above_or_never(self.second_view_above))
    }
}

fn rotation(q: &Quaternion) -> Rotation3<f64> {
    unit_quaternion(q).to_rotation_matrix()
}

fn pick_image_topic(types: &HashMap<String, String>) -> Result<String> {
    let mut images: Vec<&String> = types
        .iter()
        .filter(|(_, t)| t.as_str() == "sensor_msgs/Image")
        .map(|(n, _)| n)
        .collect();
    images.sort();
    images
        .iter()
        .find(|t| t.ends_with("depth/image_raw") || t.ends_with("depth/image"))
        .or(images.first())
        .map(|t| t.to_string())
        .context("the bag has no sensor_msgs/Image topic")
}

/// Accuracy of a frame's results against its ground truth.
#[derive(Debug, Default)]
struct Accuracy {
    orientation_deg: Vec<f64>,
    geodesic_deg: Vec<f64>,
    center_px: Vec<f64>,
    center_m: Vec<f64>,
    tracker_px: Vec<f64>,
    confidence_and_error: Vec<(f64, f64)>,
    /// Per hand with joints on both sides: the mean distance of its joints to the truth's (m).
    joint_error_m: Vec<f64>,
    matched: usize,
    /// Matched hands named with the truth's side (a detected hand is matched by position).
    side_right: usize,
    truth_hands_in_view: usize,
}

/// The truth hand within 10 cm of `h`'s centre, the nearest.
fn nearest_hand<'a>(
    truth: &'a HandOrientationArray,
    h: &HandOrientation,
) -> Option<&'a HandOrientation> {
    truth
        .hands
        .iter()
        .map(|t| ((point(&t.center) - point(&h.center)).norm(), t))
        .filter(|(d, _)| *d < 0.1)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, t)| t)
}

/// The tracker's tf topic (with or without the leading slash).
fn is_tf(topic: &str) -> bool {
    topic.trim_start_matches('/') == "tf"
}

#[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
pub fn run(args: &Args) -> Result<()> {
    let setup = args.settings()?;
    let estimator = setup.build()?;
    let (head, heads) = (setup.published.clone(), setup.heads());
    // Two passes over the bag, each holding one chunk at a time: the first gathers the topics,
    // the truth and the tracker's tf (small beside the images), the second runs the frames. A
    // damaged bag fails in the first, before anything is estimated.
    let mut types: HashMap<String, String> = HashMap::new();
    let mut truth: HashMap<i64, HandOrientationArray> = HashMap::new();
    let mut tf_messages: Vec<BagMessage> = Vec::new();
    for m in BagReader::open(&args.bag)? {
        let m = m?;
        types.entry(m.topic.clone()).or_insert_with(|| m.tp.clone());
        if m.topic == args.truth_topic {
            let t: HandOrientationArray = m.decode(&args.bag)?;
            truth.insert(nanos(&t.header.stamp), t);
        } else if is_tf(&m.topic) {
            tf_messages.push(m);
        }
    }
    tf_messages.sort_by_key(|m| m.time_ns);
    let image_topic = match &args.image_topic {
        Some(t) => t.clone(),
        None => pick_image_topic(&types)?,
    };
    let info_topic =
        args.info_topic
            .clone()
            .unwrap_or_else(|| match image_topic.rsplit_once('/') {
                Some((ns, _)) => format!("{ns}/camera_info"),
                None => "camera_info".into(),
            });
    if !types.contains_key(&image_topic) {
        bail!("{}: no topic {image_topic}", args.bag.display());
    }
    let config = ProcessorConfig {
        head: head.clone(),
        smoothing: args.smoothing,
        tracker: TrackerConfig {
            tolerance_s: args.tolerance,
            ..Default::default()
        },
        hands_from: HandsFrom::parse(&args.hands_from).map_err(anyhow::Error::msg)?,
        min_confidence: args.min_confidence,
        ..Default::default()
    };
    let hands_from = config.hands_from;
    let mut processor = FrameProcessor::new(config)?;
    let mut tf = TfBuffer::default();
    let mut info: Option<CameraInfo> = None;
    let mut out_bag = match &args.out_bag {
        Some(p) => Some(BagWriter::create(p, true)?),
        None => None,
    };

    let mut acc = Accuracy::default();
    let mut frames = 0usize;
    let mut dropped_frames = 0usize;
    let mut hands_total = 0usize;
    let mut latencies = Vec::new();
    let mut per_frame = Vec::new();
    let mut previous: HashMap<String, Rotation3<f64>> = HashMap::new();
    let mut jitter_deg = Vec::new();
    // the truth's own frame-to-frame rotation: what the estimates' jitter is to be compared with
    let mut truth_previous: HashMap<String, Rotation3<f64>> = HashMap::new();
    let mut truth_motion_deg = Vec::new();
    // by kind (a closed set), not by the reason's text, which carries the sender's frame names
    let mut skipped_reasons: std::collections::BTreeMap<String, usize> = Default::default();
    let started = Instant::now();
    // The live node waits up to the tolerance for the tracker's answer to a frame (published
    // after the frame): the replay feeds tf up to that far ahead of each image.
    let mut tf_fed = 0usize;
    let lookahead_ns = (args.tolerance * 1e9) as i64;
    // the bag's order: chunk by chunk, as it was recorded, each chunk in time order
    for m in BagReader::open(&args.bag)? {
        let m = m?;
        if let Some(w) = out_bag.as_mut() {
            w.write_raw(&m.topic, &m.tp, &m.md5, &m.definition, m.time_ns, &m.data)?;
        }
        match m.topic.as_str() {
            t if is_tf(t) => {}
            "/tf_static" | "tf_static" => {
                tf.insert_all(&m.decode::<TFMessage>(&args.bag)?, true);
            }
            t if t == info_topic => info = Some(m.decode(&args.bag)?),
            t if t == image_topic => {
                let image: Image = m.decode(&args.bag)?;
                frames += 1;
                let stamp = nanos(&image.header.stamp);
                let ready_by = stamp.max(m.time_ns) + lookahead_ns;
                // tf recorded before this image, then what the node would wait for
                while let Some(t) = tf_messages.get(tf_fed).filter(|t| t.time_ns <= m.time_ns) {
                    tf.insert_all(&t.decode::<TFMessage>(&args.bag)?, false);
                    tf_fed += 1;
                }
                while let Some(t) = tf_messages
                    .get(tf_fed)
                    .filter(|t| t.time_ns <= ready_by && !processor.tracker_ready(&tf, stamp))
                {
                    tf.insert_all(&t.decode::<TFMessage>(&args.bag)?, false);
                    tf_fed += 1;
                }
                let output =
                    match processor.process(&estimator, &image, info.as_ref(), &tf, Instant::now())
                    {
                        Ok(o) => o,
                        Err(e) => {
                            dropped_frames += 1;
                            eprintln!("frame {frames}: dropped: {e}");
                            continue;
                        }
                    };
                for s in output.skipped.iter().filter(|s| !s.expected) {
                    *skipped_reasons.entry(format!("{:?}", s.kind)).or_default() += 1;
                }
                latencies.push(output.array.latency_ms);
                hands_total += output.array.hands.len();
                let truth_frame = truth.get(&stamp);
                let mut frame_json = Vec::new();
                for h in &output.array.hands {
                    let r = rotation(&h.orientation);
                    if let Some(prev) = previous.insert(h.tracker_frame.clone(), r) {
                        jitter_deg.push(geodesic_angle_rad(&prev, &r).to_degrees());
                    }
                    let mut entry = json!({
                        "tracker_frame": h.tracker_frame, "side": h.side, "user": h.user_id,
                        "tracker_position": [h.tracker_position.x, h.tracker_position.y, h.tracker_position.z],
                        "center": [h.center.x, h.center.y, h.center.z], "center_px": [h.center_u, h.center_v],
                        "orientation_xyzw": [h.orientation.x, h.orientation.y, h.orientation.z, h.orientation.w],
                        "confidence": h.confidence, "disagreement_deg": h.disagreement_deg,
                    });
                    if !h.joints.is_empty() {
                        entry["joints"] =
                            json!(h.joints.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>());
                        entry["joint_spread_m"] = json!(h.joint_spread);
                    }
                    // a tracker hand is its own frame's truth; a detected one the nearest truth
                    // (the detector's own names may be a tracker's: `left_hand_1`)
                    let matched = truth_frame.and_then(|t| {
                        let by_name =
                            || t.hands.iter().find(|t| t.tracker_frame == h.tracker_frame);
                        match hands_from {
                            HandsFrom::Detector => nearest_hand(t, h),
                            HandsFrom::Both => by_name().or_else(|| nearest_hand(t, h)),
                            HandsFrom::Tracker => by_name(),
                        }
                    });
                    if let Some(t) = matched {
                        let e = orientation_error_rad(&r, &rotation(&t.orientation)).to_degrees();
                        let px = localization_error_px(
                            &Point2::new(h.center_u, h.center_v),
                            &Point2::new(t.center_u, t.center_v),
                        );
                        acc.orientation_deg.push(e);
                        acc.geodesic_deg
                            .push(geodesic_angle_rad(&r, &rotation(&t.orientation)).to_degrees());
                        acc.center_px.push(px);
                        acc.center_m
                            .push((point(&h.center) - point(&t.center)).norm());
                        acc.confidence_and_error.push((h.confidence, e));
                        if !h.joints.is_empty() && h.joints.len() == t.joints.len() {
                            let d = h.joints.iter().zip(&t.joints);
                            let d = d.map(|(a, b)| (point(a) - point(b)).norm()).sum::<f64>();
                            let d = d / h.joints.len() as f64;
                            acc.joint_error_m.push(d);
                            entry["joint_error_m"] = json!(d);
                        }
                        acc.matched += 1;
                        acc.side_right += usize::from(t.side == h.side);
                        entry["orientation_error_deg"] = json!(e);
                        entry["truth_side"] = json!(t.side);
                        entry["center_error_px"] = json!(px);
                    }
                    if !args.quiet {
                        let q = &h.orientation;
                        let err = entry
                            .get("orientation_error_deg")
                            .and_then(serde_json::Value::as_f64)
                            .map(|e| format!("  error {e:5.1}°"))
                            .unwrap_or_default();
                        println!(
                            "frame {frames:4} {:>14}: centre ({:6.3}, {:6.3}, {:6.3}) m  q_xyzw ({:6.3}, {:6.3}, {:6.3}, {:6.3})  conf {:.2}{err}",
                            h.tracker_frame, h.center.x, h.center.y, h.center.z, q.x, q.y, q.z, q.w, h.confidence
                        );
                    }
                    frame_json.push(entry);
                }
                if let Some(t) = truth_frame {
                    let camera = info
                        .as_ref()
                        .and_then(|i| ros_bridge::camera_from_info(i).ok());
                    for th in &t.hands {
                        let r = rotation(&th.orientation);
                        if let Some(prev) = truth_previous.insert(th.tracker_frame.clone(), r) {
                            truth_motion_deg.push(geodesic_angle_rad(&prev, &r).to_degrees());
                        }
                        let in_view = camera
                            .is_some_and(|c| c.contains(&Point2::new(th.center_u, th.center_v)));
                        if in_view {
                            acc.truth_hands_in_view += 1;
                            if let Some(px) =
                                camera.and_then(|c| c.project(&point(&th.tracker_position)).ok())
                            {
                                acc.tracker_px.push(localization_error_px(
                                    &px,
                                    &Point2::new(th.center_u, th.center_v),
                                ));
                            }
                        }
                    }
                }
                per_frame.push(json!({ "stamp_ns": stamp, "hands": frame_json, "latency_ms": output.array.latency_ms }));
                if let Some(w) = out_bag.as_mut() {
                    w.write("/hand_orientation/hands", m.time_ns, &output.array)?;
                    w.write(
                        "/tf",
                        m.time_ns,
                        &TFMessage {
                            transforms: output.transforms,
                        },
                    )?;
                    w.write("/hand_orientation/markers", m.time_ns, &output.markers)?;
                }
            }
            _ => {}
        }
    }
    if frames == 0 {
        bail!("{}: no messages on {image_topic}", args.bag.display());
    }
    let wall_s = started.elapsed().as_secs_f64();
    let summary = json!({
        "bag": args.bag.display().to_string(),
        "models": setup.models.display().to_string(),
        "refine": setup.refine,
        "threads": setup.threads,
        "head": head.name(),
        "heads": heads.iter().map(|h| h.name()).collect::<Vec<_>>(),
        "smoothing": args.smoothing,
        "views": args.views,
        "second_view_above_deg": estimator.second_view_above(),
        "frames": frames,
        "dropped_frames": dropped_frames,
        "hands": hands_total,
        "truth_hands_in_view": acc.truth_hands_in_view,
        "matched_hands": acc.matched,
        "matched_side_right_pct": (acc.matched > 0).then(|| 100.0 * acc.side_right as f64 / acc.matched as f64),
        "orientation_mean_deg": mean(&acc.orientation_deg),
        "orientation_median_deg": median(&acc.orientation_deg),
        "geodesic_mean_deg": mean(&acc.geodesic_deg),
        "center_mean_px": mean(&acc.center_px),
        "center_mean_m": mean(&acc.center_m),
        "joint_error_mean_m": mean(&acc.joint_error_m),
        "joint_error_hands": acc.joint_error_m.len(),
        "tracker_center_mean_px": mean(&acc.tracker_px),
        "confidence_error_spearman": spearman(&acc.confidence_and_error),
        "frame_to_frame_rotation_deg": mean(&jitter_deg),
        "truth_frame_to_frame_rotation_deg": mean(&truth_motion_deg),
        "latency_ms_mean": mean(&latencies),
        "skipped": skipped_reasons,
        "wall_s": wall_s,
    });
    println!(
        "replayed {frames} frames ({dropped_frames} dropped), {hands_total} hand estimates ({} matched to ground truth of {} hands in view, {} of them named with its side); orientation_mean_deg={} center_mean_px={} (tracker guess {} px); frame-to-frame rotation {} deg; {:.1} ms per frame",
        acc.matched,
        acc.truth_hands_in_view,
        acc.side_right,
        fmt(mean(&acc.orientation_deg)),
        fmt(mean(&acc.center_px)),
        fmt(mean(&acc.tracker_px)),
        fmt(mean(&jitter_deg)),
        mean(&latencies)
    );
    if let Some(path) = &args.json {
        let mut full = summary.clone();
        full["per_frame"] = json!(per_frame);
        write_json(path, &full)?;
    }
    if let (Some(w), Some(p)) = (out_bag, &args.out_bag) {
        w.finish()?;
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "n/a".into()
    }
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}
