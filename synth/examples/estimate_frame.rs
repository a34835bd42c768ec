//! Load the shipped models, render a synthetic depth frame of a hand, estimate it, and compare
//! with the truth:
//!
//! ```text
//! cargo run --release -p hand_synth --example estimate_frame [SEED]
//! ```

use estimator_core::metrics::orientation_error_rad;
use estimator_core::pipeline::{EstimatorSettings, HandGuess};
use estimator_core::JOINT_NAMES;
use hand_synth::{HandModel, Scene, SceneConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(3);
    // localization + the published heads (dense, which gives every joint, and rot6d)
    let estimator = EstimatorSettings::default().build()?;
    let scene = Scene::sample(seed, &SceneConfig::default(), &HandModel::embedded()?);
    let (depth, _) = scene.render_frame();
    // the tracker's rough position of the hand, in the camera frame (metres)
    let guess = HandGuess {
        side: scene.hand.side,
        position_in_camera: scene.hand.tracker_guess,
    };
    for result in estimator.estimate(&depth.view(), &scene.camera, &[guess]) {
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
            let error = orientation_error_rad(&head.camera_from_hand, &scene.hand.camera_from_hand);
            println!(
                "  {:10} error {:5.1}°",
                head.head.name(),
                error.to_degrees()
            );
            if let Some(joints) = &head.joints {
                let (tip, _) = joints[9];
                println!(
                    "  {:10} {} at {:.3?} m",
                    "",
                    JOINT_NAMES[9],
                    tip.coords.as_slice()
                );
            }
        }
    }
    Ok(())
}
