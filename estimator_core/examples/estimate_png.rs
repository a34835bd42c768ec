//! Load the shipped models and estimate the hand of a depth PNG (16-bit, millimetres) with the
//! runtime alone, as a user's program would: the frame and its labels come from
//! `hand_orientation synth`, which writes both.
//!
//! ```text
//! hand_orientation synth --frames 4 --out /tmp/frames
//! cargo run --release -p estimator_core --example estimate_png -- /tmp/frames [FRAME]
//! ```
//!
//! Prints each head's rotation error against the labels, the published one's, the centre and
//! the dense head's fingertip.

use std::path::PathBuf;

use estimator_core::metrics::orientation_error_rad;
use estimator_core::pipeline::{EstimatorSettings, HandGuess};
use estimator_core::{DepthData, DepthImage, PinholeCamera, Side, JOINT_NAMES};
use nalgebra::{Point3, Quaternion, UnitQuaternion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let folder = PathBuf::from(args.next().ok_or("usage: estimate_png FOLDER [FRAME]")?);
    let frame: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    // the labels of the frame: the camera, the side, the tracker's guess and the truth
    let line = std::fs::read_to_string(folder.join("labels.jsonl"))?
        .lines()
        .nth(frame)
        .ok_or("no such frame in labels.jsonl")?
        .to_string();
    let labels: serde_json::Value = serde_json::from_str(&line)?;
    let number = |v: &serde_json::Value| v.as_f64().ok_or("a label is not a number");
    let k = &labels["intrinsics"];
    let camera = PinholeCamera::new(
        number(&k["fx"])?,
        number(&k["fy"])?,
        number(&k["cx"])?,
        number(&k["cy"])?,
        number(&k["width"])? as u32,
        number(&k["height"])? as u32,
    )?;
    let side: Side = labels["side"].as_str().ok_or("no side")?.parse()?;
    let point = |v: &serde_json::Value| -> Result<Point3<f64>, &str> {
        Ok(Point3::new(number(&v[0])?, number(&v[1])?, number(&v[2])?))
    };
    let guess = HandGuess {
        side,
        position_in_camera: point(&labels["tracker_guess"])?,
    };
    let q = &labels["quaternion"];
    let truth = UnitQuaternion::from_quaternion(Quaternion::new(
        number(&q[3])?,
        number(&q[0])?,
        number(&q[1])?,
        number(&q[2])?,
    ))
    .to_rotation_matrix();

    // the depth frame: 16-bit millimetres, 0 where the sensor has no reading
    let png = image::open(folder.join(labels["depth_png"].as_str().ok_or("no depth_png")?))?;
    let (width, height) = (png.width(), png.height());
    let depth = DepthImage::new(
        width,
        height,
        DepthData::Millimetres(png.into_luma16().into_raw()),
    )?;

    // the default pipeline: localization, then the dense and rot6d heads
    let settings = EstimatorSettings::default();
    let (estimator, published) = (settings.build()?, settings.published);
    for result in estimator.estimate(&depth.view(), &camera, &[guess]) {
        let hand = result?;
        println!(
            "{:?} hand, centre {:.3?} m ({:.1}, {:.1}) px, confidence {:.2}",
            hand.side,
            hand.center_in_camera.coords.as_slice(),
            hand.center_px.x,
            hand.center_px.y,
            hand.confidence()
        );
        for head in &hand.heads {
            let error = orientation_error_rad(&head.camera_from_hand, &truth).to_degrees();
            println!("  {:12} error {error:5.1}°", head.head.name());
        }
        if let Some(rotation) = published.rotation(&hand) {
            let error = orientation_error_rad(&rotation, &truth).to_degrees();
            println!("  {:12} error {error:5.1}° (published)", published.name());
        }
        if let Some(joints) = hand.joints() {
            let (tip, spread) = joints[9];
            println!(
                "  {} at {:.3?} m (votes' spread {:.1} mm)",
                JOINT_NAMES[9],
                tip.coords.as_slice(),
                spread * 1e3
            );
        }
    }
    Ok(())
}
