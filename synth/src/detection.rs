//! Whole frames for the hand detector: people anywhere from 0.3 to 4.5 m (each sensor within its
//! range), single hands in the scenes the pose networks learn from (close views with the forearm
//! entering from the border, held objects, tables, occluders), and rooms with no hand at all;
//! each seen by a camera drawn from the sensor profiles.
//!
//! ```text
//!  seed ─► 55 % people: 1–4, hands anywhere a person puts them, furniture (SimWorld, varied)
//!          37 % one hand: Scene::sample of the sensor mixture (its whole frame)
//!           8 % an empty room: wall, floor, furniture and head-sized balls
//!  every hand: side, centre, the pixels it shows (measured by the sensor, not hidden)
//! ```

use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::hand_model::HandModel;
use super::people::{SimConfig, SimWorld, HAND_IDS};
use super::raster::{DepthBuffer, Viewport};
use super::scene::{object, render_meshes, Scene, SceneConfig};
use super::sensors::SensorProfile;
use super::shapes;
use estimator_core::geometry::Side;
use estimator_core::{DepthImage, PinholeCamera};

/// One hand of a detection frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTruth {
    pub side: Side,
    /// Midpoint of the middle- and ring-finger roots, camera frame (m).
    pub center: Point3<f64>,
    /// Where the centre projects (may be off the image).
    pub pixel: Option<Point2<f64>>,
    /// Pixels of the hand that the sensor measured (not hidden, not dropped).
    pub visible_px: usize,
    /// The person it belongs to (0 for a lone hand).
    pub person: u8,
    /// Hand frame (hand → camera).
    pub camera_from_hand: Rotation3<f64>,
    /// Where a skeleton tracker would put it.
    pub tracker_guess: Point3<f64>,
}

/// What made the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameKind {
    People(usize),
    OneHand,
    Empty,
}

/// Consecutive frames of one world of people ([`DetectionFrame::people_clip`]).
#[derive(Debug, Clone)]
pub struct PeopleClip {
    world: SimWorld,
    pub profile: SensorProfile,
    pub people: usize,
    start_s: f64,
    first_frame: u64,
    pub fps: f64,
}

impl PeopleClip {
    /// Frame `i`, `i / fps` s into the clip.
    pub fn frame(&self, i: u64, model: &HandModel) -> DetectionFrame {
        let t = self.start_s + i as f64 / self.fps;
        DetectionFrame::people_frame(
            &self.world,
            self.profile,
            self.people,
            t,
            self.first_frame + i,
            model,
        )
    }
}

/// A whole frame with every hand's truth.
#[derive(Debug, Clone)]
pub struct DetectionFrame {
    pub sensor: SensorProfile,
    pub camera: PinholeCamera,
    pub image: DepthImage,
    pub hands: Vec<HandTruth>,
    pub kind: FrameKind,
    /// What the camera sees at each pixel, row-major at the image's size: the exact z-buffer's
    /// object ids ([`object`]; in a frame of people, hand `k` of `hands` is
    /// [`HAND_IDS`]` + k`), [`super::raster::EMPTY`] where nothing is.
    pub objects: Vec<u8>,
}

/// `buffer`'s object ids at the size of its camera's image, [`super::raster::EMPTY`] outside
/// its viewport.
fn objects(buffer: &DepthBuffer) -> Vec<u8> {
    let (w, h) = (buffer.camera.width as usize, buffer.camera.height as usize);
    let mut out = vec![super::raster::EMPTY; w * h];
    let (vw, x0, y0) = (
        buffer.viewport.width(),
        buffer.viewport.x0 as usize,
        buffer.viewport.y0 as usize,
    );
    for (row, ids) in buffer.object.chunks_exact(vw.max(1)).enumerate() {
        let start = (y0 + row) * w + x0;
        out[start..start + vw].copy_from_slice(ids);
    }
    out
}

/// Pixels of object `id` that the sensor measured.
fn measured(buffer: &DepthBuffer, image: &DepthImage, id: u8) -> usize {
    let view = image.view();
    let w = buffer.viewport.width();
    buffer
        .object
        .iter()
        .enumerate()
        .filter(|(i, &o)| {
            o == id && {
                let x = (i % w) as i64 + i64::from(buffer.viewport.x0);
                let y = (i / w) as i64 + i64::from(buffer.viewport.y0);
                view.depth_m(x, y).is_some()
            }
        })
        .count()
}

impl DetectionFrame {
    /// The object seen at `pixel` ([`Self::objects`]; [`super::raster::EMPTY`] outside the
    /// image).
    pub fn object_at(&self, pixel: &Point2<f64>) -> u8 {
        let (w, h) = (self.camera.width as i64, self.camera.height as i64);
        let (x, y) = (pixel.x.floor(), pixel.y.floor());
        if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
            return super::raster::EMPTY;
        }
        let (x, y) = (x as i64, y as i64);
        if x >= w || y >= h {
            return super::raster::EMPTY;
        }
        self.objects[(y * w + x) as usize]
    }

    /// Frame `seed`, seen by a camera of one of `sensors` (all profiles where empty).
    /// Pure function of its arguments.
    pub fn sample(seed: u64, sensors: &[SensorProfile], model: &HandModel) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let profile = Self::pick(&mut rng, sensors);
        let draw: f64 = rng.gen();
        if draw < 0.37 {
            return Self::one_hand(rng.gen(), profile, model);
        }
        let drawn = profile.draw(&mut rng);
        let camera = drawn.camera;
        if draw < 0.45 {
            return Self::empty(&mut rng, profile, camera, drawn.noise);
        }
        let (world, people) = Self::people_world(&mut rng, profile, drawn);
        let t = rng.gen_range(0.0..120.0);
        Self::people_frame(&world, profile, people, t, rng.gen_range(0..1 << 20), model)
    }

    /// A stream of one world of people seen by a camera of one of `sensors` (all profiles
    /// where empty), as the node would get it ([`PeopleClip::frame`]). Pure function of its
    /// arguments.
    pub fn people_clip(seed: u64, sensors: &[SensorProfile], fps: f64) -> PeopleClip {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let profile = Self::pick(&mut rng, sensors);
        let drawn = profile.draw(&mut rng);
        let (world, people) = Self::people_world(&mut rng, profile, drawn);
        PeopleClip {
            world,
            profile,
            people,
            start_s: rng.gen_range(0.0..120.0),
            first_frame: rng.gen_range(0..1 << 20),
            fps,
        }
    }

    /// One of `sensors` (of every profile where empty).
    fn pick(rng: &mut ChaCha8Rng, sensors: &[SensorProfile]) -> SensorProfile {
        if sensors.is_empty() {
            SensorProfile::ALL[rng.gen_range(0..SensorProfile::ALL.len())]
        } else {
            sensors[rng.gen_range(0..sensors.len())]
        }
    }

    /// One to four people of `profile` within its hand range, each hand somewhere a person
    /// puts hands, furniture around (`SimWorld`, varied), and how many people.
    fn people_world(
        rng: &mut ChaCha8Rng,
        profile: SensorProfile,
        drawn: super::sensors::DrawnSensor,
    ) -> (SimWorld, usize) {
        let people = [1, 1, 1, 2, 2, 2, 3, 3, 4][rng.gen_range(0..9)];
        let (near, far) = profile.hand_range_m();
        // the body stands about 0.35 m behind the hands it holds out
        let c = rng.gen_range(near + 0.3..far + 0.2);
        let config = SimConfig {
            camera: drawn.camera,
            noise: drawn.noise,
            people,
            distance_m: ((c - 0.3).max(0.5), c + 0.3),
            varied: true,
            ..SimConfig::default()
        };
        (SimWorld::new(rng.gen(), config), people)
    }

    /// `world` at time `t` (its noise drawn by `frame`), with every hand's truth.
    fn people_frame(
        world: &SimWorld,
        profile: SensorProfile,
        people: usize,
        t: f64,
        frame: u64,
        model: &HandModel,
    ) -> Self {
        let camera = world.config.camera;
        let (image, buffer, hands) = world.frame_with_buffer(t, frame, model);
        let hands = hands
            .iter()
            .enumerate()
            .map(|(k, h)| HandTruth {
                side: h.label.side,
                center: h.label.center,
                pixel: camera.project(&h.label.center).ok(),
                visible_px: measured(&buffer, &image, HAND_IDS.saturating_add(k as u8)),
                person: h.user,
                camera_from_hand: h.label.camera_from_hand,
                tracker_guess: h.label.tracker_guess,
            })
            .collect();
        Self {
            sensor: profile,
            camera,
            image,
            hands,
            kind: FrameKind::People(people),
            objects: objects(&buffer),
        }
    }

    /// The whole frame of a pose-training scene of `profile`.
    fn one_hand(seed: u64, profile: SensorProfile, model: &HandModel) -> Self {
        let scene = Scene::sample(seed, &SceneConfig::sensor_mix(&[profile]), model);
        let (image, buffer) = scene.render_frame();
        let hand = HandTruth {
            side: scene.hand.side,
            center: scene.hand.center,
            pixel: scene.camera.project(&scene.hand.center).ok(),
            visible_px: measured(&buffer, &image, object::HAND),
            person: 0,
            camera_from_hand: scene.hand.camera_from_hand,
            tracker_guess: scene.hand.tracker_guess,
        };
        Self {
            sensor: profile,
            camera: scene.camera,
            image,
            hands: vec![hand],
            kind: FrameKind::OneHand,
            objects: objects(&buffer),
        }
    }

    /// A room with furniture and head-sized balls, and no hand.
    fn empty(
        rng: &mut ChaCha8Rng,
        profile: SensorProfile,
        camera: PinholeCamera,
        noise: super::SensorNoise,
    ) -> Self {
        let far = profile.hand_range_m().1;
        let mut meshes = vec![
            (
                shapes::plane(
                    Point3::new(0.0, 0.0, rng.gen_range(1.0..far + 1.5)),
                    -Vector3::z(),
                    12.0,
                ),
                object::ROOM,
            ),
            (
                shapes::plane(
                    Point3::new(0.0, rng.gen_range(0.6..1.4), 2.0),
                    -Vector3::y(),
                    12.0,
                ),
                object::ROOM,
            ),
        ];
        for _ in 0..rng.gen_range(1..7) {
            let z = rng.gen_range(0.4..far);
            let at = Point3::new(
                rng.gen_range(-0.6..0.6) * z,
                rng.gen_range(-0.4..0.5) * z,
                z,
            );
            let mesh = match rng.gen_range(0..3) {
                0 => shapes::cuboid(
                    at,
                    Vector3::new(
                        rng.gen_range(0.03..0.5),
                        rng.gen_range(0.03..0.5),
                        rng.gen_range(0.03..0.4),
                    ),
                    &super::scene::uniform_rotation(rng),
                ),
                1 => shapes::sphere(at, rng.gen_range(0.04..0.15)),
                _ => {
                    let r = rng.gen_range(0.02..0.06);
                    shapes::limb(
                        at,
                        at + Rotation3::from_axis_angle(
                            &Vector3::z_axis(),
                            rng.gen_range(-3.0..3.0),
                        ) * Vector3::new(0.0, rng.gen_range(0.2..0.8), 0.0),
                        -Vector3::z(),
                        (r, r),
                        (r, r),
                    )
                }
            };
            meshes.push((mesh, object::OCCLUDER));
        }
        let (image, buffer) =
            render_meshes(&camera, &noise, &meshes, rng.gen(), Viewport::full(camera));
        Self {
            sensor: profile,
            camera,
            image,
            hands: Vec::new(),
            kind: FrameKind::Empty,
            objects: objects(&buffer),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_pure_functions_of_their_seed_and_hands_show_where_they_project() {
        let model = HandModel::embedded().unwrap();
        let mut kinds = std::collections::HashSet::new();
        let mut shown = 0;
        for seed in 0..24u64 {
            let a = DetectionFrame::sample(crate::item_seed(9, seed), &[], &model);
            if seed < 3 {
                let b = DetectionFrame::sample(crate::item_seed(9, seed), &[], &model);
                assert_eq!(a.image.to_millimetres(), b.image.to_millimetres());
                assert_eq!(a.hands, b.hands);
            }
            kinds.insert(std::mem::discriminant(&a.kind));
            assert_eq!(
                (a.image.view().width(), a.image.view().height()),
                (a.camera.width, a.camera.height)
            );
            let (w, h) = (a.camera.width as usize, a.camera.height as usize);
            assert_eq!(a.objects.len(), w * h);
            for (k, hand) in a.hands.iter().enumerate() {
                // the pixels the z-buffer names this hand's are at least those it shows
                let id = match a.kind {
                    FrameKind::People(_) => HAND_IDS + k as u8,
                    _ => object::HAND,
                };
                let named = a.objects.iter().filter(|&&o| o == id).count();
                assert!(named >= hand.visible_px, "{named} {}", hand.visible_px);
            }
            let centre = Point2::new(w as f64 / 2.0, h as f64 / 2.0);
            assert_eq!(a.object_at(&centre), a.objects[h / 2 * w + w / 2]);
            assert_eq!(a.object_at(&Point2::new(-1.0, 0.0)), crate::raster::EMPTY);
            assert_eq!(
                a.object_at(&Point2::new(f64::NAN, 0.0)),
                crate::raster::EMPTY
            );
            for h in &a.hands {
                if h.visible_px >= 30 {
                    shown += 1;
                    let p = h.pixel.expect("a hand in view projects");
                    // the measured hand lies around its centre's pixel
                    assert!(a.camera.contains(&p) || h.visible_px < 2000, "{h:?}");
                }
            }
            if a.kind == FrameKind::Empty {
                assert!(a.hands.is_empty());
            }
        }
        assert!(kinds.len() >= 2, "{kinds:?}");
        assert!(shown >= 10, "{shown} hands shown in 24 frames");
    }

    #[test]
    fn a_clip_is_one_world_moving_a_little_from_frame_to_frame() {
        let model = HandModel::embedded().unwrap();
        let clip = DetectionFrame::people_clip(crate::item_seed(11, 0), &[], 30.0);
        let frames: Vec<DetectionFrame> = (0..3).map(|i| clip.frame(i, &model)).collect();
        let again =
            DetectionFrame::people_clip(crate::item_seed(11, 0), &[], 30.0).frame(1, &model);
        assert_eq!(again.hands, frames[1].hands);
        assert_eq!(
            again.image.to_millimetres(),
            frames[1].image.to_millimetres()
        );
        for w in frames.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            assert_eq!(a.camera, b.camera);
            assert_eq!(a.kind, FrameKind::People(clip.people));
            assert_eq!(a.hands.len(), b.hands.len());
            // the same hands, a thirtieth of a second on: moved, by less than 10 cm
            let moved: Vec<f64> = a
                .hands
                .iter()
                .zip(&b.hands)
                .map(|(p, q)| (p.center - q.center).norm())
                .collect();
            assert!(moved.iter().all(|&m| m < 0.1), "{moved:?}");
            // the sensor's noise is drawn anew each frame
            assert_ne!(a.image.to_millimetres(), b.image.to_millimetres());
        }
        // another seed, another world
        let other =
            DetectionFrame::people_clip(crate::item_seed(11, 1), &[], 30.0).frame(0, &model);
        assert_ne!(other.hands, frames[0].hands);
    }
}
