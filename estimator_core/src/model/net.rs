//! A stage network with its metadata, saved as `<name>.ot` (weights) + `<name>.json` (meta).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tch::nn::{self, ModuleT};
use tch::{Device, Kind, Tensor};

use super::Head;
use crate::preprocess::Preprocess;
use crate::synth::Stage;
use crate::{CROP_LEN, CROP_SIZE};

/// Why a model could not be loaded, saved or run — always naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("model file {path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("model file {path} is a {found} model, expected {expected}")]
    Mismatch { path: PathBuf, found: String, expected: String },
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    #[error("input of {len} values is not a whole number of 64×64 crops")]
    BadInput { len: usize },
}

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
    pub fn new(stage: Stage, head: Option<Head>, preprocess: Preprocess, ray_relative: bool) -> Self {
        let (conv_channels, conv_kernels) = match stage {
            Stage::Localization => (vec![12, 24, 32, 48], vec![5, 5, 3, 3]),
            Stage::Pose => (vec![24, 32, 48], vec![5, 3, 3]),
        };
        Self { format: FORMAT, stage, head, conv_channels, conv_kernels, fc_width: 256, preprocess, ray_relative, training: serde_json::Value::Null }
    }

    pub fn outputs(&self) -> i64 {
        self.head.map_or(2, Head::outputs)
    }

    /// "localization" or "pose/quaternion", for messages.
    pub fn kind(&self) -> String {
        match self.head {
            None => "localization".into(),
            Some(h) => format!("pose/{}", h.name()),
        }
    }

    /// Multiply–adds ×2 of one forward on one crop.
    pub fn flops(&self) -> f64 {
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

/// The layers.
#[derive(Debug)]
pub struct Network {
    convs: Vec<(nn::Conv2D, nn::BatchNorm)>,
    fc1: nn::Linear,
    fc2: nn::Linear,
}

impl Network {
    fn new(root: &nn::Path<'_>, meta: &ModelMeta) -> Self {
        let mut convs = Vec::new();
        let mut channels = 1;
        for (i, (&c, &k)) in meta.conv_channels.iter().zip(&meta.conv_kernels).enumerate() {
            let conv = nn::conv2d(root / format!("conv{i}"), channels, c, k, nn::ConvConfig { padding: k / 2, bias: false, ..Default::default() });
            let bn = nn::batch_norm2d(root / format!("bn{i}"), c, Default::default());
            convs.push((conv, bn));
            channels = c;
        }
        let size = CROP_SIZE as i64 >> meta.conv_channels.len();
        let fc1 = nn::linear(root / "fc1", channels * size * size, meta.fc_width, Default::default());
        let fc2 = nn::linear(root / "fc2", meta.fc_width, meta.outputs(), Default::default());
        Self { convs, fc1, fc2 }
    }
}

impl ModuleT for Network {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        // inputs live in [0.05, 1]: centre them
        let mut x = (xs - 0.5) * 2.0;
        for (conv, bn) in &self.convs {
            x = x.apply(conv).apply_t(bn, train).relu().max_pool2d_default(2);
        }
        x.flat_view().apply(&self.fc1).relu().apply(&self.fc2)
    }
}

/// A network, its weights and its metadata.
#[derive(Debug)]
pub struct StageNet {
    pub vs: nn::VarStore,
    pub net: Network,
    pub meta: ModelMeta,
}

fn meta_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

impl StageNet {
    /// A freshly initialised network (seeded by the caller through `tch::manual_seed`).
    pub fn new(meta: ModelMeta) -> Self {
        let vs = nn::VarStore::new(Device::Cpu);
        let net = Network::new(&vs.root(), &meta);
        Self { vs, net, meta }
    }

    /// Loads `<path>` (weights) and `<path with .json>` (meta); checks the stage and head.
    pub fn load(path: &Path, stage: Stage, head: Option<Head>) -> Result<Self, ModelError> {
        let file_err = |path: &Path, reason: String| ModelError::File { path: path.to_owned(), reason };
        let mp = meta_path(path);
        let text = std::fs::read_to_string(&mp).map_err(|e| file_err(&mp, e.to_string()))?;
        let meta: ModelMeta = serde_json::from_str(&text).map_err(|e| file_err(&mp, format!("not valid model metadata: {e}")))?;
        if meta.format != FORMAT {
            return Err(file_err(&mp, format!("format {} is not the supported {FORMAT}", meta.format)));
        }
        let expected = ModelMeta { stage, head, ..meta.clone() };
        if meta.stage != stage || meta.head != head {
            return Err(ModelError::Mismatch { path: mp, found: meta.kind(), expected: expected.kind() });
        }
        let mut this = Self::new(meta);
        this.vs.load(path).map_err(|e| file_err(path, e.to_string()))?;
        this.vs.freeze();
        Ok(this)
    }

    /// Saves weights to `path` and metadata beside it.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let file_err = |path: &Path, reason: String| ModelError::File { path: path.to_owned(), reason };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| file_err(dir, e.to_string()))?;
        }
        self.vs.save(path).map_err(|e| file_err(path, e.to_string()))?;
        let mp = meta_path(path);
        let text = serde_json::to_string_pretty(&self.meta).map_err(|e| file_err(&mp, e.to_string()))?;
        std::fs::write(&mp, text + "\n").map_err(|e| file_err(&mp, e.to_string()))
    }

    /// Forward of `n` crops given as `n·4096` values, in evaluation mode, without gradients.
    /// Returns `n·outputs` raw values.
    pub fn infer(&self, inputs: &[f32]) -> Result<Vec<f32>, ModelError> {
        if inputs.is_empty() || inputs.len() % CROP_LEN != 0 {
            return Err(ModelError::BadInput { len: inputs.len() });
        }
        let n = (inputs.len() / CROP_LEN) as i64;
        let out = tch::no_grad(|| {
            let x = Tensor::f_of_slice(inputs)?.f_view([n, 1, CROP_SIZE as i64, CROP_SIZE as i64])?;
            self.net.forward_t(&x, false).f_to_kind(Kind::Float)
        })?;
        let mut values = vec![0f32; out.numel()];
        out.f_copy_data(&mut values, out.numel())?;
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> ModelMeta {
        ModelMeta::new(Stage::Pose, Some(Head::Quaternion), Preprocess::default(), true)
    }

    #[test]
    fn save_load_round_trip_gives_the_same_outputs() {
        tch::manual_seed(1);
        let net = StageNet::new(meta());
        let dir = std::env::temp_dir().join(format!("model_rt_{}", std::process::id()));
        let path = dir.join("pose_quaternion.ot");
        net.save(&path).unwrap();
        let input = vec![0.3f32; 2 * CROP_LEN];
        let a = net.infer(&input).unwrap();
        let b = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap().infer(&input).unwrap();
        assert_eq!(a.len(), 8);
        assert_eq!(a, b);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_corrupt_and_mismatched_files_name_the_file() {
        let dir = std::env::temp_dir().join(format!("model_bad_{}", std::process::id()));
        let path = dir.join("m.ot");
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(err.to_string().contains("m.json"), "{err}");

        tch::manual_seed(2);
        StageNet::new(meta()).save(&path).unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Rot6d)).unwrap_err();
        assert!(matches!(err, ModelError::Mismatch { .. }) && err.to_string().contains("pose/quaternion"), "{err}");

        std::fs::write(&path, b"not a model").unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(err.to_string().contains("m.ot"), "{err}");

        std::fs::write(meta_path(&path), b"{").unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(err.to_string().contains("not valid model metadata"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_input_lengths_are_errors() {
        let net = StageNet::new(meta());
        assert!(matches!(net.infer(&[0.0; 100]), Err(ModelError::BadInput { len: 100 })));
        assert!(net.infer(&[]).is_err());
    }

    #[test]
    fn architectures_are_thesis_shaped_and_cheap() {
        let loc = ModelMeta::new(Stage::Localization, None, Preprocess::default(), true);
        assert_eq!(loc.conv_channels.len(), 4);
        assert_eq!(meta().conv_channels.len(), 3);
        for m in [loc, meta()] {
            assert!(m.flops() < 60e6, "{} MFLOP", m.flops() / 1e6);
        }
    }
}
