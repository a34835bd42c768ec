//! Crops around a pixel, resampled to the 64×64 network input.
//!
//! A [`CropBox`] is a (possibly rotated) rectangle in the image: its centre, its size in pixels
//! along its own axes, and its in-plane angle. Two ways to size it:
//! - **fixed**: a constant pixel size (the thesis's 200×200 px localization box);
//! - **metric**: a constant physical size at a depth, `size_px = f·side_m/z`, so a hand covers
//!   the same part of the crop at 1 m and at 3 m (the pose stage's 0.24 m box).
//!
//! Crop coordinates are normalised to `[−1, 1]²` with the centre at `(0, 0)`, x right, y down —
//! so mirroring a crop maps `x → −x`, exactly like the camera-frame mirror `S`.
//!
//! # Resampling filter
//! Each output cell takes the **median of the valid depths of a 3×3 grid of nearest-pixel
//! samples** spread over the cell, and is invalid (`NaN`) when fewer than half of the samples
//! are valid. The grid is odd so that the median of a cell on a silhouette is never a tie
//! between the two surfaces (an even grid would always pick the farther one and erode the hand
//! by half a cell on every side). Reasons for a median:
//! - an averaging filter (bilinear, area) mixes hand and background depths at the silhouette
//!   into values that belong to no surface; after the pose stage's depth window those become
//!   in-window "flying pixels" or pull hand pixels to the 1.0 background, by amounts that depend
//!   on the box-to-crop scale — i.e. on the hand's distance. The median picks one real depth.
//! - the median also suppresses the sensor's isolated holes and speckle, like a 3×3 median
//!   before downsampling would, at no extra cost;
//! - when a cell is at most one image pixel (a box under 64 px: a far hand) the grid is one
//!   sample, i.e. nearest neighbour.
//!
//! Samples outside the image are invalid, so a box at the image border is filled with invalid
//! pixels there, never clamped or wrapped.

use nalgebra::{Point2, Rotation2, Rotation3, Vector2, Vector3};

use crate::{DepthView, Error, PinholeCamera, Result};

mod filter;
mod smooth;

use filter::{crop_into_portable, samples_fit_i32};
pub use smooth::{smooth_into, Smoothing, MAX_RADIUS_CELLS};

/// Side of the network input in pixels.
pub const CROP_SIZE: usize = 64;
/// Number of values of one crop.
pub const CROP_LEN: usize = CROP_SIZE * CROP_SIZE;
/// Samples per axis of one output cell when the cell spans more than one image pixel.
pub const SAMPLES_PER_AXIS: usize = 3;

/// A rectangle in the image to be cut out and resampled to 64×64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropBox {
    /// Centre in image pixels (pixel centres at integer coordinates).
    pub center_px: Point2<f64>,
    /// Size along the box's own x and y axes, in image pixels.
    pub size_px: Vector2<f64>,
    /// In-plane rotation of the box's axes relative to the image's, radians (x towards y).
    pub angle_rad: f64,
}

fn checked_size(size_px: f64) -> Result<f64> {
    if size_px.is_finite() && size_px > 0.0 {
        Ok(size_px)
    } else {
        Err(Error::BadCropSize { size_px })
    }
}

impl CropBox {
    /// A square box of a fixed pixel size.
    pub fn fixed(center_px: Point2<f64>, side_px: f64) -> Result<Self> {
        let side = checked_size(side_px)?;
        Ok(Self {
            center_px,
            size_px: Vector2::new(side, side),
            angle_rad: 0.0,
        })
    }

    /// A box of `side_m` × `side_m` at depth `depth_m`: `fx·side/z` × `fy·side/z` pixels.
    pub fn metric(
        camera: &PinholeCamera,
        center_px: Point2<f64>,
        side_m: f64,
        depth_m: f64,
    ) -> Result<Self> {
        if !depth_m.is_finite() || depth_m <= crate::MIN_DEPTH_M {
            return Err(Error::BadDepth { depth_m });
        }
        let size_px = Vector2::new(
            checked_size(camera.fx * side_m / depth_m)?,
            checked_size(camera.fy * side_m / depth_m)?,
        );
        Ok(Self {
            center_px,
            size_px,
            angle_rad: 0.0,
        })
    }

    /// The same box rotated in-plane by `angle_rad` more (an augmentation).
    pub fn rotated(self, angle_rad: f64) -> Self {
        Self {
            angle_rad: self.angle_rad + angle_rad,
            ..self
        }
    }

    /// The same box moved by `offset_px` image pixels.
    pub fn translated(self, offset_px: Vector2<f64>) -> Self {
        Self {
            center_px: self.center_px + offset_px,
            ..self
        }
    }

    /// Image pixel → crop coordinates in `[−1, 1]²` (outside the box: beyond that range).
    pub fn to_crop(&self, pixel: &Point2<f64>) -> Point2<f64> {
        let d = Rotation2::new(-self.angle_rad) * (pixel - self.center_px);
        Point2::new(2.0 * d.x / self.size_px.x, 2.0 * d.y / self.size_px.y)
    }

    /// Crop coordinates → image pixel.
    pub fn to_image(&self, crop_xy: &Point2<f64>) -> Point2<f64> {
        let d = Vector2::new(crop_xy.x * self.size_px.x, crop_xy.y * self.size_px.y) * 0.5;
        self.center_px + Rotation2::new(self.angle_rad) * d
    }

    /// The crop's axes in the camera frame (`camera_from_crop`): a rotation about the optical
    /// axis by the box angle. A hand rotation seen in the crop is `crop_from_camera · R`.
    pub fn camera_from_crop(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.angle_rad)
    }

    /// Crop coordinates of the centre of output pixel `(col, row)`.
    pub(super) fn cell_center(col: usize, row: usize) -> Point2<f64> {
        let to = |i: usize| (i as f64 + 0.5) * 2.0 / CROP_SIZE as f64 - 1.0;
        Point2::new(to(col), to(row))
    }
}

/// Cuts `crop_box` out of `depth` into `out` (64×64 row-major metres, `NaN` invalid).
/// See the module docs for the filter. `out` must hold [`CROP_LEN`] values.
///
/// On a CPU with AVX2 the same code runs compiled for it (vectors twice as wide, and the
/// unsigned 16-bit min / max of the sorting network, which the x86-64 baseline emulates), with
/// the same results bit for bit: no arithmetic is fused or reordered.
pub fn crop_into(depth: &DepthView<'_>, crop_box: &CropBox, out: &mut [f32]) {
    let narrow = samples_fit_i32(crop_box);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        #[allow(unsafe_code)]
        unsafe {
            crop_into_avx2(depth, crop_box, out, narrow);
        }
        return;
    }
    crop_into_portable(depth, crop_box, out, narrow);
}

/// [`crop_into`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn crop_into_avx2(depth: &DepthView<'_>, crop_box: &CropBox, out: &mut [f32], narrow: bool) {
    crop_into_portable(depth, crop_box, out, narrow);
}

/// [`crop_into`] into a new buffer.
pub fn crop(depth: &DepthView<'_>, crop_box: &CropBox) -> Vec<f32> {
    let mut out = vec![f32::NAN; CROP_LEN];
    crop_into(depth, crop_box, &mut out);
    out
}

/// Flips a 64×64 crop left–right in place (right hand → left hand and back).
pub fn mirror_crop(crop: &mut [f32]) {
    for row in crop.chunks_exact_mut(CROP_SIZE) {
        row.reverse();
    }
}

/// Crop coordinates of the mirror image: `x → −x`.
pub fn mirror_crop_point(p: &Point2<f64>) -> Point2<f64> {
    Point2::new(-p.x, p.y)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact on purpose: the median returns input depths unchanged
pub(super) mod tests {
    use super::*;
    use crate::depth::DepthData;
    use crate::DepthImage;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// A fronto-parallel square plate `side_m` wide centred on the optical axis at `z_m`, in front
    /// of a wall 1 m behind it.
    fn plate_scene(cam: &PinholeCamera, side_m: f64, z_m: f64) -> DepthImage {
        let (w, h) = (cam.width, cam.height);
        let mut mm = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let p = cam.unproject(&Point2::new(f64::from(x), f64::from(y)), z_m);
                let on_plate = p.x.abs() < side_m / 2.0 && p.y.abs() < side_m / 2.0;
                let z = if on_plate { z_m } else { z_m + 1.0 };
                mm.push((z * 1000.0).round() as u16);
            }
        }
        DepthImage::new(w, h, DepthData::Millimetres(mm)).unwrap()
    }

    /// A test image whose every pixel has a distinct depth.
    pub(super) fn ramp_image(w: u32, h: u32) -> DepthImage {
        let mm = (0..w * h).map(|i| 500 + (i % 6007) as u16).collect();
        DepthImage::new(w, h, DepthData::Millimetres(mm)).unwrap()
    }

    #[test]
    fn a_box_turned_by_half_a_turn_is_its_crop_turned_by_half_a_turn() {
        // sampling is symmetric about the box centre: only a sample falling exactly between two
        // pixels may round the other way
        let image = ramp_image(640, 480);
        let (mut cells, mut differ) = (0, 0);
        for (k, angle) in [0.0, 0.3, -1.1, 2.5].into_iter().enumerate() {
            let center = Point2::new(300.3 + 7.1 * k as f64, 222.6 - 3.3 * k as f64);
            let b = CropBox::fixed(center, 90.0 + 13.0 * k as f64)
                .unwrap()
                .rotated(angle);
            let mut turned = crop(&image.view(), &b.rotated(std::f64::consts::PI));
            turned.reverse();
            let plain = crop(&image.view(), &b);
            cells += CROP_LEN;
            differ += plain
                .iter()
                .zip(&turned)
                .filter(|(a, b)| a.to_bits() != b.to_bits())
                .count();
        }
        assert!(differ * 200 < cells, "{differ} of {cells} cells differ");
    }

    #[test]
    fn metric_crops_at_1_m_and_3_m_cover_the_same_physical_size() {
        let cam = PinholeCamera::xtion_vga();
        let center = Point2::new(cam.cx, cam.cy);
        let plate_fraction = |z: f64| {
            let img = plate_scene(&cam, 0.10, z);
            let b = CropBox::metric(&cam, center, 0.24, z).unwrap();
            let c = crop(&img.view(), &b);
            c.iter().filter(|&&d| (d - z as f32).abs() < 0.01).count() as f64 / CROP_LEN as f64
        };
        let expected = (0.10f64 / 0.24).powi(2);
        let (near, far) = (plate_fraction(1.0), plate_fraction(3.0));
        assert!((near - expected).abs() < 0.02, "1 m: {near} vs {expected}");
        assert!((far - expected).abs() < 0.04, "3 m: {far} vs {expected}");
        // And a fixed box does not: the far plate shrinks to a ninth.
        let fixed = |z: f64| {
            let img = plate_scene(&cam, 0.10, z);
            let c = crop(&img.view(), &CropBox::fixed(center, 200.0).unwrap());
            c.iter().filter(|&&d| (d - z as f32).abs() < 0.01).count() as f64
        };
        let ratio = fixed(1.0) / fixed(3.0);
        assert!((7.5..10.5).contains(&ratio), "{ratio}");
    }

    #[test]
    fn metric_box_size_is_focal_times_side_over_depth() {
        let cam = PinholeCamera::xtion_vga();
        let b = CropBox::metric(&cam, Point2::new(10.0, 20.0), 0.24, 2.0).unwrap();
        assert_relative_eq!(b.size_px.x, 570.3422 * 0.12);
        assert!(CropBox::metric(&cam, Point2::origin(), 0.24, 0.0).is_err());
        assert!(CropBox::metric(&cam, Point2::origin(), 0.24, f64::NAN).is_err());
        assert!(CropBox::fixed(Point2::origin(), -1.0).is_err());
    }

    #[test]
    fn parts_outside_the_image_are_invalid() {
        let img = DepthImage::new(640, 480, DepthData::Millimetres(vec![1500; 640 * 480])).unwrap();
        let c = crop(
            &img.view(),
            &CropBox::fixed(Point2::new(0.0, 0.0), 200.0).unwrap(),
        );
        let invalid = c.iter().filter(|d| d.is_nan()).count();
        // The box reaches 100 px beyond the corner on both axes: three quarters are outside.
        assert!(
            (invalid as f64 / CROP_LEN as f64 - 0.75).abs() < 0.02,
            "{invalid}"
        );
        assert!(c.iter().filter(|d| !d.is_nan()).all(|&d| d == 1.5));
        // A box entirely outside is all invalid, not an error or a panic.
        let c = crop(
            &img.view(),
            &CropBox::fixed(Point2::new(-500.0, 900.0), 50.0).unwrap(),
        );
        assert!(c.iter().all(|d| d.is_nan()));
    }

    #[test]
    fn the_median_never_invents_depths_between_surfaces() {
        let cam = PinholeCamera::xtion_vga();
        let img = plate_scene(&cam, 0.10, 1.0);
        for side_px in [37.0, 100.0, 200.0, 300.0] {
            let c = crop(
                &img.view(),
                &CropBox::fixed(Point2::new(cam.cx, cam.cy), side_px).unwrap(),
            );
            assert!(c.iter().all(|&d| d == 1.0 || d == 2.0), "box {side_px} px");
        }
    }

    #[test]
    fn mostly_invalid_cells_are_invalid() {
        // A 192 px box on a 192 px image: each cell is 3×3 pixels and its 3×3 samples hit each
        // pixel once. Five valid pixels of nine keep the cell, four make it invalid.
        let (w, h) = (192u32, 192u32);
        let image_with = |valid_per_cell: u32| {
            let mm = (0..w * h)
                .map(|i| {
                    if (i % w % 3) * 3 + (i / w % 3) < valid_per_cell {
                        1000
                    } else {
                        0
                    }
                })
                .collect();
            DepthImage::new(w, h, DepthData::Millimetres(mm)).unwrap()
        };
        let b = CropBox::fixed(Point2::new(95.5, 95.5), 192.0).unwrap();
        assert!(crop(&image_with(5).view(), &b).iter().all(|&d| d == 1.0));
        assert!(crop(&image_with(4).view(), &b).iter().all(|d| d.is_nan()));
    }

    #[test]
    fn mirrored_crop_is_the_crop_of_the_mirrored_image() {
        let (w, h) = (160u32, 120u32);
        let img = ramp_image(w, h);
        let flipped: Vec<u16> = match img.data() {
            DepthData::Millimetres(p) => p
                .chunks_exact(w as usize)
                .flat_map(|r| r.iter().rev().copied())
                .collect(),
            DepthData::Metres(_) => unreachable!(),
        };
        let flipped = DepthImage::new(w, h, DepthData::Millimetres(flipped)).unwrap();
        // Sizes chosen so that no sample falls exactly between two pixels (see the tie rule).
        for side in [37.0, 100.0] {
            let (u, v) = (70.0, 55.0);
            let mut a = crop(
                &img.view(),
                &CropBox::fixed(Point2::new(u, v), side).unwrap(),
            );
            mirror_crop(&mut a);
            let b = crop(
                &flipped.view(),
                &CropBox::fixed(Point2::new(f64::from(w) - 1.0 - u, v), side).unwrap(),
            );
            assert_eq!(
                a.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                "side {side}"
            );
        }
    }

    #[test]
    fn mirroring_a_crop_twice_is_identity() {
        let img = ramp_image(200, 150);
        let original = crop(
            &img.view(),
            &CropBox::fixed(Point2::new(90.0, 80.0), 120.0).unwrap(),
        );
        let mut twice = original.clone();
        mirror_crop(&mut twice);
        assert_ne!(twice, original);
        mirror_crop(&mut twice);
        assert_eq!(twice, original);
        let p = Point2::new(0.3, -0.7);
        assert_eq!(mirror_crop_point(&mirror_crop_point(&p)), p);
    }

    #[test]
    fn a_rotated_box_samples_the_rotated_image() {
        // Rotating the box by 90° turns the crop by 90°: column c of row r comes from the
        // unrotated crop's row (63 − c)… checked through the coordinate maps instead of pixels.
        let b = CropBox::fixed(Point2::new(100.0, 100.0), 64.0)
            .unwrap()
            .rotated(std::f64::consts::FRAC_PI_2);
        // Crop +x (right) is image +y (down) after a quarter turn from x towards y.
        let p = b.to_image(&Point2::new(1.0, 0.0));
        assert_relative_eq!(p, Point2::new(100.0, 132.0), epsilon = 1e-9);
        // The same quarter turn about the optical axis maps camera x onto camera y.
        assert_relative_eq!(
            b.camera_from_crop() * Vector3::x(),
            Vector3::y(),
            epsilon = 1e-12
        );
    }

    proptest! {
        #[test]
        fn crop_coordinates_round_trip(u in -50.0..700.0f64, v in -50.0..500.0f64,
                                       side in 10.0..400.0f64, angle in -3.2..3.2f64,
                                       x in -1.5..1.5f64, y in -1.5..1.5f64) {
            let b = CropBox::fixed(Point2::new(u, v), side).unwrap().rotated(angle);
            let p = Point2::new(x, y);
            assert_relative_eq!(b.to_crop(&b.to_image(&p)), p, epsilon = 1e-9);
            assert_relative_eq!(b.to_crop(&b.center_px), Point2::origin(), epsilon = 1e-12);
        }

        #[test]
        fn crop_axes_agree_with_the_camera_rotation(angle in -3.2..3.2f64,
                                                    x in -1.0..1.0f64, y in -1.0..1.0f64) {
            // A direction seen at crop offset (x, y) lies in the image along camera_from_crop·(x, y).
            let b = CropBox::fixed(Point2::new(300.0, 200.0), 100.0).unwrap().rotated(angle);
            let in_image = b.to_image(&Point2::new(x, y)) - b.center_px;
            let in_camera = b.camera_from_crop() * Vector3::new(x, y, 0.0) * 50.0;
            assert_relative_eq!(in_image, in_camera.xy(), epsilon = 1e-9);
        }
    }
}
