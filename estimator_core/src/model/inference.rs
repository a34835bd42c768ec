//! The inference form of a network: batch norm folded, weights in oneDNN's layout.

use tch::nn;
use tch::{Device, Kind, Tensor};

use crate::CROP_SIZE;

use super::meta::*;

/// The inference form of a [`Network`](super::Network), built once from its weights: every layer a convolution
/// (each batch norm folded into the convolution before it; the fully connected layers as
/// convolutions whose kernel covers their whole input), and where libtorch has oneDNN (mkldnn),
/// the weights reordered once into oneDNN's blocked layout, so that a forward runs on oneDNN from
/// the input to the outputs. That keeps OpenBLAS, whose own threads compete with libtorch's
/// OpenMP threads, out of inference altogether (docs/performance.md). ReLU is applied after
/// the max-pool, which it commutes with, on a quarter of the values. Same outputs as the
/// training graph in evaluation mode, to float rounding (tested).
#[derive(Debug)]
pub struct InferenceNet {
    pub(super) layers: Vec<Layer>,
    onednn: bool,
    /// The holistic form's outputs are a vector per crop, the dense form's its vote maps.
    flatten: bool,
}

#[derive(Debug)]
pub(super) struct Layer {
    pub(super) weight: Tensor,
    bias: Tensor,
    padding: i64,
    dilation: i64,
    pool: bool,
    relu: bool,
}

impl Layer {
    /// A convolution that keeps its map's size (padding = dilation × half its kernel), or with
    /// `dilation` `None` a fully connected layer: no padding, its kernel covers its input. With
    /// `onednn`, its weights in oneDNN's layout.
    fn new(
        weight: &Tensor,
        bias: &Tensor,
        dilation: Option<i64>,
        pool: bool,
        relu: bool,
        onednn: bool,
    ) -> Result<Self, ModelError> {
        let padding = dilation.map_or(0, |d| d * (weight.size()[2] / 2));
        let dilation = dilation.unwrap_or(1);
        let (weight, bias) = (flush_negligible(weight)?, flush_negligible(bias)?);
        let (weight, bias) = if onednn {
            let (p, d) = ([padding, padding], [dilation, dilation]);
            (
                weight
                    .f_to_mkldnn(Kind::Float)?
                    .f_mkldnn_reorder_conv2d_weight(&p, &[1, 1], &d, 1)?,
                bias.f_to_mkldnn(Kind::Float)?,
            )
        } else {
            (weight, bias)
        };
        Ok(Self {
            weight,
            bias,
            padding,
            dilation,
            pool,
            relu,
        })
    }
}

/// Weights below this size are set to zero in the inference form. Weight decay drives the
/// weights training leaves unused towards zero: the shipped localization net has two thirds of
/// its weights below 1e-30, a fifth of them denormal, and denormal operands (and the denormal
/// products of tiny weights) cost x86 CPUs many times a normal multiply: on some x86 CPUs the
/// localization forward took 8× longer for it (docs/performance.md). Their share of any
/// output is below 1e-28.
pub const NEGLIGIBLE_WEIGHT: f64 = 1e-30;

fn flush_negligible(t: &Tensor) -> Result<Tensor, ModelError> {
    Ok(t * t.f_abs()?.f_ge(NEGLIGIBLE_WEIGHT)?.f_to_kind(Kind::Float)?)
}

/// `nn::BatchNormConfig::default().eps`, which [`Network`](super::Network) uses.
const BATCH_NORM_EPS: f64 = 1e-5;

/// The weight and bias of `conv` followed by `bn` in evaluation mode, as one convolution.
fn fold_batch_norm(conv: &nn::Conv2D, bn: &nn::BatchNorm) -> Result<(Tensor, Tensor), ModelError> {
    let scale = bn
        .ws
        .as_ref()
        .map_or_else(|| bn.running_var.ones_like(), Tensor::shallow_clone)
        / (&bn.running_var + BATCH_NORM_EPS).f_sqrt()?;
    let shift = bn
        .bs
        .as_ref()
        .map_or_else(|| bn.running_mean.zeros_like(), Tensor::shallow_clone);
    let weight = (&conv.ws * scale.f_view([-1, 1, 1, 1])?).f_contiguous()?;
    let bias = (shift - &bn.running_mean * &scale).f_contiguous()?;
    Ok((weight, bias))
}

impl InferenceNet {
    /// The inference form of the holistic shape: `convs` (each with its batch norm, a 2×2
    /// max-pool and ReLU), then `fc1` (ReLU) and `fc2`, as convolutions over their whole input.
    /// Its outputs are a vector per crop.
    pub fn holistic(
        convs: &[(nn::Conv2D, nn::BatchNorm)],
        fc1: &nn::Linear,
        fc2: &nn::Linear,
        onednn: bool,
    ) -> Result<Self, ModelError> {
        tch::no_grad(|| {
            let layer =
                |weight: Tensor, bias: Tensor, dilation: Option<i64>, pool: bool, relu: bool| {
                    Layer::new(&weight, &bias, dilation, pool, relu, onednn)
                };
            let mut layers = Vec::new();
            for (conv, bn) in convs {
                let (weight, bias) = fold_batch_norm(conv, bn)?;
                layers.push(layer(weight, bias, Some(1), true, true)?);
            }
            let channels = convs.last().map_or(1, |(c, _)| c.ws.size()[0]);
            let size = CROP_SIZE as i64 >> convs.len();
            for (fc, input, relu) in [
                (fc1, [channels, size, size], true),
                (fc2, [fc1.ws.size()[0], 1, 1], false),
            ] {
                let outputs = fc.ws.size()[0];
                let bias = fc.bs.as_ref().map_or_else(
                    || Tensor::zeros(&[outputs], (Kind::Float, Device::Cpu)),
                    Tensor::copy,
                );
                let weight = fc
                    .ws
                    .f_reshape(&[outputs, input[0], input[1], input[2]])?
                    .f_contiguous()?;
                layers.push(layer(weight, bias, None, false, relu)?);
            }
            Ok(Self {
                layers,
                onednn,
                flatten: true,
            })
        })
    }

    /// The inference form of a fully convolutional stack: `convs` (each with its batch norm and
    /// `dilations[i]`, the first `pools` followed by a 2×2 max-pool, all by ReLU), then the 1×1
    /// `head` with no activation. Its outputs are the head's maps.
    pub fn conv_stack(
        convs: &[(nn::Conv2D, nn::BatchNorm)],
        dilations: &[i64],
        pools: usize,
        head: &nn::Conv2D,
        onednn: bool,
    ) -> Result<Self, ModelError> {
        tch::no_grad(|| {
            let mut layers = Vec::new();
            for (i, (conv, bn)) in convs.iter().enumerate() {
                let (weight, bias) = fold_batch_norm(conv, bn)?;
                let d = dilations.get(i).copied().unwrap_or(1);
                layers.push(Layer::new(
                    &weight,
                    &bias,
                    Some(d),
                    i < pools,
                    true,
                    onednn,
                )?);
            }
            let bias = head.bs.as_ref().map_or_else(
                || Tensor::zeros(&[head.ws.size()[0]], (Kind::Float, Device::Cpu)),
                Tensor::copy,
            );
            layers.push(Layer::new(
                &head.ws.f_contiguous()?,
                &bias,
                Some(1),
                false,
                false,
                onednn,
            )?);
            Ok(Self {
                layers,
                onednn,
                flatten: false,
            })
        })
    }

    /// Whether it runs on oneDNN.
    pub fn onednn(&self) -> bool {
        self.onednn
    }

    /// Forward of `xs` (n × 1 × 64 × 64, inputs in [0.05, 1]) → n × outputs (the holistic
    /// form) or the vote maps, n × 4·J × 16 × 16 (the dense form).
    pub fn forward(&self, xs: &Tensor) -> Result<Tensor, ModelError> {
        tch::no_grad(|| {
            let mut x = (xs - 0.5) * 2.0;
            if self.onednn {
                x = x.f_to_mkldnn(Kind::Float)?;
            }
            for l in &self.layers {
                let (p, d) = ([l.padding, l.padding], [l.dilation, l.dilation]);
                x = if self.onednn {
                    x.f_mkldnn_convolution(&l.weight, Some(&l.bias), &p, &[1, 1], &d, 1)?
                } else {
                    x.f_conv2d(&l.weight, Some(&l.bias), &[1, 1], &p, &d, 1)?
                };
                if l.pool {
                    x = x.f_max_pool2d(&[2, 2], &[2, 2], &[0, 0], &[1, 1], false)?;
                }
                if l.relu {
                    x = x.f_relu_()?;
                }
            }
            if self.onednn {
                x = x.f_to_dense(Kind::Float)?;
            }
            if self.flatten {
                x = x.f_flatten(1, -1)?;
            }
            Ok(x)
        })
    }
}
