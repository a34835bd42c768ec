//! The depth cameras people use with ROS today, as profiles of the generator: each has the
//! resolution and intrinsics its ROS driver publishes by default, the range it measures, and a
//! noise model of its principle. Sources and parameter choices: docs/synthetic_data.md.
//!
//! | principle | profiles | model |
//! |---|---|---|
//! | structured light | [`SensorProfile::Kinect`], [`SensorProfile::Astra`] | [`KinectNoise`] |
//! | coded light, short range | [`SensorProfile::Sr305`] | [`KinectNoise`], quieter, fine steps |
//! | active stereo | [`SensorProfile::D415`], [`SensorProfile::D435`], [`SensorProfile::D455`] | [`StereoNoise`] |
//! | time of flight | [`SensorProfile::AzureNfov`], [`SensorProfile::AzureWfov`], [`SensorProfile::KinectV2`] | [`TofNoise`] |
//!
//! [`SensorProfile::draw`] draws one camera of a profile: intrinsics and every noise parameter
//! from a range around the profile's nominal values (domain randomisation), so that the networks
//! learn the principle, not one unit.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::noise::{hidden_from_right, KinectNoise};
use super::raster::DepthBuffer;
use estimator_core::PinholeCamera;

/// Active infrared stereo (Intel RealSense D400): depth from the disparity between two imagers
/// `baseline_m` apart, the left one the reference.
///
/// 1. **invalid band**: what the right imager cannot see — left of foreground edges, and the
///    image's left border, `f·B/z` px wide;
/// 2. **edge fattening**: the matching window gives a foreground's disparity to background
///    pixels up to `fattening_px` beside it (along rows, half that across);
/// 3. **disparity noise**: `σ_d = subpixel_rms_px` (Intel's RMS model σz = z²·σ_d/(f·B)),
///    spatially correlated over the window (a 3×3 mean of white noise, rescaled);
/// 4. **sub-pixel steps**: disparity in `1/subpixel_steps` px;
/// 5. **dropouts** at grazing angles, beside depth edges and at random (more far away);
/// 6. **range**.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StereoNoise {
    pub baseline_m: f64,
    pub subpixel_rms_px: f64,
    pub subpixel_steps: f64,
    pub fattening_px: f64,
    pub grazing_start_deg: f64,
    pub grazing_full_deg: f64,
    pub edge_dropout_probability: f64,
    /// Random dropouts at 1 m; they grow with z².
    pub dropout_probability: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

impl Default for StereoNoise {
    /// A D435 at 848×480.
    fn default() -> Self {
        Self {
            baseline_m: 0.050,
            subpixel_rms_px: 0.08,
            subpixel_steps: 32.0,
            fattening_px: 2.0,
            grazing_start_deg: 72.0,
            grazing_full_deg: 86.0,
            edge_dropout_probability: 0.3,
            dropout_probability: 0.002,
            min_range_m: 0.28,
            max_range_m: 6.0,
        }
    }
}

impl StereoNoise {
    /// Intel's RMS depth error at `z_m` for focal length `focal_px`.
    pub fn axial_sigma_m(&self, z_m: f64, focal_px: f64) -> f64 {
        z_m * z_m * self.subpixel_rms_px / (focal_px * self.baseline_m)
    }

    pub fn apply(&self, buffer: &DepthBuffer, rng: &mut impl Rng) -> Vec<f32> {
        let vp = buffer.viewport;
        let (w, h) = (vp.width(), vp.height());
        let fb = buffer.camera.fx * self.baseline_m;
        let exact = &buffer.depth;
        // 2. fattening: the nearest depth within the window, where it is a foreground's
        let rx = self.fattening_px.max(0.0).round() as usize;
        let ry = (self.fattening_px * 0.5).max(0.0).round() as usize;
        let mut out = exact.clone();
        if rx > 0 || ry > 0 {
            let mut rows = exact.clone();
            for y in 0..h {
                for x in 0..w {
                    let lo = x.saturating_sub(rx);
                    let hi = (x + rx + 1).min(w);
                    rows[y * w + x] = exact[y * w + lo..y * w + hi]
                        .iter()
                        .fold(f32::INFINITY, |m, &v| m.min(v));
                }
            }
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    let near = (y.saturating_sub(ry)..(y + ry + 1).min(h))
                        .map(|yy| rows[yy * w + x])
                        .fold(f32::INFINITY, f32::min);
                    // a jump of 3 % of the depth or more: another surface's disparity wins
                    if near < exact[i] * 0.97 {
                        out[i] = near;
                    }
                }
            }
        }
        // 1. invalid band on the side the right imager cannot see
        for (o, hidden) in out
            .iter_mut()
            .zip(hidden_from_right(buffer, self.baseline_m))
        {
            if hidden {
                *o = f32::INFINITY;
            }
        }
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let z = f64::from(out[i]);
                if z.is_finite() && ((x + vp.x0 as usize) as f64) < fb / z {
                    out[i] = f32::INFINITY;
                }
            }
        }
        // 3. correlated disparity noise: a 3×3 mean of white noise has σ/3; rescale by 3
        let white: Vec<f32> = (0..w * h)
            .map(|_| rng.sample::<f32, _>(StandardNormal))
            .collect();
        let mut correlated = white.clone();
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let mut s = 0.0;
                for yy in y - 1..=y + 1 {
                    s += white[yy * w + x - 1] + white[yy * w + x] + white[yy * w + x + 1];
                }
                correlated[y * w + x] = s / 3.0;
            }
        }
        let (cos_start, cos_full) = (
            self.grazing_start_deg.to_radians().cos(),
            self.grazing_full_deg.to_radians().cos(),
        );
        let edge = depth_edges(exact, w, h);
        for i in 0..w * h {
            let z = f64::from(out[i]);
            if !z.is_finite() {
                out[i] = f32::NAN;
                continue;
            }
            let c = f64::from(buffer.cos_incidence[i]);
            let p_grazing = ((cos_start - c) / (cos_start - cos_full)).clamp(0.0, 1.0);
            let p_drop = self.dropout_probability * z * z;
            let p_edge = if edge[i] {
                self.edge_dropout_probability
            } else {
                0.0
            };
            let u: f64 = rng.gen();
            if u < p_grazing || u < p_drop || rng.gen::<f64>() < p_edge {
                out[i] = f32::NAN;
                continue;
            }
            let mut d = fb / z + self.subpixel_rms_px * f64::from(correlated[i]);
            if self.subpixel_steps > 0.0 {
                d = (d * self.subpixel_steps).round() / self.subpixel_steps;
            }
            let zm = if d > 0.0 { fb / d } else { f64::INFINITY };
            out[i] = if zm >= self.min_range_m && zm <= self.max_range_m {
                zm as f32
            } else {
                f32::NAN
            };
        }
        out
    }
}

/// Continuous-wave time of flight (Azure Kinect / Orbbec Femto, Kinect v2): depth from the phase
/// of modulated light, measured per pixel.
///
/// 1. **mixed ("flying") pixels**: a pixel on a depth edge sees both surfaces and reads a depth
///    between them; the depth engine removes `flying_removed_probability` of them;
/// 2. **multipath**: light bounced off a nearby nearer surface (concave corners: a hand before
///    the body, a palm over a table) lengthens the path, up to `multipath_m`;
/// 3. **low signal**: holes where little light returns — far, at grazing angles;
/// 4. **random error**: σ = `sigma0_m` + `sigma2_per_m` · z²;
/// 5. **systematic error**: one offset per frame, `bias_m`;
/// 6. **range**.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TofNoise {
    pub flying_pixel_probability: f64,
    pub flying_removed_probability: f64,
    pub multipath_m: f64,
    /// Holes: their probability is `(z / low_signal_range_m)⁴ / cos(incidence)`.
    pub low_signal_range_m: f64,
    pub grazing_full_deg: f64,
    pub sigma0_m: f64,
    pub sigma2_per_m: f64,
    pub bias_m: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

impl Default for TofNoise {
    /// An Azure Kinect in NFOV unbinned mode.
    fn default() -> Self {
        Self {
            flying_pixel_probability: 0.8,
            flying_removed_probability: 0.6,
            multipath_m: 0.01,
            low_signal_range_m: 7.0,
            grazing_full_deg: 85.0,
            sigma0_m: 0.0015,
            sigma2_per_m: 0.0006,
            bias_m: 0.0,
            min_range_m: 0.5,
            max_range_m: 3.86,
        }
    }
}

impl TofNoise {
    pub fn axial_sigma_m(&self, z_m: f64) -> f64 {
        self.sigma0_m + self.sigma2_per_m * z_m * z_m
    }

    pub fn apply(&self, buffer: &DepthBuffer, rng: &mut impl Rng) -> Vec<f32> {
        let vp = buffer.viewport;
        let (w, h) = (vp.width(), vp.height());
        let exact = &buffer.depth;
        let mut out = exact.clone();
        let at = |x: i64, y: i64| -> Option<usize> {
            (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h)
                .then(|| y as usize * w + x as usize)
        };
        let cos_full = self.grazing_full_deg.to_radians().cos();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let z = exact[i];
                if !z.is_finite() {
                    continue;
                }
                // 1. the farthest and nearest 4-neighbour: an edge pixel mixes with one of them
                let mut other = None;
                for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                    if let Some(j) = at(x as i64 + dx, y as i64 + dy) {
                        let zn = exact[j];
                        if (zn - z).abs() > 0.03 + 0.01 * z {
                            other = Some(zn);
                            break;
                        }
                    }
                }
                if let Some(zn) = other {
                    if rng.gen::<f64>() < self.flying_pixel_probability {
                        if rng.gen::<f64>() < self.flying_removed_probability || !zn.is_finite() {
                            out[i] = f32::NAN;
                        } else {
                            let a: f32 = rng.gen();
                            out[i] = a * z + (1.0 - a) * zn;
                        }
                        continue;
                    }
                }
                // 2. multipath: nearer surfaces 1–30 cm in front within about 4 cm around
                if self.multipath_m > 0.0 {
                    let r = (buffer.camera.fx * 0.04 / f64::from(z)).clamp(2.0, 40.0) as i64;
                    let nearer = [
                        (-r, 0),
                        (r, 0),
                        (0, -r),
                        (0, r),
                        (-r, -r),
                        (r, r),
                        (-r, r),
                        (r, -r),
                    ]
                    .iter()
                    .filter(|(dx, dy)| {
                        at(x as i64 + dx, y as i64 + dy)
                            .is_some_and(|j| exact[j] < z - 0.01 && exact[j] > z - 0.3)
                    })
                    .count();
                    out[i] += (self.multipath_m * nearer as f64 / 8.0) as f32;
                }
            }
        }
        for (o, &cos) in out.iter_mut().zip(&buffer.cos_incidence) {
            let z = f64::from(*o);
            if !z.is_finite() {
                *o = f32::NAN;
                continue;
            }
            // 3. low signal
            let c = f64::from(cos).max(1e-3);
            let p = (z / self.low_signal_range_m).powi(4) / c;
            if c < cos_full || rng.gen::<f64>() < p {
                *o = f32::NAN;
                continue;
            }
            // 4.–6.
            let zm = z
                + self.bias_m
                + self.axial_sigma_m(z) / c.sqrt() * rng.sample::<f64, _>(StandardNormal);
            *o = if zm >= self.min_range_m && zm <= self.max_range_m {
                zm as f32
            } else {
                f32::NAN
            };
        }
        out
    }
}

/// Pixels with a 4-neighbour more than 3 cm + 1 % of the depth away (or empty).
fn depth_edges(depth: &[f32], w: usize, h: usize) -> Vec<bool> {
    let mut edge = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let z = depth[i];
            if !z.is_finite() {
                continue;
            }
            let jump = |j: usize| (depth[j] - z).abs() > 0.03 + 0.01 * z;
            edge[i] = (x > 0 && jump(i - 1))
                || (x + 1 < w && jump(i + 1))
                || (y > 0 && jump(i - w))
                || (y + 1 < h && jump(i + w));
        }
    }
    edge
}

/// The noise model of one sensor principle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorNoise {
    StructuredLight(KinectNoise),
    Stereo(StereoNoise),
    TimeOfFlight(TofNoise),
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self::StructuredLight(KinectNoise::default())
    }
}

impl From<KinectNoise> for SensorNoise {
    fn from(n: KinectNoise) -> Self {
        Self::StructuredLight(n)
    }
}

impl SensorNoise {
    /// Applies the model to `buffer`, returning metres per viewport pixel (`NaN` invalid).
    pub fn apply(&self, buffer: &DepthBuffer, rng: &mut impl Rng) -> Vec<f32> {
        match self {
            Self::StructuredLight(n) => n.apply(buffer, rng),
            Self::Stereo(n) => n.apply(buffer, rng),
            Self::TimeOfFlight(n) => n.apply(buffer, rng),
        }
    }

    /// How far right of a box a renderer must draw so that the box's pixels get their shadow or
    /// invalid band right, for surfaces at 0.5 m or farther (px).
    pub fn right_margin_px(&self, focal_px: f64) -> f64 {
        let baseline = match self {
            Self::StructuredLight(n) => n.baseline_m,
            Self::Stereo(n) => n.baseline_m,
            Self::TimeOfFlight(_) => 0.0,
        };
        focal_px * baseline / 0.5
    }

    /// The range the sensor reports depth in (m).
    pub fn range_m(&self) -> (f64, f64) {
        match self {
            Self::StructuredLight(n) => (n.min_range_m, n.max_range_m),
            Self::Stereo(n) => (n.min_range_m, n.max_range_m),
            Self::TimeOfFlight(n) => (n.min_range_m, n.max_range_m),
        }
    }
}

/// How far a hand reaches in front of and behind its centre (m): the fingertips of a hand
/// pointing at the camera lie about this much nearer than its centre.
pub const HAND_REACH_M: f64 = 0.1;

/// A depth camera as its ROS driver publishes it by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum SensorProfile {
    /// Kinect v1 / Asus Xtion, 640×480 (openni2_camera): the product's original sensor.
    Kinect,
    /// Orbbec Astra, 640×480 (ros_astra_camera).
    Astra,
    /// Intel RealSense D415, 1280×720 (realsense2_camera on USB 3).
    D415,
    /// Intel RealSense D435 / D435i, 848×480.
    D435,
    /// Intel RealSense D455, 848×480.
    D455,
    /// Azure Kinect / Orbbec Femto, narrow field of view unbinned, 640×576.
    AzureNfov,
    /// Azure Kinect / Orbbec Femto, wide field of view binned, 512×512.
    AzureWfov,
    /// Kinect v2, 512×424 (iai_kinect2 `sd`).
    KinectV2,
    /// Intel RealSense SR300 / SR305, 640×480.
    Sr305,
}

/// One drawn camera of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawnSensor {
    pub camera: PinholeCamera,
    pub noise: SensorNoise,
}

impl SensorProfile {
    pub const ALL: [Self; 9] = [
        Self::Kinect,
        Self::Astra,
        Self::D415,
        Self::D435,
        Self::D455,
        Self::AzureNfov,
        Self::AzureWfov,
        Self::KinectV2,
        Self::Sr305,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Kinect => "kinect",
            Self::Astra => "astra",
            Self::D415 => "d415",
            Self::D435 => "d435",
            Self::D455 => "d455",
            Self::AzureNfov => "azure_nfov",
            Self::AzureWfov => "azure_wfov",
            Self::KinectV2 => "kinect_v2",
            Self::Sr305 => "sr305",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The nominal camera: resolution and intrinsics of the driver's default stream.
    pub fn camera(self) -> PinholeCamera {
        let (fx, cx, cy, width, height) = match self {
            Self::Kinect => return PinholeCamera::xtion_vga(),
            Self::Astra => (554.0, 320.0, 240.0, 640, 480),
            Self::D415 => (940.0, 640.0, 360.0, 1280, 720),
            Self::D435 | Self::D455 => (425.0, 424.0, 240.0, 848, 480),
            Self::AzureNfov => (504.0, 320.0, 288.0, 640, 576),
            Self::AzureWfov => (252.0, 256.0, 256.0, 512, 512),
            Self::KinectV2 => (365.0, 255.0, 205.0, 512, 424),
            Self::Sr305 => (475.0, 313.7, 242.8, 640, 480),
        };
        PinholeCamera {
            fx,
            fy: fx,
            cx,
            cy,
            width,
            height,
        }
    }

    /// The hand distances this profile's scenes are drawn from (m): where all of a hand lies
    /// within the sensor's nominal range, [`HAND_REACH_M`] inside each of its ends, within the
    /// product's 0.3–4.5 m. A hand whose centre sat at the sensor's minimum range would have
    /// its nearer half without depth.
    pub fn hand_range_m(self) -> (f64, f64) {
        let (min, max) = self.nominal_noise().range_m();
        ((min + HAND_REACH_M).max(0.3), (max - HAND_REACH_M).min(4.5))
    }

    /// The nominal noise model.
    pub fn nominal_noise(self) -> SensorNoise {
        match self {
            Self::Kinect => SensorNoise::StructuredLight(KinectNoise::default()),
            Self::Astra => SensorNoise::StructuredLight(KinectNoise {
                min_range_m: 0.6,
                max_range_m: 8.0,
                ..KinectNoise::default()
            }),
            Self::Sr305 => SensorNoise::StructuredLight(KinectNoise {
                // coded light: finer depth steps and less noise at short range
                baseline_m: 0.045,
                lateral_sigma_px: 0.5,
                axial_scale: 0.5,
                subpixel_steps: 64.0,
                min_range_m: 0.2,
                max_range_m: 1.5,
                ..KinectNoise::default()
            }),
            Self::D415 => SensorNoise::Stereo(StereoNoise {
                baseline_m: 0.055,
                min_range_m: 0.44,
                max_range_m: 6.0,
                ..StereoNoise::default()
            }),
            Self::D435 => SensorNoise::Stereo(StereoNoise::default()),
            Self::D455 => SensorNoise::Stereo(StereoNoise {
                baseline_m: 0.095,
                min_range_m: 0.45,
                max_range_m: 6.0,
                ..StereoNoise::default()
            }),
            Self::AzureNfov => SensorNoise::TimeOfFlight(TofNoise::default()),
            Self::AzureWfov => SensorNoise::TimeOfFlight(TofNoise {
                min_range_m: 0.25,
                max_range_m: 2.88,
                low_signal_range_m: 5.0,
                ..TofNoise::default()
            }),
            Self::KinectV2 => SensorNoise::TimeOfFlight(TofNoise {
                flying_removed_probability: 0.3,
                multipath_m: 0.015,
                min_range_m: 0.5,
                max_range_m: 4.5,
                low_signal_range_m: 8.0,
                ..TofNoise::default()
            }),
        }
    }

    /// One camera of this profile: intrinsics within ±3 % (focal) and ±2 % of the image (centre),
    /// each noise parameter within a range around its nominal value.
    pub fn draw(self, rng: &mut impl Rng) -> DrawnSensor {
        let mut camera = self.camera();
        let f = camera.fx * rng.gen_range(0.97..1.03);
        camera.fx = f;
        camera.fy = f * rng.gen_range(0.995..1.005);
        camera.cx += f64::from(camera.width) * rng.gen_range(-0.02..0.02);
        camera.cy += f64::from(camera.height) * rng.gen_range(-0.02..0.02);
        let mut scale = |lo: f64, hi: f64| rng.gen_range(lo..hi);
        let noise = match self.nominal_noise() {
            SensorNoise::StructuredLight(n) => SensorNoise::StructuredLight(KinectNoise {
                lateral_sigma_px: n.lateral_sigma_px * scale(0.7, 1.3),
                edge_dropout_probability: (n.edge_dropout_probability * scale(0.5, 1.4)).min(1.0),
                speckle_dropout_probability: n.speckle_dropout_probability * scale(0.5, 2.0),
                axial_scale: n.axial_scale * scale(0.75, 1.4),
                grazing_start_deg: n.grazing_start_deg + scale(-6.0, 6.0),
                baseline_m: n.baseline_m * scale(0.9, 1.1),
                ..n
            }),
            SensorNoise::Stereo(n) => SensorNoise::Stereo(StereoNoise {
                subpixel_rms_px: n.subpixel_rms_px * scale(0.6, 1.8),
                fattening_px: scale(0.0, 3.5),
                edge_dropout_probability: n.edge_dropout_probability * scale(0.3, 1.8),
                dropout_probability: n.dropout_probability * scale(0.3, 4.0),
                grazing_start_deg: n.grazing_start_deg + scale(-8.0, 6.0),
                ..n
            }),
            SensorNoise::TimeOfFlight(n) => SensorNoise::TimeOfFlight(TofNoise {
                flying_pixel_probability: (n.flying_pixel_probability * scale(0.6, 1.25)).min(1.0),
                flying_removed_probability: (n.flying_removed_probability * scale(0.5, 1.5))
                    .min(1.0),
                multipath_m: n.multipath_m * scale(0.0, 2.0),
                low_signal_range_m: n.low_signal_range_m * scale(0.7, 1.3),
                sigma0_m: n.sigma0_m * scale(0.6, 1.6),
                sigma2_per_m: n.sigma2_per_m * scale(0.5, 2.0),
                // Azure Kinect's specification: systematic error < 11 mm + 0.1 % of distance
                bias_m: scale(-0.011, 0.011),
                ..n
            }),
        };
        DrawnSensor { camera, noise }
    }
}

impl std::fmt::Display for SensorProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SensorProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
            format!("unknown sensor `{s}`; one of {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Viewport;
    use crate::shapes;
    use nalgebra::{Point3, Vector3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn wall(camera: PinholeCamera, z: f64) -> DepthBuffer {
        let mut buf = DepthBuffer::new(camera, Viewport::full(camera));
        let m = shapes::plane(Point3::new(0.0, 0.0, z), Vector3::z(), 30.0);
        buf.mesh(&m.vertices, &m.triangles, 1);
        buf
    }

    fn spread(values: &[f32]) -> (f64, f64, usize) {
        let v: Vec<f64> = values
            .iter()
            .filter(|v| v.is_finite())
            .map(|&v| f64::from(v))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        (mean, sd, v.len())
    }

    #[test]
    fn stereo_noise_follows_intels_rms_model() {
        let cam = SensorProfile::D435.camera();
        let noise = StereoNoise {
            subpixel_steps: 0.0,
            dropout_probability: 0.0,
            ..StereoNoise::default()
        };
        for z in [1.0, 2.0, 4.0] {
            let out = noise.apply(&wall(cam, z), &mut ChaCha8Rng::seed_from_u64(3));
            let (_, sd, _) = spread(&out);
            let expected = noise.axial_sigma_m(z, cam.fx);
            // σ of z from σ of disparity, to first order; the wall is flat
            assert!(
                sd > 0.85 * expected && sd < 1.2 * expected,
                "z={z}: {sd} vs {expected}"
            );
        }
        // D435 at 2 m: about 15 mm (SENSORS table)
        assert!((noise.axial_sigma_m(2.0, 425.0) - 0.01506).abs() < 2e-4);
    }

    #[test]
    fn stereo_has_an_invalid_band_at_the_left_border() {
        let cam = SensorProfile::D435.camera();
        let noise = StereoNoise {
            dropout_probability: 0.0,
            ..StereoNoise::default()
        };
        let z = 1.0;
        let out = noise.apply(&wall(cam, z), &mut ChaCha8Rng::seed_from_u64(4));
        let band = (cam.fx * noise.baseline_m / z) as usize; // 21 px
        let w = cam.width as usize;
        let row = 240 * w;
        assert!(out[row..row + band - 1].iter().all(|v| v.is_nan()));
        assert!(out[row + band + 2..row + band + 40]
            .iter()
            .all(|v| v.is_finite()));
    }

    #[test]
    fn stereo_fattens_foreground_edges() {
        let cam = SensorProfile::D435.camera();
        let mut buf = wall(cam, 2.0);
        let b = shapes::cuboid(
            Point3::new(0.0, 0.0, 1.0),
            Vector3::new(0.1, 0.1, 0.02),
            &nalgebra::Rotation3::identity(),
        );
        buf.mesh(&b.vertices, &b.triangles, 2);
        let fat = StereoNoise {
            fattening_px: 3.0,
            subpixel_rms_px: 0.0,
            edge_dropout_probability: 0.0,
            dropout_probability: 0.0,
            ..StereoNoise::default()
        };
        let thin = StereoNoise {
            fattening_px: 0.0,
            ..fat
        };
        let near = |o: &[f32]| o.iter().filter(|v| v.is_finite() && **v < 1.5).count();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (a, b) = (
            near(&fat.apply(&buf, &mut rng)),
            near(&thin.apply(&buf, &mut rng)),
        );
        assert!(a > b + 2 * 40, "{a} vs {b}");
    }

    #[test]
    fn time_of_flight_mixes_edge_pixels() {
        let cam = SensorProfile::AzureNfov.camera();
        let mut buf = wall(cam, 2.5);
        let b = shapes::cuboid(
            Point3::new(0.0, 0.0, 1.0),
            Vector3::new(0.1, 0.1, 0.02),
            &nalgebra::Rotation3::identity(),
        );
        buf.mesh(&b.vertices, &b.triangles, 2);
        let noise = TofNoise {
            flying_removed_probability: 0.0,
            flying_pixel_probability: 1.0,
            sigma0_m: 0.0,
            sigma2_per_m: 0.0,
            multipath_m: 0.0,
            ..TofNoise::default()
        };
        let out = noise.apply(&buf, &mut ChaCha8Rng::seed_from_u64(6));
        let between = out
            .iter()
            .filter(|v| v.is_finite() && **v > 1.05 && **v < 2.4)
            .count();
        // the box's outline, about 2 × (2 × 50 + 2 × 50) px, is mixed
        assert!(between > 200, "{between}");
        let (mean, sd, _) =
            spread(&noise.apply(&wall(cam, 2.0), &mut ChaCha8Rng::seed_from_u64(7)));
        assert!((mean - 2.0).abs() < 1e-3 && sd < 1e-6, "{mean} {sd}");
    }

    #[test]
    fn every_profile_draws_a_valid_camera_inside_its_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for p in SensorProfile::ALL {
            assert_eq!(p.to_string().parse::<SensorProfile>(), Ok(p));
            let (lo, hi) = p.hand_range_m();
            assert!((0.3..=4.5).contains(&lo) && (0.3..=4.5).contains(&hi) && lo < hi);
            let (min, max) = p.nominal_noise().range_m();
            assert!(
                lo >= min + HAND_REACH_M - 1e-9 && hi <= max - HAND_REACH_M + 1e-9,
                "{p}"
            );
            for _ in 0..20 {
                let d = p.draw(&mut rng);
                let c = d.camera;
                assert!(
                    PinholeCamera::new(c.fx, c.fy, c.cx, c.cy, c.width, c.height).is_ok(),
                    "{p}"
                );
                let (min, max) = d.noise.range_m();
                assert!(min <= lo + 0.05 && max >= hi - 0.05, "{p}: {min}–{max}");
            }
        }
    }
}
