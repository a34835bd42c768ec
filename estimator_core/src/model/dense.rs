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
//! that aligns the canonical palm with the voted one against the true rotation, weighted in
//! centimetres per degree (the losses are `hand_training::dense`'s).

use tch::nn::{self, ModuleT};
use tch::{Kind, Tensor};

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

/// Convolutions from one input channel, `channels[i]` output channels, `kernels[i]` kernel size
/// and `dilations[i]` dilation each, zero-padded to keep their map's size, each with its batch
/// norm (named `conv{i}`, `bn{i}`): the trunk of the dense net and of the hand detector.
pub(crate) fn conv_stack(
    root: &nn::Path<'_>,
    channels: &[i64],
    kernels: &[i64],
    dilations: &[i64],
) -> Vec<(nn::Conv2D, nn::BatchNorm)> {
    let mut convs = Vec::new();
    let mut input = 1;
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
    convs
}

/// The training graph of a [`conv_stack`] on inputs `xs` in [0.05, 1] (centred first): each
/// convolution, batch norm and ReLU, the first `pools` followed by a 2×2 max-pool.
pub(crate) fn forward_stack(
    convs: &[(nn::Conv2D, nn::BatchNorm)],
    pools: usize,
    xs: &Tensor,
    train: bool,
) -> Tensor {
    let mut x = (xs - 0.5) * 2.0;
    for (i, (conv, bn)) in convs.iter().enumerate() {
        x = x.apply(conv).apply_t(bn, train).relu();
        if i < pools {
            x = x.max_pool2d_default(2);
        }
    }
    x
}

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
        let dilations: Vec<i64> = (0..channels.len())
            .map(|i| dilations.get(i).copied().unwrap_or(1))
            .collect();
        let convs = conv_stack(root, channels, kernels, &dilations);
        let input = channels.last().copied().unwrap_or(1);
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
        let x = forward_stack(&self.convs, POOLS, xs, train);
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
}

impl DenseNet {
    /// Output units → metres, `[1, 1, 3, 1]` (a crop unit is half the box side): what the
    /// training losses measure in.
    pub fn to_metres(&self) -> &Tensor {
        &self.to_metres
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::seeded;
    use tch::Device;

    fn net(vs: &nn::VarStore) -> DenseNet {
        DenseNet::new(&vs.root(), &[8, 8, 8], &[5, 3, 3], &[1, 1, 2], 0.12)
    }

    #[test]
    fn the_flat_output_is_joints_then_spreads() {
        let vs = nn::VarStore::new(Device::Cpu);
        let (net, x) = seeded(4, || {
            let net = net(&vs);
            let x = Tensor::rand(&[3, 1, 64, 64], (Kind::Float, Device::Cpu)) * 0.3 + 0.1;
            (net, x)
        });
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
