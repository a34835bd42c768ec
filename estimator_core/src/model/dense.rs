//! The dense pose network: every crop cell votes for every joint (A2J / AWR style).
//!
//! ```text
//!  64² ─conv·pool─conv·pool─► 16² ─conv(dilated)…─► 1×1 conv: per cell and joint j
//!        an offset o_j (3) and a weight logit l_j
//!  cell point p = (cell centre x, y in crop units, nearest depth of its 4×4 pixels)
//!  vote_j = p + o_j·(1, 1, s_d)          weights w_j = softmax over foreground cells of l_j
//!  joint_j = Σ w_j·vote_j                spread_j = √(Σ w_j·|vote_j − joint_j|²)  (metres)
//! ```
//!
//! Joints are in the keypoint network's units (crop x, y in `[−1, 1]`, depth in the pose
//! window's metres), so the runtime turns them into camera points like the keypoint head's, and
//! the orientation is the rotation that aligns the canonical palm with the voted palm
//! ([`crate::geometry::joints::align_rotation`]). Trained with two losses in centimetres: the
//! voted joints' distance to the truth, and every hand cell's votes' distance to it (the dense
//! signal: each hand cell is supervised for every joint); and optionally a third, the rotation
//! that aligns the canonical palm with the voted one ([`aligning_rotations`]) against the true
//! rotation ([`rotation_loss`], weighted in centimetres per degree).

use tch::nn::{self, ModuleT};
use tch::{Kind, Tensor};

use super::Loss;
use crate::{CROP_SIZE, JOINTS};

/// Side of the vote grid: the 64 px crop after two 2×2 pools.
pub const GRID: i64 = 16;
/// Pools before the vote grid.
pub const POOLS: usize = 2;
/// Metres of depth offset per unit of network output (x, y offsets are in crop units, a crop
/// half-side, 0.12 m for the 0.24 m box).
pub const DEPTH_OFFSET_SCALE_M: f64 = 0.12;
/// Cells whose nearest depth is at least this are background (the window maps them to 1.0).
const BACKGROUND: f64 = 0.99;

/// The layers of the dense network.
#[derive(Debug)]
pub struct DenseNet {
    pub(super) convs: Vec<(nn::Conv2D, nn::BatchNorm)>,
    /// Dilation of each convolution.
    pub(super) dilations: Vec<i64>,
    pub(super) head: nn::Conv2D,
    /// Crop coordinates of the cell centres, `[1, 1, 2, GRID²]`.
    grid: Tensor,
    /// Output units → metres, `[1, 1, 3, 1]`: a crop unit is half the box side.
    to_metres: Tensor,
    /// Offset outputs → crop units, `[1, 1, 3, 1]`: depth offsets are in units of
    /// [`DEPTH_OFFSET_SCALE_M`].
    offset_scale: Tensor,
}

/// One batch's forward, with what training needs beside the joints.
#[derive(Debug)]
pub struct DenseOut {
    /// Every cell's vote for every joint, `[n, J, 3, GRID²]` (crop units).
    pub votes: Tensor,
    /// Vote weights, `[n, J, GRID²]` (sum 1 over the cells).
    pub weights: Tensor,
    /// The voted joints, `[n, J, 3]`.
    pub joints: Tensor,
    /// Spread of each joint's votes, `[n, J]` (m).
    pub spread_m: Tensor,
}

impl DenseNet {
    /// `channels[i]` output channels, `kernels[i]` kernel size and `dilations[i]` dilation of
    /// convolution `i`; the first [`POOLS`] are followed by a 2×2 max-pool. `half_side_m`: half
    /// the pose box's side.
    pub fn new(
        root: &nn::Path<'_>,
        channels: &[i64],
        kernels: &[i64],
        dilations: &[i64],
        half_side_m: f64,
    ) -> Self {
        let mut convs = Vec::new();
        let mut input = 1;
        let dilations: Vec<i64> = (0..channels.len())
            .map(|i| dilations.get(i).copied().unwrap_or(1))
            .collect();
        for (i, (&c, &k)) in channels.iter().zip(kernels).enumerate() {
            let d = dilations[i];
            let config = nn::ConvConfig {
                padding: d * (k / 2),
                dilation: d,
                bias: false,
                ..Default::default()
            };
            convs.push((
                nn::conv2d(root / format!("conv{i}"), input, c, k, config),
                nn::batch_norm2d(root / format!("bn{i}"), c, Default::default()),
            ));
            input = c;
        }
        let head = nn::conv2d(
            root / "votes",
            input,
            4 * JOINTS as i64,
            1,
            Default::default(),
        );
        let to = |i: i64| (i as f64 + 0.5) * 2.0 / GRID as f64 - 1.0;
        let xs: Vec<f32> = (0..GRID * GRID).map(|c| to(c % GRID) as f32).collect();
        let ys: Vec<f32> = (0..GRID * GRID).map(|c| to(c / GRID) as f32).collect();
        let grid = Tensor::cat(&[Tensor::of_slice(&xs), Tensor::of_slice(&ys)], 0).view([
            1,
            1,
            2,
            GRID * GRID,
        ]);
        let to_metres =
            Tensor::of_slice(&[half_side_m as f32, half_side_m as f32, 1.0]).view([1, 1, 3, 1]);
        let offset_scale =
            Tensor::of_slice(&[1.0f32, 1.0, DEPTH_OFFSET_SCALE_M as f32]).view([1, 1, 3, 1]);
        Self {
            convs,
            dilations,
            head,
            grid,
            offset_scale,
            to_metres,
        }
    }

    /// Multiply–adds ×2 of one forward on one crop.
    pub fn flops(channels: &[i64], kernels: &[i64]) -> f64 {
        let mut size = CROP_SIZE as f64;
        let mut input = 1.0;
        let mut flops = 0.0;
        for (i, (&c, &k)) in channels.iter().zip(kernels).enumerate() {
            flops += 2.0 * size * size * input * c as f64 * (k * k) as f64;
            input = c as f64;
            if i < POOLS {
                size /= 2.0;
            }
        }
        flops + 2.0 * size * size * input * 4.0 * JOINTS as f64
    }

    /// The votes, weights and joints of crops `xs` (`[n, 1, 64, 64]`, values in [0.05, 1]).
    pub fn dense(&self, xs: &Tensor, train: bool) -> DenseOut {
        let mut x = (xs - 0.5) * 2.0;
        for (i, (conv, bn)) in self.convs.iter().enumerate() {
            x = x.apply(conv).apply_t(bn, train).relu();
            if i < POOLS {
                x = x.max_pool2d_default(2);
            }
        }
        self.vote(&x.apply(&self.head), xs)
    }

    /// The votes, weights and joints from the head's output maps `maps` (`[n, 4·J, GRID,
    /// GRID]`: offsets, then weight logits) for the crops `xs` they came from.
    pub fn vote(&self, maps: &Tensor, xs: &Tensor) -> DenseOut {
        let n = xs.size()[0];
        let (j, cells) = (JOINTS as i64, GRID * GRID);
        let out = maps.view([n, 4 * j, cells]);
        let offsets = out.narrow(1, 0, 3 * j).view([n, j, 3, cells]);
        let logits = out.narrow(1, 3 * j, j);
        // each cell's point: its centre and the nearest depth of its pixels
        let depth = (-(-xs).max_pool2d_default(4)).view([n, 1, 1, cells]);
        let foreground = depth
            .lt(BACKGROUND)
            .to_kind(Kind::Float)
            .view([n, 1, cells]);
        let points = Tensor::cat(&[self.grid.expand(&[n, 1, 2, cells], false), depth], 2);
        let votes = points + offsets * &self.offset_scale;
        let weights = (logits + (foreground - 1.0) * 1e4).softmax(-1, Kind::Float);
        let joints = (&votes * weights.unsqueeze(2)).sum_dim_intlist(
            Some([-1i64].as_slice()),
            false,
            Kind::Float,
        );
        let deviation = (&votes - joints.unsqueeze(-1)) * &self.to_metres;
        let spread_m =
            ((deviation
                .square()
                .sum_dim_intlist(Some([2i64].as_slice()), false, Kind::Float)
                * &weights)
                .sum_dim_intlist(Some([-1i64].as_slice()), false, Kind::Float)
                + 1e-12)
                .sqrt();
        DenseOut {
            votes,
            weights,
            joints,
            spread_m,
        }
    }

    /// The loss of a batch in centimetres: the voted joints' distance to `joints` (`[n, J, 3]`,
    /// crop units) plus the mean distance of every hand cell's votes (`hand_mask`: `[n, 1, 64,
    /// 64]`, 1 on the hand; a cell is the hand's where at least half its pixels are).
    pub fn loss(&self, out: &DenseOut, joints: &Tensor, hand_mask: &Tensor, loss: Loss) -> Tensor {
        let n = joints.size()[0];
        let cells = GRID * GRID;
        let to_cm = &self.to_metres * 100.0;
        let joint_loss =
            loss.of_differences(&((&out.joints - joints).unsqueeze(-1) * &to_cm).squeeze_dim(-1));
        let hand = hand_mask
            .avg_pool2d_default(4)
            .ge(0.5)
            .to_kind(Kind::Float)
            .view([n, 1, cells]);
        let cell_error = ((&out.votes - joints.unsqueeze(-1)) * &to_cm)
            .square()
            .sum_dim_intlist(Some([2i64].as_slice()), false, Kind::Float);
        let cell_error = match loss {
            Loss::Squared => cell_error,
            Loss::Distance => (cell_error + 1e-8).sqrt(),
        };
        let hand_cells = hand.sum(Kind::Float) * JOINTS as f64;
        let vote_loss = (cell_error * &hand).sum(Kind::Float) / hand_cells.clamp_min(1.0);
        joint_loss + vote_loss
    }
}

/// The rotations `[n, 3, 3]` of the weighted similarity transforms that best map the points
/// `from` (`[P, 3]`) onto each point set of `to` (`[n, P, 3]`), point p weighted by `weights[p]`
/// (`[P]`): Umeyama's rotation, as [`crate::geometry::joints::align_rotation`] gives it for one
/// set, differentiable for training. The points of positive weight must not be collinear.
pub fn aligning_rotations(from: &Tensor, weights: &Tensor, to: &Tensor) -> Tensor {
    let n = to.size()[0];
    let w = weights / weights.sum(Kind::Float);
    let from =
        from - (from * w.unsqueeze(1)).sum_dim_intlist(Some([0i64].as_slice()), true, Kind::Float);
    let to =
        to - (to * w.view([1, -1, 1])).sum_dim_intlist(Some([1i64].as_slice()), true, Kind::Float);
    // Σ w·q·pᵀ over the points
    let cov = (&to * w.view([1, -1, 1])).transpose(1, 2).matmul(&from);
    let (u, _, v) = cov.svd(true, true);
    // singular values come in descending order: a reflection flips the smallest's axis
    let d = u.matmul(&v.transpose(1, 2)).det();
    let ones = Tensor::ones(&[n, 2], (Kind::Float, to.device()));
    let signs = Tensor::cat(&[ones, d.view([n, 1])], 1).view([n, 1, 3]);
    (u * signs).matmul(&v.transpose(1, 2))
}

/// The loss of the rotations `rotations` against `targets` (both `[n, 3, 3]`): their chordal
/// distance ‖R − T‖ in degrees of the rotation it equals for small angles (‖R − T‖ = √2·θ),
/// the batch mean.
pub fn rotation_loss(rotations: &Tensor, targets: &Tensor) -> Tensor {
    let chordal = ((rotations - targets).square().sum_dim_intlist(
        Some([1i64, 2].as_slice()),
        false,
        Kind::Float,
    ) + 1e-10)
        .sqrt();
    chordal.mean(Kind::Float) * (180.0 / std::f64::consts::PI / std::f64::consts::SQRT_2)
}

impl DenseOut {
    /// `[n, 4·J]`: the joints (x, y, depth each), then their spreads (m): the network's output.
    pub fn flat(&self) -> Tensor {
        let n = self.joints.size()[0];
        Tensor::cat(
            &[
                self.joints.view([n, 3 * JOINTS as i64]),
                self.spread_m.shallow_clone(),
            ],
            1,
        )
    }
}

impl ModuleT for DenseNet {
    /// `[n, 4·J]`: the joints (x, y, depth each), then their spreads (m).
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.dense(xs, train).flat()
    }
}

/// Crop-unit joints of a batch as a tensor `[n, J, 3]`.
pub fn joint_targets<'a>(
    joints: impl IntoIterator<Item = &'a [[f32; 3]]>,
) -> Result<Tensor, tch::TchError> {
    let flat: Vec<f32> = joints.into_iter().flatten().flatten().copied().collect();
    Tensor::f_of_slice(&flat)?.f_view([-1, JOINTS as i64, 3])
}

/// Hand masks of a batch as a tensor `[n, 1, 64, 64]`.
pub fn mask_targets<'a>(
    masks: impl IntoIterator<Item = &'a [f32]>,
) -> Result<Tensor, tch::TchError> {
    let flat: Vec<f32> = masks.into_iter().flatten().copied().collect();
    Tensor::f_of_slice(&flat)?.f_view([-1, 1, CROP_SIZE as i64, CROP_SIZE as i64])
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    fn net(vs: &nn::VarStore) -> DenseNet {
        DenseNet::new(&vs.root(), &[8, 8, 8], &[5, 3, 3], &[1, 1, 2], 0.12)
    }

    #[test]
    fn votes_are_weighted_means_over_foreground_cells_and_the_loss_is_zero_at_the_truth() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = net(&vs);
        // background everywhere but a square of hand at 0.27
        let x = Tensor::ones(&[2, 1, 64, 64], (Kind::Float, Device::Cpu));
        let _ = x.narrow(2, 20, 16).narrow(3, 24, 12).fill_(0.27);
        let out = tch::no_grad(|| net.dense(&x, false));
        assert_eq!(out.votes.size(), [2, JOINTS as i64, 3, GRID * GRID]);
        let w = &out.weights;
        let total = w.sum_dim_intlist(Some([-1i64].as_slice()), false, Kind::Float);
        assert!(total.allclose(&total.ones_like(), 1e-5, 1e-5, false));
        // the cells outside the square carry no weight
        let inside = Tensor::zeros(&[GRID, GRID], (Kind::Float, Device::Cpu));
        let _ = inside.narrow(0, 5, 4).narrow(1, 6, 3).fill_(1.0);
        let outside_mask: Tensor = 1.0 - inside.view([1, 1, GRID * GRID]);
        let outside = (w * outside_mask).sum(Kind::Float).double_value(&[]);
        assert!(outside < 1e-6, "{outside}");
        let again = (&out.votes * w.unsqueeze(2)).sum_dim_intlist(
            Some([-1i64].as_slice()),
            false,
            Kind::Float,
        );
        assert!(again.allclose(&out.joints, 1e-5, 1e-6, false));
        // the vote spread is zero only when every vote agrees: here it is not
        assert!(out.spread_m.min().double_value(&[]) > 0.0);

        // losses: zero where every vote is the truth, positive at these random ones
        let mask = x.lt(0.5).to_kind(Kind::Float);
        for loss in Loss::ALL {
            let l = net.loss(&out, &out.joints, &mask, loss).double_value(&[]);
            assert!(l > 0.01, "the cells' votes disagree with their mean: {l}");
            let agreeing = DenseOut {
                votes: out.joints.unsqueeze(-1).expand_as(&out.votes),
                weights: out.weights.shallow_clone(),
                joints: out.joints.shallow_clone(),
                spread_m: out.spread_m.shallow_clone(),
            };
            assert!(
                net.loss(&agreeing, &out.joints, &mask, loss)
                    .double_value(&[])
                    < 1e-2
            );
        }
    }

    #[test]
    fn aligning_rotations_are_umeyamas_and_have_gradients() {
        use crate::geometry::joints::align_rotation;
        use nalgebra::{Point3, Rotation3, Vector3};
        tch::manual_seed(5);
        let from = Tensor::randn(&[9, 3], (Kind::Float, Device::Cpu)) * 0.05;
        let to =
            (Tensor::randn(&[4, 9, 3], (Kind::Float, Device::Cpu)) * 0.05).set_requires_grad(true);
        let ones = Tensor::ones(&[9], (Kind::Float, Device::Cpu));
        let wrist: [f64; 9] = [8.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let weighted = Tensor::of_slice(&wrist.map(|v| v as f32));
        let got = aligning_rotations(&from, &ones, &to);
        let got_weighted = aligning_rotations(&from, &weighted, &to);
        let point = |t: &Tensor, i: i64| {
            let v = Vec::<f32>::from(t.get(i));
            Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
        };
        for n in 0..4 {
            let f: Vec<_> = (0..9).map(|i| point(&from, i)).collect();
            let t: Vec<_> = (0..9).map(|i| point(&to.get(n).detach(), i)).collect();
            for (got, weights) in [(&got, [1.0; 9]), (&got_weighted, wrist)] {
                let want = align_rotation(&f, &t, &weights).unwrap();
                let m = Vec::<f32>::from(got.get(n).detach().view([9]));
                let m = nalgebra::Matrix3::from_row_iterator(m.iter().map(|v| f64::from(*v)));
                assert!((m - want.matrix()).norm() < 1e-4, "{m} against {want}");
            }
            // the weights change the fit of these random points
            let unweighted = align_rotation(&f, &t, &[1.0; 9]).unwrap();
            let heavy_wrist = align_rotation(&f, &t, &wrist).unwrap();
            assert!(unweighted.angle_to(&heavy_wrist) > 1e-3);
        }
        // a rotated, scaled and moved copy gives back the rotation: the loss is zero there
        let r = Rotation3::from_axis_angle(&Vector3::y_axis(), 2.5);
        let rm: Vec<f32> = r.matrix().transpose().iter().map(|v| *v as f32).collect();
        let copy = (from.matmul(&Tensor::of_slice(&rm).view([3, 3]).transpose(0, 1)) * 1.3 + 0.2)
            .unsqueeze(0);
        let target = Tensor::of_slice(&rm).view([1, 3, 3]);
        let at_truth =
            rotation_loss(&aligning_rotations(&from, &weighted, &copy), &target).double_value(&[]);
        assert!(at_truth < 0.05, "{at_truth}");
        // an error of θ is 2·sin(θ/2) radians in these units, θ for small angles
        let loss = rotation_loss(
            &got,
            &got.detach().matmul(&target.expand(&[4, 3, 3], false)),
        );
        let want = (2.0 * (2.5f64 / 2.0).sin()).to_degrees();
        assert!(
            (loss.double_value(&[]) - want).abs() < 0.01,
            "{loss} against {want}"
        );
        loss.backward();
        let grad = to.grad();
        assert!(grad.isfinite().all().int64_value(&[]) != 0);
        assert!(grad.abs().sum(Kind::Float).double_value(&[]) > 0.0);
    }

    #[test]
    fn the_flat_output_is_joints_then_spreads() {
        tch::manual_seed(4);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = net(&vs);
        let x = Tensor::rand(&[3, 1, 64, 64], (Kind::Float, Device::Cpu)) * 0.3 + 0.1;
        let flat = tch::no_grad(|| net.forward_t(&x, false));
        let out = tch::no_grad(|| net.dense(&x, false));
        assert_eq!(flat.size(), [3, 4 * JOINTS as i64]);
        assert!(flat.narrow(1, 0, 3 * JOINTS as i64).allclose(
            &out.joints.view([3, -1]),
            1e-6,
            1e-6,
            false
        ));
        assert!(flat.narrow(1, 3 * JOINTS as i64, JOINTS as i64).allclose(
            &out.spread_m,
            1e-6,
            1e-6,
            false
        ));
    }
}
