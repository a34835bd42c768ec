//! Simulated people in front of a depth camera, moving their hands smoothly: the world of the
//! simulator node and of the demo bags.
//!
//! ```text
//!  person k: torso, neck, head, legs and feet facing the camera, shoulders at ±0.19 m
//!    each hand: wrist path = shoulder + reach + sum of slow sinusoids (0.1–0.4 Hz)
//!               elbow by two-link inverse kinematics (upper arm 0.29 m, forearm 0.26 m)
//!               hand y along the forearm, bent at the wrist, rolled about the forearm
//!               articulation blended between two sampled poses
//!    tracker guess: centre + 2 cm towards the wrist + slowly drifting error + jitter
//!  room: wall behind the people, floor under their feet
//! ```
//! Everything is a pure function of `(seed, t)`: the same seed replays the same motion.

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::articulation::{sample_angles, PoseClass};
use super::hand_model::{HandModel, JointAngles};
use super::noise::KinectNoise;
use super::raster::Viewport;
use super::scene::{
    arm_meshes, object, render_meshes, HandLabel, PlacedHand, FOREARM_M, UPPER_ARM_M,
};
use super::sensors::{SensorNoise, SensorProfile};
use super::shapes::{self, Mesh};
use estimator_core::geometry::Side;
use estimator_core::{DepthImage, PinholeCamera};

/// The object id of the first hand in [`SimWorld::frame_with_buffer`]'s z-buffer.
pub const HAND_IDS: u8 = 16;

/// What the simulated world looks like.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    pub camera: PinholeCamera,
    pub noise: SensorNoise,
    /// Number of people (1–4), side by side.
    pub people: usize,
    /// Standard deviation of the tracker's slowly drifting position error, per axis (m).
    pub tracker_sigma_m: f64,
    /// Frame-to-frame jitter of the tracker (m).
    pub tracker_jitter_m: f64,
    /// The tracker's hand joint sits this much nearer the wrist than the hand centre (m).
    pub tracker_wrist_bias_m: f64,
    /// The people's distance from the camera (m).
    pub distance_m: (f64, f64),
    /// Hands anywhere a person puts them (at the hips, raised, crossed, near the face, out to
    /// the side, in front), not only reaching towards the camera; and furniture in the room.
    pub varied: bool,
}

impl SimConfig {
    /// The world seen by a camera of `profile` with its nominal intrinsics and noise.
    pub fn for_sensor(profile: SensorProfile) -> Self {
        Self {
            camera: profile.camera(),
            noise: profile.nominal_noise(),
            ..Self::default()
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            camera: PinholeCamera::xtion_vga(),
            noise: SensorNoise::StructuredLight(KinectNoise::default()),
            people: 2,
            tracker_sigma_m: 0.02,
            tracker_jitter_m: 0.004,
            tracker_wrist_bias_m: 0.02,
            distance_m: (1.8, 2.7),
            varied: false,
        }
    }
}

/// One hand's truth in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SimHand {
    /// The tracker's user number (1, 2, …).
    pub user: u8,
    pub label: HandLabel,
}

/// A person's body without its arms, standing on the floor at `floor_y` (the camera frame's y
/// points down), turned by `yaw` about the vertical: a rounded torso with its shoulders, a neck,
/// a head of a head's proportions (15 cm wide, 19 cm deep, 21 cm from chin to crown), and legs
/// with feet down to the floor. The shoulders' centres, where the arms hang, are at
/// `torso + yaw·(±0.19, −0.26, −0.02)`. Seen by a depth camera, a head on its neck and a foot at
/// the end of its leg are blobs at the end of a narrower limb, as hands are: the distractors a
/// hand detector must learn to tell from hands. The torso and shoulders are [`object::BODY`],
/// the neck and head [`object::HEAD`], the legs and feet [`object::LEG`].
pub fn figure_meshes(torso: Point3<f64>, yaw: &Rotation3<f64>, floor_y: f64) -> Vec<(Mesh, u8)> {
    let at = |x: f64, y: f64, z: f64| torso + yaw * Vector3::new(x, y, z);
    let across = yaw * Vector3::x();
    let limb = |from: (f64, f64, f64), to: (f64, f64, f64), radii: [(f64, f64); 2], id: u8| {
        let (from, to) = (at(from.0, from.1, from.2), at(to.0, to.1, to.2));
        (shapes::limb(from, to, across, radii[0], radii[1]), id)
    };
    let (body, head, leg) = (object::BODY, object::HEAD, object::LEG);
    let mut meshes = vec![
        // torso: waist to chest, wider and deeper at the chest
        limb(
            (0.0, 0.22, 0.0),
            (0.0, -0.17, 0.0),
            [(0.15, 0.1), (0.17, 0.11)],
            body,
        ),
        // shoulders: a bar across, its first semi-axis along the camera's view
        (
            shapes::limb(
                at(-0.17, -0.25, -0.01),
                at(0.17, -0.25, -0.01),
                yaw * Vector3::z(),
                (0.06, 0.06),
                (0.06, 0.06),
            ),
            body,
        ),
        limb(
            (0.0, -0.27, 0.0),
            (0.0, -0.35, 0.01),
            [(0.055, 0.05), (0.05, 0.05)],
            head,
        ),
        // head: the domes add 0.8 × 0.09 m above and below
        limb(
            (0.0, -0.40, 0.0),
            (0.0, -0.47, 0.0),
            [(0.075, 0.09); 2],
            head,
        ),
        // nose
        limb(
            (0.0, -0.43, -0.085),
            (0.0, -0.40, -0.1),
            [(0.012, 0.01), (0.015, 0.012)],
            head,
        ),
    ];
    let hip_y = 0.26;
    let ankle_y = (floor_y - torso.y - 0.08).max(hip_y + 0.2);
    let knee_y = hip_y + (ankle_y - hip_y) * 0.52;
    for side in [-1.0, 1.0] {
        let (hip, knee, ankle) = (
            (side * 0.085, hip_y, 0.0),
            (side * 0.095, knee_y, -0.02),
            (side * 0.1, ankle_y, 0.0),
        );
        meshes.push(limb(hip, knee, [(0.075, 0.075), (0.05, 0.05)], leg));
        meshes.push(limb(knee, ankle, [(0.05, 0.05), (0.035, 0.035)], leg));
        let foot = at(side * 0.105, ankle_y + 0.04, -0.07);
        meshes.push((
            shapes::cuboid(foot, Vector3::new(0.045, 0.035, 0.12), yaw),
            leg,
        ));
    }
    meshes
}

/// A slow sinusoid: `amplitude · sin(2π f t + phase)`.
#[derive(Debug, Clone, Copy)]
struct Wave {
    amplitude: f64,
    frequency_hz: f64,
    phase: f64,
}

impl Wave {
    fn random(rng: &mut impl Rng, amplitude: f64, hz: (f64, f64)) -> Self {
        Self {
            amplitude,
            frequency_hz: rng.gen_range(hz.0..hz.1),
            phase: rng.gen_range(0.0..std::f64::consts::TAU),
        }
    }

    fn at(&self, t: f64) -> f64 {
        self.amplitude * (std::f64::consts::TAU * self.frequency_hz * t + self.phase).sin()
    }
}

#[derive(Debug, Clone)]
struct HandMotion {
    side: Side,
    scale: f64,
    pose_classes: (PoseClass, PoseClass),
    angles: (JointAngles, JointAngles),
    blend: Wave,
    reach: Vector3<f64>,
    path: [Wave; 3],
    roll_base: f64,
    roll: Wave,
    bend: Wave,
    tracker_drift: [Wave; 3],
}

#[derive(Debug, Clone)]
struct Person {
    user: u8,
    torso: Point3<f64>,
    yaw: Rotation3<f64>,
    hands: [HandMotion; 2],
}

/// The simulated world: people and a room, rendered at any time `t`.
#[derive(Debug, Clone)]
pub struct SimWorld {
    pub config: SimConfig,
    seed: u64,
    people: Vec<Person>,
    still: Vec<(Mesh, u8)>,
}

fn lerp_angles(a: &JointAngles, b: &JointAngles, w: f64) -> JointAngles {
    JointAngles {
        rotations: a
            .rotations
            .iter()
            .map(|(name, ra)| {
                let rb = b
                    .rotations
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or(*ra, |(_, r)| *r);
                (name.clone(), ra * (1.0 - w) + rb * w)
            })
            .collect(),
    }
}

/// The elbow of a two-link arm from `shoulder` to `wrist`, bent towards `hint`.
fn elbow(
    shoulder: &Point3<f64>,
    wrist: &Point3<f64>,
    upper: f64,
    fore: f64,
    hint: &Vector3<f64>,
) -> Point3<f64> {
    let d = wrist - shoulder;
    let len = d.norm().clamp(0.05, (upper + fore) * 0.999);
    let axis = d.normalize();
    // distance along the axis to the foot of the elbow, and the elbow's offset from it
    let a = (upper * upper - fore * fore + len * len) / (2.0 * len);
    let h = (upper * upper - a * a).max(0.0).sqrt();
    let perpendicular = (hint - axis * hint.dot(&axis))
        .try_normalize(1e-9)
        .unwrap_or_else(|| axis.cross(&Vector3::x()).normalize());
    shoulder + axis * a + perpendicular * h
}

impl SimWorld {
    /// The world of `seed`.
    pub fn new(seed: u64, config: SimConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = config.people.clamp(1, 4);
        let mut people = Vec::with_capacity(n);
        let mut farthest: f64 = 0.0;
        for k in 0..n {
            let x = (k as f64 - (n as f64 - 1.0) / 2.0) * 0.7 + rng.gen_range(-0.05..0.05);
            let z = rng.gen_range(
                config.distance_m.0..config.distance_m.1.max(config.distance_m.0 + 1e-6),
            );
            farthest = farthest.max(z);
            let torso = Point3::new(x, rng.gen_range(0.05..0.2), z);
            let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), rng.gen_range(-0.3..0.3));
            let hand = |side: Side, rng: &mut ChaCha8Rng| {
                let classes = (PoseClass::sample(rng), PoseClass::sample(rng));
                let outward = if side == Side::Left { 1.0 } else { -1.0 };
                HandMotion {
                    side,
                    scale: 1.0 + rng.gen_range(-0.1..0.1),
                    pose_classes: classes,
                    angles: (sample_angles(classes.0, rng), sample_angles(classes.1, rng)),
                    blend: Wave::random(rng, 0.5, (0.1, 0.3)),
                    reach: Vector3::new(
                        outward * rng.gen_range(-0.05..0.1),
                        rng.gen_range(-0.05..0.15),
                        -rng.gen_range(0.3..0.42),
                    ),
                    path: [
                        Wave::random(rng, 0.12, (0.1, 0.35)),
                        Wave::random(rng, 0.12, (0.1, 0.35)),
                        Wave::random(rng, 0.06, (0.1, 0.35)),
                    ],
                    roll_base: rng.gen_range(-0.6..0.6)
                        + if rng.gen::<bool>() {
                            0.0
                        } else {
                            outward * 1.4
                        },
                    roll: Wave::random(rng, 1.0, (0.08, 0.25)),
                    bend: Wave::random(rng, 0.45, (0.1, 0.3)),
                    tracker_drift: [
                        Wave::random(
                            rng,
                            config.tracker_sigma_m * std::f64::consts::SQRT_2,
                            (0.2, 0.6),
                        ),
                        Wave::random(
                            rng,
                            config.tracker_sigma_m * std::f64::consts::SQRT_2,
                            (0.2, 0.6),
                        ),
                        Wave::random(
                            rng,
                            config.tracker_sigma_m * std::f64::consts::SQRT_2,
                            (0.2, 0.6),
                        ),
                    ],
                }
            };
            let hands = [hand(Side::Left, &mut rng), hand(Side::Right, &mut rng)];
            people.push(Person {
                user: k as u8 + 1,
                torso,
                yaw,
                hands,
            });
        }
        let mut still = Vec::new();
        let wall_z = farthest + rng.gen_range(0.6..1.5);
        still.push((
            shapes::plane(Point3::new(0.0, 0.0, wall_z), -Vector3::z(), 12.0),
            object::ROOM,
        ));
        let floor_y = rng.gen_range(1.0..1.3);
        still.push((
            shapes::plane(Point3::new(0.0, floor_y, 2.0), -Vector3::y(), 12.0),
            object::ROOM,
        ));
        for p in &people {
            still.extend(figure_meshes(p.torso, &p.yaw, floor_y));
        }
        let mut world = Self {
            config,
            seed,
            people,
            still,
        };
        if world.config.varied {
            world.vary(&mut ChaCha8Rng::seed_from_u64(super::item_seed(
                seed, 0x7A_21ED,
            )));
        }
        world
    }

    /// Puts every hand somewhere a person puts hands, and furniture in the room (its own
    /// random stream, so that worlds without it are unchanged).
    fn vary(&mut self, rng: &mut ChaCha8Rng) {
        for person in &mut self.people {
            for m in &mut person.hands {
                let out = if m.side == Side::Left { 1.0 } else { -1.0 };
                let mut r = |lo: f64, hi: f64| rng.gen_range(lo..hi);
                let reach = match (r(0.0, 6.0)) as u32 {
                    0 => Vector3::new(out * r(-0.05, 0.1), r(-0.05, 0.15), -r(0.3, 0.42)),
                    1 => Vector3::new(out * r(0.0, 0.12), r(0.35, 0.5), -r(0.0, 0.15)),
                    2 => Vector3::new(out * r(0.0, 0.2), r(-0.42, -0.2), -r(0.05, 0.25)),
                    3 => Vector3::new(-out * r(0.1, 0.3), r(0.05, 0.3), -r(0.2, 0.35)),
                    4 => Vector3::new(-out * r(0.1, 0.2), r(-0.28, -0.15), -r(0.15, 0.25)),
                    _ => Vector3::new(out * r(0.3, 0.45), r(-0.1, 0.2), -r(0.0, 0.2)),
                };
                // within the arm's reach
                m.reach = reach * (0.5 / reach.norm()).min(1.0);
                for (w, a) in m.path.iter_mut().zip([0.06, 0.06, 0.04]) {
                    w.amplitude = a;
                }
            }
        }
        let farthest = self.people.iter().map(|p| p.torso.z).fold(1.0, f64::max);
        for _ in 0..rng.gen_range(0..4) {
            let at = Point3::new(
                rng.gen_range(-2.0..2.0),
                rng.gen_range(0.3..1.0),
                rng.gen_range(0.5..farthest + 1.0),
            );
            let mesh = match rng.gen_range(0..3) {
                0 => shapes::cuboid(
                    at,
                    Vector3::new(
                        rng.gen_range(0.1..0.5),
                        rng.gen_range(0.1..0.5),
                        rng.gen_range(0.1..0.4),
                    ),
                    &Rotation3::from_axis_angle(&Vector3::y_axis(), rng.gen_range(-1.5..1.5)),
                ),
                1 => shapes::sphere(at, rng.gen_range(0.06..0.2)),
                _ => shapes::limb(
                    at,
                    at + Vector3::new(rng.gen_range(-0.3..0.3), -rng.gen_range(0.3..1.2), 0.0),
                    -Vector3::z(),
                    (0.03, 0.03),
                    (0.03, 0.03),
                ),
            };
            self.still.push((mesh, object::OCCLUDER));
        }
    }

    /// The hands and the meshes at time `t` (s).
    fn pose_at(&self, t: f64, frame: u64, model: &HandModel) -> (Vec<SimHand>, Vec<(Mesh, u8)>) {
        let mut jitter_rng = ChaCha8Rng::seed_from_u64(super::item_seed(self.seed ^ 0x5EED, frame));
        let jitter = Normal::new(0.0, self.config.tracker_jitter_m.max(1e-9))
            .unwrap_or_else(|_| unreachable!("σ > 0"));
        let mut hands = Vec::new();
        let mut meshes = self.still.clone();
        for person in &self.people {
            for m in &person.hands {
                let outward = if m.side == Side::Left { 1.0 } else { -1.0 };
                let shoulder =
                    person.torso + person.yaw * Vector3::new(outward * 0.19, -0.26, -0.02);
                let offset =
                    m.reach + Vector3::new(m.path[0].at(t), m.path[1].at(t), m.path[2].at(t));
                let wrist = shoulder + person.yaw * offset;
                let hint = person.yaw * Vector3::new(outward * 0.5, 1.0, 0.3);
                let elbow = elbow(&shoulder, &wrist, UPPER_ARM_M, FOREARM_M * m.scale, &hint);

                // hand frame: y along the forearm, palm towards the camera at roll 0
                let y0 = (wrist - elbow).normalize();
                let towards_camera = -Vector3::z();
                let z0 = (towards_camera - y0 * towards_camera.dot(&y0))
                    .try_normalize(1e-6)
                    .unwrap_or_else(Vector3::x);
                let x0 = y0.cross(&z0);
                let base = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x0, y0, z0]));
                let camera_from_hand = base
                    * Rotation3::from_axis_angle(&Vector3::y_axis(), m.roll_base + m.roll.at(t))
                    * Rotation3::from_axis_angle(&Vector3::x_axis(), m.bend.at(t));
                let w = 0.5 + m.blend.at(t);
                let angles = lerp_angles(&m.angles.0, &m.angles.1, w);
                // place by the centre, then move so the wrist lands on the arm
                let mut placed =
                    PlacedHand::new(model, &angles, m.side, m.scale, wrist, camera_from_hand);
                let shift = wrist - placed.keypoints.wrist;
                placed.translate(&shift);
                let center = placed.center;
                let towards_wrist = (placed.keypoints.wrist - center)
                    .try_normalize(1e-9)
                    .unwrap_or_else(Vector3::zeros);
                let drift = Vector3::new(
                    m.tracker_drift[0].at(t),
                    m.tracker_drift[1].at(t),
                    m.tracker_drift[2].at(t),
                );
                let noise = Vector3::new(
                    jitter.sample(&mut jitter_rng),
                    jitter.sample(&mut jitter_rng),
                    jitter.sample(&mut jitter_rng),
                );
                let tracker_guess =
                    center + towards_wrist * self.config.tracker_wrist_bias_m + drift + noise;

                let forearm_dir = (elbow - wrist).normalize();
                let across = camera_from_hand * Vector3::x();
                meshes.extend(arm_meshes(
                    wrist,
                    forearm_dir,
                    elbow,
                    shoulder,
                    across,
                    m.scale,
                ));
                hands.push(SimHand {
                    user: person.user,
                    label: HandLabel {
                        side: m.side,
                        pose_class: if w < 0.5 {
                            m.pose_classes.0
                        } else {
                            m.pose_classes.1
                        },
                        scale: m.scale,
                        keypoints: placed.keypoints,
                        center,
                        camera_from_hand: placed.camera_from_hand,
                        joints: placed.joints.clone(),
                        tracker_guess,
                    },
                });
                meshes.push((placed.mesh, object::HAND));
            }
        }
        (hands, meshes)
    }

    /// Frame `frame` at time `t` (s): the noisy 32FC1 depth image and every hand's truth
    /// (hands are listed even when out of view or hidden: the tracker would still report them).
    pub fn frame(&self, t: f64, frame: u64, model: &HandModel) -> (DepthImage, Vec<SimHand>) {
        let (image, _, hands) = self.frame_with_buffer(t, frame, model);
        (image, hands)
    }

    /// [`Self::frame`] with the exact z-buffer beside it, in which hand `k` of the list is
    /// object [`HAND_IDS`]` + k`.
    pub fn frame_with_buffer(
        &self,
        t: f64,
        frame: u64,
        model: &HandModel,
    ) -> (DepthImage, super::DepthBuffer, Vec<SimHand>) {
        let (hands, mut meshes) = self.pose_at(t, frame, model);
        let mut k = 0u8;
        for (_, id) in &mut meshes {
            if *id == object::HAND {
                *id = HAND_IDS.saturating_add(k);
                k = k.saturating_add(1);
            }
        }
        let cam = self.config.camera;
        let (image, buffer) = render_meshes(
            &cam,
            &self.config.noise,
            &meshes,
            super::item_seed(self.seed, frame),
            Viewport::full(cam),
        );
        (image, buffer, hands)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::metrics::geodesic_angle_rad;

    #[test]
    fn hands_move_smoothly_stay_in_view_and_sit_on_their_arms() {
        let model = HandModel::embedded().unwrap();
        let world = SimWorld::new(
            7,
            SimConfig {
                noise: KinectNoise::clean().into(),
                ..SimConfig::default()
            },
        );
        let dt = 1.0 / 30.0;
        let mut previous: Option<Vec<SimHand>> = None;
        let mut visible = 0;
        for k in 0..60u64 {
            let (hands, meshes) = world.pose_at(k as f64 * dt, k, &model);
            assert_eq!(hands.len(), 4);
            assert_eq!(meshes.len(), 2 * 11 + 2 + 4 * 3);
            for h in &hands {
                let px = world.config.camera.project(&h.label.center).unwrap();
                if world.config.camera.contains(&px) {
                    visible += 1;
                }
                let r = h.label.keypoints.frame(h.label.side).unwrap();
                let e = geodesic_angle_rad(&r, &h.label.camera_from_hand);
                assert!(e < 1e-6, "{e} {:?}", h.label.side);
                assert!((h.label.tracker_guess - h.label.center).norm() < 0.12);
            }
            if let Some(prev) = &previous {
                for (a, b) in prev.iter().zip(&hands) {
                    // at 30 Hz a hand moves at most a few cm and turns a few degrees per frame
                    assert!((a.label.center - b.label.center).norm() < 0.05);
                    assert!(
                        geodesic_angle_rad(&a.label.camera_from_hand, &b.label.camera_from_hand)
                            < 0.2
                    );
                }
            }
            previous = Some(hands);
        }
        assert!(visible >= 200, "{visible}/240 hand centres in view");
    }

    #[test]
    fn a_person_stands_on_the_floor_with_the_head_on_the_neck() {
        let torso = Point3::new(0.3, 0.1, 3.5);
        let floor_y = 1.15;
        let meshes = figure_meshes(torso, &Rotation3::identity(), floor_y);
        let ys = || {
            meshes
                .iter()
                .flat_map(|(m, _)| m.vertices.iter().map(|v| v.y))
        };
        let lowest = ys().fold(f64::MIN, f64::max);
        let highest = ys().fold(f64::MAX, f64::min);
        assert!(
            (floor_y - 0.01..=floor_y).contains(&lowest),
            "feet at {lowest}"
        );
        assert!(
            (-0.6..-0.5).contains(&(highest - torso.y)),
            "crown at {highest}"
        );
        // seen from the front, the body is one piece: the image column through its middle
        // meets it in every row from the crown to the waist, and the one through a leg from
        // the waist to the foot
        let camera = PinholeCamera::xtion_vga();
        let buffer =
            super::super::scene::rasterize_meshes(&camera, &meshes, Viewport::full(camera));
        let pixel = |x: f64, y: f64| camera.project(&Point3::new(x, y, torso.z)).unwrap();
        let mut rows = 0;
        for (x, from, to) in [
            (torso.x, highest + 0.01, torso.y + 0.28),
            (torso.x + 0.09, torso.y + 0.25, lowest - 0.01),
        ] {
            let (top, bottom) = (pixel(x, from), pixel(x, to));
            for v in top.y.ceil() as i64..bottom.y.floor() as i64 {
                let i = buffer.index(top.x.round() as i64, v).unwrap();
                let id = buffer.object[i];
                let parts = [object::BODY, object::HEAD, object::LEG];
                assert!(parts.contains(&id), "a gap at row {v}, x {x}");
                rows += 1;
            }
        }
        assert!(rows > 200, "{rows} rows");
        let count = |id: u8| meshes.iter().filter(|(_, i)| *i == id).count();
        let counts = (count(object::BODY), count(object::HEAD), count(object::LEG));
        assert_eq!(counts, (2, 3, 6));
    }

    #[test]
    fn the_same_seed_replays_the_same_frame() {
        let model = HandModel::embedded().unwrap();
        let a = SimWorld::new(3, SimConfig::default()).frame(1.0, 30, &model);
        let b = SimWorld::new(3, SimConfig::default()).frame(1.0, 30, &model);
        assert_eq!(a.0.to_millimetres(), b.0.to_millimetres());
        assert_eq!(a.1, b.1);
    }
}
