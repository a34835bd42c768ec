//! The resampling filter of [`super::crop_into`]: per output cell the median of a 3×3 grid of
//! nearest-pixel samples (the module docs of [`super`] say why), computed a row of cells at a
//! time so that the sorting network and the sample positions run on whole rows.

use nalgebra::{Rotation2, Vector2};

use super::{CropBox, CROP_LEN, CROP_SIZE, SAMPLES_PER_AXIS};
use crate::depth::{mm_to_m, valid_m};
use crate::{DepthPixels, DepthView};

/// [`super::crop_into`] for any x86-64 (or other) CPU; inlined into its AVX2 form. `narrow`: the
/// sample positions are rounded through 32-bit integers ([`samples_fit_i32`] must hold).
#[inline(always)]
pub(super) fn crop_into_portable(
    depth: &DepthView<'_>,
    crop_box: &CropBox,
    out: &mut [f32],
    narrow: bool,
) {
    assert_eq!(out.len(), CROP_LEN, "crop buffer must hold 64×64 values");
    let (w, h) = (i64::from(depth.width()), i64::from(depth.height()));
    // a cell wider than a pixel takes the 3×3 grid, a smaller one a single sample
    let three = (crop_box.size_px / CROP_SIZE as f64).max() > 1.0;
    // Millimetres are sorted as integers and only the median is converted (the conversion is
    // monotonic, so the median is the same value).
    match depth.pixels() {
        DepthPixels::Millimetres(p) => crop_grid(
            three,
            (crop_box, w, h, narrow),
            out,
            u16::MAX,
            |i| p[i],
            |mm| mm != 0,
            |mm| mm_to_m(mm).unwrap_or(f32::NAN),
        ),
        DepthPixels::Metres(p) => crop_grid(
            three,
            (crop_box, w, h, narrow),
            out,
            f32::INFINITY,
            |i| p[i],
            |m| valid_m(m).is_some(),
            |m| m,
        ),
    }
}

/// [`crop_with`] with the grid of [`SAMPLES_PER_AXIS`]² samples per cell, or with one.
#[inline(always)]
fn crop_grid<T: Sample>(
    three: bool,
    (crop_box, w, h, narrow): (&CropBox, i64, i64, bool),
    out: &mut [f32],
    invalid: T,
    pixel: impl Fn(usize) -> T,
    is_valid: impl Fn(T) -> bool,
    metres: impl Fn(T) -> f32,
) {
    if three {
        crop_with::<_, SAMPLES_PER_AXIS>(
            crop_box, w, h, narrow, out, invalid, pixel, is_valid, metres,
        );
    } else {
        crop_with::<_, 1>(
            crop_box, w, h, narrow, out, invalid, pixel, is_valid, metres,
        );
    }
}

/// `floor(v) as i64` without a libm call (x86-64's baseline has no rounding instruction).
#[inline]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t - i64::from((t as f64) > v)
}

/// [`floor_i64`] through 32-bit integers, which vector units convert four or eight at a time
/// (there is no packed conversion to 64 bits before AVX-512): the same value for |v| < 2³¹ and
/// for NaN (0).
#[inline(always)]
fn floor_i32(v: f64) -> i32 {
    let t = v as i32;
    t - i32::from(f64::from(t) > v)
}

/// Whether every sample position of `crop_box` lies well within ±2³¹ pixels, so that
/// [`floor_i32`] gives [`floor_i64`]'s pixels: any box a real image and hand give; a box
/// that does not (or a non-finite one) takes the 64-bit path.
pub(super) fn samples_fit_i32(crop_box: &CropBox) -> bool {
    let reach = crop_box.center_px.x.abs().max(crop_box.center_px.y.abs())
        + crop_box.size_px.x.abs()
        + crop_box.size_px.y.abs();
    reach < 1e9 && crop_box.angle_rad.is_finite()
}

/// [`super::crop_into`] for one pixel type. The arithmetic is [`CropBox::to_image`]'s, with the
/// rotation's sine and cosine taken once per crop instead of once per cell; the median comes
/// from a sorting network over the nine samples with invalid ones as `invalid` (sorted last).
/// Bit-identical to cutting each cell through `to_image` and a selection (tested). `narrow`: see
/// [`crop_into_portable`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn crop_with<T: Sample, const N: usize>(
    crop_box: &CropBox,
    w: i64,
    h: i64,
    narrow: bool,
    out: &mut [f32],
    invalid: T,
    pixel: impl Fn(usize) -> T,
    is_valid: impl Fn(T) -> bool,
    metres: impl Fn(T) -> f32,
) {
    let cell_px = crop_box.size_px / CROP_SIZE as f64;
    let rot = Rotation2::new(crop_box.angle_rad);
    let step_x = rot * Vector2::new(cell_px.x / N as f64, 0.0);
    let step_y = rot * Vector2::new(0.0, cell_px.y / N as f64);
    let first = -(step_x + step_y) * ((N as f64 - 1.0) * 0.5);
    let m = rot.matrix();
    let (c00, c01, c10, c11) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    // One row of cells at a time: sample k of every cell in lane row k, so that the sorting
    // network runs on whole rows (vectorised min / max).
    let mut lanes = [[invalid; CROP_SIZE]; 9];
    let sample_at = |col: usize, row: usize, i: usize, j: usize| {
        let cx = CropBox::cell_center(col, 0).x * crop_box.size_px.x * 0.5;
        let cy = CropBox::cell_center(0, row).y * crop_box.size_px.y * 0.5;
        let sx = crop_box.center_px.x + (c00 * cx + c01 * cy) + first.x;
        let sy = crop_box.center_px.y + (c10 * cx + c11 * cy) + first.y;
        let px = sx + step_x.x * i as f64 + step_y.x * j as f64;
        let py = sy + step_x.y * i as f64 + step_y.y * j as f64;
        (floor_i64(px + 0.5), floor_i64(py + 0.5))
    };
    // An upright box (every box at inference): a sample's column depends only on (col, i) and
    // its row only on (row, j) — the other terms are exact zeros — so they are computed once, and
    // a row of cells reads lane by lane from one image row (a gather the compiler keeps free of
    // branches: outside columns read column 0 and are masked).
    let upright = crop_box.angle_rad == 0.0;
    // a turned box's inside tests in 32 bits where its samples fit them (an image side beyond
    // i32::MAX holds every sample of such a box); its pixel indices in 64
    let (w32, h32) = (
        w.min(i64::from(i32::MAX)) as i32,
        h.min(i64::from(i32::MAX)) as i32,
    );
    let (mut xs, mut ys) = ([[0usize; CROP_SIZE]; N], [[-1i64; N]; CROP_SIZE]);
    let mut x_inside = [[false; CROP_SIZE]; N];
    // a turned box: each column's share of the sample positions, and room for a row's
    let (mut ax, mut ay) = ([0f64; CROP_SIZE], [0f64; CROP_SIZE]);
    let (mut sx, mut sy) = ([0f64; CROP_SIZE], [0f64; CROP_SIZE]);
    if upright {
        for k in 0..CROP_SIZE {
            for i in 0..N {
                let x = sample_at(k, 0, i, 0).0;
                x_inside[i][k] = (0..w).contains(&x);
                xs[i][k] = if x_inside[i][k] { x as usize } else { 0 };
                let y = sample_at(0, k, 0, i).1;
                ys[k][i] = if (0..h).contains(&y) { y } else { -1 };
            }
        }
    } else {
        for col in 0..CROP_SIZE {
            let cx = CropBox::cell_center(col, 0).x * crop_box.size_px.x * 0.5;
            (ax[col], ay[col]) = (c00 * cx, c10 * cx);
        }
    }
    for row in 0..CROP_SIZE {
        let mut valid = [0u8; CROP_SIZE];
        if upright {
            for j in 0..N {
                let y = ys[row][j];
                for i in 0..N {
                    let lane = &mut lanes[j * N + i];
                    if y < 0 {
                        *lane = [invalid; CROP_SIZE];
                        continue;
                    }
                    let base = y as usize * w as usize;
                    for col in 0..CROP_SIZE {
                        let z = pixel(base + xs[i][col]);
                        let ok = x_inside[i][col] & is_valid(z);
                        lane[col] = if ok { z } else { invalid };
                        valid[col] += u8::from(ok);
                    }
                }
            }
        } else {
            // A turned box: `sample_at`'s arithmetic term by term, in its order (so the same
            // bits), with the column's and the row's terms computed once and the samples of one
            // lane taken along the row of cells.
            let cy = CropBox::cell_center(0, row).y * crop_box.size_px.y * 0.5;
            let (bx, by) = (c01 * cy, c11 * cy);
            for col in 0..CROP_SIZE {
                sx[col] = crop_box.center_px.x + (ax[col] + bx) + first.x;
                sy[col] = crop_box.center_px.y + (ay[col] + by) + first.y;
            }
            for j in 0..N {
                for i in 0..N {
                    let (di, dj) = (i as f64, j as f64);
                    // the pixel of each sample (outside ones read pixel 0, which an image
                    // has, and are masked), in a loop of arithmetic only, which vectorises
                    // where the sample positions fit 32-bit integers; then the reads
                    let (mut at, mut inside) = ([0usize; CROP_SIZE], [false; CROP_SIZE]);
                    let position = |col: usize| {
                        (
                            sx[col] + step_x.x * di + step_y.x * dj,
                            sy[col] + step_x.y * di + step_y.y * dj,
                        )
                    };
                    if narrow {
                        for col in 0..CROP_SIZE {
                            let (px, py) = position(col);
                            let (x, y) = (floor_i32(px + 0.5), floor_i32(py + 0.5));
                            inside[col] = (x >= 0) & (y >= 0) & (x < w32) & (y < h32);
                            let (x, y) = (x as u32 as usize, y as u32 as usize);
                            at[col] = if inside[col] { y * w as usize + x } else { 0 };
                        }
                    } else {
                        for col in 0..CROP_SIZE {
                            let (px, py) = position(col);
                            let (x, y) = (floor_i64(px + 0.5), floor_i64(py + 0.5));
                            inside[col] = (x >= 0) & (y >= 0) & (x < w) & (y < h);
                            at[col] = if inside[col] { (y * w + x) as usize } else { 0 };
                        }
                    }
                    let lane = &mut lanes[j * N + i];
                    for col in 0..CROP_SIZE {
                        let z = pixel(at[col]);
                        let ok = inside[col] & is_valid(z);
                        lane[col] = if ok { z } else { invalid };
                        valid[col] += u8::from(ok);
                    }
                }
            }
        }
        if N > 1 {
            sort9_lanes(&mut lanes);
        }
        let out_row = &mut out[row * CROP_SIZE..(row + 1) * CROP_SIZE];
        for (col, o) in out_row.iter_mut().enumerate() {
            let v = usize::from(valid[col]);
            // sorted (N = 3) or the single sample (N = 1, v = 1): the upper median is lane v / 2
            *o = if 2 * v < N * N || v == 0 {
                f32::NAN
            } else {
                metres(lanes[v / 2][col])
            };
        }
    }
}

/// Depth samples the sorting network orders (branch-free min / max).
trait Sample: Copy {
    fn lo(self, other: Self) -> Self;
    fn hi(self, other: Self) -> Self;
}

impl Sample for u16 {
    #[inline(always)]
    fn lo(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline(always)]
    fn hi(self, other: Self) -> Self {
        self.max(other)
    }
}

impl Sample for f32 {
    #[inline(always)]
    fn lo(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline(always)]
    fn hi(self, other: Self) -> Self {
        self.max(other)
    }
}

/// The 25-comparator network that sorts nine values (Knuth, TAOCP vol. 3, §5.3.4).
const SORT9: [(usize, usize); 25] = [
    (0, 3),
    (1, 7),
    (2, 5),
    (4, 8),
    (0, 7),
    (2, 4),
    (3, 8),
    (5, 6),
    (0, 2),
    (1, 3),
    (4, 5),
    (7, 8),
    (1, 4),
    (3, 6),
    (5, 7),
    (0, 1),
    (2, 4),
    (3, 5),
    (6, 8),
    (2, 3),
    (4, 5),
    (6, 7),
    (1, 2),
    (3, 4),
    (5, 6),
];

/// Sorts each column of nine lane rows.
#[inline(always)]
fn sort9_lanes<T: Sample>(v: &mut [[T; CROP_SIZE]; 9]) {
    for (a, b) in SORT9 {
        let (head, tail) = v.split_at_mut(b);
        let (low, high) = (&mut head[a], &mut tail[0]);
        for (x, y) in low.iter_mut().zip(high.iter_mut()) {
            let (p, q) = (*x, *y);
            *x = p.lo(q);
            *y = p.hi(q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::ramp_image;
    use super::super::{crop, CropBox};
    use super::*;
    use crate::depth::DepthData;
    use crate::DepthImage;
    use nalgebra::Point2;
    use proptest::prelude::*;

    /// The filter written plainly, cell by cell through `to_image`: the reference `crop_into`
    /// must match bit for bit.
    fn crop_reference(depth: &DepthView<'_>, crop_box: &CropBox) -> Vec<f32> {
        let cell_px = crop_box.size_px / CROP_SIZE as f64;
        let n = if cell_px.max() > 1.0 {
            SAMPLES_PER_AXIS
        } else {
            1
        };
        let rot = Rotation2::new(crop_box.angle_rad);
        let step_x = rot * Vector2::new(cell_px.x / n as f64, 0.0);
        let step_y = rot * Vector2::new(0.0, cell_px.y / n as f64);
        let first = -(step_x + step_y) * ((n as f64 - 1.0) * 0.5);
        let mut out = vec![0f32; CROP_LEN];
        for row in 0..CROP_SIZE {
            for col in 0..CROP_SIZE {
                let start = crop_box.to_image(&CropBox::cell_center(col, row)) + first;
                let mut samples = Vec::new();
                for j in 0..n {
                    for i in 0..n {
                        let p = start + step_x * i as f64 + step_y * j as f64;
                        samples.extend(
                            depth.depth_m((p.x + 0.5).floor() as i64, (p.y + 0.5).floor() as i64),
                        );
                    }
                }
                out[row * CROP_SIZE + col] = if 2 * samples.len() < n * n || samples.is_empty() {
                    f32::NAN
                } else {
                    let k = samples.len() / 2;
                    *samples.select_nth_unstable_by(k, f32::total_cmp).1
                };
            }
        }
        out
    }

    #[test]
    fn the_sorting_network_sorts_every_input() {
        // the 0-1 principle: a comparator network that sorts all 2⁹ binary inputs sorts everything
        for bits in 0u32..512 {
            let mut v: [[u16; CROP_SIZE]; 9] =
                std::array::from_fn(|i| [((bits >> i) & 1) as u16; CROP_SIZE]);
            sort9_lanes(&mut v);
            assert!(
                v.windows(2).all(|w| w[0][0] <= w[1][0]),
                "{bits:09b} → {:?}",
                v.map(|l| l[0])
            );
        }
    }

    proptest! {
        #[test]
        fn crop_into_is_bit_identical_to_the_plain_filter(
            cx in -50.0..700.0f64, cy in -50.0..530.0f64, side in 5.0..400.0f64, aspect in 0.7..1.4f64, angle in -3.2..3.2f64,
        ) {
            let mm = ramp_image(640, 480);
            let metres = DepthImage::new(640, 480, DepthData::Metres(
                (0..640 * 480).map(|i| if i % 7 == 0 { f32::NAN } else { 0.5 + (i % 5003) as f32 * 1e-3 }).collect(),
            )).unwrap();
            let rotated = CropBox { center_px: Point2::new(cx, cy), size_px: Vector2::new(side, side * aspect), angle_rad: angle };
            // upright boxes (the inference case) take a faster path
            let upright = CropBox { angle_rad: 0.0, ..rotated };
            for b in [rotated, upright] {
                for img in [&mm, &metres] {
                    let want = crop_reference(&img.view(), &b);
                    let same = |got: &[f32]| got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
                    // what runs here (AVX2 where the CPU has it), and both portable paths
                    prop_assert!(same(&crop(&img.view(), &b)));
                    prop_assert!(samples_fit_i32(&b));
                    for narrow in [true, false] {
                        let mut got = vec![0.0; CROP_LEN];
                        crop_into_portable(&img.view(), &b, &mut got, narrow);
                        prop_assert!(same(&got));
                    }
                }
            }
        }
    }

    #[test]
    fn a_box_far_beyond_32_bit_pixel_coordinates_takes_the_64_bit_path() {
        let img = DepthImage::new(640, 480, DepthData::Millimetres(vec![1500; 640 * 480])).unwrap();
        for center in [Point2::new(3e9, 100.0), Point2::new(-1e12, -1e12)] {
            let far = CropBox::fixed(center, 50.0).unwrap().rotated(0.3);
            assert!(!samples_fit_i32(&far));
            assert!(crop(&img.view(), &far).iter().all(|d| d.is_nan()));
        }
        let nan_turn = CropBox::fixed(Point2::new(10.0, 10.0), 50.0)
            .unwrap()
            .rotated(f64::NAN);
        assert!(!samples_fit_i32(&nan_turn));
        assert_eq!(crop(&img.view(), &nan_turn).len(), CROP_LEN);
    }
}
