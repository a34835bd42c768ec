//! The detector's targets and loss (CenterNet's): a Gaussian bump per hand on its side's score
//! map, a focal loss on the scores, L1 losses on the centre's offset in its cell and on its
//! depth's offset from the grid's reference depth.
//!
//! ```text
//!  frame grid ──random window of TRAIN_W × TRAIN_H (padded with "nothing measured"),
//!               or its mirror image with the sides swapped──► input
//!  hand (≥ MIN_VISIBLE_PX measured pixels, centre on the image) ──► score target
//!    exp(−d²/2σ²) around its cell on its side's map, 1 at the cell, σ = max(0.5, r/2) cells
//!    (r: the hand's 9 cm radius in cells); offsets and depth at that cell
//!  hand with fewer pixels ──► neither a hand nor background: its cells are not scored
//! ```

use std::path::Path;

use estimator_core::detect::{DetectorModel, Grid, CELL, DEPTH_OFFSET_SCALE_M};
use estimator_core::model::ModelError;
use estimator_core::{PinholeCamera, Side};
use nalgebra::Point3;
use tch::{Kind, Tensor};

/// Training window, grid pixels (multiples of [`CELL`]).
pub const TRAIN_W: usize = 160;
pub const TRAIN_H: usize = 128;
/// A hand counts when the sensor measured at least this many of its pixels.
pub const MIN_VISIBLE_PX: usize = 30;
/// The hand's radius for the score bump's size (m).
const HAND_RADIUS_M: f64 = 0.09;

/// What training knows of one hand in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTarget {
    pub side: Side,
    pub center: Point3<f64>,
    pub visible_px: usize,
}

/// One training window with its targets.
#[derive(Debug, Clone)]
pub struct DetectorSample {
    /// `TRAIN_H × TRAIN_W` network input.
    pub input: Vec<f32>,
    /// `2 × cells` score targets (left, right).
    pub heat: Vec<f32>,
    /// `cells` weights of the score loss (0 around hands too small to count).
    pub weight: Vec<f32>,
    /// Per counted hand: its cell index, offsets (cells) and depth offset (output units, `NaN`
    /// where the grid has no reference depth there).
    pub peaks: Vec<(usize, [f32; 3])>,
}

fn cells() -> (usize, usize) {
    (TRAIN_W / CELL, TRAIN_H / CELL)
}

impl DetectorSample {
    /// The window of `grid` at grid offset `(x0, y0)` (may be negative or run past the grid:
    /// padded), mirrored left–right with `mirror`, and its targets for `hands`.
    pub fn new(
        grid: &Grid,
        camera: &PinholeCamera,
        hands: &[HandTarget],
        origin: (i64, i64),
        mirror: bool,
    ) -> Self {
        let (x0, y0) = origin;
        let w = TRAIN_W as i64;
        // window column → grid column
        let column = |x: i64| if mirror { x0 + w - 1 - x } else { x0 + x };
        let values = grid.input();
        let mut input = vec![1.0f32; TRAIN_W * TRAIN_H];
        for y in 0..TRAIN_H {
            let gy = y0 + y as i64;
            if gy < 0 || gy >= grid.height as i64 {
                continue;
            }
            for x in 0..TRAIN_W {
                let gx = column(x as i64);
                if gx >= 0 && gx < grid.width as i64 {
                    input[y * TRAIN_W + x] = values[gy as usize * grid.width + gx as usize];
                }
            }
        }
        let (cw, ch) = cells();
        let mut heat = vec![0.0f32; 2 * cw * ch];
        let mut weight = vec![1.0f32; cw * ch];
        let mut peaks = Vec::new();
        let focal = grid.focal_px(camera);
        for h in hands {
            let Ok(p) = camera.project(&h.center) else {
                continue;
            };
            let g = grid.from_pixel(&p);
            // window coordinates (continuous): a mirrored column x maps to w − x
            let wx = if mirror {
                (x0 + w) as f64 - g.x
            } else {
                g.x - x0 as f64
            };
            let wy = g.y - y0 as f64;
            let (cx, cy) = (wx / CELL as f64, wy / CELL as f64);
            let on_image = camera.contains(&p);
            let side = if mirror { h.side.mirrored() } else { h.side };
            let radius = HAND_RADIUS_M * focal / h.center.z / CELL as f64;
            if h.visible_px < MIN_VISIBLE_PX || !on_image {
                if h.visible_px > 0 {
                    let reach = radius.max(1.0).ceil() as i64;
                    for_cells_near(cx, cy, reach, |i, _| weight[i] = 0.0);
                }
                continue;
            }
            let sigma = (radius / 2.0).max(0.5);
            let channel = usize::from(side == Side::Right);
            let reach = (3.0 * sigma).ceil() as i64;
            for_cells_near(cx, cy, reach, |i, d2| {
                let v = (-d2 / (2.0 * sigma * sigma)).exp() as f32;
                let t = &mut heat[channel * cw * ch + i];
                *t = t.max(v);
            });
            let (ix, iy) = (cx.floor(), cy.floor());
            if ix < 0.0 || iy < 0.0 || ix >= cw as f64 || iy >= ch as f64 {
                continue;
            }
            let i = iy as usize * cw + ix as usize;
            heat[channel * cw * ch + i] = 1.0;
            // the reference depth is read where the detector will read it: at the centre
            let depth = grid.reference_depth(&g).map_or(f32::NAN, |r| {
                ((h.center.z - f64::from(r)) / DEPTH_OFFSET_SCALE_M).clamp(-3.0, 3.0) as f32
            });
            peaks.push((i, [(cx - ix - 0.5) as f32, (cy - iy - 0.5) as f32, depth]));
        }
        Self {
            input,
            heat,
            weight,
            peaks,
        }
    }
}

/// Calls `f(cell index, squared distance in cells)` for every cell of the window within
/// `reach` cells of the continuous cell position `(cx, cy)`.
fn for_cells_near(cx: f64, cy: f64, reach: i64, mut f: impl FnMut(usize, f64)) {
    let (cw, ch) = cells();
    let (ix, iy) = (cx.floor() as i64, cy.floor() as i64);
    for y in (iy - reach).max(0)..=(iy + reach).min(ch as i64 - 1) {
        for x in (ix - reach).max(0)..=(ix + reach).min(cw as i64 - 1) {
            let d2 = (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2);
            f(y as usize * cw + x as usize, d2);
        }
    }
}

/// The detector's loss on `samples` (training mode with `train`): the focal loss on the scores
/// plus the offsets' and the depth's L1, each per counted hand.
pub fn loss(model: &DetectorModel, samples: &[DetectorSample], train: bool) -> Tensor {
    use tch::nn::ModuleT;
    let n = samples.len() as i64;
    let (cw, ch) = cells();
    let plane = (cw * ch) as i64;
    let stack = |f: &dyn Fn(&DetectorSample) -> &[f32]| {
        let flat: Vec<f32> = samples.iter().flat_map(|s| f(s).iter().copied()).collect();
        Tensor::of_slice(&flat)
    };
    let xs = stack(&|s| &s.input).view([n, 1, TRAIN_H as i64, TRAIN_W as i64]);
    let heat = stack(&|s| &s.heat).view([n, 2, plane]);
    let weight = stack(&|s| &s.weight).view([n, 1, plane]);
    let maps = model.net.forward_t(&xs, train).view([n, 5, plane]);
    let logits = maps.narrow(1, 0, 2);
    let p = logits.sigmoid();
    let positive = heat.eq(1.0).to_kind(Kind::Float);
    let log_p = logits.log_sigmoid();
    let log_not_p = (-&logits).log_sigmoid();
    let not_p: Tensor = 1.0 - &p;
    let pos_loss = -(&positive * not_p.square() * log_p);
    let negative: Tensor = 1.0 - &positive;
    let background: Tensor = 1.0 - &heat;
    let neg_loss = -(negative * background.pow_tensor_scalar(4) * p.square() * log_not_p);
    let hands = samples.iter().map(|s| s.peaks.len()).sum::<usize>().max(1) as f64;
    let focal = ((pos_loss + neg_loss) * weight).sum(Kind::Float) / hands;
    let (mut b, mut c, mut targets, mut has_depth) = (vec![], vec![], vec![], vec![]);
    for (k, s) in samples.iter().enumerate() {
        for (i, t) in &s.peaks {
            b.push(k as i64);
            c.push(*i as i64);
            targets.extend_from_slice(&[t[0], t[1], if t[2].is_nan() { 0.0 } else { t[2] }]);
            has_depth.push(if t[2].is_nan() { 0.0f32 } else { 1.0 });
        }
    }
    if b.is_empty() {
        return focal;
    }
    let k = b.len() as i64;
    let picked = maps
        .narrow(1, 2, 3)
        .index(&[Some(Tensor::of_slice(&b)), None, Some(Tensor::of_slice(&c))])
        .view([k, 3]);
    let targets = Tensor::of_slice(&targets).view([k, 3]);
    let has_depth = Tensor::of_slice(&has_depth).view([k, 1]);
    let mask = Tensor::cat(
        &[has_depth.ones_like(), has_depth.ones_like(), has_depth],
        1,
    );
    let regression = ((picked - targets).abs() * mask).sum(Kind::Float) / hands;
    focal + regression
}

/// Writes the detector's weights and its metadata beside them.
pub fn save(model: &DetectorModel, path: &Path) -> Result<(), ModelError> {
    crate::files::save_with_metadata(&model.vs, &model.meta, path)
}

/// The window origins that keep a frame's grid in view: a random one where the grid is larger
/// than the window, the grid centred in it where smaller. `u` and `v` in [0, 1).
pub fn window_origin(grid: &Grid, u: f64, v: f64) -> (i64, i64) {
    let place = |size: usize, window: usize, t: f64| {
        if size >= window {
            ((size - window) as f64 * t).floor() as i64
        } else {
            -(((window - size) as f64 * t).floor() as i64)
        }
    };
    (
        place(grid.width, TRAIN_W, u),
        place(grid.height, TRAIN_H, v),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::detect::{decode, DetectorMeta};
    use estimator_core::DepthView;
    use nalgebra::Point2;
    use tch::nn::OptimizerConfig;

    fn scene() -> (Grid, PinholeCamera, Vec<HandTarget>) {
        let camera = PinholeCamera::xtion_vga();
        let mut mm = vec![3000u16; 640 * 480];
        // a hand-sized patch at 1.5 m around pixel (200, 240)
        for y in 230..250 {
            for x in 190..210 {
                mm[y * 640 + x] = 1500;
            }
        }
        let grid = Grid::new(&DepthView::millimetres(640, 480, &mm).unwrap(), &camera).unwrap();
        let center = camera.unproject(&Point2::new(200.0, 240.0), 1.52);
        let hands = vec![
            HandTarget {
                side: Side::Left,
                center,
                visible_px: 400,
            },
            HandTarget {
                side: Side::Right,
                center: camera.unproject(&Point2::new(500.0, 100.0), 2.0),
                visible_px: 5,
            },
        ];
        (grid, camera, hands)
    }

    #[test]
    fn the_targets_decode_to_the_hand_and_a_mirror_swaps_its_side() {
        let (grid, camera, hands) = scene();
        for mirror in [false, true] {
            let s = DetectorSample::new(&grid, &camera, &hands, (0, 0), mirror);
            assert_eq!(s.peaks.len(), 1);
            let (cw, ch) = cells();
            // the targets as network outputs: logits ±, offsets, depth
            let mut maps = vec![-20.0f32; 5 * cw * ch];
            for c in 0..2 {
                for i in 0..cw * ch {
                    if s.heat[c * cw * ch + i] >= 1.0 {
                        maps[c * cw * ch + i] = 20.0;
                    }
                }
            }
            let (i, t) = s.peaks[0];
            for k in 0..3 {
                maps[(2 + k) * cw * ch + i] = t[k];
            }
            // decode on a window-sized grid of the same frame (the window is the frame's
            // top-left, unmirrored): check the side and, unmirrored, the position
            let window = Grid {
                width: TRAIN_W,
                height: TRAIN_H,
                depth_m: (0..TRAIN_W * TRAIN_H)
                    .map(|j| {
                        let (x, y) = (j % TRAIN_W, j / TRAIN_W);
                        let x = if mirror { TRAIN_W - 1 - x } else { x };
                        grid.at(x as i64, y as i64).unwrap_or(f32::NAN)
                    })
                    .collect(),
                ..grid.clone()
            };
            let found = decode(&maps, (cw, ch), &window, &camera, 0.5);
            assert_eq!(found.len(), 1);
            let expected = if mirror { Side::Right } else { Side::Left };
            assert_eq!(found[0].side, expected);
            if !mirror {
                assert!((found[0].pixel - Point2::new(200.0, 240.0)).norm() < 1e-3);
                assert!((found[0].position_in_camera - hands[0].center).norm() < 1e-3);
            }
            // the barely visible hand is neither scored nor a target
            assert!(s.weight.contains(&0.0));
        }
    }

    #[test]
    fn the_loss_falls_on_one_window() {
        tch::manual_seed(1);
        let (grid, camera, hands) = scene();
        let samples = vec![DetectorSample::new(&grid, &camera, &hands, (0, 0), false)];
        let mut model = DetectorModel::new(DetectorMeta {
            conv_channels: vec![8, 8, 8],
            conv_kernels: vec![3; 3],
            conv_dilations: vec![1, 1, 2],
            ..DetectorMeta::default()
        });
        let mut opt = tch::nn::Adam::default().build(&model.vs, 1e-2).unwrap();
        let first = loss(&model, &samples, true).double_value(&[]);
        for _ in 0..60 {
            let l = loss(&model, &samples, true);
            opt.backward_step(&l);
        }
        let last = loss(&model, &samples, true).double_value(&[]);
        assert!(last < first * 0.5, "{first} → {last}");
        model.prepare_inference().unwrap();
    }
}
