//! Finding every hand in a whole depth frame, with no skeleton tracker: a small fully
//! convolutional network on a downscaled grid of the frame (CenterNet style).
//!
//! ```text
//!  DepthView + PinholeCamera ──Grid (≈115 px/rad, nearest depth per block)──► DetectorNet
//!    ──► per 4×4-cell: left / right scores, centre offset, depth offset
//!    ──► peaks (3×3 local maxima ≥ threshold) ──► centre pixel, depth = reference + offset
//!    ──► 3-D point (PinholeCamera::unproject) ──► one detection per hand (the weaker of a
//!        left and a right peak within 8 cm is dropped)
//! ```
//! A detection's position goes through the localization stage as a tracker's guess does
//! ([`crate::geometry::HandGuess`]); [`crate::tracking`] gives detections ids that persist.

mod grid;
mod net;

use nalgebra::{Point2, Point3};
use tch::Tensor;

pub use grid::{factor_for, Grid, CELL, GRID_FOCAL_PX, MAX_GRID_PIXELS, RANGE_M};
pub use net::{
    DetectorMeta, DetectorModel, DetectorNet, DEPTH_OFFSET_SCALE_M, DETECTOR_FILE, DETECTOR_FORMAT,
    OUTPUTS, POOLS,
};

use crate::geometry::HandGuess;
use crate::model::ModelError;
use crate::{DepthView, PinholeCamera, Side};

/// The most hands one frame reports (the highest scores).
pub const MAX_DETECTIONS: usize = 32;
/// A left and a right peak nearer than this are one hand (m).
pub const SAME_HAND_M: f64 = 0.08;

/// One hand found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    pub side: Side,
    /// The network's score in (0, 1).
    pub score: f64,
    /// The hand centre's pixel in the full image.
    pub pixel: Point2<f64>,
    /// The hand centre in the camera frame (m).
    pub position_in_camera: Point3<f64>,
}

impl Detection {
    /// The detection as the pose stages' input.
    pub fn guess(&self) -> HandGuess {
        HandGuess {
            side: self.side,
            position_in_camera: self.position_in_camera,
        }
    }
}

/// Why a frame could not be searched.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    #[error(transparent)]
    Input(#[from] crate::Error),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    #[error("no hand detector is loaded (the models folder has no {DETECTOR_FILE})")]
    NotLoaded,
}

/// A loaded detector.
#[derive(Debug)]
pub struct Detector {
    pub model: DetectorModel,
    /// Hands scoring at least this are reported (the model's own threshold unless set).
    pub threshold: f64,
}

fn sigmoid(x: f32) -> f64 {
    1.0 / (1.0 + (-f64::from(x)).exp())
}

/// The decoded maps of one grid: every peak at or above `threshold`, strongest first.
pub fn decode(
    maps: &[f32],
    cells: (usize, usize),
    grid: &Grid,
    camera: &PinholeCamera,
    threshold: f64,
) -> Vec<Detection> {
    let (cw, ch) = cells;
    let plane = cw * ch;
    let at = |c: usize, x: usize, y: usize| maps[c * plane + y * cw + x];
    let mut found = Vec::new();
    for (c, side) in [(0, Side::Left), (1, Side::Right)] {
        for y in 0..ch {
            for x in 0..cw {
                let v = at(c, x, y);
                if sigmoid(v) < threshold {
                    continue;
                }
                let peak = (y.saturating_sub(1)..(y + 2).min(ch)).all(|yy| {
                    (x.saturating_sub(1)..(x + 2).min(cw))
                        .all(|xx| (xx, yy) == (x, y) || at(c, xx, yy) < v)
                });
                if !peak {
                    continue;
                }
                let offset = |k: usize| f64::from(at(k, x, y)).clamp(-1.5, 1.5);
                let g = Point2::new(
                    (x as f64 + 0.5 + offset(2)) * CELL as f64,
                    (y as f64 + 0.5 + offset(3)) * CELL as f64,
                );
                let Some(reference) = grid.reference_depth(&g) else {
                    continue;
                };
                let depth = f64::from(reference)
                    + (f64::from(at(4, x, y)) * DEPTH_OFFSET_SCALE_M).clamp(-0.3, 0.3);
                if depth <= crate::MIN_DEPTH_M {
                    continue;
                }
                let pixel = grid.to_pixel(&g);
                found.push(Detection {
                    side,
                    score: sigmoid(v),
                    pixel,
                    position_in_camera: camera.unproject(&pixel, depth),
                });
            }
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept: Vec<Detection> = Vec::new();
    for d in found {
        let same = kept.iter().any(|k| {
            k.side != d.side && (k.position_in_camera - d.position_in_camera).norm() < SAME_HAND_M
        });
        if !same {
            kept.push(d);
        }
        if kept.len() == MAX_DETECTIONS {
            break;
        }
    }
    kept
}

impl Detector {
    /// The detector in `path` (see [`DETECTOR_FILE`]), at its own threshold.
    pub fn load(path: &std::path::Path) -> Result<Self, ModelError> {
        let model = DetectorModel::load(path)?;
        let threshold = model.meta.threshold;
        Ok(Self { model, threshold })
    }

    /// Every hand in the frame `view` of `camera`, strongest first.
    pub fn detect(
        &self,
        view: &DepthView<'_>,
        camera: &PinholeCamera,
    ) -> Result<Vec<Detection>, DetectError> {
        let grid = Grid::new(view, camera)?;
        self.detect_grid(&grid, camera)
    }

    /// Every hand of a frame's grid.
    pub fn detect_grid(
        &self,
        grid: &Grid,
        camera: &PinholeCamera,
    ) -> Result<Vec<Detection>, DetectError> {
        self.detect_grid_at(grid, camera, self.threshold)
    }

    /// Every hand of a frame's grid scoring at least `threshold`.
    pub fn detect_grid_at(
        &self,
        grid: &Grid,
        camera: &PinholeCamera,
        threshold: f64,
    ) -> Result<Vec<Detection>, DetectError> {
        let input = Tensor::f_of_slice(&grid.input())?.f_view([
            1,
            1,
            grid.height as i64,
            grid.width as i64,
        ])?;
        let maps = self.model.maps(&input)?;
        let cells = (grid.width / CELL, grid.height / CELL);
        let flat = Vec::<f32>::from(&maps.f_flatten(0, -1)?.f_contiguous()?);
        Ok(decode(&flat, cells, grid, camera, threshold))
    }

    /// Multiply–adds ×2 of one frame of `camera`.
    pub fn flops(&self, camera: &PinholeCamera) -> f64 {
        let f = factor_for(camera) as f64;
        let pixels = (f64::from(camera.width) / f).ceil() * (f64::from(camera.height) / f).ceil();
        pixels * self.model.meta.flops_per_grid_pixel()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_at(depth_m: f32) -> (Grid, PinholeCamera) {
        let camera = PinholeCamera::xtion_vga();
        let m = vec![depth_m; 640 * 480];
        let g = Grid::new(&DepthView::metres(640, 480, &m).unwrap(), &camera).unwrap();
        (g, camera)
    }

    #[test]
    fn a_peak_decodes_to_its_cell_offset_and_depth() {
        let (grid, camera) = grid_at(2.0);
        let (cw, ch) = (grid.width / CELL, grid.height / CELL);
        let mut maps = vec![-10.0f32; 5 * cw * ch];
        let (x, y) = (10, 7);
        maps[y * cw + x] = 3.0; // left
        maps[2 * cw * ch + y * cw + x] = 0.25;
        maps[3 * cw * ch + y * cw + x] = -0.25;
        maps[4 * cw * ch + y * cw + x] = 0.2; // 2 cm behind the surface
        let found = decode(&maps, (cw, ch), &grid, &camera, 0.5);
        assert_eq!(found.len(), 1);
        let d = found[0];
        assert_eq!(d.side, Side::Left);
        let g = Point2::new((10.75) * 4.0, (7.25) * 4.0);
        assert!((d.pixel - grid.to_pixel(&g)).norm() < 1e-9);
        assert!((d.position_in_camera.z - 2.02).abs() < 1e-6);
    }

    #[test]
    fn a_hand_scored_as_both_sides_is_one_detection_and_neighbours_are_not_peaks() {
        let (grid, camera) = grid_at(1.5);
        let (cw, ch) = (grid.width / CELL, grid.height / CELL);
        let mut maps = vec![-10.0f32; 5 * cw * ch];
        maps[5 * cw + 5] = 2.0; // left, strong
        maps[5 * cw + 6] = 1.0; // its neighbour: not a peak
        maps[cw * ch + 5 * cw + 5] = 1.5; // right at the same cell: the same hand
        maps[20 * cw + 25] = 1.0; // another left hand far away
        let found = decode(&maps, (cw, ch), &grid, &camera, 0.5);
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found.iter().all(|d| d.side == Side::Left));
        assert!(found[0].score > found[1].score);
    }

    #[test]
    fn no_more_than_the_cap_are_reported() {
        let (grid, camera) = grid_at(1.0);
        let (cw, ch) = (grid.width / CELL, grid.height / CELL);
        let mut maps = vec![-10.0f32; 5 * cw * ch];
        for y in (0..ch).step_by(2) {
            for x in (0..cw).step_by(2) {
                maps[y * cw + x] = 1.0;
            }
        }
        let found = decode(&maps, (cw, ch), &grid, &camera, 0.5);
        assert_eq!(found.len(), MAX_DETECTIONS);
    }
}
