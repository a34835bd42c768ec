//! An edge-preserving smoother for a cut crop: each valid cell becomes the mean of the valid
//! cells of a square window around it whose depth lies within a gate of its own.
//!
//! Active-stereo depth far away is noisy across the whole hand (Intel's RMS model gives
//! σz ≈ 3 cm at 3 m on a D435) while the jumps that matter — hand before body, fingers before
//! palm — are larger than the gate, so averaging within it lowers the noise and keeps the
//! silhouette. The window is sized in image pixels (the sensor's noise is correlated over image
//! pixels, not crop cells), so it spans several cells for a far hand and none for a near one.

use serde::{Deserialize, Serialize};

use super::{CropBox, CROP_LEN, CROP_SIZE};

/// The largest window half-width in cells (a 17×17 window).
pub const MAX_RADIUS_CELLS: usize = 8;

/// Parameters of [`smooth_into`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Smoothing {
    /// Half-width of the window in image pixels (converted to cells per crop; at most
    /// [`MAX_RADIUS_CELLS`] cells).
    pub radius_px: f64,
    /// Cells whose depth differs from the centre's by more than this are left out (m).
    pub gate_m: f64,
}

impl Smoothing {
    /// Whether both parameters are finite, positive and at most 64 px and 1 m.
    pub fn is_valid(&self) -> bool {
        self.radius_px.is_finite()
            && self.radius_px > 0.0
            && self.radius_px <= CROP_SIZE as f64
            && self.gate_m.is_finite()
            && self.gate_m > 0.0
            && self.gate_m <= 1.0
    }

    /// The window's half-width in cells for a crop cut from `crop_box`.
    pub fn radius_cells(&self, crop_box: &CropBox) -> usize {
        let cells_per_px = CROP_SIZE as f64 / crop_box.size_px.max();
        let r = (self.radius_px * cells_per_px).round();
        if r.is_finite() && r > 0.0 {
            (r as usize).min(MAX_RADIUS_CELLS)
        } else {
            0
        }
    }

    /// Smooths `crop` (64×64 metres, `NaN` invalid, as [`super::crop_into`] writes it) cut from
    /// `crop_box`, in place. Invalid cells stay invalid and are never averaged in.
    pub fn apply(&self, crop: &mut [f32], crop_box: &CropBox) {
        let radius = self.radius_cells(crop_box);
        if radius > 0 {
            // 16 KB on the stack, not one more allocation per crop
            let mut out = [0.0; CROP_LEN];
            smooth_into(crop, radius, self.gate_m as f32, &mut out);
            crop.copy_from_slice(&out);
        }
    }
}

/// `out[i]`: the mean of the valid cells of `crop` within `radius` cells of `i` (a square
/// window, clipped at the border) whose value is within `gate` of `crop[i]`; `NaN` where
/// `crop[i]` is not finite.
pub fn smooth_into(crop: &[f32], radius: usize, gate: f32, out: &mut [f32]) {
    assert_eq!(crop.len(), CROP_LEN, "crop must hold 64×64 values");
    assert_eq!(out.len(), CROP_LEN, "output must hold 64×64 values");
    let r = radius.min(CROP_SIZE - 1) as isize;
    for (y, out_row) in out.chunks_exact_mut(CROP_SIZE).enumerate() {
        let centre = &crop[y * CROP_SIZE..(y + 1) * CROP_SIZE];
        // per cell the sum and count of its window's cells within the gate, one window offset
        // at a time over the whole row (the same order of additions as cell by cell: rows, then
        // columns, ascending), so that the loop over the row vectorises
        let mut sum = [0.0f32; CROP_SIZE];
        let mut n = [0.0f32; CROP_SIZE];
        for yy in y.saturating_sub(radius)..(y + radius + 1).min(CROP_SIZE) {
            let row = &crop[yy * CROP_SIZE..(yy + 1) * CROP_SIZE];
            for dx in -r..=r {
                // the cells x whose neighbour x + dx lies in the row
                let lo = (-dx).max(0) as usize;
                let hi = (CROP_SIZE as isize - dx).min(CROP_SIZE as isize) as usize;
                let shifted = &row[(lo as isize + dx) as usize..(hi as isize + dx) as usize];
                for (((s, k), &c), &v) in sum[lo..hi]
                    .iter_mut()
                    .zip(&mut n[lo..hi])
                    .zip(&centre[lo..hi])
                    .zip(shifted)
                {
                    // NaN fails the comparison and is left out
                    let inside = (v - c).abs() <= gate;
                    *s += if inside { v } else { 0.0 };
                    *k += if inside { 1.0 } else { 0.0 };
                }
            }
        }
        for (((o, &c), &s), &k) in out_row.iter_mut().zip(centre).zip(&sum).zip(&n) {
            // k ≥ 1 for a finite centre: it passes itself
            *o = if c.is_finite() { s / k } else { f32::NAN };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn far_box() -> CropBox {
        // a 0.24 m box at 3 m through a D435's 425 px focal length: 34 px, ~1.9 cells a pixel
        CropBox::fixed(Point2::new(100.0, 100.0), 34.0).unwrap()
    }

    #[test]
    fn the_window_is_sized_in_image_pixels() {
        let s = Smoothing {
            radius_px: 2.0,
            gate_m: 0.06,
        };
        assert_eq!(s.radius_cells(&far_box()), 4);
        // a near hand: a cell spans several pixels, no window
        let near = CropBox::fixed(Point2::new(100.0, 100.0), 400.0).unwrap();
        assert_eq!(s.radius_cells(&near), 0);
        // a tiny box is capped
        let tiny = CropBox::fixed(Point2::new(100.0, 100.0), 4.0).unwrap();
        assert_eq!(s.radius_cells(&tiny), MAX_RADIUS_CELLS);
    }

    #[test]
    fn noise_falls_and_a_step_beyond_the_gate_stays_sharp() {
        // left half a hand at 3.0 m, right half a body at 3.3 m, noise of σ 2 cm, some holes
        let exact = |x: usize| if x < 32 { 3.0f32 } else { 3.3 };
        let noise: Vec<f32> = crate::test_rng::seeded(5, || {
            Vec::<f32>::from(tch::Tensor::randn(&[CROP_LEN as i64], tch::kind::FLOAT_CPU))
        });
        let mut crop: Vec<f32> = (0..CROP_LEN)
            .map(|i| exact(i % CROP_SIZE) + 0.02 * noise[i])
            .collect();
        for i in (0..CROP_LEN).step_by(37) {
            crop[i] = f32::NAN;
        }
        let before = crop.clone();
        Smoothing {
            radius_px: 2.0,
            gate_m: 0.06,
        }
        .apply(&mut crop, &far_box());
        let rms = |c: &[f32]| {
            let e: Vec<f32> = c
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(i, v)| v - exact(i % CROP_SIZE))
                .collect();
            (e.iter().map(|e| e * e).sum::<f32>() / e.len() as f32).sqrt()
        };
        assert!(rms(&before) > 0.018, "{}", rms(&before));
        // a 9×9 window of independent noise: σ/9 if no cell were gated out; well under half
        assert!(rms(&crop) < 0.008, "{}", rms(&crop));
        // the holes stay holes, nothing else becomes one
        for (a, b) in before.iter().zip(&crop) {
            assert_eq!(a.is_nan(), b.is_nan());
        }
        // the step: the columns beside it keep their own surface's depth
        for y in 0..CROP_SIZE {
            for (x, want) in [(31, 3.0), (32, 3.3)] {
                let v = crop[y * CROP_SIZE + x];
                assert!(v.is_nan() || (v - want).abs() < 0.05, "({x}, {y}): {v}");
            }
        }
    }

    /// [`smooth_into`] cell by cell, as its docs say.
    fn smooth_cell_by_cell(crop: &[f32], radius: usize, gate: f32) -> Vec<f32> {
        let mut out = vec![f32::NAN; CROP_LEN];
        for y in 0..CROP_SIZE {
            for x in 0..CROP_SIZE {
                let c = crop[y * CROP_SIZE + x];
                if !c.is_finite() {
                    continue;
                }
                let (mut sum, mut n) = (0.0f32, 0u32);
                for yy in y.saturating_sub(radius)..(y + radius + 1).min(CROP_SIZE) {
                    for xx in x.saturating_sub(radius)..(x + radius + 1).min(CROP_SIZE) {
                        let v = crop[yy * CROP_SIZE + xx];
                        if (v - c).abs() <= gate {
                            sum += v;
                            n += 1;
                        }
                    }
                }
                out[y * CROP_SIZE + x] = sum / n as f32;
            }
        }
        out
    }

    #[test]
    fn the_row_at_a_time_smoother_is_the_cell_by_cell_one_bit_for_bit() {
        let noise: Vec<f32> = crate::test_rng::seeded(6, || {
            Vec::<f32>::from(tch::Tensor::rand(&[CROP_LEN as i64], tch::kind::FLOAT_CPU))
        });
        // depths 1–1.3 m with holes
        let crop: Vec<f32> = noise
            .iter()
            .map(|&u| if u < 0.1 { f32::NAN } else { 1.0 + 0.3 * u })
            .collect();
        for radius in [0, 1, 4, MAX_RADIUS_CELLS, CROP_SIZE + 3] {
            let mut out = vec![0.0; CROP_LEN];
            smooth_into(&crop, radius, 0.05, &mut out);
            let want = smooth_cell_by_cell(&crop, radius, 0.05);
            for (i, (a, b)) in out.iter().zip(&want).enumerate() {
                assert!(
                    a.to_bits() == b.to_bits(),
                    "radius {radius}, cell {i}: {a} against {b}"
                );
            }
        }
    }

    #[test]
    fn a_flat_crop_is_unchanged() {
        let mut crop = vec![1.5f32; CROP_LEN];
        Smoothing {
            radius_px: 3.0,
            gate_m: 0.01,
        }
        .apply(&mut crop, &far_box());
        assert!(crop.iter().all(|&v| (v - 1.5).abs() < 1e-6));
    }
}
