//! Training and test samples of both stages, made with the runtime's own preprocessing
//! ([`estimator_core::preprocess`]) from rendered scenes.
//!
//! Each scene is rendered once, in a viewport just big enough for its crops (plus the margins
//! the IR shadow and jitter need), and gives `samples_per_scene` augmented samples: random
//! in-plane rotation (labels rotated to match; for aligned pose boxes the runtime's turn and a
//! random 180° one), translation, depth shift — or, for test sets,
//! a fixed centre shift of `s` px in a random diagonal direction (thesis fig. 5.2).
//! Deterministic in `(stream seed, scene index)`; scenes are made in parallel (rayon).

use nalgebra::{Point2, Rotation3, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::hand_model::HandModel;
use super::item_seed;
use super::raster::Viewport;
use super::scene::{object, Scene, SceneConfig};
use estimator_core::geometry::angle_between;
use estimator_core::preprocess::{PoseAlign, Preprocess, StageInput};
use estimator_core::{CropBox, DepthImage, Side};

pub use estimator_core::Stage;

/// How samples are made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleConfig {
    pub scene: SceneConfig,
    pub preprocess: Preprocess,
    pub samples_per_scene: usize,
    /// In-plane rotations are uniform in ±this (radians).
    pub rotation_range_rad: f64,
    /// σ of the pose box's random translation (image px).
    pub pose_translation_sigma_px: f64,
    /// Uniform ±shift of the reference depth (m).
    pub depth_shift_m: f64,
    /// Test sets: this exact diagonal centre shift (image px) and no augmentation.
    pub test_shift_px: Option<f64>,
    /// Pose labels relative to the ray through the crop centre (docs/method.md).
    pub ray_relative: bool,
    /// Scenes whose hand shows fewer valid pixels than this are skipped (a tracker would not
    /// report them; nothing could be learnt from them).
    pub min_hand_pixels: usize,
    /// Pose samples also carry every joint and the hand's pixels (for the dense pose network).
    pub dense_labels: bool,
}

impl Default for SampleConfig {
    fn default() -> Self {
        Self {
            scene: SceneConfig::default(),
            preprocess: Preprocess::default(),
            samples_per_scene: 8,
            rotation_range_rad: std::f64::consts::PI,
            // the pose stage must tolerate the localization stage's errors (thesis fig. 5.5)
            pose_translation_sigma_px: 5.0,
            depth_shift_m: 0.04,
            test_shift_px: None,
            ray_relative: true,
            min_hand_pixels: 30,
            dense_labels: false,
        }
    }
}

/// Where a sample came from, for evaluation breakdowns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleMeta {
    pub scene_seed: u64,
    pub side: Side,
    pub distance_m: f64,
    /// Angle between the hand's z (palm normal) and the camera's z, radians.
    pub palm_angle_rad: f64,
    pub camera_from_hand: Rotation3<f64>,
    /// True hand centre in image pixels.
    pub center_px: Point2<f64>,
    /// Centre shift applied to the pose box (image px; 0 for localization).
    pub shift_px: f64,
    /// Test sets: the hand depth read at the (shifted) centre is more than 0.1 m from the
    /// hand's (an occluder or the background there), so the crop's window misses the hand.
    #[serde(default)]
    pub depth_off_hand: bool,
}

/// One 64×64 input with its labels.
#[derive(Debug, Clone)]
pub struct Sample {
    pub input: StageInput,
    /// Localization: the hand centre in (mirrored) crop coordinates.
    pub center_target: [f32; 2],
    /// Pose: wrist, index root, pinkie root as the keypoint network outputs them.
    pub keypoints_target: [f32; 9],
    /// Pose: the hand rotation as the orientation networks output it.
    pub rotation_target: Rotation3<f64>,
    /// Pose, with [`SampleConfig::dense_labels`]: every joint as the keypoint network's labels
    /// are (crop x, y and window depth), in [`estimator_core::JOINT_NAMES`] order; else empty.
    pub joints_target: Vec<[f32; 3]>,
    /// Pose, with [`SampleConfig::dense_labels`]: 1 where the crop shows the hand, 0 elsewhere
    /// (64×64, mirrored like the input); else empty.
    pub hand_mask: Vec<f32>,
    pub meta: SampleMeta,
}

/// The rendered image of the hand alone: the sensor's depth where the exact z-buffer shows the
/// hand, invalid elsewhere (cut like a depth image, it gives a crop's hand mask).
fn hand_only(image: &DepthImage, buffer: &super::raster::DepthBuffer) -> DepthImage {
    let view = image.view();
    let w = view.width() as usize;
    let mut metres = vec![f32::NAN; w * view.height() as usize];
    for (x, y, z) in hand_pixels(image, buffer) {
        metres[y as usize * w + x as usize] = z;
    }
    DepthImage::new(
        view.width(),
        view.height(),
        estimator_core::DepthData::Metres(metres),
    )
    .unwrap_or_else(|_| unreachable!("same size as the image"))
}

/// The pixels of a rendered viewport that show the hand (by the exact z-buffer) and have a
/// valid sensor depth: `(x, y, depth in m)`.
fn hand_pixels<'a>(
    image: &'a DepthImage,
    buffer: &'a super::raster::DepthBuffer,
) -> impl Iterator<Item = (u32, u32, f32)> + 'a {
    let (view, vp) = (image.view(), buffer.viewport);
    (vp.y0..vp.y1)
        .flat_map(move |y| (vp.x0..vp.x1).map(move |x| (x, y)))
        .filter_map(move |(x, y)| {
            let i = buffer.index(i64::from(x), i64::from(y))?;
            let z = view.depth_m(i64::from(x), i64::from(y))?;
            (buffer.object[i] == object::HAND).then_some((x, y, z))
        })
}

/// Valid hand pixels of a rendered viewport.
pub fn visible_hand_pixels(image: &DepthImage, buffer: &super::raster::DepthBuffer) -> usize {
    hand_pixels(image, buffer).count()
}

/// The viewport that holds every rotation of a square box of `side_px` around `center`, with
/// room for the IR shadow cast from the right and the lateral jitter.
fn viewport_for(scene: &Scene, center: Point2<f64>, side_px: f64) -> Viewport {
    let cam = &scene.camera;
    let r = side_px * std::f64::consts::FRAC_1_SQRT_2 + 4.0;
    let shadow = scene.noise.right_margin_px(cam.fx);
    Viewport::around(
        cam,
        center.x - r,
        center.y - r,
        center.x + r + shadow,
        center.y + r,
    )
}

impl SampleConfig {
    /// The samples of scene `index` of stream `stream_seed` (possibly none).
    #[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
    pub fn scene_samples(
        &self,
        stage: Stage,
        stream_seed: u64,
        index: u64,
        model: &HandModel,
    ) -> Vec<Sample> {
        let seed = item_seed(stream_seed, index);
        let scene = Scene::sample(seed, &self.scene, model);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5A5A_5A5A);
        let cam = scene.camera;
        let hand = &scene.hand;
        let Ok(center_px) = cam.project(&hand.center) else {
            return Vec::new();
        };
        let meta = |shift_px: f64| SampleMeta {
            scene_seed: seed,
            side: hand.side,
            distance_m: hand.center.coords.norm(),
            palm_angle_rad: angle_between(&(hand.camera_from_hand * Vector3::z()), &Vector3::z()),
            camera_from_hand: hand.camera_from_hand,
            center_px,
            shift_px,
            depth_off_hand: false,
        };
        let pre = &self.preprocess;
        let angle = |rng: &mut ChaCha8Rng| {
            if self.test_shift_px.is_some() || self.rotation_range_rad <= 0.0 {
                0.0
            } else {
                rng.gen_range(-self.rotation_range_rad..self.rotation_range_rad)
            }
        };
        let depth_shift = |rng: &mut ChaCha8Rng| {
            if self.test_shift_px.is_some() || self.depth_shift_m <= 0.0 {
                0.0
            } else {
                rng.gen_range(-self.depth_shift_m..self.depth_shift_m)
            }
        };
        let mut out = Vec::with_capacity(self.samples_per_scene);
        match stage {
            Stage::Localization => {
                let guess = hand.tracker_guess;
                // the box the runtime searches (moved into the image for a guess beyond it)
                let Ok(base) = pre.localization_start(&cam, &guess) else {
                    return out;
                };
                let (image, buffer) =
                    scene.render(viewport_for(&scene, base.center_px, base.size_px.max()));
                if visible_hand_pixels(&image, &buffer) < self.min_hand_pixels {
                    return out;
                }
                for _ in 0..self.samples_per_scene {
                    let crop_box = base.rotated(angle(&mut rng));
                    let reference = guess.z + depth_shift(&mut rng);
                    let input = pre.cut(
                        &image.view(),
                        crop_box,
                        reference,
                        Stage::Localization,
                        hand.side,
                    );
                    let c = input.image_to_crop(&center_px);
                    out.push(Sample {
                        input,
                        center_target: [c.x as f32, c.y as f32],
                        keypoints_target: [0.0; 9],
                        rotation_target: Rotation3::identity(),
                        joints_target: Vec::new(),
                        hand_mask: Vec::new(),
                        meta: meta(0.0),
                    });
                }
            }
            Stage::Pose => {
                let side_px = cam.focal_px() * pre.pose_side_m / hand.center.z;
                let reach = side_px
                    + 2.0
                        * (self.test_shift_px.unwrap_or(0.0)
                            + 3.0 * self.pose_translation_sigma_px);
                let (image, buffer) = scene.render(viewport_for(&scene, center_px, reach));
                if visible_hand_pixels(&image, &buffer) < self.min_hand_pixels {
                    return out;
                }
                let hand_image = self.dense_labels.then(|| hand_only(&image, &buffer));
                let trans = Normal::new(0.0, self.pose_translation_sigma_px.max(1e-9))
                    .unwrap_or_else(|_| unreachable!());
                for _ in 0..self.samples_per_scene {
                    let (offset, shift) = match self.test_shift_px {
                        Some(s) => {
                            let sign =
                                |rng: &mut ChaCha8Rng| if rng.gen::<bool>() { 1.0 } else { -1.0 };
                            (Vector2::new(sign(&mut rng) * s, sign(&mut rng) * s), s)
                        }
                        None => (
                            Vector2::new(trans.sample(&mut rng), trans.sample(&mut rng)),
                            0.0,
                        ),
                    };
                    let shifted = center_px + offset;
                    // The runtime reads the hand depth at its (imperfect) centre estimate too.
                    let Ok(hand_depth) =
                        pre.hand_depth_m(&image.view(), &cam, &shifted, hand.tracker_guess.z)
                    else {
                        continue;
                    };
                    // the depth there is not this hand's (an occluder, a gap): training learns
                    // nothing from it, a test keeps it (the pipeline must answer it too)
                    let depth_off_hand = (hand_depth - hand.center.z).abs() > 0.1;
                    if depth_off_hand && self.test_shift_px.is_none() {
                        continue;
                    }
                    let reference = hand_depth + depth_shift(&mut rng);
                    let Ok(crop_box) = CropBox::metric(&cam, shifted, pre.pose_side_m, reference)
                    else {
                        continue;
                    };
                    let crop_box = match pre.pose_align {
                        PoseAlign::None => crop_box.rotated(angle(&mut rng)),
                        // the runtime's turn, and in training the same turned by 180° half the
                        // time: the in-plane rotations an aligned network has to tell apart
                        PoseAlign::PrincipalAxis => {
                            let aligned = pre.pose_aligned(&image.view(), crop_box, reference);
                            if self.test_shift_px.is_none() && rng.gen::<bool>() {
                                aligned.rotated(std::f64::consts::PI)
                            } else {
                                aligned
                            }
                        }
                    };
                    let input = pre.cut(&image.view(), crop_box, reference, Stage::Pose, hand.side);
                    let mut keypoints_target = [0.0f32; 9];
                    let kps = [
                        hand.keypoints.wrist,
                        hand.keypoints.index_root,
                        hand.keypoints.pinkie_root,
                    ];
                    let mut ok = true;
                    for (k, p) in kps.iter().enumerate() {
                        match input.keypoint_to_network(&cam, &pre.pose_window, p) {
                            Ok(v) => keypoints_target[3 * k..3 * k + 3]
                                .copy_from_slice(&v.map(|x| x as f32)),
                            Err(_) => ok = false,
                        }
                    }
                    if !ok {
                        continue;
                    }
                    let rotation_target =
                        input.rotation_to_network(&cam, &hand.camera_from_hand, self.ray_relative);
                    let (mut joints_target, mut hand_mask) = (Vec::new(), Vec::new());
                    if let Some(hand_image) = &hand_image {
                        for p in &hand.joints {
                            match input.keypoint_to_network(&cam, &pre.pose_window, p) {
                                Ok(v) => joints_target.push(v.map(|x| x as f32)),
                                Err(_) => ok = false,
                            }
                        }
                        hand_mask = estimator_core::crop::crop(&hand_image.view(), &input.crop_box)
                            .iter()
                            .map(|z| if z.is_nan() { 0.0 } else { 1.0 })
                            .collect();
                        if hand.side == Side::Right {
                            estimator_core::crop::mirror_crop(&mut hand_mask);
                        }
                    }
                    if !ok {
                        continue;
                    }
                    out.push(Sample {
                        input,
                        center_target: [0.0; 2],
                        keypoints_target,
                        rotation_target,
                        joints_target,
                        hand_mask,
                        meta: SampleMeta {
                            depth_off_hand,
                            ..meta(shift)
                        },
                    });
                }
            }
        }
        out
    }

    /// Samples of scenes `first..first + count`, in order, made in parallel.
    pub fn batch(
        &self,
        stage: Stage,
        stream_seed: u64,
        first: u64,
        count: u64,
        model: &HandModel,
    ) -> Vec<Sample> {
        (first..first + count)
            .into_par_iter()
            .map(|i| self.scene_samples(stage, stream_seed, i, model))
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }
}

/// An endless, deterministic stream of samples of one stage.
#[derive(Debug)]
pub struct SampleStream<'a> {
    config: SampleConfig,
    stage: Stage,
    stream_seed: u64,
    model: &'a HandModel,
    next_scene: u64,
    pending: std::collections::VecDeque<Sample>,
}

impl<'a> SampleStream<'a> {
    pub fn new(config: SampleConfig, stage: Stage, stream_seed: u64, model: &'a HandModel) -> Self {
        Self {
            config,
            stage,
            stream_seed,
            model,
            next_scene: 0,
            pending: Default::default(),
        }
    }

    /// Scene index the stream continues from (store it in a checkpoint to resume).
    pub fn position(&self) -> u64 {
        self.next_scene
    }

    pub fn seek(&mut self, scene: u64) {
        self.next_scene = scene;
        self.pending.clear();
    }

    /// The next `n` samples.
    pub fn next_batch(&mut self, n: usize) -> Vec<Sample> {
        while self.pending.len() < n {
            let scenes = (n / self.config.samples_per_scene.max(1) + 1)
                .max(rayon::current_num_threads()) as u64;
            let more = self.config.batch(
                self.stage,
                self.stream_seed,
                self.next_scene,
                scenes,
                self.model,
            );
            self.next_scene += scenes;
            self.pending.extend(more);
        }
        self.pending.drain(..n).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::metrics::orientation_error_rad;

    #[test]
    fn localization_targets_are_the_centre_and_inputs_are_windowed() {
        let model = HandModel::embedded().unwrap();
        let config = SampleConfig::default();
        let samples = config.batch(Stage::Localization, 11, 0, 24, &model);
        assert!(samples.len() >= 24, "{}", samples.len());
        for s in &samples {
            assert!(s.input.pixels.iter().all(|&v| (0.05..=1.0).contains(&v)));
            let back = s.input.crop_to_image(&Point2::new(
                f64::from(s.center_target[0]),
                f64::from(s.center_target[1]),
            ));
            assert!((back - s.meta.center_px).norm() < 1e-3);
        }
        // the tracker error is a few cm: most centres lie well inside the 0.5 m box
        let inside = samples
            .iter()
            .filter(|s| s.center_target.iter().all(|c| c.abs() < 0.6))
            .count();
        assert!(
            inside as f64 > 0.8 * samples.len() as f64,
            "{inside}/{}",
            samples.len()
        );
    }

    #[test]
    fn pose_targets_give_back_the_true_orientation() {
        let model = HandModel::embedded().unwrap();
        for ray_relative in [false, true] {
            let config = SampleConfig {
                ray_relative,
                ..SampleConfig::default()
            };
            let samples = config.batch(Stage::Pose, 12, 0, 16, &model);
            assert!(samples.len() >= 32, "{}", samples.len());
            for s in &samples {
                let cam = config.scene.camera;
                let r = s
                    .input
                    .rotation_from_network(&cam, &s.rotation_target, ray_relative);
                assert!(orientation_error_rad(&r, &s.meta.camera_from_hand) < 1e-9);
                // the keypoint labels also give the orientation back, through the hand frame
                let k = |i: usize| {
                    let v = [0, 1, 2].map(|j| f64::from(s.keypoints_target[3 * i + j]));
                    s.input
                        .keypoint_from_network(&cam, &config.preprocess.pose_window, &v)
                };
                let kp = estimator_core::HandKeypoints {
                    wrist: k(0),
                    index_root: k(1),
                    pinkie_root: k(2),
                };
                let r_kp = kp.frame(s.meta.side).unwrap();
                assert!(orientation_error_rad(&r_kp, &s.meta.camera_from_hand).to_degrees() < 0.05);
                // the hand is in the crop: some pixels inside the thesis window
                assert!(s.input.pixels.iter().filter(|&&v| v < 1.0).count() > 20);
            }
        }
    }

    #[test]
    fn aligned_pose_boxes_stand_the_hand_upright_and_the_labels_follow() {
        use estimator_core::preprocess::principal_axis_turn;
        use std::f64::consts::FRAC_PI_2;
        let model = HandModel::embedded().unwrap();
        let aligned = |test_shift_px| SampleConfig {
            preprocess: Preprocess {
                pose_align: PoseAlign::PrincipalAxis,
                ..Preprocess::default()
            },
            test_shift_px,
            ..SampleConfig::default()
        };
        for config in [aligned(None), aligned(Some(4.0))] {
            let samples = config.batch(Stage::Pose, 12, 0, 24, &model);
            assert!(samples.len() >= 48, "{}", samples.len());
            let cam = config.scene.camera;
            let mut upright = 0;
            let mut flipped = 0;
            for s in &samples {
                let r = s
                    .input
                    .rotation_from_network(&cam, &s.rotation_target, true);
                assert!(orientation_error_rad(&r, &s.meta.camera_from_hand) < 1e-9);
                // the crop's hand stands upright: turning it again would barely turn it
                let again =
                    principal_axis_turn(&s.input.pixels, config.preprocess.pose_window.background);
                upright += usize::from(again.abs() < 0.05);
                // the runtime's turns lie in (-90°, 90°]; the training's flip adds 180°
                flipped += usize::from(s.input.crop_box.angle_rad.abs() > FRAC_PI_2 + 1e-9);
            }
            assert!(
                upright * 10 >= samples.len() * 9,
                "{upright} of {} upright",
                samples.len()
            );
            if config.test_shift_px.is_some() {
                assert_eq!(flipped, 0, "a test box is the runtime's, never flipped");
            } else {
                let n = samples.len();
                assert!(
                    flipped * 4 > n && flipped * 4 < 3 * n,
                    "{flipped} of {n} flipped"
                );
            }
        }
    }

    #[test]
    fn dense_labels_give_back_the_orientation_and_the_stream_is_unchanged() {
        let model = HandModel::embedded().unwrap();
        let canonical: Vec<[f64; 3]> = estimator_core::hand_shape::canonical_joints(&model)
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        let config = SampleConfig {
            dense_labels: true,
            ..SampleConfig::default()
        };
        let cam = config.scene.camera;
        let samples = config.batch(Stage::Pose, 12, 0, 40, &model);
        let plain = SampleConfig::default().batch(Stage::Pose, 12, 0, 40, &model);
        assert_eq!(
            samples.len(),
            plain.len(),
            "the dense labels draw nothing from the stream"
        );
        let mut errors = Vec::new();
        let mut totals = (0, 0);
        for (s, p) in samples.iter().zip(&plain) {
            assert_eq!(s.input.pixels, p.input.pixels);
            assert!(p.joints_target.is_empty() && p.hand_mask.is_empty());
            assert_eq!(s.joints_target.len(), estimator_core::JOINTS);
            // the labels are the keypoint labels for the three keypoints
            for (j, k) in [
                estimator_core::geometry::joints::WRIST,
                estimator_core::geometry::joints::INDEX_ROOT,
                estimator_core::geometry::joints::PINKIE_ROOT,
            ]
            .iter()
            .enumerate()
            {
                for c in 0..3 {
                    assert!((s.joints_target[*k][c] - s.keypoints_target[3 * j + c]).abs() < 1e-6);
                }
            }
            let joints: Vec<nalgebra::Point3<f64>> = s
                .joints_target
                .iter()
                .map(|v| {
                    s.input.keypoint_from_network(
                        &cam,
                        &config.preprocess.pose_window,
                        &v.map(f64::from),
                    )
                })
                .collect();
            let r = estimator_core::pipeline::palm_rotation(
                &canonical,
                &[1.0; estimator_core::geometry::joints::PALM_JOINTS.len()],
                &joints,
                s.meta.side,
            )
            .unwrap();
            errors.push(orientation_error_rad(&r, &s.meta.camera_from_hand).to_degrees());
            // the mask covers hand pixels only: they are in the hand's depth window
            let (hand, in_window) =
                s.hand_mask
                    .iter()
                    .zip(&s.input.pixels)
                    .fold((0, 0), |(h, w), (m, v)| {
                        (
                            h + usize::from(*m > 0.5),
                            w + usize::from(*m > 0.5 && *v < 1.0),
                        )
                    });
            assert!(hand > 20, "{hand} hand pixels");
            // (a hand depth found near the tracker's, past an occluder, can leave the hand's
            // nearest part in front of the window)
            assert!(
                in_window as f64 > 0.5 * hand as f64,
                "{in_window} of {hand} hand pixels in the window"
            );
            totals = (totals.0 + hand, totals.1 + in_window);
        }
        assert!(
            totals.1 as f64 > 0.9 * totals.0 as f64,
            "{} of {} hand pixels in the window",
            totals.1,
            totals.0
        );
        // the palm bends a little with the fingers: a few degrees at most between the aligned
        // canonical palm and the label frame of the three keypoints
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().copied().fold(0.0, f64::max);
        assert!(
            mean < 3.0 && worst < 8.0,
            "mean {mean:.2}°, worst {worst:.2}°"
        );
    }

    #[test]
    fn test_shifts_move_the_box_by_the_shift_diagonally() {
        let model = HandModel::embedded().unwrap();
        let config = SampleConfig {
            test_shift_px: Some(12.0),
            ..SampleConfig::default()
        };
        for s in config.batch(Stage::Pose, 13, 0, 8, &model) {
            let d = s.input.crop_box.center_px - s.meta.center_px;
            assert!(
                (d.x.abs() - 12.0).abs() < 1e-9 && (d.y.abs() - 12.0).abs() < 1e-9,
                "{d:?}"
            );
            assert!(
                s.input.crop_box.angle_rad.abs() < 1e-12,
                "no augmentation in test sets"
            );
        }
    }

    #[test]
    fn streams_are_deterministic_and_seeds_differ() {
        let model = HandModel::embedded().unwrap();
        let config = SampleConfig::default();
        let a = SampleStream::new(config.clone(), Stage::Pose, 5, &model).next_batch(8);
        let b = SampleStream::new(config.clone(), Stage::Pose, 5, &model).next_batch(8);
        let c = SampleStream::new(config, Stage::Pose, 6, &model).next_batch(8);
        let bits = |s: &[Sample]| {
            s.iter()
                .flat_map(|x| x.input.pixels.iter().map(|v| v.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_ne!(bits(&a), bits(&c));
    }

    #[test]
    fn flushing_denormals_leaves_the_samples_as_they_were() {
        // `train` flushes denormals on every thread, its data generator's too; eval does not
        let model = HandModel::embedded().unwrap();
        let config = SampleConfig::default();
        let bits = |s: &[Sample]| {
            s.iter()
                .flat_map(|x| {
                    x.input
                        .pixels
                        .iter()
                        .chain(&x.keypoints_target)
                        .chain(&x.center_target)
                        .map(|v| v.to_bits())
                })
                .collect::<Vec<_>>()
        };
        for stage in [Stage::Localization, Stage::Pose] {
            let plain = bits(&SampleStream::new(config.clone(), stage, 7, &model).next_batch(16));
            let flushed = std::thread::scope(|scope| {
                scope
                    .spawn(|| {
                        let flushes = hand_training::flush_denormals();
                        // as train's generator: a pool of its own, started after the flush
                        rayon::ThreadPoolBuilder::new()
                            .num_threads(2)
                            .build()
                            .unwrap()
                            .install(|| {
                                let product =
                                    std::hint::black_box(1e-38f32) * std::hint::black_box(0.01f32);
                                assert!(
                                    !flushes || product.to_bits() == 0,
                                    "the pool's threads flush"
                                );
                                bits(
                                    &SampleStream::new(config.clone(), stage, 7, &model)
                                        .next_batch(16),
                                )
                            })
                    })
                    .join()
                    .unwrap()
            });
            assert!(plain == flushed, "{stage:?}: the flushed stream differs");
        }
    }
}
