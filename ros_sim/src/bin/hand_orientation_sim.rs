//! `hand_orientation_sim`: publishes what a Kinect + openni driver + openni_tracker would, for
//! simulated people moving their hands, plus the ground truth.
//!
//! Publishes `camera/depth/image_raw` (16UC1), `camera/depth/camera_info`, `/tf_static`
//! (`camera_link → camera_depth_frame → camera_depth_optical_frame`, and `openni_depth_frame`),
//! `/tf` (`left_hand_<user>`, `right_hand_<user>` under `openni_depth_frame`, stamped when
//! published, like openni_tracker; `<frame>_truth` frames if `~truth_frames`), and
//! `~ground_truth` (`hand_orientation_msgs/HandOrientationArray`).
//!
//! Private parameters (defaults): `~rate` (30 Hz; if rendering is slower, as fast as it can),
//! `~people` (2), `~seed` (7), `~tracker_latency` (0.033 s), `~truth_frames` (true), `~clean`
//! (false: the Kinect noise model on), `~tracker` (true; false: a depth camera alone, no hand
//! frames on /tf), `~tracker_swaps_sides` (false; true names every hand frame by the other side,
//! as a tracker that mirrors the user does), `~image_topic` and `~camera_info_topic` (the
//! simulated camera's driver's topics: `camera/depth/image_raw` for the Kinect,
//! `camera/depth/image_rect_raw` for a RealSense, ...).

use std::time::{Duration, Instant};

use anyhow::Result;
use hand_synth::{HandModel, KinectNoise, SensorProfile, SimConfig, SimWorld};
use ros_bridge::msg::hand_orientation_msgs::HandOrientationArray;
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::tf::nanos;
use ros_bridge::{param, ros_error};
use ros_sim::{self as sim, SimTiming};
use rosrust::{ros_info, ros_warn_throttle};

fn run() -> Result<()> {
    rosrust::init("hand_orientation_sim");
    let rate: f64 = param("~rate", 30.0f64).clamp(0.1, 120.0);
    let people: usize = param("~people", 2usize);
    let seed: u64 = param("~seed", 7u64);
    let latency_s: f64 = param("~tracker_latency", 0.033);
    let truth_frames: bool = param("~truth_frames", true);
    let clean: bool = param("~clean", false);
    let tracker: bool = param("~tracker", true);
    let swaps_sides: bool = param("~tracker_swaps_sides", false);

    let model = HandModel::embedded()?;
    let sensor_name: String = param("~sensor", "kinect".to_string());
    let sensor: SensorProfile = sensor_name.parse().map_err(anyhow::Error::msg)?;
    let mut config = SimConfig {
        people,
        ..SimConfig::for_sensor(sensor)
    };
    if clean {
        config.noise = KinectNoise::clean().into();
    }
    let world = SimWorld::new(seed, config);

    let driver = sim::driver(sensor);
    // the launch files name the topics the node listens on; alone, the driver's own
    let image_topic: String = param("~image_topic", driver.image_topic.to_string());
    let info_topic: String = param("~camera_info_topic", driver.info_topic.to_string());
    let image_pub = rosrust::publish::<Image>(&image_topic, 2).map_err(ros_error)?;
    let info_pub = rosrust::publish::<CameraInfo>(&info_topic, 2).map_err(ros_error)?;
    let tf_pub = rosrust::publish::<TFMessage>("/tf", 100).map_err(ros_error)?;
    let mut static_pub = rosrust::publish::<TFMessage>("/tf_static", 1).map_err(ros_error)?;
    static_pub.set_latching(true);
    let truth_pub =
        rosrust::publish::<HandOrientationArray>("~ground_truth", 10).map_err(ros_error)?;
    static_pub
        .send(sim::static_transforms(nanos(&rosrust::now()), &driver))
        .map_err(ros_error)?;
    ros_info!(
        "simulating {people} people (seed {seed}) at up to {rate} Hz seen by a {sensor} as {} publishes it ({}, frame {})",
        driver.package,
        image_topic,
        driver.optical_frame
    );

    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / rate);
    let mut next = Instant::now();
    let mut frame = 0u64;
    while rosrust::is_ok() {
        let capture = nanos(&rosrust::now());
        let t = start.elapsed().as_secs_f64();
        let timing = SimTiming {
            image_stamp: capture,
            tracker_stamp: capture + (latency_s * 1e9) as i64,
        };
        let f = sim::sim_frame(&world, &model, t, frame, timing, truth_frames, &driver);
        info_pub.send(f.info).map_err(ros_error)?;
        image_pub.send(f.image).map_err(ros_error)?;
        if tracker {
            let mut hands = f.tracker;
            if swaps_sides {
                for t in &mut hands.transforms {
                    t.child_frame_id = sim::other_side_name(&t.child_frame_id);
                }
            }
            tf_pub.send(hands).map_err(ros_error)?;
        }
        truth_pub.send(f.truth).map_err(ros_error)?;
        frame += 1;
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            ros_warn_throttle!(
                30.0,
                "rendering is slower than ~rate {rate} Hz: publishing as fast as it renders"
            );
            next = now;
        }
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("hand_orientation_sim: {e:#}");
        std::process::exit(1);
    }
}
