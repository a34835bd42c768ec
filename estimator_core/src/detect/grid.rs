//! The detector's view of a whole depth frame: a downscaled grid of the nearest depth of each
//! block of pixels, at about the same angular resolution whatever the camera.
//!
//! ```text
//!  full image (any size) ──nearest valid depth of each f×f block──► grid (≈115 px per radian)
//!    f = round(focal / 115): Kinect v1 5, D435 4, D415 8, Azure NFOV 4, Kinect v2 3
//!  grid sides padded to multiples of CELL with "nothing measured"
//! ```
//! Coordinates: a full-image pixel `u` (centre at the integer) spans `[u − ½, u + ½)`; the
//! grid pixel `i` spans full coordinates `[i·f − ½, (i+1)·f − ½)`.

use nalgebra::Point2;

use crate::depth::{mm_to_m, valid_m, DepthPixels};
use crate::{DepthView, Error, PinholeCamera, Result};

/// Grid pixels per radian near the image centre that the detector sees.
pub const GRID_FOCAL_PX: f64 = 115.0;
/// Grid pixels per side of a detector cell (its two 2×2 pools).
pub const CELL: usize = 4;
/// Depth that the input maps to 1 (m); nearer depths map linearly down to 0.05.
pub const RANGE_M: f32 = 5.0;
/// The most grid pixels one frame may give (a 2048×2048 grid: no camera of today comes near).
pub const MAX_GRID_PIXELS: usize = 1 << 22;

/// The nearest valid depth of each block of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Full-image pixels per grid pixel, each way.
    pub factor: u32,
    /// Grid size, multiples of [`CELL`].
    pub width: usize,
    pub height: usize,
    /// Nearest valid depth of each block (m), `NaN` where the block measured nothing.
    pub depth_m: Vec<f32>,
}

/// The grid factor for `camera`: full-image pixels per grid pixel.
pub fn factor_for(camera: &PinholeCamera) -> u32 {
    let f = (camera.focal_px() / GRID_FOCAL_PX).round();
    if f.is_finite() {
        f.clamp(1.0, 64.0) as u32
    } else {
        1
    }
}

impl Grid {
    /// The grid of `view`, a frame of `camera` (their sizes must agree).
    pub fn new(view: &DepthView<'_>, camera: &PinholeCamera) -> Result<Self> {
        if (view.width(), view.height()) != (camera.width, camera.height) {
            return Err(Error::WrongLength {
                width: camera.width,
                height: camera.height,
                expected: camera.width as usize * camera.height as usize,
                actual: view.width() as usize * view.height() as usize,
            });
        }
        let factor = factor_for(camera);
        let f = factor as usize;
        let (w, h) = (view.width() as usize, view.height() as usize);
        let round_up = |n: usize| n.div_ceil(f).div_ceil(CELL) * CELL;
        let (gw, gh) = (round_up(w), round_up(h));
        if gw.saturating_mul(gh) > MAX_GRID_PIXELS {
            return Err(Error::FrameTooLarge {
                width: camera.width,
                height: camera.height,
                pixels: gw.saturating_mul(gh),
                limit: MAX_GRID_PIXELS,
            });
        }
        // the grid column of each image column, once: no division per pixel
        let columns: Vec<usize> = (0..w).map(|x| x / f).collect();
        let depth_m = match view.pixels() {
            DepthPixels::Millimetres(p) => {
                // the nearest reading in millimetres first (0: none), metres once per grid pixel
                let mut nearest = vec![u32::MAX; gw * gh];
                for (y, row) in p.chunks_exact(w).enumerate() {
                    let out = &mut nearest[(y / f) * gw..][..gw];
                    for (&mm, &gx) in row.iter().zip(&columns) {
                        if mm != 0 {
                            out[gx] = out[gx].min(u32::from(mm));
                        }
                    }
                }
                nearest
                    .into_iter()
                    .map(|mm| u16::try_from(mm).ok().and_then(mm_to_m).unwrap_or(f32::NAN))
                    .collect()
            }
            DepthPixels::Metres(p) => {
                let mut nearest = vec![f32::INFINITY; gw * gh];
                for (y, row) in p.chunks_exact(w).enumerate() {
                    let out = &mut nearest[(y / f) * gw..][..gw];
                    for (&m, &gx) in row.iter().zip(&columns) {
                        if let Some(m) = valid_m(m) {
                            out[gx] = out[gx].min(m);
                        }
                    }
                }
                nearest
                    .into_iter()
                    .map(|d| if d.is_infinite() { f32::NAN } else { d })
                    .collect()
            }
        };
        Ok(Self {
            factor,
            width: gw,
            height: gh,
            depth_m,
        })
    }

    /// The network's input: depth / [`RANGE_M`] within [0.05, 1], 1 where nothing was measured
    /// (the crops' convention: missing depth reads as far).
    pub fn input(&self) -> Vec<f32> {
        self.depth_m
            .iter()
            .map(|&d| {
                if d.is_nan() {
                    1.0
                } else {
                    (d / RANGE_M).clamp(0.05, 1.0)
                }
            })
            .collect()
    }

    /// Depth at grid pixel `(x, y)`, `None` outside or where nothing was measured.
    pub fn at(&self, x: i64, y: i64) -> Option<f32> {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        let d = self.depth_m[y as usize * self.width + x as usize];
        (!d.is_nan()).then_some(d)
    }

    /// The depth a detection at grid position `g` starts from: the median of the measured
    /// depths of the 3×3 grid pixels around it (`None` where none was measured). The detector
    /// learns the hand centre's offset from it.
    pub fn reference_depth(&self, g: &Point2<f64>) -> Option<f32> {
        let (cx, cy) = (g.x.floor() as i64, g.y.floor() as i64);
        let mut near: Vec<f32> = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .filter_map(|(x, y)| self.at(x, y))
            .collect();
        if near.is_empty() {
            return None;
        }
        near.sort_by(f32::total_cmp);
        Some(near[near.len() / 2])
    }

    /// The full-image pixel of grid position `g` (continuous grid coordinates: pixel `i` spans
    /// `[i, i + 1)`).
    pub fn to_pixel(&self, g: &Point2<f64>) -> Point2<f64> {
        let f = f64::from(self.factor);
        Point2::new(g.x * f - 0.5, g.y * f - 0.5)
    }

    /// The grid position of full-image pixel `p`.
    pub fn from_pixel(&self, p: &Point2<f64>) -> Point2<f64> {
        let f = f64::from(self.factor);
        Point2::new((p.x + 0.5) / f, (p.y + 0.5) / f)
    }

    /// Grid pixels per radian (the camera's focal length over the factor).
    pub fn focal_px(&self, camera: &PinholeCamera) -> f64 {
        camera.focal_px() / f64::from(self.factor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_grid_pixel_keeps_the_nearest_depth_of_its_block_and_sides_pad_to_cells() {
        let camera = PinholeCamera::xtion_vga(); // f = 5
        let mut mm = vec![2000u16; 640 * 480];
        mm[3 * 640 + 7] = 800; // block (1, 0)
        mm[479 * 640 + 639] = 0;
        let view = DepthView::millimetres(640, 480, &mm).unwrap();
        let g = Grid::new(&view, &camera).unwrap();
        assert_eq!((g.factor, g.width, g.height), (5, 128, 96));
        assert_eq!(g.at(1, 0), Some(0.8));
        assert_eq!(g.at(0, 0), Some(2.0));
        assert_eq!(g.at(127, 95), Some(2.0));
        let camera = PinholeCamera {
            fx: 425.0,
            fy: 425.0,
            cx: 424.0,
            cy: 240.0,
            width: 848,
            height: 480,
        };
        let m = vec![f32::NAN; 848 * 480];
        let g = Grid::new(&DepthView::metres(848, 480, &m).unwrap(), &camera).unwrap();
        assert_eq!((g.factor, g.width, g.height), (4, 212, 120));
        assert!(g.input().iter().all(|&v| (v - 1.0).abs() < 1e-9));
        assert_eq!(g.reference_depth(&Point2::new(3.0, 3.0)), None);
    }

    #[test]
    fn both_encodings_give_the_nearest_reading_of_each_block() {
        // a size the factor does not divide, readings up to the encoding's largest, holes
        let camera = PinholeCamera {
            fx: 400.0,
            fy: 400.0,
            cx: 150.0,
            cy: 100.0,
            width: 301,
            height: 203,
        };
        let f = factor_for(&camera) as usize;
        let mut state = 12345u32;
        let mm: Vec<u16> = (0..301 * 203)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                match state >> 28 {
                    0..=2 => 0,
                    3 => u16::MAX,
                    _ => (state >> 16) as u16,
                }
            })
            .collect();
        let m: Vec<f32> = mm
            .iter()
            .map(|&v| {
                if v == 0 {
                    f32::NAN
                } else {
                    f32::from(v) / 1000.0
                }
            })
            .collect();
        let a = Grid::new(&DepthView::millimetres(301, 203, &mm).unwrap(), &camera).unwrap();
        let b = Grid::new(&DepthView::metres(301, 203, &m).unwrap(), &camera).unwrap();
        for gy in 0..a.height {
            for gx in 0..a.width {
                let block = (gy * f..((gy + 1) * f).min(203))
                    .flat_map(|y| (gx * f..((gx + 1) * f).min(301)).map(move |x| y * 301 + x));
                let nearest = block.filter_map(|i| mm_to_m(mm[i])).reduce(f32::min);
                let (x, y) = (gx as i64, gy as i64);
                assert_eq!(a.at(x, y), nearest, "({gx}, {gy})");
                assert_eq!(b.at(x, y), nearest, "({gx}, {gy})");
            }
        }
    }

    #[test]
    fn pixel_and_grid_coordinates_invert() {
        let camera = PinholeCamera::xtion_vga();
        let mm = vec![1000u16; 640 * 480];
        let g = Grid::new(&DepthView::millimetres(640, 480, &mm).unwrap(), &camera).unwrap();
        let p = Point2::new(321.3, 17.8);
        let back = g.to_pixel(&g.from_pixel(&p));
        assert!((back - p).norm() < 1e-9);
        // the first grid pixel's centre is the centre of the first 5×5 block
        assert_eq!(g.to_pixel(&Point2::new(0.5, 0.5)), Point2::new(2.0, 2.0));
    }
}
