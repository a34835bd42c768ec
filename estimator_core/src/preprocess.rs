//! The network inputs of both stages, built from a depth image — the one implementation that
//! the runtime pipeline and the training-data generator share.
//!
//! ```text
//!  localization: tracker guess (3D) ─project─► box (metric side at the guess depth, or fixed px)
//!                ─crop─► window around the guess depth ─mirror (right)─► 64×64
//!  pose:         centre pixel ─hand depth (low quantile around it)─► 0.24 m box
//!                ─crop─► thesis window (0.27 m, 0.1–0.4 m, else 1.0)
//!                [─turn the box so the hand's principal axis is vertical, cut again]
//!                ─mirror (right)─► 64×64
//! ```
//!
//! The turn ([`PoseAlign::PrincipalAxis`]) is the in-plane analogue of Hand PointNet's
//! oriented bounding box (Ge et al., CVPR 2018): the pose network no longer has to learn every
//! rotation about the optical axis, only the two directions of the axis.

use nalgebra::{Point2, Point3, Rotation3};
use serde::{Deserialize, Serialize};

use crate::crop::{crop_into, mirror_crop, CropBox, Smoothing, CROP_LEN, CROP_SIZE};
use crate::geometry::{camera_from_ray, mirror_rotation};
use crate::{DepthView, DepthWindow, Error, PinholeCamera, Result, Side};

/// The two stages: localization (the hand centre) and pose (the orientation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    Localization,
    Pose,
}

/// How the localization stage sizes its box around the tracker's guess.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocalizationBox {
    /// A box of this physical side at the guess depth (docs/method.md, the localization stage).
    Metric { side_m: f64 },
    /// The thesis's constant pixel box.
    Fixed { side_px: f64 },
}

/// How the pose stage turns its box about the crop centre before cutting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseAlign {
    /// Upright boxes; the network learnt every in-plane rotation.
    #[default]
    None,
    /// The box turned so that the principal axis of the hand's cells (the window's foreground
    /// in the upright crop) is vertical, its turn in (−90°, 90°]; the network learnt that turn
    /// and the same turn plus 180°.
    PrincipalAxis,
}

/// Parameters of both stages' inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Preprocess {
    pub localization_box: LocalizationBox,
    /// Localization depth window around the guess depth: ±0.45 m kept, the rest background.
    pub localization_window: DepthWindow,
    /// Side of the pose stage's box (thesis: 0.24 m).
    pub pose_side_m: f64,
    pub pose_window: DepthWindow,
    /// Radius of the window the hand depth is read from (m), and its quantile.
    pub hand_depth_radius_m: f64,
    pub hand_depth_quantile: f64,
    /// A hand depth read at the centre farther than this from the approximate depth (the
    /// tracker's) is not the hand's — an occluder in front of it, the background behind it —,
    /// and the hand's is looked for among the depths within this of the approximate one, in a
    /// disc of a quarter of the pose box (m; 0: the reading at the centre is always kept).
    pub hand_depth_gate_m: f64,
    /// The pose box's in-plane turn (networks saved before it existed: upright boxes).
    pub pose_align: PoseAlign,
    /// The pose crop smoothed before its window ([`Smoothing`]; none unless a network was
    /// trained with it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose_smoothing: Option<Smoothing>,
}

impl Default for Preprocess {
    fn default() -> Self {
        Self {
            // 0.5 m is the thesis's 200 px box at 1.43 m, the middle of its 0.8–3.5 m range
            localization_box: LocalizationBox::Metric { side_m: 0.5 },
            localization_window: DepthWindow {
                center_m: 0.5,
                near_m: 0.05,
                far_m: 0.95,
                background: 1.0,
            },
            pose_side_m: 0.24,
            pose_window: DepthWindow::THESIS_POSE,
            // wide and low: a centre estimate a few px off the hand still reads the hand's depth
            hand_depth_radius_m: 0.02,
            hand_depth_quantile: 0.25,
            // the generator's own test of a depth "off the hand", ~3σ of the tracker's depth
            hand_depth_gate_m: 0.1,
            pose_align: PoseAlign::None,
            pose_smoothing: None,
        }
    }
}

/// One stage's 64×64 input with the box it was cut from.
#[derive(Debug, Clone)]
pub struct StageInput {
    pub pixels: Vec<f32>,
    pub crop_box: CropBox,
    /// The depth the window is relative to (m).
    pub reference_depth_m: f64,
    pub side: Side,
}

impl StageInput {
    /// Network-output crop coordinates → image pixel (undoing the mirror of right hands).
    pub fn crop_to_image(&self, crop_xy: &Point2<f64>) -> Point2<f64> {
        let unmirrored = match self.side {
            Side::Left => *crop_xy,
            Side::Right => crate::crop::mirror_crop_point(crop_xy),
        };
        self.crop_box.to_image(&unmirrored)
    }

    /// Image pixel → crop coordinates as the network sees them (mirrored for right hands).
    pub fn image_to_crop(&self, pixel: &Point2<f64>) -> Point2<f64> {
        let p = self.crop_box.to_crop(pixel);
        match self.side {
            Side::Left => p,
            Side::Right => crate::crop::mirror_crop_point(&p),
        }
    }
}

impl StageInput {
    /// A camera-frame hand rotation as the pose network sees it: relative to the ray through the
    /// crop centre (when `ray_relative`), then to the crop's in-plane rotation, then mirrored
    /// for right hands (`S·R·S`).
    pub fn rotation_to_network(
        &self,
        camera: &PinholeCamera,
        camera_from_hand: &Rotation3<f64>,
        ray_relative: bool,
    ) -> Rotation3<f64> {
        let ray = self.ray_rotation(camera, ray_relative);
        let in_crop = self.crop_box.camera_from_crop().inverse() * ray.inverse() * camera_from_hand;
        match self.side {
            Side::Left => in_crop,
            Side::Right => mirror_rotation(&in_crop),
        }
    }

    /// The inverse of [`Self::rotation_to_network`]: a network rotation back to the camera frame.
    pub fn rotation_from_network(
        &self,
        camera: &PinholeCamera,
        network: &Rotation3<f64>,
        ray_relative: bool,
    ) -> Rotation3<f64> {
        let in_crop = match self.side {
            Side::Left => *network,
            Side::Right => mirror_rotation(network),
        };
        self.ray_rotation(camera, ray_relative) * self.crop_box.camera_from_crop() * in_crop
    }

    fn ray_rotation(&self, camera: &PinholeCamera, ray_relative: bool) -> Rotation3<f64> {
        if ray_relative {
            camera_from_ray(camera, &self.crop_box.center_px)
        } else {
            Rotation3::identity()
        }
    }

    /// A camera-frame keypoint as the keypoint network's label (thesis eq. 4.3): crop
    /// coordinates x, y (mirrored for right hands) and the depth in the input's window units.
    pub fn keypoint_to_network(
        &self,
        camera: &PinholeCamera,
        window: &DepthWindow,
        p_in_camera: &Point3<f64>,
    ) -> Result<[f64; 3]> {
        let c = self.image_to_crop(&camera.project(p_in_camera)?);
        Ok([
            c.x,
            c.y,
            p_in_camera.z - self.reference_depth_m + f64::from(window.center_m),
        ])
    }

    /// The inverse of [`Self::keypoint_to_network`].
    pub fn keypoint_from_network(
        &self,
        camera: &PinholeCamera,
        window: &DepthWindow,
        k: &[f64; 3],
    ) -> Point3<f64> {
        let pixel = self.crop_to_image(&Point2::new(k[0], k[1]));
        camera.unproject(
            &pixel,
            k[2] - f64::from(window.center_m) + self.reference_depth_m,
        )
    }
}

impl Preprocess {
    /// The localization box around a guess at `guess_px` with depth `guess_depth_m`.
    pub fn localization_box(
        &self,
        camera: &PinholeCamera,
        guess_px: Point2<f64>,
        guess_depth_m: f64,
    ) -> Result<CropBox> {
        match self.localization_box {
            LocalizationBox::Metric { side_m } => {
                CropBox::metric(camera, guess_px, side_m, guess_depth_m)
            }
            LocalizationBox::Fixed { side_px } => CropBox::fixed(guess_px, side_px),
        }
    }

    /// The box the localization stage searches for a tracker guess in the camera frame.
    ///
    /// A hand at the image's border may have its guess beyond it (a tracker's position is a few
    /// centimetres off, tens of pixels at arm's length). Such a guess still starts the
    /// search as long as the box around it reaches into the image: the box is moved to the
    /// nearest pixel of the image, where it still holds the visible hand. A guess farther out
    /// is an error.
    pub fn localization_start(
        &self,
        camera: &PinholeCamera,
        guess_in_camera: &Point3<f64>,
    ) -> Result<CropBox> {
        let guess_px = camera.project(guess_in_camera)?;
        let crop_box = self.localization_box(camera, guess_px, guess_in_camera.z)?;
        if camera.contains(&guess_px) {
            return Ok(crop_box);
        }
        let inside = camera.nearest_inside(&guess_px);
        let beyond = (guess_px - inside).abs();
        if beyond.x > crop_box.size_px.x / 2.0 || beyond.y > crop_box.size_px.y / 2.0 {
            return Err(Error::CropOutsideImage {
                u: guess_px.x,
                v: guess_px.y,
                width: camera.width,
                height: camera.height,
            });
        }
        self.localization_box(camera, inside, guess_in_camera.z)
    }

    /// The localization stage's input for a tracker guess in the camera frame, in the box of
    /// [`Self::localization_start`].
    pub fn localization_input(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guess_in_camera: &Point3<f64>,
        side: Side,
    ) -> Result<StageInput> {
        let crop_box = self.localization_start(camera, guess_in_camera)?;
        Ok(self.cut(
            depth,
            crop_box,
            guess_in_camera.z,
            Stage::Localization,
            side,
        ))
    }

    /// Depth of the hand at `pixel`: a low quantile of the valid depths within
    /// `hand_depth_radius_m` of it (the foreground hand, not the background beside it).
    pub fn hand_depth_m(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        pixel: &Point2<f64>,
        approx_depth_m: f64,
    ) -> Result<f64> {
        let radius_px = |m: f64| {
            (camera.focal_px() * m / approx_depth_m.max(0.1))
                .round()
                .max(1.0) as i64
        };
        let (x, y) = (pixel.x.round() as i64, pixel.y.round() as i64);
        let q = self.hand_depth_quantile;
        let read = depth.quantile_depth_m(x, y, radius_px(self.hand_depth_radius_m), 3, q);
        let gate = self.hand_depth_gate_m;
        if gate > 0.0 && read.map_or(true, |d| (f64::from(d) - approx_depth_m).abs() > gate) {
            let band = (approx_depth_m - gate) as f32..=(approx_depth_m + gate) as f32;
            let near = radius_px(self.pose_side_m / 4.0);
            if let Some(d) = depth.quantile_depth_within_m(x, y, near, 3, q, band) {
                return Ok(f64::from(d));
            }
        }
        read.map(f64::from)
            .ok_or(Error::BadDepth { depth_m: f64::NAN })
    }

    /// The pose stage's input around the hand centre `center_px` at hand depth `hand_depth_m`.
    pub fn pose_input(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        center_px: Point2<f64>,
        hand_depth_m: f64,
        side: Side,
    ) -> Result<StageInput> {
        let crop_box = CropBox::metric(camera, center_px, self.pose_side_m, hand_depth_m)?;
        let crop_box = self.pose_aligned(depth, crop_box, hand_depth_m);
        Ok(self.cut(depth, crop_box, hand_depth_m, Stage::Pose, side))
    }

    /// `crop_box` turned as [`Self::pose_align`] asks (unchanged for [`PoseAlign::None`]):
    /// the principal axis of the window's foreground in the upright crop made vertical.
    /// Independent of the side: the axis of a mirrored crop is the mirrored axis.
    pub fn pose_aligned(
        &self,
        depth: &DepthView<'_>,
        crop_box: CropBox,
        reference_depth_m: f64,
    ) -> CropBox {
        match self.pose_align {
            PoseAlign::None => crop_box,
            PoseAlign::PrincipalAxis => {
                let upright = self.cut(depth, crop_box, reference_depth_m, Stage::Pose, Side::Left);
                let turn = principal_axis_turn(&upright.pixels, self.pose_window.background);
                crop_box.rotated(turn)
            }
        }
    }

    /// `stage`'s depth window.
    pub fn window(&self, stage: Stage) -> &DepthWindow {
        match stage {
            Stage::Localization => &self.localization_window,
            Stage::Pose => &self.pose_window,
        }
    }

    /// Crop, smooth (the pose stage, where [`Self::pose_smoothing`] asks), window and mirror:
    /// the common tail of both stages (also used with augmented boxes).
    pub fn cut(
        &self,
        depth: &DepthView<'_>,
        crop_box: CropBox,
        reference_depth_m: f64,
        stage: Stage,
        side: Side,
    ) -> StageInput {
        let mut pixels = vec![0.0; CROP_LEN];
        crop_into(depth, &crop_box, &mut pixels);
        if let (Stage::Pose, Some(smoothing)) = (stage, &self.pose_smoothing) {
            smoothing.apply(&mut pixels, &crop_box);
        }
        self.window(stage)
            .apply(&mut pixels, reference_depth_m as f32);
        if side == Side::Right {
            mirror_crop(&mut pixels);
        }
        StageInput {
            pixels,
            crop_box,
            reference_depth_m,
            side,
        }
    }
}

/// The in-plane turn (radians, in (−π/2, π/2]) of a box that makes the principal axis of a
/// crop's foreground vertical: the axis at angle φ in the crop (x right, y down) is vertical
/// in the box turned by φ − 90° (or φ + 90°). The foreground is the cells whose value is not
/// `background` within the crop's inscribed circle, which a turn of the box does not change:
/// a hand turned in the image turns the box with it. 0 for fewer than 3 foreground cells.
#[allow(clippy::float_cmp)] // the window writes `background` itself
pub fn principal_axis_turn(pixels: &[f32], background: f32) -> f64 {
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
    let half = CROP_SIZE as f64 / 2.0;
    for (i, &z) in pixels.iter().enumerate() {
        if z == background || z.is_nan() {
            continue;
        }
        // cell centres relative to the crop centre
        let (x, y) = (
            (i % CROP_SIZE) as f64 + 0.5 - half,
            (i / CROP_SIZE) as f64 + 0.5 - half,
        );
        if x * x + y * y > half * half {
            continue;
        }
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    if n < 3.0 {
        return 0.0;
    }
    let (mx, my) = (sx / n, sy / n);
    let (cxx, cyy, cxy) = (sxx / n - mx * mx, syy / n - my * my, sxy / n - mx * my);
    let phi = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let turn = phi - std::f64::consts::FRAC_PI_2;
    if turn <= -std::f64::consts::FRAC_PI_2 {
        turn + std::f64::consts::PI
    } else {
        turn
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DepthData, DepthImage};
    use approx::assert_relative_eq;
    use nalgebra::Rotation2;

    fn wall(depth_m: f32) -> DepthImage {
        DepthImage::new(640, 480, DepthData::Metres(vec![depth_m; 640 * 480])).unwrap()
    }

    #[test]
    fn crop_coordinates_of_right_hands_are_mirrored_and_map_back() {
        let cam = PinholeCamera::xtion_vga();
        let img = wall(2.0);
        let pre = Preprocess::default();
        for side in [Side::Left, Side::Right] {
            let input = pre
                .pose_input(&img.view(), &cam, Point2::new(300.0, 200.0), 2.0, side)
                .unwrap();
            let p = Point2::new(310.0, 195.0);
            let c = input.image_to_crop(&p);
            assert_eq!(
                c.x > 0.0,
                side == Side::Left,
                "{side}: right of centre stays right only for left hands"
            );
            assert_relative_eq!(input.crop_to_image(&c), p, epsilon = 1e-9);
        }
    }

    #[test]
    fn network_rotations_and_keypoints_round_trip_for_every_variant() {
        let cam = PinholeCamera::xtion_vga();
        let img = wall(2.0);
        let pre = Preprocess::default();
        let r = Rotation3::from_euler_angles(0.4, -1.1, 2.0);
        let p = Point3::new(0.55, -0.3, 1.93);
        for side in [Side::Left, Side::Right] {
            for ray_relative in [false, true] {
                let mut input = pre
                    .pose_input(&img.view(), &cam, Point2::new(600.0, 40.0), 2.0, side)
                    .unwrap();
                input.crop_box = input.crop_box.rotated(0.7);
                let net = input.rotation_to_network(&cam, &r, ray_relative);
                assert_relative_eq!(
                    input.rotation_from_network(&cam, &net, ray_relative),
                    r,
                    epsilon = 1e-12
                );
                let k = input
                    .keypoint_to_network(&cam, &pre.pose_window, &p)
                    .unwrap();
                assert_relative_eq!(
                    input.keypoint_from_network(&cam, &pre.pose_window, &k),
                    p,
                    epsilon = 1e-9
                );
            }
        }
    }

    #[test]
    fn a_right_hand_and_its_mirror_image_give_the_same_network_rotation() {
        // A right hand at pixel u and the mirror image of the scene (a left hand at W−1−u with
        // the mirrored rotation) must look identical to the network, labels included.
        let cam = PinholeCamera::xtion_vga();
        let img = wall(2.0);
        let pre = Preprocess::default();
        let r_right = Rotation3::from_euler_angles(0.3, 0.9, -0.5);
        let (u, v) = (500.0, 120.0);
        let right = pre
            .pose_input(&img.view(), &cam, Point2::new(u, v), 2.0, Side::Right)
            .unwrap();
        let left = pre
            .pose_input(
                &img.view(),
                &cam,
                Point2::new(2.0 * cam.cx - u, v),
                2.0,
                Side::Left,
            )
            .unwrap();
        let r_left = mirror_rotation(&r_right);
        for ray_relative in [false, true] {
            assert_relative_eq!(
                right.rotation_to_network(&cam, &r_right, ray_relative),
                left.rotation_to_network(&cam, &r_left, ray_relative),
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn a_guess_behind_the_camera_or_off_the_image_is_an_error() {
        let cam = PinholeCamera::xtion_vga();
        let img = wall(2.0);
        let pre = Preprocess::default();
        assert!(matches!(
            pre.localization_input(&img.view(), &cam, &Point3::new(0.0, 0.0, -1.0), Side::Left),
            Err(Error::BehindCamera { .. })
        ));
        assert!(matches!(
            pre.localization_input(&img.view(), &cam, &Point3::new(5.0, 0.0, 1.0), Side::Left),
            Err(Error::CropOutsideImage { .. })
        ));
    }

    #[test]
    fn a_guess_just_beyond_the_border_starts_the_search_at_the_border() {
        let cam = PinholeCamera::xtion_vga();
        let img = wall(2.0);
        let pre = Preprocess::default();
        let at = |u: f64, v: f64| {
            let p = cam.unproject(&Point2::new(u, v), 0.6);
            pre.localization_input(&img.view(), &cam, &p, Side::Left)
        };
        // 40 px beyond the right border and above the top: the box at the nearest image pixel
        let input = at(679.0, -40.0).unwrap();
        let c = input.crop_box.center_px;
        assert!((c - Point2::new(639.0, 0.0)).norm() < 1e-6, "{c:?}");
        let inside = at(639.0, 0.0).unwrap();
        assert_eq!(input.pixels, inside.pixels);
        // beyond half the box (0.5 m at 0.6 m: about 480 px wide): no search
        let half = input.crop_box.size_px.x / 2.0;
        assert!(at(639.0 + half + 1.0, 240.0).is_err());
        assert!(at(639.0 + half - 1.0, 240.0).is_ok());
    }

    #[test]
    fn hand_depth_prefers_the_foreground_and_fails_on_holes() {
        let cam = PinholeCamera::xtion_vga();
        let mut m = vec![3.0f32; 640 * 480];
        for y in 220..260 {
            for x in 298..308 {
                m[y * 640 + x] = 1.0; // a hand part, much narrower than the 2 cm depth window
            }
        }
        let img = DepthImage::new(640, 480, DepthData::Metres(m)).unwrap();
        let pre = Preprocess::default();
        let d = pre
            .hand_depth_m(&img.view(), &cam, &Point2::new(303.0, 240.0), 1.0)
            .unwrap();
        assert_relative_eq!(d, 1.0);
        let holes = wall(f32::NAN);
        assert!(pre
            .hand_depth_m(&holes.view(), &cam, &Point2::new(303.0, 240.0), 1.0)
            .is_err());
    }

    #[test]
    fn hand_depth_looks_past_an_occluder_or_the_background_to_the_trackers_depth() {
        let cam = PinholeCamera::xtion_vga();
        // a hand at 1.5 m (a 40 px square) before a wall at 3 m, and at the centre a 14 px
        // occluder at 1.1 m
        let mut m = vec![3.0f32; 640 * 480];
        for y in 220..260 {
            for x in 300..340 {
                m[y * 640 + x] = 1.5;
            }
        }
        for y in 233..247 {
            for x in 313..327 {
                m[y * 640 + x] = 1.1;
            }
        }
        let img = DepthImage::new(640, 480, DepthData::Metres(m)).unwrap();
        let gated = Preprocess::default();
        let plain = Preprocess {
            hand_depth_gate_m: 0.0,
            ..gated
        };
        let at = |pre: &Preprocess, x: f64, approx: f64| {
            pre.hand_depth_m(&img.view(), &cam, &Point2::new(x, 240.0), approx)
                .unwrap()
        };
        // the occluder at the centre; the tracker's depth 4 cm off the hand's
        assert_relative_eq!(at(&plain, 320.0, 1.54), 1.1, epsilon = 1e-6);
        assert_relative_eq!(at(&gated, 320.0, 1.54), 1.5, epsilon = 1e-6);
        // a centre 10 px beside the hand, on the wall
        assert_relative_eq!(at(&plain, 290.0, 1.46), 3.0, epsilon = 1e-6);
        assert_relative_eq!(at(&gated, 290.0, 1.46), 1.5, epsilon = 1e-6);
        // a reading within the gate is kept
        assert_relative_eq!(at(&gated, 336.0, 1.58), 1.5, epsilon = 1e-6);
        // nothing near the tracker's depth in the disc: the reading at the centre stays
        assert_relative_eq!(at(&gated, 320.0, 2.2), 1.1, epsilon = 1e-6);
    }

    /// A bar at 2 m in front of a wall at 3 m, its long axis at `phi` in the image (y down).
    fn bar(phi: f64) -> DepthImage {
        let mut m = vec![3.0f32; 640 * 480];
        let (c, s) = (phi.cos(), phi.sin());
        for y in 0..480 {
            for x in 0..640 {
                let (dx, dy) = (x as f64 - 320.0, y as f64 - 240.0);
                let (along, across) = (c * dx + s * dy, -s * dx + c * dy);
                if along.abs() < 40.0 && across.abs() < 10.0 {
                    m[y * 640 + x] = 2.0;
                }
            }
        }
        DepthImage::new(640, 480, DepthData::Metres(m)).unwrap()
    }

    #[test]
    fn aligned_pose_boxes_turn_the_principal_axis_upright_for_either_side() {
        let cam = PinholeCamera::xtion_vga();
        let pre = Preprocess {
            pose_align: PoseAlign::PrincipalAxis,
            ..Preprocess::default()
        };
        for phi in [0.0, 0.3, 1.2, -0.7, 2.5, std::f64::consts::FRAC_PI_2] {
            let img = bar(phi);
            for side in [Side::Left, Side::Right] {
                let input = pre
                    .pose_input(&img.view(), &cam, Point2::new(320.0, 240.0), 2.0, side)
                    .unwrap();
                let turn = input.crop_box.angle_rad;
                assert!(
                    turn > -std::f64::consts::FRAC_PI_2 - 1e-9
                        && turn <= std::f64::consts::FRAC_PI_2 + 1e-9
                );
                // the box's axes: the bar lies along its y axis, up to the sign
                let along = Rotation2::new(turn) * nalgebra::Vector2::y();
                let cos = along.dot(&nalgebra::Vector2::new(phi.cos(), phi.sin()));
                assert!(cos.abs() > 0.999, "phi {phi} {side}: turn {turn}");
                // and the turned crop's own axis is vertical: no further turn
                let again = principal_axis_turn(&input.pixels, pre.pose_window.background);
                assert!(again.abs() < 0.05, "phi {phi} {side}: {again}");
            }
        }
        // without foreground: upright
        assert!(principal_axis_turn(&[1.0; CROP_LEN], 1.0).abs() < 1e-12);
        let upright = Preprocess::default()
            .pose_input(
                &bar(0.3).view(),
                &cam,
                Point2::new(320.0, 240.0),
                2.0,
                Side::Left,
            )
            .unwrap();
        assert!(upright.crop_box.angle_rad.abs() < 1e-12);
    }
}
