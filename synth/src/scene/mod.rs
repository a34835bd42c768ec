//! One random scene: a posed hand on its arm and body, in a room, seen by a depth camera.
//!
//! ```text
//!   camera_depth_optical_frame (x right, y down, z forward)
//!     ├── hand      camera_from_model = placement of the skinned mesh (mirrored for right hands)
//!     ├── forearm   wrist → elbow, elliptic like a real forearm, bent at the wrist
//!     ├── upper arm elbow → shoulder, away from the camera
//!     ├── torso     a box hanging from the shoulder
//!     └── room      wall, floor, sometimes a table and an occluding object
//! ```

use nalgebra::{Point3, Rotation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use serde::{Deserialize, Serialize};

use super::articulation::{sample_angles, PoseClass};
use super::hand_model::HandModel;
use super::noise::KinectNoise;
use super::raster::{DepthBuffer, Viewport};
use super::sensors::{SensorNoise, SensorProfile};
use super::shapes::{self, Mesh};
use estimator_core::geometry::{quaternion_to_xyzw, HandKeypoints, Side};
pub use estimator_core::hand_shape::PlacedHand;
use estimator_core::PinholeCamera;

/// Object ids in the z-buffer.
pub mod object {
    pub const HAND: u8 = 1;
    pub const ARM: u8 = 2;
    pub const BODY: u8 = 3;
    pub const ROOM: u8 = 4;
    pub const OCCLUDER: u8 = 5;
    /// A simulated person's head and neck.
    pub const HEAD: u8 = 6;
    /// A simulated person's legs and feet.
    pub const LEG: u8 = 7;
}

/// How hand orientations are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OrientationSampler {
    /// Uniform over SO(3): every orientation equally often (the thesis balanced its data so).
    Uniform,
    /// A person facing the camera: fingers mostly up and forward, any forearm roll.
    Natural,
}

/// What scenes look like. `Default` is an Xtion at VGA with the Kinect v1 noise model (docs/synthetic_data.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    pub camera: PinholeCamera,
    pub min_distance_m: f64,
    pub max_distance_m: f64,
    pub orientation: OrientationSampler,
    pub noise: SensorNoise,
    /// Each scene is seen by a camera drawn from one of these profiles, chosen uniformly (its
    /// intrinsics, noise and hand range then replace `camera`, `noise` and the distances).
    /// Empty: `camera` and `noise` as given.
    pub sensors: Vec<SensorProfile>,
    /// With `sensors`: the chance that a scene is instead drawn as the default config draws it
    /// (`camera` and `noise` as given, hands at the default 0.8–3.5 m, no close view, no held
    /// object), so that a network trained on the mixture keeps seeing the scenes it learnt
    /// first.
    pub default_scene_share: f64,
    /// Close views (a wrist, head or tabletop camera): for hands nearer than 0.8 m, the chance
    /// that the forearm comes towards the camera and leaves the image, with no body in view.
    pub close_view_probability: f64,
    /// The chance that a grasp or pinch hand holds an object (a cylinder, box or tool handle).
    pub held_object_probability: f64,
    /// σ per axis of the simulated tracker's hand position error (m).
    pub tracker_sigma_m: f64,
    /// Offset of the tracker's hand point from the hand centre towards the wrist (m).
    pub tracker_wrist_bias_m: f64,
    /// Hand size varies uniformly within ±this fraction.
    pub hand_scale_spread: f64,
    pub right_hand_probability: f64,
    pub table_probability: f64,
    pub occluder_probability: f64,
    /// The hand centre projects at least this far inside the image border (px; may be negative).
    pub border_margin_px: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            camera: PinholeCamera::xtion_vga(),
            min_distance_m: 0.8,
            max_distance_m: 3.5,
            orientation: OrientationSampler::Uniform,
            noise: SensorNoise::StructuredLight(KinectNoise::default()),
            sensors: Vec::new(),
            default_scene_share: 0.0,
            close_view_probability: 0.0,
            held_object_probability: 0.0,
            tracker_sigma_m: 0.03,
            tracker_wrist_bias_m: 0.02,
            hand_scale_spread: 0.15,
            right_hand_probability: 0.5,
            table_probability: 0.35,
            occluder_probability: 0.15,
            border_margin_px: 8.0,
        }
    }
}

impl SceneConfig {
    /// The scenes of the sensor mixture the shipped networks learn from: every profile in
    /// `sensors`, hands at 0.3–4.5 m (each profile within its range), close views for a
    /// third of the hands nearer than 0.8 m, and objects in half the grasping and pinching hands.
    pub fn sensor_mix(sensors: &[SensorProfile]) -> Self {
        Self {
            sensors: sensors.to_vec(),
            min_distance_m: 0.3,
            max_distance_m: 4.5,
            close_view_probability: 0.35,
            held_object_probability: 0.5,
            ..Self::default()
        }
    }

    /// Scenes of one profile's cameras at `distance_m` (within the profile's range), as the
    /// mixture makes them; `clean` renders the exact z-buffer of the profile's nominal camera.
    pub fn for_sensor(profile: SensorProfile, distance_m: (f64, f64), clean: bool) -> Self {
        let mut c = Self {
            min_distance_m: distance_m.0,
            max_distance_m: distance_m.1,
            ..Self::sensor_mix(&[profile])
        };
        if clean {
            c.sensors.clear();
            c.camera = profile.camera();
            c.noise = KinectNoise::clean().into();
        }
        c
    }
}

/// The exact labels of the scene's hand, in the camera frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandLabel {
    pub side: Side,
    pub pose_class: PoseClass,
    pub scale: f64,
    /// Wrist, index root, pinkie root (skeleton joints, inside the hand).
    pub keypoints: HandKeypoints,
    /// Midpoint of the middle- and ring-finger roots.
    pub center: Point3<f64>,
    /// Hand frame `R = [x y z]` (hand → camera).
    pub camera_from_hand: Rotation3<f64>,
    /// Every joint of the hand model (in [`estimator_core::JOINT_NAMES`] order), in the camera frame.
    #[serde(default)]
    pub joints: Vec<Point3<f64>>,
    /// Where the simulated openni_tracker reports the hand.
    pub tracker_guess: Point3<f64>,
}

impl HandLabel {
    pub fn quaternion_xyzw(&self) -> [f64; 4] {
        quaternion_to_xyzw(&UnitQuaternion::from_rotation_matrix(
            &self.camera_from_hand,
        ))
    }
}

/// A sampled scene, ready to render (deterministic in its seed).
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: PinholeCamera,
    pub noise: SensorNoise,
    /// The profile the camera was drawn from, where the config names profiles.
    pub sensor: Option<SensorProfile>,
    pub hand: HandLabel,
    meshes: Vec<(Mesh, u8)>,
    noise_seed: u64,
}

/// A unit vector uniformly distributed on the sphere.
fn random_direction(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        );
        if let Some(v) = v.try_normalize(1e-6) {
            return v;
        }
    }
}

/// A rotation uniformly distributed over SO(3) (normalised 4-D Gaussian).
pub fn uniform_rotation(rng: &mut impl Rng) -> Rotation3<f64> {
    loop {
        let q = nalgebra::Quaternion::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        );
        if q.norm() > 1e-6 {
            return UnitQuaternion::from_quaternion(q).to_rotation_matrix();
        }
    }
}

/// Fingers mostly up and towards the camera, forearm roll anywhere.
fn natural_rotation(rng: &mut impl Rng) -> Rotation3<f64> {
    let y = Vector3::new(
        rng.gen_range(-0.7..0.7),
        -rng.gen_range(0.1..1.0),
        -rng.gen_range(-0.4..0.9),
    )
    .normalize();
    let helper = Vector3::x() - y * y.x;
    let x0 = helper.try_normalize(1e-6).unwrap_or_else(Vector3::z);
    let roll = Rotation3::from_axis_angle(
        &Unit::new_normalize(y),
        rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
    );
    let x = roll * x0;
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, x.cross(&y)]))
}

/// Forearm and upper arm lengths (m); the forearm scales with the hand.
pub const FOREARM_M: f64 = 0.26;
pub const UPPER_ARM_M: f64 = 0.29;

/// Forearm (elliptic, `across` its wide axis, from just inside the wrist along `forearm_dir`
/// to the elbow) and upper arm, for a hand of `scale`.
pub fn arm_meshes(
    wrist: Point3<f64>,
    forearm_dir: Vector3<f64>,
    elbow: Point3<f64>,
    shoulder: Point3<f64>,
    across: Vector3<f64>,
    scale: f64,
) -> [(Mesh, u8); 2] {
    let forearm_start = wrist - forearm_dir * 0.012 * scale;
    [
        (
            shapes::limb(
                forearm_start,
                elbow,
                across,
                (0.027 * scale, 0.017 * scale),
                (0.042, 0.037),
            ),
            object::ARM,
        ),
        (
            shapes::limb(elbow, shoulder, Vector3::x(), (0.042, 0.04), (0.05, 0.05)),
            object::ARM,
        ),
    ]
}

/// Torso (a box turned by `yaw`) and head above it.
pub fn body_meshes(torso_center: Point3<f64>, yaw: &Rotation3<f64>) -> [(Mesh, u8); 2] {
    [
        (
            shapes::cuboid(torso_center, Vector3::new(0.18, 0.3, 0.11), yaw),
            object::BODY,
        ),
        (
            shapes::sphere(torso_center + yaw * Vector3::new(0.0, -0.42, 0.0), 0.1),
            object::HEAD,
        ),
    ]
}

/// An object held by a hand of `class` (grasp: a cylinder, a box or a tool's handle across
/// the palm; pinch: a small piece between thumb and index tips), `joints` in the camera frame.
fn held_object(
    class: PoseClass,
    joints: &[Point3<f64>],
    camera_from_hand: &Rotation3<f64>,
    scale: f64,
    rng: &mut impl Rng,
) -> Mesh {
    const THUMB_TIP: usize = 4;
    const INDEX_TIP: usize = 9;
    let (x, y, z) = (
        camera_from_hand * Vector3::x(),
        camera_from_hand * Vector3::y(),
        camera_from_hand * Vector3::z(),
    );
    if class == PoseClass::Pinch {
        let at = nalgebra::center(&joints[THUMB_TIP], &joints[INDEX_TIP]);
        let half = Vector3::new(
            rng.gen_range(0.006..0.02),
            rng.gen_range(0.006..0.02),
            rng.gen_range(0.006..0.03),
        );
        return if rng.gen::<bool>() {
            shapes::sphere(at, half.x * 1.2)
        } else {
            shapes::cuboid(at, half, &uniform_rotation(rng))
        };
    }
    // in front of the palm, between the finger roots and the middle of the fingers
    let palm = nalgebra::center(&joints[11], &joints[16]);
    let radius = rng.gen_range(0.012..0.04) * scale;
    let at = palm + z * (radius + 0.012 * scale) + y * rng.gen_range(0.0..0.03) * scale;
    let tilt = Rotation3::from_axis_angle(&Unit::new_normalize(y), rng.gen_range(-0.4..0.4));
    let axis = tilt * x;
    match rng.gen_range(0..3) {
        0 => {
            let half = rng.gen_range(0.05..0.13);
            shapes::limb(
                at - axis * half,
                at + axis * half,
                z,
                (radius, radius),
                (radius, radius),
            )
        }
        1 => {
            let turn = Rotation3::face_towards(&axis, &z);
            let half = Vector3::new(
                radius,
                radius * rng.gen_range(0.6..1.5),
                rng.gen_range(0.04..0.1),
            );
            shapes::cuboid(at, half, &turn)
        }
        _ => {
            // a tool: a handle in the fist and a long shaft out of it
            let r = radius.min(0.018);
            let out = rng.gen_range(0.12..0.25);
            shapes::limb(
                at - axis * 0.06,
                at + axis * out,
                z,
                (r, r),
                (r * 0.7, r * 0.7),
            )
        }
    }
}

impl Scene {
    /// Samples scene `seed` with one hand. Pure function of `(seed, config, model)`.
    #[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
    pub fn sample(seed: u64, config: &SceneConfig, model: &HandModel) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // What the sensor profiles add draws from a stream of its own, so that a config without
        // them gives the scenes it always gave.
        let mut extra = ChaCha8Rng::seed_from_u64(crate::item_seed(seed, 0x5E45_0A11));
        // drawn only where asked for, so that the mixture's scenes stay what they were
        let default_scene = !config.sensors.is_empty()
            && config.default_scene_share > 0.0
            && extra.gen::<f64>() < config.default_scene_share;
        let (cam, noise, sensor, (min_distance, max_distance)) = if config.sensors.is_empty() {
            let range = (config.min_distance_m, config.max_distance_m);
            (config.camera, config.noise, None, range)
        } else if default_scene {
            let d = SceneConfig::default();
            (
                config.camera,
                config.noise,
                None,
                (d.min_distance_m, d.max_distance_m),
            )
        } else {
            let profile = config.sensors[extra.gen_range(0..config.sensors.len())];
            let drawn = profile.draw(&mut extra);
            let (lo, hi) = profile.hand_range_m();
            let (lo, hi) = (lo.max(config.min_distance_m), hi.min(config.max_distance_m));
            // a config range outside the profile's: the profile's own
            let range = if lo < hi {
                (lo, hi)
            } else {
                profile.hand_range_m()
            };
            (drawn.camera, drawn.noise, Some(profile), range)
        };
        let side = if rng.gen::<f64>() < config.right_hand_probability {
            Side::Right
        } else {
            Side::Left
        };
        let pose_class = PoseClass::sample(&mut rng);
        let angles = sample_angles(pose_class, &mut rng);
        let scale = 1.0 + rng.gen_range(-config.hand_scale_spread..=config.hand_scale_spread);

        // Where the hand is and how it is turned.
        let distance = rng.gen_range(min_distance..=max_distance);
        let close_view =
            !default_scene && distance < 0.8 && extra.gen::<f64>() < config.close_view_probability;
        let m = config.border_margin_px;
        let pixel = nalgebra::Point2::new(
            rng.gen_range(m..f64::from(cam.width) - m),
            rng.gen_range(m..f64::from(cam.height) - m),
        );
        let mut center = Point3::from(cam.ray(&pixel) * distance);
        // The range is the sensor's along its axis: a hand off the axis moves out along its
        // ray until all of it is within the sensor's range.
        if let Some(profile) = sensor {
            let near = profile.hand_range_m().0;
            if center.z < near {
                center *= near / center.z;
            }
        }
        let mut camera_from_hand = match config.orientation {
            OrientationSampler::Uniform => uniform_rotation(&mut rng),
            OrientationSampler::Natural => natural_rotation(&mut rng),
        };
        // A close view: the wearer's forearm comes from the camera's side (the hand's −y
        // towards the camera), so it leaves the image at its border.
        while close_view && (camera_from_hand * -Vector3::y()).z > -0.25 {
            camera_from_hand = uniform_rotation(&mut extra);
        }
        let placed = PlacedHand::new(model, &angles, side, scale, center, camera_from_hand);
        let keypoints = placed.keypoints;
        let placed_joints = placed.joints.clone();
        let mut meshes = vec![(placed.mesh, object::HAND)];

        // Forearm: from just inside the wrist towards the elbow, bent at the wrist.
        let hand_x = camera_from_hand * Vector3::x();
        let hand_y = camera_from_hand * Vector3::y();
        let hand_z = camera_from_hand * Vector3::z();
        let bend =
            Rotation3::from_axis_angle(&Unit::new_normalize(hand_x), rng.gen_range(-0.6..0.6))
                * Rotation3::from_axis_angle(
                    &Unit::new_normalize(hand_z),
                    rng.gen_range(-0.3..0.3),
                );
        let forearm_dir = bend * -hand_y;
        let wrist = keypoints.wrist;
        let elbow = wrist + forearm_dir * FOREARM_M * scale;
        let across = bend * hand_x;
        let mut upper_dir = Vector3::new(
            rng.gen_range(-0.5..0.5),
            rng.gen_range(-0.8..0.3),
            rng.gen_range(0.3..1.0),
        )
        .normalize();
        if close_view {
            // the upper arm goes on towards the camera, to a shoulder beside or behind it
            upper_dir = (forearm_dir + random_direction(&mut extra) * 0.5)
                .try_normalize(1e-6)
                .unwrap_or(forearm_dir);
            upper_dir.z = -upper_dir.z.abs();
        }
        let shoulder = elbow + upper_dir * UPPER_ARM_M;
        meshes.extend(arm_meshes(
            wrist,
            forearm_dir,
            elbow,
            shoulder,
            across,
            scale,
        ));
        let toward_midline = if side == Side::Left { 1.0 } else { -1.0 };
        let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), rng.gen_range(-0.7..0.7));
        let mut torso_center = shoulder + yaw * Vector3::new(toward_midline * 0.19, 0.26, 0.06);
        // A body is never in front of its own hand: keep the torso's front ≥ 10 cm behind it.
        torso_center.z = torso_center.z.max(center.z + 0.1 + 0.11);
        if !close_view {
            meshes.extend(body_meshes(torso_center, &yaw));
        }
        if !default_scene
            && matches!(pose_class, PoseClass::Grasp | PoseClass::Pinch)
            && extra.gen::<f64>() < config.held_object_probability
        {
            meshes.push((
                held_object(
                    pose_class,
                    &placed_joints,
                    &camera_from_hand,
                    scale,
                    &mut extra,
                ),
                object::OCCLUDER,
            ));
        }

        // Room.
        let wall_tilt = Rotation3::from_axis_angle(
            &Unit::new_normalize(random_direction(&mut rng)),
            rng.gen_range(0.0..0.45),
        );
        let wall_z = center.z + rng.gen_range(0.4..2.5);
        meshes.push((
            shapes::plane(
                Point3::new(0.0, 0.0, wall_z),
                wall_tilt * -Vector3::z(),
                12.0,
            ),
            object::ROOM,
        ));
        let pitch = Rotation3::from_axis_angle(&Vector3::x_axis(), rng.gen_range(-0.35..0.35));
        let floor_y = rng.gen_range(0.9..1.5f64).max(center.y + 0.4);
        meshes.push((
            shapes::plane(
                Point3::new(0.0, floor_y, center.z),
                pitch * -Vector3::y(),
                12.0,
            ),
            object::ROOM,
        ));
        if rng.gen::<f64>() < config.table_probability {
            let top = center.y + rng.gen_range(0.08..0.35);
            let table_center = Point3::new(
                center.x + rng.gen_range(-0.3..0.3),
                top + 0.02,
                center.z + rng.gen_range(-0.1..0.3),
            );
            meshes.push((
                shapes::cuboid(
                    table_center,
                    Vector3::new(0.6, 0.02, 0.4),
                    &Rotation3::identity(),
                ),
                object::ROOM,
            ));
        }
        if rng.gen::<f64>() < config.occluder_probability {
            let lateral = Vector3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.0)
                .normalize()
                * rng.gen_range(0.06..0.15);
            let at = center + lateral - center.coords.normalize() * rng.gen_range(0.05..0.3);
            let mesh = if rng.gen::<bool>() {
                shapes::sphere(at, rng.gen_range(0.03..0.08))
            } else {
                let half = Vector3::new(
                    rng.gen_range(0.02..0.08),
                    rng.gen_range(0.02..0.08),
                    rng.gen_range(0.02..0.08),
                );
                shapes::cuboid(at, half, &uniform_rotation(&mut rng))
            };
            meshes.push((mesh, object::OCCLUDER));
        }

        // The tracker's guess: nearer the wrist than the true centre, with a few cm of error.
        let towards_wrist = (keypoints.wrist - center)
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::zeros);
        let err = Normal::new(0.0, config.tracker_sigma_m.max(1e-9))
            .unwrap_or_else(|_| Normal::new(0.0, 1e-9).expect("tiny normal"));
        let tracker_guess = center
            + towards_wrist * config.tracker_wrist_bias_m
            + Vector3::new(
                err.sample(&mut rng),
                err.sample(&mut rng),
                err.sample(&mut rng),
            );

        let hand = HandLabel {
            side,
            pose_class,
            scale,
            keypoints,
            center,
            camera_from_hand: placed.camera_from_hand,
            joints: placed.joints,
            tracker_guess,
        };
        Self {
            camera: cam,
            noise,
            sensor,
            hand,
            meshes,
            noise_seed: rng.gen(),
        }
    }

    /// The exact z-buffer of `viewport`.
    pub fn rasterize(&self, viewport: Viewport) -> DepthBuffer {
        rasterize_meshes(&self.camera, &self.meshes, viewport)
    }
}

mod render;
pub use render::{rasterize_meshes, render_meshes};

#[cfg(test)]
mod tests;
