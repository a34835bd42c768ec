//! A stage network with its metadata, saved as `<name>.ot` (weights) + `<name>.json` (meta).

use std::path::{Path, PathBuf};

use tch::nn::{self, ModuleT};
use tch::{Device, Kind, Tensor};

use super::dense::DenseNet;
use super::Head;
use crate::model::Stage;
use crate::{CROP_LEN, CROP_SIZE};

use super::inference::InferenceNet;
use super::meta::*;

/// The layers: the holistic shape, or the dense one.
#[derive(Debug)]
pub enum Network {
    Holistic(Holistic),
    Dense(DenseNet),
}

impl Network {
    /// Its inference form: batch norm folded and (with `onednn`) the weights prepacked. For the
    /// dense network the form ends at the vote maps ([`DenseNet::vote`] turns them into joints).
    pub fn inference(&self, onednn: bool) -> Result<InferenceNet, ModelError> {
        match self {
            Self::Holistic(net) => InferenceNet::holistic(&net.convs, &net.fc1, &net.fc2, onednn),
            Self::Dense(net) => InferenceNet::conv_stack(
                &net.convs,
                &net.dilations,
                super::dense::POOLS,
                &net.head,
                onednn,
            ),
        }
    }

    fn new(root: &nn::Path<'_>, meta: &ModelMeta) -> Self {
        if meta.is_dense() {
            Self::Dense(DenseNet::new(
                root,
                &meta.conv_channels,
                &meta.conv_kernels,
                &meta.conv_dilations,
                meta.preprocess.pose_side_m / 2.0,
            ))
        } else {
            Self::Holistic(Holistic::new(root, meta))
        }
    }

    /// The dense network, if this is one.
    pub fn dense(&self) -> Option<&DenseNet> {
        match self {
            Self::Dense(d) => Some(d),
            Self::Holistic(_) => None,
        }
    }
}

impl ModuleT for Network {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        match self {
            Self::Holistic(h) => h.forward_t(xs, train),
            Self::Dense(d) => d.forward_t(xs, train),
        }
    }
}

/// Convolutions with pools, then two fully connected layers (thesis ch. 4).
#[derive(Debug)]
pub struct Holistic {
    pub(super) convs: Vec<(nn::Conv2D, nn::BatchNorm)>,
    pub(super) fc1: nn::Linear,
    pub(super) fc2: nn::Linear,
}

impl Holistic {
    fn new(root: &nn::Path<'_>, meta: &ModelMeta) -> Self {
        let mut convs = Vec::new();
        let mut channels = 1;
        for (i, (&c, &k)) in meta
            .conv_channels
            .iter()
            .zip(&meta.conv_kernels)
            .enumerate()
        {
            let conv = nn::conv2d(
                root / format!("conv{i}"),
                channels,
                c,
                k,
                nn::ConvConfig {
                    padding: k / 2,
                    bias: false,
                    ..Default::default()
                },
            );
            let bn = nn::batch_norm2d(root / format!("bn{i}"), c, Default::default());
            convs.push((conv, bn));
            channels = c;
        }
        let size = CROP_SIZE as i64 >> meta.conv_channels.len();
        let fc1 = nn::linear(
            root / "fc1",
            channels * size * size,
            meta.fc_width,
            Default::default(),
        );
        let fc2 = nn::linear(
            root / "fc2",
            meta.fc_width,
            meta.outputs(),
            Default::default(),
        );
        Self { convs, fc1, fc2 }
    }
}

impl ModuleT for Holistic {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        // inputs live in [0.05, 1]: centre them
        let mut x = (xs - 0.5) * 2.0;
        for (conv, bn) in &self.convs {
            x = x
                .apply(conv)
                .apply_t(bn, train)
                .relu()
                .max_pool2d_default(2);
        }
        x.flat_view().apply(&self.fc1).relu().apply(&self.fc2)
    }
}

/// A network, its weights and its metadata; once loaded, also its [`InferenceNet`].
#[derive(Debug)]
pub struct StageNet {
    pub vs: nn::VarStore,
    pub net: Network,
    pub meta: ModelMeta,
    inference: Option<InferenceNet>,
}

fn file_err(
    path: &Path,
    source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> ModelError {
    ModelError::file(path, source)
}

/// The bytes of the metadata file `mp`, within the metadata limit.
pub(crate) fn read_metadata(mp: &Path) -> Result<Vec<u8>, ModelError> {
    crate::files::read_bounded(mp, crate::files::MAX_METADATA_BYTES)
        .map_err(|e| ModelError::of_file_check(mp, e))
}

/// The size of the weights file `path`, if it is a regular file within the weights limit.
pub(crate) fn weights_file_bytes(path: &Path) -> Result<u64, ModelError> {
    crate::files::check_regular(path, super::archive::MAX_WEIGHTS_BYTES)
        .map_err(|e| ModelError::of_file_check(path, e))
}

/// Loads the weights file `path` of `bytes` bytes into `vs`, for a network of `weights`
/// weights: the file must be able to hold them (4 bytes each at least), be a valid archive
/// within the limit, load, and give finite weights; `vs` is frozen.
pub(crate) fn load_weights(
    vs: &mut nn::VarStore,
    path: &Path,
    bytes: u64,
    weights: f64,
) -> Result<(), ModelError> {
    if weights * 4.0 > bytes as f64 {
        return Err(file_err(
            path,
            format!("{bytes} bytes cannot hold the {weights:.0} weights its metadata describes"),
        ));
    }
    let archive = crate::files::read_bounded(path, super::archive::MAX_WEIGHTS_BYTES)
        .map_err(|e| ModelError::of_file_check(path, e))?;
    super::archive::check(&archive).map_err(|e| file_err(path, e))?;
    vs.load(path).map_err(|e| file_err(path, e))?;
    vs.freeze();
    let finite = vs
        .variables()
        .values()
        .all(|t| t.isfinite().all().int64_value(&[]).eq(&1));
    if !finite {
        return Err(file_err(path, "weights are not all finite"));
    }
    Ok(())
}

fn meta_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

impl StageNet {
    /// A freshly initialised network (seeded by the caller through `tch::manual_seed`).
    pub fn new(meta: ModelMeta) -> Self {
        let vs = nn::VarStore::new(Device::Cpu);
        let net = Network::new(&vs.root(), &meta);
        Self {
            vs,
            net,
            meta,
            inference: None,
        }
    }

    /// Loads `<path>` (weights) and `<path with .json>` (meta); checks the stage and head.
    pub fn load(path: &Path, stage: Stage, head: Option<Head>) -> Result<Self, ModelError> {
        let mp = meta_path(path);
        let text = read_metadata(&mp)?;
        let meta: ModelMeta = serde_json::from_slice(&text)
            .map_err(|e| file_err(&mp, format!("not valid model metadata: {e}")))?;
        if meta.format != FORMAT {
            return Err(file_err(
                &mp,
                format!("format {} is not the supported {FORMAT}", meta.format),
            ));
        }
        let expected = ModelMeta {
            stage,
            head,
            ..meta.clone()
        };
        if meta.stage != stage || meta.head != head {
            return Err(ModelError::Mismatch {
                path: mp,
                found: meta.kind(),
                expected: expected.kind(),
            });
        }
        let weights_bytes = weights_file_bytes(path)?;
        meta.validate().map_err(|e| file_err(&mp, e))?;
        let mut this = Self::new(meta);
        let weights = this.meta.weights();
        load_weights(&mut this.vs, path, weights_bytes, weights)?;
        this.prepare_inference()?;
        Ok(this)
    }

    /// Builds the inference form from the current weights (done by [`StageNet::load`]; call it
    /// again after changing the weights). Uses oneDNN when this libtorch has it and it gives the
    /// training graph's outputs on a probe batch; the dense folded form otherwise.
    pub fn prepare_inference(&mut self) -> Result<(), ModelError> {
        self.inference = None;
        let probe = tch::no_grad(|| {
            Tensor::f_rand(
                &[2, 1, CROP_SIZE as i64, CROP_SIZE as i64],
                (Kind::Float, Device::Cpu),
            )
        })?;
        let expected = tch::no_grad(|| self.net.forward_t(&probe, false));
        let agrees = |f: &InferenceNet| {
            self.forward_with(f, &probe)
                .map(|y| y.allclose(&expected, 1e-4, 1e-4, false))
                .unwrap_or(false)
        };
        let onednn = self.net.inference(true).ok().filter(agrees);
        let inference = match onednn {
            Some(f) => f,
            None => self.net.inference(false)?,
        };
        self.inference = Some(inference);
        Ok(())
    }

    /// The network's outputs for `xs` through the inference form `f` (the dense network's
    /// votes counted from its maps).
    fn forward_with(&self, f: &InferenceNet, xs: &Tensor) -> Result<Tensor, ModelError> {
        let y = f.forward(xs)?;
        Ok(match &self.net {
            Network::Holistic(_) => y,
            Network::Dense(d) => tch::no_grad(|| d.vote(&y, xs).flat()),
        })
    }

    /// The inference form, once prepared.
    pub fn inference(&self) -> Option<&InferenceNet> {
        self.inference.as_ref()
    }

    /// Forward of `n` crops given as `n·4096` values, in evaluation mode, without gradients
    /// (the inference form once prepared, else the training graph). Returns `n·outputs` raw values.
    pub fn infer(&self, inputs: &[f32]) -> Result<Vec<f32>, ModelError> {
        if inputs.is_empty() || inputs.len() % CROP_LEN != 0 {
            return Err(ModelError::BadInput { len: inputs.len() });
        }
        super::apply_threads();
        let n = (inputs.len() / CROP_LEN) as i64;
        let x = Tensor::f_of_slice(inputs)?.f_view([n, 1, CROP_SIZE as i64, CROP_SIZE as i64])?;
        let out = match &self.inference {
            Some(f) => self.forward_with(f, &x)?,
            None => tch::no_grad(|| self.net.forward_t(&x, false)),
        };
        let mut values = vec![0f32; out.numel()];
        out.f_copy_data(&mut values, out.numel())?;
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inference::NEGLIGIBLE_WEIGHT;
    use crate::preprocess::Preprocess;
    use crate::test_rng::seeded;

    fn meta() -> ModelMeta {
        ModelMeta::new(
            Stage::Pose,
            Some(Head::Quaternion),
            Preprocess::default(),
            true,
        )
    }

    #[test]
    fn a_hand_depth_gate_that_is_not_a_length_is_refused() {
        for (gate, ok) in [
            (0.0, true),
            (0.1, true),
            (-0.1, false),
            (f64::NAN, false),
            (1e9, false),
        ] {
            let mut m = meta();
            m.preprocess.hand_depth_gate_m = gate;
            assert_eq!(m.validate().is_ok(), ok, "gate {gate}");
        }
    }

    #[test]
    fn palm_fit_weights_are_nine_bounded_weights_three_of_them_positive() {
        let mut wrist = [1.0; 9];
        wrist[0] = 8.0;
        let mut two = [0.0; 9];
        two[..2].copy_from_slice(&[1.0, 1.0]);
        let mut three = two;
        three[2] = 1.0;
        for (weights, ok) in [
            (vec![], true),
            (wrist.to_vec(), true),
            (three.to_vec(), true),
            (two.to_vec(), false),
            (vec![1.0; 8], false),
            (vec![-1.0; 9], false),
            ([[1.0; 8].as_slice(), &[f64::NAN]].concat(), false),
            ([[1.0; 8].as_slice(), &[f64::INFINITY]].concat(), false),
            ([[1.0; 8].as_slice(), &[1e300]].concat(), false),
        ] {
            let mut m = meta();
            m.palm_fit_weights = weights.clone();
            assert_eq!(m.validate().is_ok(), ok, "{weights:?}");
            if ok && !weights.is_empty() {
                assert_eq!(m.palm_weights().to_vec(), weights);
            }
        }
        assert_eq!(meta().palm_weights().to_vec(), vec![1.0; 9]);
        // the field round-trips and is left out where it is empty
        let mut m = meta();
        m.palm_fit_weights = wrist.to_vec();
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<ModelMeta>(&text).unwrap(), m);
        assert!(!serde_json::to_string(&meta()).unwrap().contains("palm_fit"));
    }

    /// Batch-norm statistics and affine parameters away from their initial values, as training
    /// leaves them (drawn from libtorch's generator: call inside [`seeded`]).
    fn trained_batch_norms(convs: &[(nn::Conv2D, nn::BatchNorm)]) {
        tch::no_grad(|| {
            for (conv, bn) in convs {
                let c = conv.ws.size()[0];
                let mut var = bn.running_var.shallow_clone();
                var.copy_(&(Tensor::rand(&[c], (Kind::Float, Device::Cpu)) + 0.2));
                let mut mean = bn.running_mean.shallow_clone();
                mean.copy_(&(Tensor::randn(&[c], (Kind::Float, Device::Cpu)) * 0.3));
                let mut w = bn.ws.as_ref().unwrap().shallow_clone();
                w.copy_(&(Tensor::rand(&[c], (Kind::Float, Device::Cpu)) + 0.5));
            }
        });
    }

    #[test]
    fn the_inference_form_gives_the_training_graphs_outputs() {
        seeded(4, || {
            // a deeper pose shape too (`train --conv-channels`): five pools leave a 2×2 map for fc1
            let deep = ModelMeta {
                conv_channels: vec![8, 8, 16, 16, 32],
                conv_kernels: vec![5, 3, 3, 3, 3],
                fc_width: 32,
                ..meta()
            };
            for stage_meta in [
                ModelMeta::new(Stage::Localization, None, Preprocess::default(), true),
                meta(),
                deep,
            ] {
                let mut net = StageNet::new(stage_meta);
                let Network::Holistic(holistic) = &net.net else {
                    unreachable!("holistic shapes")
                };
                trained_batch_norms(&holistic.convs);
                tch::no_grad(|| {
                    // weights that weight decay has driven to denormals, as in the shipped nets
                    let mut w = holistic.convs[1].0.ws.shallow_clone();
                    let kept = Tensor::rand(&w.size(), (Kind::Float, Device::Cpu)).ge(0.5);
                    w.copy_(&w.where_self(&kept, &(&w * 1e-39)));
                });
                let dense = net.net.inference(false).unwrap();
                for l in &dense.layers {
                    let a = l.weight.abs();
                    let negligible = a
                        .gt(0.0)
                        .logical_and(&a.lt(NEGLIGIBLE_WEIGHT))
                        .sum(Kind::Int64)
                        .int64_value(&[]);
                    assert_eq!(
                        negligible, 0,
                        "the inference form keeps no denormal weights"
                    );
                }
                let x = Tensor::rand(
                    &[5, 1, CROP_SIZE as i64, CROP_SIZE as i64],
                    (Kind::Float, Device::Cpu),
                );
                let expected = tch::no_grad(|| net.net.forward_t(&x, false));
                for onednn in [false, true] {
                    let got = net.net.inference(onednn).and_then(|f| f.forward(&x));
                    match got {
                        Ok(y) => assert!(
                            y.allclose(&expected, 1e-4, 1e-4, false),
                            "onednn {onednn}: {:?}",
                            (y - &expected).abs().max()
                        ),
                        Err(e) => assert!(onednn, "the dense form must always work: {e}"),
                    }
                }
                net.prepare_inference().unwrap();
                let input: Vec<f32> = Vec::<f32>::from(x.flatten(0, -1));
                let got = Tensor::of_slice(&net.infer(&input).unwrap());
                assert!(got.allclose(&expected.flatten(0, -1), 1e-4, 1e-4, false));
            }
        });
    }

    #[test]
    fn the_dense_networks_inference_form_gives_its_training_graphs_outputs() {
        seeded(6, || {
            let mut net = StageNet::new(ModelMeta::new(
                Stage::Pose,
                Some(Head::Dense),
                Preprocess::default(),
                true,
            ));
            let Network::Dense(dense) = &net.net else {
                unreachable!("a dense meta")
            };
            trained_batch_norms(&dense.convs);
            // crops with background (1.0) around a hand, as the votes need foreground cells
            let x = Tensor::ones(
                &[3, 1, CROP_SIZE as i64, CROP_SIZE as i64],
                (Kind::Float, Device::Cpu),
            );
            let hand = Tensor::rand(&[3, 1, 30, 24], (Kind::Float, Device::Cpu)) * 0.2 + 0.3;
            x.narrow(2, 16, 30).narrow(3, 20, 24).copy_(&hand);
            let expected = tch::no_grad(|| net.net.forward_t(&x, false));
            for onednn in [false, true] {
                match net.net.inference(onednn) {
                    Ok(f) => {
                        let y = net.forward_with(&f, &x).unwrap();
                        assert!(
                            y.allclose(&expected, 1e-4, 1e-4, false),
                            "onednn {onednn}: {:?}",
                            (y - &expected).abs().max()
                        );
                    }
                    Err(e) => assert!(onednn, "the plain form must always work: {e}"),
                }
            }
            net.prepare_inference().unwrap();
            assert!(net.inference().is_some());
            let input: Vec<f32> = Vec::<f32>::from(x.flatten(0, -1));
            let got = Tensor::of_slice(&net.infer(&input).unwrap());
            assert!(got.allclose(&expected.flatten(0, -1), 1e-4, 1e-4, false));
        });
    }

    #[test]
    fn bad_input_lengths_are_errors() {
        let net = seeded(1, || StageNet::new(meta()));
        assert!(matches!(
            net.infer(&[0.0; 100]),
            Err(ModelError::BadInput { len: 100 })
        ));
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
