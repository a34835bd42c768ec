//! `hand_orientation bench`: per-frame latency from ROS image bytes to encoded results, per
//! stage, on the frames of a recorded bag — and the same pipeline in Python + PyTorch, in the
//! same run, as the yardstick.
//!
//! ```text
//!  bag ──all tf──► TfBuffer (the tracker answered in time)
//!  each Image's bytes ──decode──► process (checks, tf lookup, crops, forwards, messages)
//!                     ──encode HandOrientationArray + TFMessage + MarkerArray──► bytes
//! ```
//! Every configuration (libtorch threads × tracked hands) runs the frames once to warm up and
//! then `--repeat` times; each frame's wall time is one latency sample. `fps` is the sequential
//! throughput of one camera (1000 / mean latency). Nothing here asserts a time: tests check the
//! report's shape, docs/performance.md holds the figures with this command.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args as ClapArgs;
use estimator_core::metrics::geodesic_angle_rad;
use estimator_core::model::{set_threads, Head};
use estimator_core::pipeline::{
    ms_since, select_heads, Estimator, EstimatorSettings, Published, StageTimes, DEFAULT_PUBLISHED,
    DEFAULT_SECOND_VIEW_ABOVE_DEG,
};
use ros_bridge::bag::read_messages;
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::processor::{FrameProcessor, FrameTimes, ProcessorConfig, TrackerConfig};
use ros_bridge::tf::TfBuffer;
use ros_bridge::unit_quaternion;
use rosrust::RosMsg;
use serde_json::{json, Value};

use crate::bench_check;
use crate::stats::{mean_of as mean, quantile};

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    /// Recorded frames with two tracked people (default: the demo bag).
    #[arg(long)]
    pub bag: Option<PathBuf>,
    /// Model folder (default: the shipped models).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// What is published, and exactly the heads that run: the default pipeline is the
    /// localization net and the dense head; `dense:16+rot6d` adds the rot6d head, the two
    /// rotations averaged, and the second view where they disagree.
    #[arg(long, default_value = DEFAULT_PUBLISHED)]
    pub head: String,
    /// Also measure this list of heads with 4 hands (e.g. "all"); empty: skip.
    #[arg(long, default_value = "all")]
    pub also_heads: String,
    /// Also measure the headline heads with this many test-time in-plane views
    /// (`Estimator::set_views`), 2 and 4 hands; 1: skip.
    #[arg(long, default_value_t = 4)]
    pub also_views: usize,
    /// With one view: a hand whose published heads disagree by more (degrees) also gets its
    /// pose crop turned by 180° (`Estimator::set_second_view_above`); negative: never.
    #[arg(long, default_value_t = DEFAULT_SECOND_VIEW_ABOVE_DEG.unwrap_or(-1.0), allow_negative_numbers = true)]
    pub second_view_above: f64,
    /// Whether the localization stage refines the tracker's positions (`--refine false`: the
    /// pose crop centred on them).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub refine: bool,
    /// libtorch thread counts to measure (comma-separated); the last is the headline. Left out:
    /// 1 and the default of the node, replay and Python (the cores available, at most 2), so
    /// that the headline is what runs without flags.
    #[arg(long)]
    pub threads: Option<String>,
    /// Timed passes over the bag's frames per configuration (after one warm-up pass).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Python interpreter for the reference (default: the project venv, else python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Skip the Python + PyTorch reference.
    #[arg(long)]
    pub no_python: bool,
    /// Skip the hand detector's timings (measured where the model folder has a detector).
    #[arg(long)]
    pub no_detector: bool,
    /// The detector's weights (default: `detector.ot` in the model folder).
    #[arg(long)]
    pub detector: Option<PathBuf>,
    /// Write the report as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The tracker frames of 1, 2 and 4 hands (the demo bag's two people).
fn tracker_frames(hands: usize) -> Vec<String> {
    ["left_hand_1", "right_hand_1", "left_hand_2", "right_hand_2"]
        .iter()
        .take(hands)
        .map(|s| s.to_string())
        .collect()
}

pub(crate) struct Frames {
    images: Vec<Vec<u8>>,
    info: CameraInfo,
    tf: TfBuffer,
}

fn load_frames(bag: &Path) -> Result<Frames> {
    let messages = read_messages(bag)?;
    let mut tf = TfBuffer::new(3600.0);
    let mut info = None;
    let mut images = Vec::new();
    for m in &messages {
        match (m.topic.trim_start_matches('/'), m.tp.as_str()) {
            ("tf", _) => {
                tf.insert_all(&m.decode::<TFMessage>(bag)?, false);
            }
            ("tf_static", _) => {
                tf.insert_all(&m.decode::<TFMessage>(bag)?, true);
            }
            (_, "sensor_msgs/CameraInfo") if info.is_none() => {
                info = Some(m.decode::<CameraInfo>(bag)?);
            }
            // the drivers' depth topics: openni2 and Azure Kinect, realsense2_camera, iai_kinect2
            (t, "sensor_msgs/Image")
                if [
                    "depth/image_raw",
                    "depth/image",
                    "depth/image_rect_raw",
                    "image_depth",
                ]
                .iter()
                .any(|s| t.ends_with(s)) =>
            {
                images.push(m.data.clone());
            }
            _ => {}
        }
    }
    let info = info.with_context(|| format!("{}: no sensor_msgs/CameraInfo", bag.display()))?;
    if images.is_empty() {
        bail!("{}: no depth image topic", bag.display());
    }
    Ok(Frames { images, info, tf })
}

/// One hand's published answer: tracker frame, quaternion (x, y, z, w), centre pixel.
type HandResult = (String, [f64; 4], [f64; 2]);

/// Latency samples and the mean time of every stage.
#[derive(Default)]
pub(crate) struct Run {
    latency_ms: Vec<f64>,
    bytes_decode_ms: Vec<f64>,
    encode_ms: Vec<f64>,
    pub(crate) times: Vec<FrameTimes>,
    hands: Vec<usize>,
    /// Per frame of the last pass: (tracker frame, quaternion xyzw, centre px).
    results: Vec<Vec<HandResult>>,
}

pub(crate) fn run_config(
    estimator: &Estimator,
    head: &Published,
    frames: &Frames,
    hands: usize,
    repeat: usize,
) -> Result<Run> {
    let mut processor = FrameProcessor::new(ProcessorConfig {
        head: head.clone(),
        tracker: TrackerConfig {
            frames: tracker_frames(hands),
            ..Default::default()
        },
        ..Default::default()
    })?;
    let mut run = Run::default();
    for pass in 0..=repeat {
        let last = pass == repeat;
        for bytes in &frames.images {
            let received = Instant::now();
            let image =
                Image::decode(&mut bytes.as_slice()).context("decoding a sensor_msgs/Image")?;
            let decoded = ms_since(received);
            let out =
                processor.process(estimator, &image, Some(&frames.info), &frames.tf, received)?;
            let started = Instant::now();
            let mut encoded = Vec::new();
            out.array.encode(&mut encoded)?;
            TFMessage {
                transforms: out.transforms,
            }
            .encode(&mut encoded)?;
            out.markers.encode(&mut encoded)?;
            let latency = ms_since(received);
            if pass == 0 {
                continue; // warm-up
            }
            run.encode_ms.push(ms_since(started));
            run.latency_ms.push(latency);
            run.bytes_decode_ms.push(decoded);
            run.times.push(out.times);
            run.hands.push(out.array.hands.len());
            if last {
                run.results.push(
                    out.array
                        .hands
                        .iter()
                        .map(|h| {
                            let q = &h.orientation;
                            (
                                h.tracker_frame.clone(),
                                [q.x, q.y, q.z, q.w],
                                [h.center_u, h.center_v],
                            )
                        })
                        .collect(),
                );
            }
        }
    }
    Ok(run)
}

fn stage_means(run: &Run) -> Value {
    let e = |f: &dyn Fn(&StageTimes) -> f64| mean(run.times.iter().map(|t| f(&t.estimate)));
    let mut pose = serde_json::Map::new();
    if let Some(first) = run.times.first() {
        for (i, (head, _)) in first.estimate.pose_forward_ms.iter().enumerate() {
            pose.insert(
                head.name().into(),
                json!(e(&|s| s.pose_forward_ms.get(i).map_or(f64::NAN, |p| p.1))),
            );
        }
    }
    json!({
        "decode_ms": mean(run.bytes_decode_ms.iter().zip(&run.times).map(|(b, t)| b + t.decode_ms)),
        "decode_message_ms": mean(run.bytes_decode_ms.iter().copied()),
        "tf_lookup_ms": mean(run.times.iter().map(|t| t.tf_ms)),
        "localization_crop_ms": e(&|s| s.localization_input_ms),
        "localization_forward_ms": e(&|s| s.localization_forward_ms),
        "pose_crop_ms": e(&|s| s.pose_input_ms),
        "pose_forward_ms": pose,
        "decode_heads_ms": e(&|s| s.decode_ms),
        "depth_check_ms": e(&|s| s.check_ms),
        "output_ms": mean(run.times.iter().zip(&run.encode_ms).map(|(t, enc)| t.output_ms + enc)),
    })
}

pub(crate) fn summary(run: &Run) -> Value {
    let m = mean(run.latency_ms.iter().copied());
    json!({
        "latency_ms": {"p50": quantile(&run.latency_ms, 0.5), "p95": quantile(&run.latency_ms, 0.95), "p99": quantile(&run.latency_ms, 0.99), "mean": m, "max": quantile(&run.latency_ms, 1.0)},
        "fps": 1000.0 / m,
        "frames": run.latency_ms.len(),
        "hands_per_frame": mean(run.hands.iter().map(|&h| h as f64)),
        "stages_ms": stage_means(run),
    })
}

/// The best of ten 1024² single-precision products through libtorch (OpenBLAS, its own threads).
fn sgemm_gflops() -> Result<f64> {
    Ok(crate::doctor::sgemm_rates(10)?
        .into_iter()
        .fold(0.0, f64::max))
}

fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn python_interpreter(args: &Args) -> PathBuf {
    if let Some(p) = &args.python {
        return p.clone();
    }
    let venv = crate::repo_root().join(".venv/bin/python");
    if venv.exists() {
        venv
    } else {
        "python3".into()
    }
}

/// Runs scripts/reference_pipeline.py (`optimize`: with torch.jit.optimize_for_inference) and
/// reads its report.
fn python_reference(
    args: &Args,
    bag: &Path,
    models: &Path,
    head: &Published,
    threads: i32,
    second_view_above: Option<f64>,
    optimize: bool,
) -> Result<Value> {
    if !head
        .heads()
        .iter()
        .all(|h| matches!(h, Head::Rot6d | Head::Dense))
    {
        bail!("the Python reference runs the rot6d and dense heads, not {head} (--no-python skips it)");
    }
    let script = crate::repo_root().join("scripts/reference_pipeline.py");
    let out = std::env::temp_dir().join(format!("reference_{}.json", std::process::id()));
    let python = python_interpreter(args);
    let status = Command::new(&python)
        .arg(&script)
        .arg("--bag")
        .arg(bag)
        .arg("--models")
        .arg(models)
        .args([
            "--head",
            &head.name(),
            "--threads",
            &threads.to_string(),
            "--repeat",
            &args.repeat.to_string(),
            "--json",
        ])
        .arg(&out)
        .args(optimize.then_some("--optimize"))
        .args(
            second_view_above
                .map(|d| ["--second-view-above".to_string(), d.to_string()])
                .into_iter()
                .flatten(),
        )
        .status()
        .with_context(|| format!("running {} {}", python.display(), script.display()))?;
    if !status.success() {
        bail!("{} failed ({status})", script.display());
    }
    let text =
        std::fs::read_to_string(&out).with_context(|| format!("reading {}", out.display()))?;
    let _ = std::fs::remove_file(&out);
    Ok(serde_json::from_str(&text)?)
}

/// Mean rotation and centre difference between our results and the reference's.
fn agreement(run: &Run, reference: &Value) -> (f64, f64, usize) {
    let mut deg = Vec::new();
    let mut px = Vec::new();
    let empty = Vec::new();
    let frames = reference["results"].as_array().unwrap_or(&empty);
    for (ours, theirs) in run.results.iter().zip(frames) {
        for (frame, q, c) in ours {
            let Some(t) = theirs.as_array().and_then(|hs| {
                hs.iter()
                    .find(|h| h["tracker_frame"].as_str() == Some(frame.as_str()))
            }) else {
                continue;
            };
            let v = |key: &str, i: usize| t[key][i].as_f64().unwrap_or(f64::NAN);
            let quat = |q: [f64; 4]| {
                unit_quaternion(&ros_bridge::msg::geometry_msgs::Quaternion {
                    x: q[0],
                    y: q[1],
                    z: q[2],
                    w: q[3],
                })
                .to_rotation_matrix()
            };
            let theirs_q = [
                v("orientation_xyzw", 0),
                v("orientation_xyzw", 1),
                v("orientation_xyzw", 2),
                v("orientation_xyzw", 3),
            ];
            deg.push(geodesic_angle_rad(&quat(*q), &quat(theirs_q)).to_degrees());
            px.push(
                ((c[0] - v("center_px", 0)).powi(2) + (c[1] - v("center_px", 1)).powi(2)).sqrt(),
            );
        }
    }
    (
        mean(deg.iter().copied()),
        mean(px.iter().copied()),
        deg.len(),
    )
}

/// `--threads`: its comma-separated list, or 1 and the default of the node, replay and Python.
fn thread_counts(list: Option<&str>) -> Result<Vec<i32>> {
    let Some(list) = list else {
        let mut t = vec![1, estimator_core::model::default_threads()];
        t.dedup();
        return Ok(t);
    };
    list.split(',')
        .map(|t| {
            t.trim()
                .parse()
                .context("--threads: a comma-separated list of numbers")
        })
        .collect()
}

#[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
pub fn run(args: &Args) -> Result<()> {
    let bag = args
        .bag
        .clone()
        .unwrap_or_else(|| crate::repo_root().join("bags/demo.bag"));
    let models = args
        .models
        .clone()
        .unwrap_or_else(ros_bridge::shipped_models_dir);
    let threads = thread_counts(args.threads.as_deref())?;
    let Some(&headline_threads) = threads.last() else {
        bail!("--threads is empty")
    };
    // exactly the heads published, as the reference runs them
    let head = Published::parse(&args.head).map_err(|e| anyhow::anyhow!("--head: {e}"))?;
    let heads = head.heads().to_vec();
    let frames = load_frames(&bag)?;
    // before libtorch's OpenMP threads exist: they would spin beside OpenBLAS's
    let gflops = sgemm_gflops()?;
    // the estimator as every entry point sets it up; the thread counts are set per run below
    let setup = EstimatorSettings {
        models: models.clone(),
        published: head.clone(),
        extra_heads: Vec::new(),
        threads: headline_threads.into(),
        refine: args.refine,
        ..EstimatorSettings::default()
    }
    .second_view_above_or_never(args.second_view_above);
    let estimator = setup.build()?;
    let flops_per_hand = estimator.flops_per_hand();

    let mut configs = Vec::new();
    let mut headline = None;
    for &t in &threads {
        set_threads(t);
        for hands in [1, 2, 4] {
            let run = run_config(&estimator, &head, &frames, hands, args.repeat)?;
            let s = summary(&run);
            eprintln!(
                "threads {t}, {hands} hand(s), heads {}: p50 {:.2} ms, p99 {:.2} ms, {:.0} fps",
                args.head,
                s["latency_ms"]["p50"].as_f64().unwrap_or(f64::NAN),
                s["latency_ms"]["p99"].as_f64().unwrap_or(f64::NAN),
                s["fps"].as_f64().unwrap_or(f64::NAN)
            );
            configs.push(json!({"threads": t, "hands": hands, "heads": heads.iter().map(|h| h.name()).collect::<Vec<_>>(), "result": s}));
            if t == headline_threads && hands == 4 {
                headline = Some(run);
            } else if t == headline_threads && hands == 2 {
                configs.last_mut().expect("just pushed")["headline_2_hands"] = json!(true);
            }
        }
    }
    let headline = headline.context("no 4-hand run")?;
    let fps_2 = configs
        .iter()
        .find(|c| c["threads"] == headline_threads && c["hands"] == 2)
        .and_then(|c| c["result"]["fps"].as_f64());
    set_threads(headline_threads);

    let mut all_heads = Value::Null;
    if !args.also_heads.is_empty() {
        let (_, more) = select_heads(Some(&head.name()), &args.also_heads)
            .map_err(|e| anyhow::anyhow!("--also-heads: {e}"))?;
        let more_estimator = EstimatorSettings {
            extra_heads: more.clone(),
            ..setup.clone()
        }
        .build()?;
        let run = run_config(&more_estimator, &head, &frames, 4, args.repeat)?;
        let s = summary(&run);
        eprintln!(
            "threads {headline_threads}, 4 hands, heads {}: p50 {:.2} ms",
            args.also_heads,
            s["latency_ms"]["p50"].as_f64().unwrap_or(f64::NAN)
        );
        all_heads = json!({"threads": headline_threads, "hands": 4, "heads": more.iter().map(|h| h.name()).collect::<Vec<_>>(), "result": s});
    }

    let mut views = Value::Null;
    if args.also_views > 1 {
        let viewed = EstimatorSettings {
            views: args.also_views,
            ..setup.clone()
        }
        .build()
        .context("--also-views")?;
        let mut runs = Vec::new();
        for hands in [2, 4] {
            let s = summary(&run_config(&viewed, &head, &frames, hands, args.repeat)?);
            eprintln!(
                "threads {headline_threads}, {hands} hands, {} views: p50 {:.2} ms, {:.0} fps",
                args.also_views,
                s["latency_ms"]["p50"].as_f64().unwrap_or(f64::NAN),
                s["fps"].as_f64().unwrap_or(f64::NAN)
            );
            runs.push(json!({"hands": hands, "result": s}));
        }
        views = json!({"views": args.also_views, "threads": headline_threads, "heads": heads.iter().map(|h| h.name()).collect::<Vec<_>>(), "runs": runs});
    }

    let p50 = quantile(&headline.latency_ms, 0.5);
    let hands = mean(headline.hands.iter().map(|&h| h as f64));
    // the second views the pipeline cut count in its floor too
    let second_views = mean(
        headline
            .times
            .iter()
            .map(|t| t.estimate.second_views as f64),
    );
    let frame_flops = hands * flops_per_hand + second_views * estimator.pose_flops_per_crop();
    let floor_ms = frame_flops / (gflops * 1e9) * 1e3;
    let forward_ms = mean(headline.times.iter().map(|t| {
        t.estimate.localization_forward_ms
            + t.estimate.pose_forward_ms.iter().map(|p| p.1).sum::<f64>()
    }));

    let mut python = [Value::Null, Value::Null];
    let mut ratio = [Value::Null, Value::Null];
    if !args.no_python {
        for (k, optimize) in [false, true].into_iter().enumerate() {
            let reference = python_reference(
                args,
                &bag,
                &models,
                &head,
                headline_threads,
                estimator.second_view_above(),
                optimize,
            )?;
            let py_p50 = reference["latency_ms"]["p50"].as_f64().unwrap_or(f64::NAN);
            let (deg, px, n) = agreement(&headline, &reference);
            let name = if optimize {
                "python reference (optimize_for_inference)"
            } else {
                "python reference"
            };
            eprintln!("{name}: p50 {py_p50:.2} ms ({:.1}× ours); agrees to {deg:.3}° and {px:.3} px on {n} hands", py_p50 / p50);
            ratio[k] = json!(py_p50 / p50);
            python[k] = json!({
                "latency_ms": reference["latency_ms"], "fps": reference["fps"], "stages_ms": reference["stages_ms"],
                "torch": reference["torch"], "threads": headline_threads, "hands_per_frame": reference["hands_per_frame"],
                "agreement": {"orientation_mean_deg": deg, "center_mean_px": px, "hands": n},
            });
        }
    }
    let [python, python_optimized] = python;
    let [ratio, ratio_optimized] = ratio;
    let detector = crate::bench_detector::timings(args, &models, headline_threads)?;
    let unchecked = bench_check::without(&setup, &head, &frames, args.repeat, headline_threads)?;
    let check_hand_ms = bench_check::by_hand(&setup, &head, &frames, args.repeat)?;
    let report = json!({
        "command": crate::command_line(),
        "bag": bag.display().to_string(),
        "frames_in_bag": frames.images.len(),
        "repeat": args.repeat,
        "machine": machine(),
        "latency_ms": summary(&headline)["latency_ms"],
        "fps_2_hands": fps_2,
        "stages_ms": stage_means(&headline),
        "headline": {"threads": headline_threads, "hands": 4, "published": head.name(), "heads": heads.iter().map(|h| h.name()).collect::<Vec<_>>()},
        "configurations": configs,
        "all_heads_4_hands": all_heads,
        "in_plane_views": views,
        "peak_rss_mb": peak_rss_mb(),
        "sgemm_gflops": gflops,
        "network_mflop_per_hand": flops_per_hand / 1e6,
        "second_view_above_deg": estimator.second_view_above(),
        "refine": args.refine,
        "second_views_per_frame": second_views,
        "compute_floor_ms": floor_ms,
        "compute_floor_ratio": p50 / floor_ms,
        "forward_floor_ratio": forward_ms / floor_ms,
        "onednn": estimator.onednn(),
        "python_reference_ratio": ratio,
        "python_reference": python,
        "python_optimized_ratio": ratio_optimized,
        "python_optimized": python_optimized,
        "detector": detector,
        "without_depth_check": unchecked,
        "depth_check_ms_by_hand": check_hand_ms,
    });
    if let Some(d) = detector.as_object() {
        for (k, v) in d {
            println!("detector, {k}: {v}");
        }
    }
    println!(
        "p50 {:.2} ms, p99 {:.2} ms for 4 hands ({headline_threads} thread(s)); {:.0} fps with 2 hands; compute floor {floor_ms:.2} ms (×{:.2}); python reference ×{}",
        p50,
        quantile(&headline.latency_ms, 0.99),
        fps_2.unwrap_or(f64::NAN),
        p50 / floor_ms,
        report["python_reference_ratio"].as_f64().map_or("-".into(), |r| format!("{r:.1}"))
    );
    if let Some(path) = &args.json {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// CPU model, cores and the libraries that set the speed.
fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
    });
    json!({
        "cpu": cpu,
        "cores": std::thread::available_parallelism().map(|n| n.get()).ok(),
        "libtorch": "Debian libtorch 1.13 (tch 0.10.3)",
    })
}
