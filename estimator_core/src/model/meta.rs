//! What a model file says about its network (architecture, preprocessing, training record),
//! and the errors of loading one.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::dense::DenseNet;
use super::Head;
use crate::geometry::joints::PALM_JOINTS;
use crate::model::Stage;
use crate::preprocess::{LocalizationBox, Preprocess};
use crate::DepthWindow;
use crate::CROP_SIZE;

/// Why a model could not be loaded, saved or run — always naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("model file {path}: {source}")]
    File {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("model file {path} is a {found} model, expected {expected}")]
    Mismatch {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    #[error("input of {len} values is not a whole number of 64×64 crops")]
    BadInput { len: usize },
    #[error("the depth check's hand mesh: {0}")]
    HandMesh(#[from] hand_mesh::MeshError),
}

impl ModelError {
    /// A [`ModelError::File`] of `path`, keeping what went wrong as its source.
    pub fn file(path: &Path, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self::File {
            path: path.to_owned(),
            source: source.into(),
        }
    }

    /// A file check's error as a [`ModelError::File`], an I/O error kept as itself.
    pub fn of_file_check(path: &Path, e: crate::files::FileError) -> Self {
        match e {
            crate::files::FileError::Io(io) => Self::file(path, io),
            other => Self::file(path, other),
        }
    }
}

/// Why a model's metadata describes no network or preprocessing that can be run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MetaError(pub String);

/// Everything needed to rebuild and use a network, stored beside its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMeta {
    /// File format version.
    pub format: u32,
    pub stage: Stage,
    /// The pose head; `None` for localization.
    pub head: Option<Head>,
    /// Output channels of each convolution, and their kernel sizes.
    pub conv_channels: Vec<i64>,
    pub conv_kernels: Vec<i64>,
    pub fc_width: i64,
    /// Dilation of each convolution (empty: all 1). The dense network's convolutions after its
    /// two pools are dilated to see the whole crop from every cell.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub conv_dilations: Vec<i64>,
    /// The dense network: every joint of the unarticulated hand at scale 1 in its (left) hand
    /// frame, in [`crate::JOINT_NAMES`] order — the canonical palm the voted one is aligned with.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub canonical_joints: Vec<[f64; 3]>,
    /// The dense network: the weight of each palm joint ([`PALM_JOINTS`] order) in the fit of
    /// the canonical palm to the voted one, at run time and in the training's rotation loss;
    /// empty: all 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub palm_fit_weights: Vec<f64>,
    /// The preprocessing the network was trained with (the runtime must use the same).
    pub preprocess: Preprocess,
    /// Pose labels relative to the ray through the crop centre.
    pub ray_relative: bool,
    /// Free-form record of how it was trained (command, seed, steps, wall time).
    #[serde(default)]
    pub training: serde_json::Value,
}

pub const FORMAT: u32 = 1;

impl ModelMeta {
    /// The thesis-shaped architecture of a stage (sizes chosen for ≈ 1 ms per crop on 2 cores).
    pub fn new(
        stage: Stage,
        head: Option<Head>,
        preprocess: Preprocess,
        ray_relative: bool,
    ) -> Self {
        let (conv_channels, conv_kernels, conv_dilations) = match (stage, head) {
            (Stage::Localization, _) => (vec![12, 24, 32, 48], vec![5, 3, 3, 3], vec![]),
            (Stage::Pose, Some(Head::Dense)) => (
                vec![16, 24, 40, 40, 48],
                vec![5, 3, 3, 3, 3],
                vec![1, 1, 1, 2, 4],
            ),
            (Stage::Pose, _) => (vec![24, 32, 48], vec![5, 3, 3], vec![]),
        };
        Self {
            format: FORMAT,
            stage,
            head,
            conv_channels,
            conv_kernels,
            fc_width: 256,
            conv_dilations,
            canonical_joints: Vec::new(),
            palm_fit_weights: Vec::new(),
            preprocess,
            ray_relative,
            training: serde_json::Value::Null,
        }
    }

    /// Whether this is the dense network (else the holistic one: convolutions, two fully
    /// connected layers).
    pub fn is_dense(&self) -> bool {
        self.head == Some(Head::Dense)
    }

    pub fn outputs(&self) -> i64 {
        self.head.map_or(2, Head::outputs)
    }

    /// The palm fit's weights, [`PALM_JOINTS`] order ([`Self::palm_fit_weights`], all 1 where
    /// it is empty).
    pub fn palm_weights(&self) -> [f64; PALM_JOINTS.len()] {
        let mut weights = [1.0; PALM_JOINTS.len()];
        if self.palm_fit_weights.len() == weights.len() {
            weights.copy_from_slice(&self.palm_fit_weights);
        }
        weights
    }

    /// "localization" or "pose/quaternion", for messages.
    pub fn kind(&self) -> String {
        match self.head {
            None => "localization".into(),
            Some(h) => format!("pose/{}", h.name()),
        }
    }

    /// Weights of the network this metadata describes (convolutions, batch norms, fully
    /// connected layers or the vote head).
    pub fn weights(&self) -> f64 {
        let mut input = 1.0;
        let mut total = 0.0;
        for (&c, &k) in self.conv_channels.iter().zip(&self.conv_kernels) {
            total += input * c as f64 * (k * k) as f64 + 4.0 * c as f64;
            input = c as f64;
        }
        if self.is_dense() {
            return total + (input + 1.0) * 4.0 * crate::JOINTS as f64;
        }
        let size = (CROP_SIZE >> self.conv_channels.len().min(6)) as f64;
        let flat = input * size * size;
        let fc = self.fc_width as f64;
        total + (flat + 1.0) * fc + (fc + 1.0) * self.outputs() as f64
    }

    /// Refuses metadata whose numbers make no network or no preprocessing (checked before the
    /// network is built; [`crate::model::StageNet::load`] also refuses a network larger than its weights
    /// file, so that damaged metadata cannot ask for more memory than the weights hold).
    pub fn validate(&self) -> Result<(), MetaError> {
        let n = self.conv_channels.len();
        if n == 0 || n > 6 || self.conv_kernels.len() != n {
            return Err(MetaError(format!(
                "{n} convolutions with {} kernel sizes (1 to 6 of each, as many of both)",
                self.conv_kernels.len()
            )));
        }
        let positive = |v: i64, max: i64| (1..=max).contains(&v);
        if !self.conv_channels.iter().all(|&c| positive(c, 4096))
            || !self
                .conv_kernels
                .iter()
                .all(|&k| positive(k, 15) && k % 2 == 1)
            || !self.conv_dilations.iter().all(|&d| positive(d, 16))
            || (!self.is_dense() && !positive(self.fc_width, 1 << 16))
        {
            return Err(MetaError(
                "channels (1 to 4096), odd kernels (1 to 15), dilations (1 to 16) or the \
                 fully connected width (1 to 65536) out of range"
                    .into(),
            ));
        }
        let p = &self.preprocess;
        let length = |v: f64| v.is_finite() && v > 0.0 && v < 100.0;
        let window = |w: &DepthWindow| {
            [w.center_m, w.near_m, w.far_m, w.background]
                .iter()
                .all(|v| v.is_finite())
                && w.near_m < w.far_m
        };
        let boxed = match p.localization_box {
            LocalizationBox::Metric { side_m } => length(side_m),
            LocalizationBox::Fixed { side_px } => (1.0..1e5).contains(&side_px),
        };
        if !boxed
            || !length(p.pose_side_m)
            || !length(p.hand_depth_radius_m)
            || !(0.0..=1.0).contains(&p.hand_depth_quantile)
            || !(0.0..100.0).contains(&p.hand_depth_gate_m)
            || !window(&p.localization_window)
            || !window(&p.pose_window)
            || p.pose_smoothing.is_some_and(|s| !s.is_valid())
        {
            return Err(MetaError(format!("preprocessing out of range: {p:?}")));
        }
        if self
            .canonical_joints
            .iter()
            .flatten()
            .any(|v| !v.is_finite())
        {
            return Err(MetaError("canonical joints are not all finite".into()));
        }
        if self.head == Some(Head::Dense) && self.canonical_joints.len() != crate::JOINTS {
            return Err(MetaError(format!(
                "a dense head needs its {} canonical joints (its palm fit aligns them), not {}",
                crate::JOINTS,
                self.canonical_joints.len()
            )));
        }
        let w = &self.palm_fit_weights;
        if !w.is_empty()
            && (w.len() != PALM_JOINTS.len()
                || !w.iter().all(|v| (0.0..=1e6).contains(v))
                || w.iter().filter(|v| **v > 0.0).count() < 3)
        {
            return Err(MetaError(format!(
                "palm fit weights {w:?}: {} weights from 0 to 10⁶, three of them or more above 0",
                PALM_JOINTS.len()
            )));
        }
        Ok(())
    }

    /// Multiply–adds ×2 of one forward on one crop.
    pub fn flops(&self) -> f64 {
        if self.is_dense() {
            return DenseNet::flops(&self.conv_channels, &self.conv_kernels);
        }
        let mut size = CROP_SIZE as f64;
        let mut channels = 1.0;
        let mut flops = 0.0;
        for (&c, &k) in self.conv_channels.iter().zip(&self.conv_kernels) {
            flops += 2.0 * size * size * channels * c as f64 * (k * k) as f64;
            channels = c as f64;
            size /= 2.0;
        }
        let flat = channels * size * size;
        flops + 2.0 * (flat * self.fc_width as f64 + self.fc_width as f64 * self.outputs() as f64)
    }
}
