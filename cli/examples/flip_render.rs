//! A render-and-compare check of the palm-for-back flip, measured (it is not in the product).
//!
//! For each scene of a stream, the default pipeline answers at the exact hand centre (0 px,
//! refinement off; the second view as shipped). Its rotation R and the flip F = R·Rot(y, 180°)
//! about the finger axis are each rendered with the hand model and compared with the observed
//! depth within 0.16 m of the centre; F replaces R where its score is lower by more than a
//! margin. Two ways to pose the rendered hand:
//!
//! - `oracle`: the scene's own articulation, hand scale and centre (what no runtime knows: an
//!   upper bound for the check);
//! - `templates`: the best of 18 articulations (three drawn per pose class), scale 1, at the
//!   estimated centre (what a runtime could do).
//!
//! and two scores: `depth` (per pixel |rendered − observed| capped at 3 cm, 3 cm where only one
//! of them has the hand) and `silhouette` (pixels where only one of them has the hand).
//!
//! ```text
//! cargo run --release -p hand_orientation_cli --example flip_render -- SEED SCENES
//! ```
//!
//! Prints, per setting, the mean error (thesis metric, degrees), its paired difference from the
//! pipeline's with the standard error, and how many hands were flipped (rightly: the flip is
//! nearer the truth). `perfect check` flips exactly the hands whose flip is nearer the truth.

use estimator_core::metrics::orientation_error_rad;
use estimator_core::pipeline::{EstimatorSettings, HandGuess, Published};
use estimator_core::{DepthImage, PinholeCamera, Side};
use hand_synth::articulation::sample_angles;
use hand_synth::raster::DepthBuffer;
use hand_synth::{item_seed, HandModel, JointAngles, PlacedHand, PoseClass, SceneConfig, Viewport};
use nalgebra::{Point3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The cap of a pixel's depth difference, and the cost of a pixel only one image has (m).
const CAP_M: f32 = 0.03;
/// Observed pixels within this depth of the centre are the hand's (m).
const WINDOW_M: f64 = 0.12;
/// Half the side of the compared square, at the hand's depth (m).
const HALF_SIDE_M: f64 = 0.16;

/// One scene's observation: what the rendered candidates are compared with.
struct Observed<'a> {
    camera: PinholeCamera,
    image: &'a DepthImage,
    viewport: Viewport,
    side: Side,
}

/// A candidate's (depth, silhouette) scores: lower is a better match.
fn scores(
    obs: &Observed<'_>,
    model: &HandModel,
    angles: &JointAngles,
    (scale, center): (f64, Point3<f64>),
    rotation: Rotation3<f64>,
) -> (f64, f64) {
    let placed = PlacedHand::new(model, angles, obs.side, scale, center, rotation);
    let mut buffer = DepthBuffer::new(obs.camera, obs.viewport);
    buffer.mesh(&placed.mesh.vertices, &placed.mesh.triangles, 1);
    let view = obs.image.view();
    let (mut depth, mut silhouette) = (0.0f64, 0.0f64);
    let vp = obs.viewport;
    for y in i64::from(vp.y0)..i64::from(vp.y1) {
        for x in i64::from(vp.x0)..i64::from(vp.x1) {
            let rendered = buffer
                .index(x, y)
                .map(|i| buffer.depth[i])
                .filter(|d| d.is_finite());
            let seen = view
                .depth_m(x, y)
                .filter(|o| (f64::from(*o) - center.z).abs() < WINDOW_M);
            silhouette += f64::from(u8::from(rendered.is_some() != seen.is_some()));
            depth += f64::from(match (rendered, seen) {
                (Some(r), Some(o)) => (r - o).abs().min(CAP_M),
                (None, None) => 0.0,
                _ => CAP_M,
            });
        }
    }
    (depth, silhouette)
}

/// One hand: its errors as answered and flipped, and each setting's (R, F) scores.
struct Hand {
    error: f64,
    flipped_error: f64,
    /// (oracle depth, oracle silhouette, templates depth, templates silhouette): (R, F)
    scores: [(f64, f64); 4],
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: flip_render SEED SCENES";
    let stream: u64 = args.next().ok_or(usage)?.parse()?;
    let scenes: usize = args.next().ok_or(usage)?.parse()?;
    let model = HandModel::embedded()?;
    let config = SceneConfig::default();
    let published = Published::default();
    let estimator = EstimatorSettings {
        models: ros_bridge::shipped_models_dir(),
        refine: false,
        ..EstimatorSettings::default()
    }
    .build()?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let templates: Vec<JointAngles> = PoseClass::ALL
        .iter()
        .flat_map(|&c| [c; 3])
        .map(|c| sample_angles(c, &mut rng))
        .collect();
    let finger_flip = Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
    let mut hands = Vec::with_capacity(scenes);
    for index in 0.. {
        if hands.len() >= scenes {
            break;
        }
        let seed = item_seed(stream, index);
        let scene = hand_synth::Scene::sample(seed, &config, &model);
        let truth = &scene.hand;
        let camera = scene.camera;
        let Ok(c) = camera.project(&truth.center) else {
            continue;
        };
        let half = camera.focal_px() * HALF_SIDE_M / truth.center.z;
        let viewport = Viewport::around(camera, c.x - half, c.y - half, c.x + half, c.y + half);
        let (image, _) = scene.render(viewport);
        let guess = HandGuess {
            side: truth.side,
            position_in_camera: truth.center,
        };
        let Some(Ok(estimate)) = estimator.estimate(&image.view(), &camera, &[guess]).pop() else {
            continue;
        };
        let Some(r) = published.rotation(&estimate) else {
            continue;
        };
        let f = r * finger_flip;
        // the scene's own articulation: the first draws of Scene::sample
        let mut scene_rng = ChaCha8Rng::seed_from_u64(seed);
        let _side: f64 = scene_rng.gen();
        let class = PoseClass::sample(&mut scene_rng);
        let own = sample_angles(class, &mut scene_rng);
        let obs = Observed {
            camera,
            image: &image,
            viewport,
            side: truth.side,
        };
        let exact = (truth.scale, truth.center);
        let (oracle_r, oracle_f) = (
            scores(&obs, &model, &own, exact, r),
            scores(&obs, &model, &own, exact, f),
        );
        let best = |rotation| {
            templates
                .iter()
                .map(|a| scores(&obs, &model, a, (1.0, estimate.center_in_camera), rotation))
                .fold((f64::INFINITY, f64::INFINITY), |(d, s), (x, y)| {
                    (d.min(x), s.min(y))
                })
        };
        let (templates_r, templates_f) = (best(r), best(f));
        hands.push(Hand {
            error: orientation_error_rad(&r, &truth.camera_from_hand).to_degrees(),
            flipped_error: orientation_error_rad(&f, &truth.camera_from_hand).to_degrees(),
            scores: [
                (oracle_r.0, oracle_f.0),
                (oracle_r.1, oracle_f.1),
                (templates_r.0, templates_f.0),
                (templates_r.1, templates_f.1),
            ],
        });
    }
    let n = hands.len() as f64;
    let base = hands.iter().map(|h| h.error).sum::<f64>() / n;
    println!(
        "stream {stream}: {} hands at 0 px, pipeline {base:.2} deg",
        hands.len()
    );
    let report = |name: &str, flip: &dyn Fn(&Hand) -> bool| {
        let diffs: Vec<f64> = hands
            .iter()
            .map(|h| {
                if flip(h) {
                    h.flipped_error - h.error
                } else {
                    0.0
                }
            })
            .collect();
        let mean = diffs.iter().sum::<f64>() / n;
        let var = diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let flipped = hands.iter().filter(|h| flip(h)).count();
        let right = hands
            .iter()
            .filter(|h| flip(h) && h.flipped_error < h.error)
            .count();
        println!(
            "{name:<28} {:6.2} deg  {mean:+.3} ± {:.3}  flipped {flipped:4} (rightly {right})",
            base + mean,
            (var / n).sqrt()
        );
    };
    report("perfect check", &|h| h.flipped_error < h.error);
    for (k, name) in [
        "oracle, depth",
        "oracle, silhouette",
        "templates, depth",
        "templates, silhouette",
    ]
    .iter()
    .enumerate()
    {
        for margin in [0.0, 0.1, 0.2, 0.3] {
            report(&format!("{name}, margin {margin}"), &|h| {
                let (r, f) = h.scores[k];
                f < r * (1.0 - margin)
            });
        }
    }
    Ok(())
}
