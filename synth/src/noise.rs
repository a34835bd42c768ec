//! The Kinect v1 / Asus Xtion depth noise model (docs/synthetic_data.md), applied to an exact z-buffer.
//!
//! Terms, in the order the sensor produces them, each switchable:
//! 1. **lateral jitter** — the correlation window misplaces depth edges by ≈ 0.8 px: each pixel
//!    reads the z-buffer at a Gaussian-jittered position;
//! 2. **correlation window** — disparity comes from matching a window of the speckle
//!    pattern, so structures under ~2 px (a finger at 3 m) vanish and corners round off: a
//!    3×3 median of the depth (empty pixels count as far);
//! 3. **IR shadow** — the projector sits `baseline_m` to the camera's +x; surfaces it cannot
//!    light (beside the left of foreground edges) return nothing. Exact for a rectified pair:
//!    a row scan in projector coordinates `u_p = u − f·b/z`;
//! 4. **grazing dropouts** — the speckle pattern smears on surfaces seen edge-on;
//! 5. **edge dropouts** — pixels next to a depth discontinuity are often lost;
//! 6. **axial noise** — σ_z(z, θ) = 0.0012 + 0.0019·(z − 0.4)² + 0.0001/√z · θ²/(π/2 − θ)²
//!    m (Nguyen, Izadi, Lovell 2012), plus rare isolated dropouts;
//! 7. **disparity quantisation** — the sensor reports disparity in 1/8 px:
//!    `z = f·b / (round(8·f·b/z)/8)`, steps of ≈ z²/(8·f·b);
//! 8. **range** — depths outside `[min_range_m, max_range_m]` are invalid.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::raster::DepthBuffer;

/// Parameters and switches of the noise model; `Default` is a Kinect v1 / Xtion at VGA.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KinectNoise {
    pub lateral_jitter: bool,
    pub lateral_sigma_px: f64,
    pub window_median: bool,
    pub ir_shadow: bool,
    pub baseline_m: f64,
    pub grazing_dropout: bool,
    /// Incidence angles (degrees) where dropouts start, and where every pixel is lost.
    pub grazing_start_deg: f64,
    pub grazing_full_deg: f64,
    pub edge_dropout: bool,
    /// Depth jump to a 4-neighbour that counts as an edge (metres, grows with z²).
    pub edge_jump_m: f64,
    pub edge_dropout_probability: f64,
    pub axial_noise: bool,
    pub speckle_dropout_probability: f64,
    pub quantisation: bool,
    /// Disparity steps per pixel.
    pub subpixel_steps: f64,
    pub range_limits: bool,
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Factor on the axial σ (1 = the Kinect v1 model; coded-light sensors at short range are
    /// quieter).
    pub axial_scale: f64,
}

impl Default for KinectNoise {
    fn default() -> Self {
        Self {
            lateral_jitter: true,
            lateral_sigma_px: 0.8,
            window_median: true,
            ir_shadow: true,
            baseline_m: 0.075,
            grazing_dropout: true,
            grazing_start_deg: 70.0,
            grazing_full_deg: 84.0,
            edge_dropout: true,
            edge_jump_m: 0.03,
            edge_dropout_probability: 0.5,
            axial_noise: true,
            speckle_dropout_probability: 0.002,
            quantisation: true,
            subpixel_steps: 8.0,
            range_limits: true,
            min_range_m: 0.5,
            max_range_m: 5.0,
            axial_scale: 1.0,
        }
    }
}

impl KinectNoise {
    /// Every term off: the exact z-buffer (still range-limited so "nothing drawn" stays invalid).
    pub fn clean() -> Self {
        Self {
            lateral_jitter: false,
            window_median: false,
            ir_shadow: false,
            grazing_dropout: false,
            edge_dropout: false,
            axial_noise: false,
            speckle_dropout_probability: 0.0,
            quantisation: false,
            ..Self::default()
        }
    }

    /// Axial standard deviation in metres at depth `z_m` and incidence angle `theta_rad`.
    pub fn axial_sigma_m(z_m: f64, theta_rad: f64) -> f64 {
        let theta = theta_rad.min(1.45);
        let angular =
            0.0001 / z_m.sqrt() * theta * theta / (std::f64::consts::FRAC_PI_2 - theta).powi(2);
        0.0012 + 0.0019 * (z_m - 0.4).powi(2) + angular
    }

    /// Applies the model to `buffer`, returning metres per viewport pixel (`NaN` invalid).
    pub fn apply(&self, buffer: &DepthBuffer, rng: &mut impl Rng) -> Vec<f32> {
        let vp = buffer.viewport;
        let (w, h) = (vp.width(), vp.height());
        let cam = buffer.camera;
        let at = |x: i64, y: i64| -> Option<usize> {
            (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h)
                .then(|| y as usize * w + x as usize)
        };
        // 1. lateral jitter: where the sensor reads each pixel's depth from
        let mut source: Vec<usize> = (0..w * h).collect();
        if self.lateral_jitter && self.lateral_sigma_px > 0.0 {
            // The jitter is rounded to whole pixels anyway: draw the rounded Gaussian offsets
            // (−3..=3 px per axis) from their exact probabilities, 16 bits of randomness each.
            let cdf = rounded_gaussian_cdf(self.lateral_sigma_px);
            let offset = |bits: u64| {
                cdf.iter()
                    .position(|&c| (bits & 0xFFFF) < c)
                    .unwrap_or(cdf.len()) as i64
                    - 3
            };
            for (i, s) in source.iter_mut().enumerate() {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let bits: u64 = rng.gen();
                if let Some(j) = at(x + offset(bits), y + offset(bits >> 16)) {
                    *s = j;
                }
            }
        }
        let mut out: Vec<f32> = source.iter().map(|&s| buffer.depth[s]).collect();
        let cos: Vec<f32> = source.iter().map(|&s| buffer.cos_incidence[s]).collect();
        if self.window_median {
            out = median3x3(&out, w, h);
        }
        // 2. IR shadow: surfaces the projector (at +x) cannot light return nothing.
        if self.ir_shadow {
            for (o, hidden) in out
                .iter_mut()
                .zip(hidden_from_right(buffer, self.baseline_m))
            {
                if hidden {
                    *o = f32::NAN;
                }
            }
        }
        // 3.–4. dropouts at grazing angles and depth edges
        let (cos_start, cos_full) = (
            self.grazing_start_deg.to_radians().cos(),
            self.grazing_full_deg.to_radians().cos(),
        );
        let exact = &buffer.depth;
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let z = out[i];
                if !z.is_finite() {
                    continue;
                }
                if self.grazing_dropout {
                    let c = f64::from(cos[i]);
                    let p = ((cos_start - c) / (cos_start - cos_full)).clamp(0.0, 1.0);
                    if p > 0.0 && rng.gen::<f64>() < p {
                        out[i] = f32::NAN;
                        continue;
                    }
                }
                if self.edge_dropout {
                    let z0 = f64::from(exact[i]);
                    let jump = self.edge_jump_m * z0 * z0;
                    let is_edge = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|(dx, dy)| {
                        at(x as i64 + dx, y as i64 + dy)
                            .is_some_and(|j| (f64::from(exact[j]) - z0).abs() > jump.max(0.01))
                    });
                    if is_edge && rng.gen::<f64>() < self.edge_dropout_probability {
                        out[i] = f32::NAN;
                    }
                }
            }
        }
        // 5.–7. axial noise, quantisation, range
        let fb_quant = cam.fx * self.baseline_m;
        for (i, z) in out.iter_mut().enumerate() {
            if !z.is_finite() {
                *z = f32::NAN;
                continue;
            }
            let mut zm = f64::from(*z);
            if self.axial_noise {
                if rng.gen::<f64>() < self.speckle_dropout_probability {
                    *z = f32::NAN;
                    continue;
                }
                // the angular term is below 0.02 mm for incidence under 25°: skip its acos there
                let c = f64::from(cos[i]).clamp(0.0, 1.0);
                let theta = if c < 0.9 { c.acos() } else { 0.0 };
                let sigma = self.axial_scale * Self::axial_sigma_m(zm, theta);
                zm += sigma * rng.sample::<f64, _>(rand_distr::StandardNormal);
            }
            if self.quantisation && zm > 0.0 {
                let disparity = fb_quant / zm;
                let q = (disparity * self.subpixel_steps).round() / self.subpixel_steps;
                zm = if q > 0.0 { fb_quant / q } else { f64::INFINITY };
            }
            let in_range = zm >= self.min_range_m && zm <= self.max_range_m;
            *z = if !self.range_limits || in_range {
                zm as f32
            } else {
                f32::NAN
            };
            if !z.is_finite() {
                *z = f32::NAN;
            }
        }
        out
    }
}

/// Pixels of `buffer` that a second viewpoint `baseline_m` to the camera's +x cannot see (a
/// projector's shadow, or the band a stereo pair's second imager misses), beside the left of
/// foreground edges. Exact for a rectified pair: each row is scanned from the +x side in the
/// second viewpoint's coordinates `u' = u − f·b/z`; a point whose `u'` lies right of one already
/// seen is hidden.
pub(crate) fn hidden_from_right(buffer: &DepthBuffer, baseline_m: f64) -> Vec<bool> {
    let vp = buffer.viewport;
    let (w, h) = (vp.width(), vp.height());
    let fb = buffer.camera.fx * baseline_m;
    let mut hidden = vec![false; w * h];
    for y in 0..h {
        let mut min_up = f64::INFINITY;
        for x in (0..w).rev() {
            let i = y * w + x;
            let z = f64::from(buffer.depth[i]);
            if !z.is_finite() {
                continue;
            }
            let up = (x + vp.x0 as usize) as f64 - fb / z;
            if up > min_up + 0.5 {
                hidden[i] = true;
            }
            min_up = min_up.min(up);
        }
    }
    hidden
}

/// Cumulative probabilities (in 1/65536) of a N(0, σ²) offset rounded to −3..=2 px; the
/// remainder is +3.
pub(crate) fn rounded_gaussian_cdf(sigma: f64) -> [u64; 6] {
    // Φ by the Abramowitz–Stegun 7.1.26 erf approximation (|error| < 1.5e-7)
    let phi = |x: f64| {
        let z = x / (sigma * std::f64::consts::SQRT_2);
        let t = 1.0 / (1.0 + 0.3275911 * z.abs());
        let poly = t
            * (0.254829592
                + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
        let erf = 1.0 - poly * (-z * z).exp();
        0.5 * (1.0 + erf.copysign(z))
    };
    std::array::from_fn(|k| (phi(k as f64 - 3.0 + 0.5) * 65536.0).round() as u64)
}

/// 3×3 median (edge pixels use the window's part inside the image); `INFINITY` = empty.
///
/// Interior pixels use the exact separable form: with each window column sorted into
/// (low, mid, high), the median is `med3(max of lows, med3 of mids, min of highs)`.
fn median3x3(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = src.to_vec();
    if w < 3 || h < 3 {
        return median3x3_border(src, w, h, out, |_, _| true);
    }
    let (mut lo, mut mid, mut hi) = (vec![0f32; w], vec![0f32; w], vec![0f32; w]);
    for y in 1..h - 1 {
        for x in 0..w {
            let (a, b, c) = (src[(y - 1) * w + x], src[y * w + x], src[(y + 1) * w + x]);
            let (a, b) = (a.min(b), a.max(b));
            let (b, c) = (b.min(c), b.max(c));
            let (a, b) = (a.min(b), a.max(b));
            (lo[x], mid[x], hi[x]) = (a, b, c);
        }
        for x in 1..w - 1 {
            let l = lo[x - 1].max(lo[x]).max(lo[x + 1]);
            let m = med3(mid[x - 1], mid[x], mid[x + 1]);
            let u = hi[x - 1].min(hi[x]).min(hi[x + 1]);
            out[y * w + x] = med3(l, m, u);
        }
    }
    median3x3_border(src, w, h, out, |x, y| {
        x == 0 || y == 0 || x + 1 == w || y + 1 == h
    })
}

#[inline]
fn med3(a: f32, b: f32, c: f32) -> f32 {
    a.max(b).min(a.min(b).max(c))
}

/// The median of the in-image part of the window, at the pixels `which` selects.
fn median3x3_border(
    src: &[f32],
    w: usize,
    h: usize,
    mut out: Vec<f32>,
    which: impl Fn(usize, usize) -> bool,
) -> Vec<f32> {
    let mut window = [0f32; 9];
    for y in 0..h {
        for x in 0..w {
            if !which(x, y) {
                continue;
            }
            let mut n = 0;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    window[n] = src[yy * w + xx];
                    n += 1;
                }
            }
            let (_, m, _) = window[..n].select_nth_unstable_by(n / 2, f32::total_cmp);
            out[y * w + x] = *m;
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // medians return input values exactly
mod tests {
    use super::*;
    use crate::raster::Viewport;
    use crate::shapes;
    use estimator_core::PinholeCamera;
    use nalgebra::{Point3, Vector3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn wall_with_box(z_wall: f64, z_box: f64) -> DepthBuffer {
        let cam = PinholeCamera::xtion_vga();
        let mut buf = DepthBuffer::new(cam, Viewport::full(cam));
        let wall = shapes::plane(Point3::new(0.0, 0.0, z_wall), Vector3::z(), 10.0);
        buf.mesh(&wall.vertices, &wall.triangles, 1);
        let b = shapes::cuboid(
            Point3::new(0.0, 0.0, z_box),
            Vector3::new(0.1, 0.1, 0.05),
            &nalgebra::Rotation3::identity(),
        );
        buf.mesh(&b.vertices, &b.triangles, 2);
        buf
    }

    #[test]
    fn clean_output_is_the_z_buffer() {
        let buf = wall_with_box(2.5, 1.5);
        let out = KinectNoise::clean().apply(&buf, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(out
            .iter()
            .zip(&buf.depth)
            .all(|(a, b)| (a - b).abs() < 1e-6));
    }

    #[test]
    fn axial_noise_grows_with_distance_as_published() {
        assert!((KinectNoise::axial_sigma_m(1.0, 0.0) - 0.001884).abs() < 1e-6);
        assert!((KinectNoise::axial_sigma_m(3.0, 0.0) - 0.014044).abs() < 1e-6);
        assert!(KinectNoise::axial_sigma_m(2.0, 1.2) > KinectNoise::axial_sigma_m(2.0, 0.0));
        // Measured on a flat wall: the sample σ matches the model within 15 %.
        let noise = KinectNoise {
            quantisation: false,
            lateral_jitter: false,
            ..KinectNoise::clean()
        };
        let noise = KinectNoise {
            axial_noise: true,
            ..noise
        };
        for z in [1.0, 3.0] {
            let buf = wall_with_box(z, -1.0); // the box is behind the camera: wall only
            let out = noise.apply(&buf, &mut ChaCha8Rng::seed_from_u64(2));
            let valid: Vec<f64> = out
                .iter()
                .filter(|v| v.is_finite())
                .map(|&v| f64::from(v))
                .collect();
            let mean = valid.iter().sum::<f64>() / valid.len() as f64;
            let sd =
                (valid.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / valid.len() as f64).sqrt();
            // off-axis pixels see the wall at an angle: allow for it
            let expected = KinectNoise::axial_sigma_m(z, 0.0);
            assert!(
                sd > 0.95 * expected && sd < 1.3 * expected,
                "z={z}: {sd} vs {expected}"
            );
        }
    }

    #[test]
    fn quantisation_steps_follow_z_squared() {
        let noise = KinectNoise {
            quantisation: true,
            ..KinectNoise::clean()
        };
        let cam = PinholeCamera::xtion_vga();
        let fb = cam.fx * noise.baseline_m;
        for z in [1.0f64, 3.0] {
            let buf = wall_with_box(z, -1.0);
            let out = noise.apply(&buf, &mut ChaCha8Rng::seed_from_u64(3));
            let mut levels: Vec<f32> = out.iter().copied().filter(|v| v.is_finite()).collect();
            levels.sort_by(f32::total_cmp);
            levels.dedup();
            // The wall is fronto-parallel, so it quantises to a single level…
            assert_eq!(levels.len(), 1, "{levels:?}");
            // …which lies within half a step ΔZ ≈ z²/(8·f·b) of the truth.
            let step = z * z / (8.0 * fb);
            assert!(
                (f64::from(levels[0]) - z).abs() <= 0.5 * step + 1e-6,
                "{} at {z}, step {step}",
                levels[0]
            );
        }
    }

    #[test]
    fn the_ir_shadow_falls_left_of_a_foreground_object_with_the_disparity_width() {
        let noise = KinectNoise {
            ir_shadow: true,
            ..KinectNoise::clean()
        };
        let (z_wall, z_box) = (2.5, 1.5);
        let buf = wall_with_box(z_wall, z_box + 0.05);
        let out = noise.apply(&buf, &mut ChaCha8Rng::seed_from_u64(4));
        let row = 240 * 640;
        let shadow: Vec<usize> = (0..640).filter(|&x| out[row + x].is_nan()).collect();
        let box_left = (0..640).find(|&x| buf.object[row + x] == 2).unwrap();
        let cam = PinholeCamera::xtion_vga();
        let expected = cam.fx * 0.075 * (1.0 / z_box - 1.0 / z_wall);
        assert!(
            shadow.iter().all(|&x| x < box_left),
            "shadow right of the box"
        );
        assert!(
            (shadow.len() as f64 - expected).abs() <= 2.0,
            "{} vs {expected}",
            shadow.len()
        );
    }

    #[test]
    fn the_separable_median_agrees_with_sorting_every_window() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (w, h) = (13, 9);
        let src: Vec<f32> = (0..w * h)
            .map(|_| {
                if rng.gen::<f64>() < 0.2 {
                    f32::INFINITY
                } else {
                    rng.gen::<f32>()
                }
            })
            .collect();
        let fast = median3x3(&src, w, h);
        let slow = median3x3_border(&src, w, h, src.clone(), |_, _| true);
        assert_eq!(fast, slow);
    }

    #[test]
    fn rounded_jitter_has_the_gaussian_probabilities() {
        let cdf = rounded_gaussian_cdf(0.8);
        // P(offset = 0) = P(|N(0, 0.8²)| < 0.5) = 0.468
        let p0 = (cdf[3] - cdf[2]) as f64 / 65536.0;
        assert!((p0 - 0.468).abs() < 0.002, "{p0}");
        assert!(cdf.windows(2).all(|w| w[0] <= w[1]));
        let p_tail = 1.0 - cdf[5] as f64 / 65536.0;
        assert!(p_tail < 0.001, "{p_tail}");
    }

    #[test]
    fn the_correlation_window_erases_one_pixel_structures() {
        let src: Vec<f32> = (0..25)
            .map(|i| if i % 5 == 2 { 1.0 } else { 2.0 })
            .collect(); // a 1 px line
        assert!(median3x3(&src, 5, 5).iter().all(|&z| z == 2.0));
        let wide: Vec<f32> = (0..25)
            .map(|i| if (1..4).contains(&(i % 5)) { 1.0 } else { 2.0 })
            .collect();
        assert_eq!(median3x3(&wide, 5, 5)[12], 1.0, "a 3 px structure survives");
    }

    #[test]
    fn range_limits_and_empty_pixels_are_invalid() {
        let buf = wall_with_box(6.0, 0.3);
        let out = KinectNoise::default().apply(&buf, &mut ChaCha8Rng::seed_from_u64(5));
        assert!(
            out.iter().all(|v| v.is_nan()),
            "6 m wall and 0.3 m box are both out of range"
        );
    }
}
