//! The detector network and its file: `detector.ot` (weights) + `detector.json` (metadata).
//!
//! ```text
//!  grid (1 × H × W, depth / 5 m) ─conv3·16─pool─conv3·24─pool─conv3·48─conv3·48 (dil 2)
//!      ─conv3·48 (dil 4)─conv3·48 (dil 8)─1×1 conv ─► per cell of 4×4 grid pixels:
//!      left and right hand logits, the centre's offset in the cell (x, y), its depth's
//!      offset from the grid's reference depth (in 0.1 m)
//! ```
//! The receptive field spans about 130 grid pixels (1.1 m at 1 m): wide enough to see the arm
//! and shoulder that tell a left hand from a right one.

use std::path::Path;

use serde::{Deserialize, Serialize};
use tch::nn::{self, ModuleT};
use tch::{Device, Kind, Tensor};

use super::grid::CELL;
use crate::model::dense::{conv_stack, forward_stack};
use crate::model::net::{load_weights, read_metadata, weights_file_bytes};
use crate::model::{InferenceNet, MetaError, ModelError};

/// Output maps per cell: two hand logits, two centre offsets, one depth offset.
pub const OUTPUTS: i64 = 5;
/// 2×2 max-pools after the first convolutions: a cell is 4×4 grid pixels.
pub const POOLS: usize = 2;
/// Metres of depth offset per unit of output.
pub const DEPTH_OFFSET_SCALE_M: f64 = 0.1;
/// The metadata format this build reads.
pub const DETECTOR_FORMAT: u32 = 1;
/// The detector's file name in a models directory.
pub const DETECTOR_FILE: &str = "detector.ot";

/// What a detector file says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorMeta {
    pub format: u32,
    pub conv_channels: Vec<i64>,
    pub conv_kernels: Vec<i64>,
    pub conv_dilations: Vec<i64>,
    /// Hands scoring at least this are reported.
    pub threshold: f64,
    /// How it was trained (free-form, for people).
    #[serde(default)]
    pub training: serde_json::Value,
}

impl Default for DetectorMeta {
    /// The shipped shape.
    fn default() -> Self {
        Self {
            format: DETECTOR_FORMAT,
            conv_channels: vec![16, 24, 48, 48, 48, 48],
            conv_kernels: vec![3; 6],
            conv_dilations: vec![1, 1, 1, 2, 4, 8],
            threshold: 0.4,
            training: serde_json::json!({}),
        }
    }
}

impl DetectorMeta {
    /// Whether the shape is one this build can run.
    pub fn validate(&self) -> Result<(), MetaError> {
        let n = self.conv_channels.len();
        if self.format != DETECTOR_FORMAT {
            return Err(MetaError(format!(
                "format {} is not the supported {DETECTOR_FORMAT}",
                self.format
            )));
        }
        if !(POOLS + 1..=12).contains(&n)
            || self.conv_kernels.len() != n
            || self.conv_dilations.len() != n
        {
            return Err(MetaError(format!(
                "{n} convolutions with {} kernels and {} dilations: expected {} to 12 of each",
                self.conv_kernels.len(),
                self.conv_dilations.len(),
                POOLS + 1
            )));
        }
        let bad = |v: &[i64], lo: i64, hi: i64| v.iter().any(|&x| !(lo..=hi).contains(&x));
        if bad(&self.conv_channels, 1, 512)
            || bad(&self.conv_dilations, 1, 32)
            || self
                .conv_kernels
                .iter()
                .any(|&k| !(1..=7).contains(&k) || k % 2 == 0)
        {
            return Err(MetaError(
                "channels must be 1–512, kernels odd 1–7, dilations 1–32".into(),
            ));
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(MetaError(format!(
                "threshold {} is not a score in (0, 1)",
                self.threshold
            )));
        }
        Ok(())
    }

    /// Weights of the shape (for the file size check).
    pub fn weights(&self) -> f64 {
        let mut input = 1;
        let mut n = 0;
        for (&c, &k) in self.conv_channels.iter().zip(&self.conv_kernels) {
            n += input * c * k * k + 4 * c;
            input = c;
        }
        (n + input * OUTPUTS + OUTPUTS) as f64
    }

    /// Multiply–adds ×2 per grid pixel.
    pub fn flops_per_grid_pixel(&self) -> f64 {
        let mut input = 1.0;
        let mut area = 1.0;
        let mut flops = 0.0;
        for (i, (&c, &k)) in self
            .conv_channels
            .iter()
            .zip(&self.conv_kernels)
            .enumerate()
        {
            flops += 2.0 * area * input * c as f64 * (k * k) as f64;
            input = c as f64;
            if i < POOLS {
                area /= 4.0;
            }
        }
        flops + 2.0 * area * input * OUTPUTS as f64
    }
}

/// The detector's layers.
#[derive(Debug)]
pub struct DetectorNet {
    pub convs: Vec<(nn::Conv2D, nn::BatchNorm)>,
    pub dilations: Vec<i64>,
    pub head: nn::Conv2D,
}

impl DetectorNet {
    pub fn new(root: &nn::Path<'_>, meta: &DetectorMeta) -> Self {
        let convs = conv_stack(
            root,
            &meta.conv_channels,
            &meta.conv_kernels,
            &meta.conv_dilations,
        );
        let input = meta.conv_channels.last().copied().unwrap_or(1);
        let head = nn::conv2d(root / "head", input, OUTPUTS, 1, Default::default());
        Self {
            convs,
            dilations: meta.conv_dilations.clone(),
            head,
        }
    }
}

impl ModuleT for DetectorNet {
    /// Grids `xs` (`[n, 1, H, W]`, values in [0.05, 1], sides multiples of 4) → maps
    /// `[n, 5, H/4, W/4]`.
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        forward_stack(&self.convs, POOLS, xs, train).apply(&self.head)
    }
}

/// A detector: its weights, metadata and inference form.
#[derive(Debug)]
pub struct DetectorModel {
    pub vs: nn::VarStore,
    pub net: DetectorNet,
    pub meta: DetectorMeta,
    inference: Option<InferenceNet>,
}

fn file_err(
    path: &Path,
    source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> ModelError {
    ModelError::file(path, source)
}

impl DetectorModel {
    /// A freshly initialised detector (seeded by the caller through `tch::manual_seed`).
    pub fn new(meta: DetectorMeta) -> Self {
        let vs = nn::VarStore::new(Device::Cpu);
        let net = DetectorNet::new(&vs.root(), &meta);
        Self {
            vs,
            net,
            meta,
            inference: None,
        }
    }

    /// Loads `path` (weights) and its `.json` metadata, checking both as the pose models are
    /// checked: regular files within their size limits, a shape this build runs, a weights
    /// file large enough for it, a valid archive, finite weights.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let mp = path.with_extension("json");
        let text = read_metadata(&mp)?;
        let meta: DetectorMeta = serde_json::from_slice(&text)
            .map_err(|e| file_err(&mp, format!("not valid detector metadata: {e}")))?;
        meta.validate().map_err(|e| file_err(&mp, e))?;
        let bytes = weights_file_bytes(path)?;
        let mut this = Self::new(meta);
        let weights = this.meta.weights();
        load_weights(&mut this.vs, path, bytes, weights)?;
        this.prepare_inference()?;
        Ok(this)
    }

    /// Builds the inference form from the current weights: oneDNN where it gives the training
    /// graph's maps on a probe grid, the folded dense form otherwise.
    pub fn prepare_inference(&mut self) -> Result<(), ModelError> {
        self.inference = None;
        let side = 8 * CELL as i64;
        let probe =
            tch::no_grad(|| Tensor::f_rand(&[1, 1, side, side], (Kind::Float, Device::Cpu)))?;
        let expected = tch::no_grad(|| self.net.forward_t(&probe, false));
        let form = |onednn| {
            InferenceNet::conv_stack(
                &self.net.convs,
                &self.net.dilations,
                POOLS,
                &self.net.head,
                onednn,
            )
        };
        let agrees = |f: &InferenceNet| {
            f.forward(&probe)
                .map(|y| y.allclose(&expected, 1e-4, 1e-4, false))
                .unwrap_or(false)
        };
        self.inference = Some(match form(true).ok().filter(agrees) {
            Some(f) => f,
            None => form(false)?,
        });
        Ok(())
    }

    /// The maps of one grid (`[1, 1, H, W]`) through the inference form (the training graph
    /// in evaluation mode before [`Self::prepare_inference`]).
    pub fn maps(&self, xs: &Tensor) -> Result<Tensor, ModelError> {
        crate::model::apply_threads();
        match &self.inference {
            Some(f) => f.forward(xs),
            None => Ok(tch::no_grad(|| self.net.forward_t(xs, false))),
        }
    }
}
