//! Saving a network and widening one: what only training does with model files.

use std::path::Path;

use tch::Tensor;

use estimator_core::model::{MetaError, ModelError, ModelMeta, StageNet};

fn file_err(
    path: &Path,
    source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> ModelError {
    ModelError::file(path, source)
}

/// Saves the weights of `vs` to `path` and `meta` beside it (`path` with `.json`), creating
/// the folder.
pub fn save_with_metadata(
    vs: &tch::nn::VarStore,
    meta: &impl serde::Serialize,
    path: &Path,
) -> Result<(), ModelError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| file_err(dir, e))?;
    }
    vs.save(path).map_err(|e| file_err(path, e))?;
    let mp = path.with_extension("json");
    let text = serde_json::to_string_pretty(meta).map_err(|e| file_err(&mp, e))?;
    std::fs::write(&mp, text + "\n").map_err(|e| file_err(&mp, e))
}

/// What training does with a [`StageNet`]: save it, widen it.
pub trait StageNetTraining: Sized {
    /// The dense network widened to `channels` output channels per convolution (each at least
    /// this network's), computing the same function: every weight is kept, every new channel is
    /// freshly initialised, and each weight from a new channel into a kept one (the kept
    /// convolutions' and the vote head's) is zero, so training can grow the new channels from
    /// where this network stands (Net2Net-style, Chen et al. 2016).
    fn widened(&self, channels: &[i64]) -> Result<Self, MetaError>;
    /// Saves weights to `path` and metadata beside it (`path` with `.json`).
    fn save(&self, path: &Path) -> Result<(), ModelError>;
}

impl StageNetTraining for StageNet {
    fn widened(&self, channels: &[i64]) -> Result<Self, MetaError> {
        let old = &self.meta.conv_channels;
        if !self.meta.is_dense()
            || channels.len() != old.len()
            || channels.iter().zip(old).any(|(n, o)| n < o)
        {
            return Err(MetaError(format!(
                "widening makes a dense network's {} convolutions {old:?} wider, not {channels:?}",
                old.len()
            )));
        }
        let meta = ModelMeta {
            conv_channels: channels.to_vec(),
            ..self.meta.clone()
        };
        meta.validate()?;
        let wide = StageNet::new(meta);
        let kept = self.vs.variables();
        tch::no_grad(|| {
            for (name, w) in wide.vs.variables() {
                let Some(k) = kept.get(&name) else {
                    return Err(MetaError(format!("{name} has no counterpart to widen")));
                };
                let block = |t: &Tensor| {
                    k.size()
                        .iter()
                        .enumerate()
                        .fold(t.shallow_clone(), |t, (d, &n)| t.narrow(d as i64, 0, n))
                };
                if k.dim() >= 2 {
                    // what the kept outputs read from the new inputs
                    let (outputs, inputs) = (k.size()[0], k.size()[1]);
                    let _ = w
                        .narrow(0, 0, outputs)
                        .narrow(1, inputs, w.size()[1] - inputs)
                        .fill_(0.0);
                }
                block(&w).copy_(k);
            }
            Ok(())
        })?;
        Ok(wide)
    }

    fn save(&self, path: &Path) -> Result<(), ModelError> {
        save_with_metadata(&self.vs, &self.meta, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::model::{Head, Stage};
    use estimator_core::preprocess::Preprocess;
    use estimator_core::{CROP_LEN, CROP_SIZE};
    use tch::nn::ModuleT;
    use tch::Kind;

    fn meta() -> ModelMeta {
        ModelMeta::new(
            Stage::Pose,
            Some(Head::Quaternion),
            Preprocess::default(),
            true,
        )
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
        let b = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion))
            .unwrap()
            .infer(&input)
            .unwrap();
        assert_eq!(a.len(), 8);
        // the loaded net runs its inference form: equal to float rounding
        assert!(
            a.iter()
                .zip(&b)
                .all(|(a, b)| (a - b).abs() <= 1e-4 * (1.0 + a.abs())),
            "{a:?} vs {b:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_widened_dense_network_computes_what_it_was_widened_from_and_can_learn() {
        tch::manual_seed(3);
        let mut dense = ModelMeta::new(Stage::Pose, Some(Head::Dense), Preprocess::default(), true);
        dense.canonical_joints = (0..estimator_core::JOINTS)
            .map(|j| [0.001 * j as f64, 0.01, 0.0])
            .collect();
        let net = StageNet::new(dense);
        let wide = net.widened(&[16, 32, 48, 40, 64]).unwrap();
        assert_eq!(wide.meta.conv_channels, [16, 32, 48, 40, 64]);
        assert!(wide.meta.weights() > net.meta.weights());
        let input: Vec<f32> = (0..2 * CROP_LEN)
            .map(|i| 0.05 + 0.95 * ((i * 7919) % 101) as f32 / 100.0)
            .collect();
        let (a, b) = (net.infer(&input).unwrap(), wide.infer(&input).unwrap());
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(worst <= 1e-4, "outputs differ by {worst}");
        // in training mode too (batch statistics of the kept channels are the kept ones')
        let x = Tensor::of_slice(&input).view([2, 1, CROP_SIZE as i64, CROP_SIZE as i64]);
        let (ta, tb) = (net.net.forward_t(&x, true), wide.net.forward_t(&x, true));
        assert!(ta.allclose(&tb, 1e-4, 1e-4, false));
        // the new channels are not dead: the head's weights from them get a gradient
        tb.square().sum(Kind::Float).backward();
        let head = &wide.vs.variables()["votes.weight"];
        let from_new = head.grad().narrow(1, 48, 16).abs().sum(Kind::Float);
        assert!(from_new.double_value(&[]) > 0.0);
        // narrower, another depth or a holistic network: refused
        assert!(net.widened(&[8, 24, 40, 40, 48]).is_err());
        assert!(net.widened(&[16, 24, 40, 40]).is_err());
        assert!(StageNet::new(meta()).widened(&[24, 32, 48]).is_err());
    }

    #[test]
    fn missing_corrupt_and_mismatched_files_name_the_file() {
        let dir = std::env::temp_dir().join(format!("model_bad_{}", std::process::id()));
        let path = dir.join("m.ot");
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(err.to_string().contains("m.json"), "{err}");
        // the error keeps the I/O error it comes from, not only its text
        let io = std::error::Error::source(&err).and_then(|e| e.downcast_ref::<std::io::Error>());
        assert_eq!(
            io.map(|e| e.kind()),
            Some(std::io::ErrorKind::NotFound),
            "{err:?}"
        );

        tch::manual_seed(2);
        StageNet::new(meta()).save(&path).unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Rot6d)).unwrap_err();
        assert!(
            matches!(err, ModelError::Mismatch { .. })
                && err.to_string().contains("pose/quaternion"),
            "{err}"
        );

        std::fs::write(&path, b"not a model").unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(err.to_string().contains("m.ot"), "{err}");

        std::fs::write(path.with_extension("json"), b"{").unwrap();
        let err = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)).unwrap_err();
        assert!(
            err.to_string().contains("not valid model metadata"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
