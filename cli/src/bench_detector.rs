//! `bench`'s timings of the hand detector.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use estimator_core::detect::DETECTOR_FILE;
use estimator_core::model::set_threads;
use estimator_core::pipeline::{ms_since, EstimatorSettings};
use serde_json::{json, Value};

use crate::bench::Args;
use crate::stats::quantile;

/// The detector's timings ([`detector_timings`]), unless skipped or the model folder has none.
pub fn timings(args: &Args, models: &Path, threads: i32) -> Result<Value> {
    let file = args
        .detector
        .clone()
        .unwrap_or_else(|| models.join(DETECTOR_FILE));
    if args.no_detector || !file.is_file() {
        return Ok(Value::Null);
    }
    detector_timings(models, &file, args.repeat, threads)
}

/// The hand detector on the simulated Kinect's frames of one person and of three (30 frames
/// each): its time per frame on one thread, alone (grid, network, decoding) and with the
/// localization stage moving its detections (`Estimator::detect`), and a whole frame
/// with the hands from it (detection, then every hand found through both stages) at the
/// headline threads; p50 ms.
fn detector_timings(
    models: &Path,
    detector_file: &Path,
    repeat: usize,
    threads: i32,
) -> Result<Value> {
    use hand_synth::{HandModel, SimConfig, SimWorld};
    let setup = EstimatorSettings {
        models: models.to_path_buf(),
        detector: true,
        detector_file: Some(detector_file.to_path_buf()),
        threads: threads.into(),
        ..EstimatorSettings::default()
    };
    let estimator = setup.build()?;
    let model = HandModel::embedded()?;
    let mut out = serde_json::Map::new();
    for people in [1usize, 3] {
        let world = SimWorld::new(
            11,
            SimConfig {
                people,
                ..SimConfig::default()
            },
        );
        let camera = world.config.camera;
        let frames: Vec<_> = (0..30u64)
            .map(|k| world.frame(k as f64 / 15.0, k, &model).0)
            .collect();
        let detector = estimator
            .detector()
            .context("the estimator was built with its detector")?;
        let (mut alone_ms, mut detect_ms, mut frame_ms, mut frame_detect_ms, mut hands) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0usize);
        // each thread count through all the frames before the other, so that no timing holds
        // libtorch switching its threads
        for pass in 0..=repeat {
            set_threads(1);
            for image in &frames {
                let t = Instant::now();
                detector.detect(&image.view(), &camera)?;
                let a = ms_since(t);
                let t = Instant::now();
                estimator.detect(&image.view(), &camera)?;
                if pass > 0 {
                    alone_ms.push(a);
                    detect_ms.push(ms_since(t));
                }
            }
            set_threads(threads);
            for image in &frames {
                let view = image.view();
                let t = Instant::now();
                let found: Vec<_> = estimator
                    .detect(&view, &camera)?
                    .iter()
                    .map(|d| d.guess())
                    .collect();
                let d = ms_since(t);
                let results = estimator.estimate(&view, &camera, &found);
                if pass > 0 {
                    frame_ms.push(ms_since(t));
                    frame_detect_ms.push(d);
                    hands += results.iter().filter(|r| r.is_ok()).count();
                }
            }
        }
        let label = if people == 1 {
            "1 person".to_string()
        } else {
            format!("{people} people")
        };
        out.insert(
            label,
            json!({
                "width": camera.width, "height": camera.height,
                // the detector alone (grid, network, decoding)
                "detector_one_thread_ms_p50": quantile(&alone_ms, 0.5),
                // the detector and the localization stage moving its detections
                "detect_one_thread_ms_p50": quantile(&detect_ms, 0.5),
                "frame_with_detected_hands_ms_p50": quantile(&frame_ms, 0.5),
                // of it, the detection with its refinement (on one thread, as always)
                "frame_detect_ms_p50": quantile(&frame_detect_ms, 0.5),
                "threads": threads,
                "hands_per_frame": hands as f64 / frame_ms.len().max(1) as f64,
            }),
        );
    }
    Ok(Value::Object(out))
}
