//! `hand_orientation train`: one stage network on on-the-fly synthetic samples.
//!
//! Data come from a generator thread (its own one-thread rayon pool) while libtorch trains on
//! the other core; Adam with weight decay and a cosine schedule; checkpoints every
//! `--checkpoint-every` steps and at the time limit, `--resume` continues from the last one
//! (weights, step, data-stream position; Adam's moments restart).

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use estimator_core::crop::Smoothing;
use estimator_core::geometry::joints::PALM_JOINTS;
use estimator_core::geometry::{mirror_matrix, PinholeCamera, Side};
use estimator_core::model::{Head, ModelMeta, StageNet};
use estimator_core::normalize::DepthWindow;
use estimator_core::preprocess::{LocalizationBox, PoseAlign, Preprocess};
use estimator_core::{CROP_LEN, CROP_SIZE, JOINTS};
use hand_synth::{
    HandModel, KinectNoise, Sample, SampleConfig, SampleStream, SceneConfig, SensorProfile, Stage,
};
use hand_training::{dense, flush_denormals, DenseTraining, HeadTraining, Loss, StageNetTraining};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Matrix3, Rotation3};
use serde::{Deserialize, Serialize};
use tch::nn::{ModuleT, OptimizerConfig};
use tch::Tensor;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    Localization,
    Keypoint,
    Quaternion,
    Rot6d,
    /// The dense pose network (every joint voted per pixel, the palm aligned).
    Dense,
}

impl Target {
    pub fn stage_head(self) -> (Stage, Option<Head>) {
        match self {
            Target::Localization => (Stage::Localization, None),
            Target::Keypoint => (Stage::Pose, Some(Head::Keypoint)),
            Target::Quaternion => (Stage::Pose, Some(Head::Quaternion)),
            Target::Rot6d => (Stage::Pose, Some(Head::Rot6d)),
            Target::Dense => (Stage::Pose, Some(Head::Dense)),
        }
    }
}

/// `--align`: [`PoseAlign`] on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Align {
    #[default]
    None,
    PrincipalAxis,
}

impl From<Align> for PoseAlign {
    fn from(a: Align) -> Self {
        match a {
            Align::None => PoseAlign::None,
            Align::PrincipalAxis => PoseAlign::PrincipalAxis,
        }
    }
}

#[derive(Debug, Clone, clap::Args, Serialize, Deserialize)]
pub struct Args {
    /// Which network.
    #[arg(long, value_enum)]
    pub stage: Target,
    /// Weights file to write (`.ot`; metadata goes beside it as `.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Training steps (the schedule's length).
    #[arg(long, default_value_t = 4000)]
    pub steps: u64,
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Peak learning rate (Adam).
    #[arg(long, default_value_t = 2e-3)]
    pub lr: f64,
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Seed of the training data stream and the initial weights. Training seeds are < 1000;
    /// evaluation uses seeds from 1 000 000 on.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop (with a checkpoint) after this many minutes even if steps remain.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// With `--minutes`: the cosine schedule runs over this run's minutes instead of over
    /// `--steps` (for runs that compare networks at an equal wall-clock budget).
    #[arg(long, requires = "minutes")]
    #[serde(default)]
    pub time_schedule: bool,
    /// With `--resume`: the cosine schedule restarts at the resumed step and runs to `--steps`
    /// (a warm restart counted in steps; `--time-schedule` is the same counted in minutes).
    #[arg(long, conflicts_with = "time_schedule")]
    #[serde(default)]
    pub restart_schedule: bool,
    #[arg(long, default_value_t = 250)]
    pub checkpoint_every: u64,
    /// Continue from the checkpoint at `--out`.
    #[arg(long)]
    pub resume: bool,
    /// Continue the dense network at this path, widened to `--conv-channels` (each at least its
    /// own), into `--out`: the wider network starts computing what this one does (its new
    /// channels' weights into the kept ones are zero) and goes on from its step, data-stream
    /// position and loss log, like `--resume`.
    #[arg(long, conflicts_with = "resume", requires = "conv_channels")]
    #[serde(default)]
    pub widen_from: Option<PathBuf>,
    /// Pose labels relative to the camera instead of the ray through the crop (ablation).
    #[arg(long)]
    pub camera_relative: bool,
    /// The thesis's fixed 200 px localization box instead of the 0.5 m metric box (ablation).
    #[arg(long)]
    pub fixed_box: bool,
    /// Train on clean depth, every noise term off (ablation).
    #[arg(long)]
    pub clean: bool,
    /// Output channels of the convolutions, comma-separated, one per convolution (default: the
    /// stage's shipped shape). Each convolution is followed by a 2×2 max-pool, so at most 6.
    #[arg(long, value_delimiter = ',')]
    pub conv_channels: Option<Vec<i64>>,
    /// Kernel sizes of the convolutions, comma-separated (default: the stage's shipped shape, or
    /// 5 then 3s for a `--conv-channels` of another depth; the width ablation trains a
    /// localization net with 5,5,3,3).
    #[arg(long, value_delimiter = ',')]
    pub conv_kernels: Option<Vec<i64>>,
    /// Width of the hidden fully connected layer (default: the stage's shipped shape).
    #[arg(long)]
    pub fc_width: Option<i64>,
    /// σ of the pose box's random centre shift in training (image px, per axis): how far off
    /// the localization stage's centre the pose networks learn to cope with.
    #[arg(long, default_value_t = SampleConfig::default().pose_translation_sigma_px)]
    #[serde(default = "default_shift_sigma_px")]
    pub shift_sigma_px: f64,
    /// How the loss weighs each sample's error e: `squared` (e², the thesis's MSE and
    /// quaternion losses) or `distance` (e itself, which minimises the mean error; the centre's
    /// distance, the rotation's chordal distance, each keypoint's distance). A resumed run may
    /// change it.
    #[arg(long, default_value_t = Loss::Squared)]
    #[serde(default)]
    pub loss: Loss,
    /// Pose boxes turned so the hand's principal axis is vertical (`principal-axis`; the
    /// network then learns that turn and its 180° flip instead of every in-plane rotation) or
    /// upright (`none`). A resumed run may change it: the network is fine-tuned on the new boxes.
    #[arg(long, value_enum, default_value_t = Align::None)]
    #[serde(default)]
    pub align: Align,
    /// The dense network's rotation loss, in centimetres per degree: the chordal distance (in
    /// degrees) of the rotation that aligns the canonical palm with the voted palm joints, as
    /// the runtime makes it, to the true rotation, added to the joint and vote distances
    /// (`--loss distance`). 0 leaves it out. A resumed run may change it.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub rotation_weight: f64,
    /// The dense network's palm fit: the weight of each palm joint (the wrist, then the
    /// metacarpal and proximal joints of the index, middle, ring and little fingers),
    /// comma-separated, stored in its metadata, where the runtime's fit and the rotation loss
    /// read them. Left out, a new network weights them all 1 and a resumed one keeps its own.
    #[arg(long, value_delimiter = ',')]
    #[serde(default)]
    pub palm_fit_weights: Option<Vec<f64>>,
    /// Train on the scenes of these depth-camera profiles (comma-separated, or `all`): a camera
    /// drawn from one of them per scene, hands at 0.3–4.5 m, close views and held objects
    /// (`SceneConfig::sensor_mix`). Left out: the Kinect v1 at 0.8–3.5 m. A resumed run may
    /// change it.
    #[arg(long, value_delimiter = ',')]
    #[serde(default)]
    pub sensors: Option<Vec<String>>,
    /// With `--sensors`: the share of scenes drawn from the default distribution instead (the
    /// Kinect v1 at 0.8–3.5 m, `SceneConfig::default_scene_share`), so that a network trained
    /// on the mixture keeps what it learnt there. A resumed run may change it.
    #[arg(long, default_value_t = 0.0, requires = "sensors")]
    #[serde(default)]
    pub default_scenes: f64,
    /// The pose crops smoothed before their window: `RADIUS_PX,GATE_M`, each valid cell the
    /// mean of the cells within RADIUS_PX image pixels whose depth is within GATE_M of its own
    /// (`estimator_core::crop::Smoothing`), stored in the network's metadata for the runtime.
    /// Left out, none. A resumed run may change it.
    #[arg(long, value_delimiter = ',', value_name = "RADIUS_PX,GATE_M")]
    #[serde(default)]
    pub smooth_pose: Option<Vec<f64>>,
    /// libtorch intra-op threads (the data generator uses one more).
    #[arg(long, default_value_t = 1)]
    pub threads: i32,
}

/// The centre shift of checkpoints and models written before `--shift-sigma-px` existed: the
/// 5 px of then.
pub fn default_shift_sigma_px() -> f64 {
    5.0
}

impl Args {
    pub fn sample_config(&self) -> Result<SampleConfig> {
        let mut c = SampleConfig {
            ray_relative: !self.camera_relative,
            pose_translation_sigma_px: self.shift_sigma_px,
            dense_labels: self.stage == Target::Dense,
            ..SampleConfig::default()
        };
        if let Some(names) = &self.sensors {
            c.scene = SceneConfig::sensor_mix(&sensor_list(names)?);
            if !(0.0..=1.0).contains(&self.default_scenes) {
                bail!(
                    "--default-scenes {} is a share: 0 to 1",
                    self.default_scenes
                );
            }
            c.scene.default_scene_share = self.default_scenes;
        }
        c.preprocess.pose_align = self.align.into();
        if let Some(v) = &self.smooth_pose {
            let smoothing = match v[..] {
                [radius_px, gate_m] => Smoothing { radius_px, gate_m },
                _ => bail!("--smooth-pose {v:?}: RADIUS_PX,GATE_M"),
            };
            if !smoothing.is_valid() {
                bail!("--smooth-pose {v:?}: RADIUS_PX (0–64) and GATE_M (0–1 m), both above 0");
            }
            c.preprocess.pose_smoothing = Some(smoothing);
        }
        if self.fixed_box {
            c.preprocess = Preprocess {
                localization_box: LocalizationBox::Fixed { side_px: 200.0 },
                ..c.preprocess
            };
        }
        if self.clean {
            c.scene.noise = KinectNoise::clean().into();
            c.scene.sensors.clear();
        }
        Ok(c)
    }
}

/// Profiles by name; `all` is every one.
pub fn sensor_list(names: &[String]) -> Result<Vec<SensorProfile>> {
    if names.iter().any(|n| n == "all") {
        return Ok(SensorProfile::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| n.parse::<SensorProfile>().map_err(anyhow::Error::msg))
        .collect()
}

/// `meta` with the architecture `--conv-channels`, `--conv-kernels` and `--fc-width` ask for.
fn shape(mut meta: ModelMeta, args: &Args) -> Result<ModelMeta> {
    if let Some(c) = &args.conv_channels {
        if c.is_empty() || c.len() > 6 || c.iter().any(|&c| c < 1) {
            bail!("--conv-channels: 1 to 6 positive channel counts (each convolution halves the 64 px crop)");
        }
        if c.len() != meta.conv_channels.len() {
            meta.conv_kernels = (0..c.len()).map(|i| if i == 0 { 5 } else { 3 }).collect();
        }
        meta.conv_channels.clone_from(c);
    }
    if let Some(k) = &args.conv_kernels {
        let n = meta.conv_channels.len();
        if k.len() != n || k.iter().any(|&k| k < 1 || k % 2 == 0) {
            bail!("--conv-kernels: {n} odd sizes for the {n} convolutions of this network");
        }
        meta.conv_kernels.clone_from(k);
    }
    if let Some(w) = args.fc_width {
        if w < 1 {
            bail!("--fc-width {w} must be positive");
        }
        meta.fc_width = w;
    }
    Ok(meta)
}

/// Where a run stands, saved with each checkpoint.
#[derive(Debug, Serialize, Deserialize)]
struct Progress {
    step: u64,
    stream_position: u64,
    elapsed_s: f64,
    args: Args,
}

impl Progress {
    /// The progress file at `path`, for the run that `flag` continues.
    fn read(path: &Path, flag: &str) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{flag}: reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }
}

/// A file beside the model `out`: `pose_dense.ot` → `pose_dense.<suffix>` (its metadata, loss
/// curve, training state).
pub(crate) fn sidecar(out: &Path, suffix: &str) -> PathBuf {
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("model");
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// A batch's inputs `[n, 1, 64, 64]` and targets: `[n, k]` for the holistic shape; the
/// joints `[n, J, 3]` and the hand masks `[n, 1, 64, 64]` for the dense one.
struct Batch {
    x: Tensor,
    y: Tensor,
    mask: Option<Tensor>,
    /// The dense network's: what its rotation loss compares with.
    rotations: Option<RotationLabels>,
}

/// A batch's true rotations and the frames they are in, for the dense network's rotation loss.
struct RotationLabels {
    /// The rotation labels, `[n, 3, 3]`.
    rotations: Tensor,
    /// Each sample's [`label_frame`], `[n, 3, 3]`.
    frames: Tensor,
}

/// Matrices as a tensor `[n, 3, 3]`.
fn matrix_tensor(matrices: impl Iterator<Item = Matrix3<f64>>) -> Result<Tensor> {
    let flat: Vec<f32> = matrices
        .flat_map(|m| (0..9).map(move |k| m[(k / 3, k % 3)] as f32))
        .collect();
    Ok(Tensor::f_of_slice(&flat)?.f_view([-1, 3, 3])?)
}

/// Rotations as a tensor `[n, 3, 3]`.
fn rotation_tensor(rotations: &[Rotation3<f64>]) -> Result<Tensor> {
    matrix_tensor(rotations.iter().map(|r| *r.matrix()))
}

/// The linear map from a change of a joint's label (crop x, y and window depth, as the dense
/// network votes them) to the change of the joint, in metres, in the frame the sample's
/// rotation label is in (the ray through the crop, the crop's in-plane turn, mirrored for right
/// hands), at the crop's centre: the camera's projection, nearly linear over a hand.
fn label_frame(
    sample: &Sample,
    camera: &PinholeCamera,
    window: &DepthWindow,
    ray_relative: bool,
) -> Matrix3<f64> {
    let input = &sample.input;
    let to_network = input
        .rotation_from_network(camera, &Rotation3::identity(), ray_relative)
        .inverse();
    let mirror = match input.side {
        Side::Left => Matrix3::identity(),
        Side::Right => mirror_matrix(),
    };
    let point = |k: [f64; 3]| {
        mirror * (to_network * input.keypoint_from_network(camera, window, &k)).coords
    };
    let centre = [0.0, 0.0, f64::from(window.center_m)];
    let step = 1e-3;
    let mut frame = Matrix3::zeros();
    for axis in 0..3 {
        let (mut ahead, mut behind) = (centre, centre);
        ahead[axis] += step;
        behind[axis] -= step;
        frame.set_column(axis, &((point(ahead) - point(behind)) / (2.0 * step)));
    }
    frame
}

/// The joints of the unarticulated hand model in its hand frame: the dense network's canonical
/// hand, stored in its metadata.
fn canonical_joints(model: &HandModel) -> Vec<[f64; 3]> {
    estimator_core::hand_shape::canonical_joints(model)
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect()
}

/// Whether every trainable variable's gradient is finite.
fn gradients_finite(vs: &tch::nn::VarStore) -> bool {
    vs.trainable_variables()
        .iter()
        .all(|v| v.grad().isfinite().all().int64_value(&[]) != 0)
}

/// The rotation loss of the dense network: what it adds to a batch's loss, and how much.
struct RotationLoss {
    /// The canonical palm, `[P, 3]` (metres, a left hand).
    canonical_palm: Tensor,
    /// [`PALM_JOINTS`] as an index tensor.
    palm: Tensor,
    /// The palm fit's weight of each of them (`[P]`, the network's metadata).
    palm_weights: Tensor,
    weight: f64,
}

impl RotationLoss {
    fn new(meta: &ModelMeta, weight: f64) -> Result<Option<Self>> {
        if weight == 0.0 {
            return Ok(None);
        }
        if meta.canonical_joints.len() != JOINTS {
            bail!("--rotation-weight: the dense network has no canonical hand in its metadata");
        }
        let flat: Vec<f32> = PALM_JOINTS
            .iter()
            .flat_map(|&j| meta.canonical_joints[j].map(|v| v as f32))
            .collect();
        let palm: Vec<i64> = PALM_JOINTS.iter().map(|&j| j as i64).collect();
        Ok(Some(Self {
            canonical_palm: Tensor::f_of_slice(&flat)?.f_view([-1, 3])?,
            palm: Tensor::f_of_slice(&palm)?,
            palm_weights: Tensor::f_of_slice(&meta.palm_weights().map(|w| w as f32))?,
            weight,
        }))
    }

    /// The rotations `[n, 3, 3]` the palm fit makes of the joints `joints` (`[n, J, 3]`, the
    /// network's units), in the frames of `labels`: what the loss compares with their rotations.
    fn fitted(&self, joints: &Tensor, labels: &RotationLabels) -> Tensor {
        let palm = joints
            .index_select(1, &self.palm)
            .matmul(&labels.frames.transpose(1, 2));
        dense::aligning_rotations(&self.canonical_palm, &self.palm_weights, &palm)
    }
}

fn batch_tensors(samples: &[Sample], head: Option<Head>, config: &SampleConfig) -> Result<Batch> {
    let center_m = config.preprocess.pose_window.center_m;
    if head == Some(Head::Dense) {
        return Ok(Batch {
            x: inputs(samples)?,
            y: dense::joint_targets(samples.iter().map(|s| s.joints_target.as_slice()))?,
            mask: Some(dense::mask_targets(
                samples.iter().map(|s| s.hand_mask.as_slice()),
            )?),
            rotations: Some(RotationLabels {
                rotations: rotation_tensor(
                    &samples
                        .iter()
                        .map(|s| s.rotation_target)
                        .collect::<Vec<_>>(),
                )?,
                frames: matrix_tensor(samples.iter().map(|s| {
                    label_frame(
                        s,
                        &config.scene.camera,
                        &config.preprocess.pose_window,
                        config.ray_relative,
                    )
                }))?,
            }),
        });
    }
    let (x, y) = tensors(samples, head, center_m)?;
    Ok(Batch {
        x,
        y,
        mask: None,
        rotations: None,
    })
}

/// The crops of a batch, `[n, 1, 64, 64]`.
fn inputs(samples: &[Sample]) -> Result<Tensor> {
    let n = samples.len() as i64;
    let mut pixels = Vec::with_capacity(samples.len() * CROP_LEN);
    for s in samples {
        pixels.extend_from_slice(&s.input.pixels);
    }
    Ok(Tensor::f_of_slice(&pixels)?.f_view([n, 1, CROP_SIZE as i64, CROP_SIZE as i64])?)
}

/// Inputs `[n, 1, 64, 64]` and targets `[n, k]` of a batch.
fn tensors(samples: &[Sample], head: Option<Head>, center_m: f32) -> Result<(Tensor, Tensor)> {
    let n = samples.len() as i64;
    let x = inputs(samples)?;
    let (targets, k) = match head {
        None => (
            samples
                .iter()
                .flat_map(|s| s.center_target)
                .collect::<Vec<f32>>(),
            2,
        ),
        Some(h) => {
            let kps: Vec<[f32; 9]> = samples.iter().map(|s| s.keypoints_target).collect();
            let rots: Vec<_> = samples.iter().map(|s| s.rotation_target).collect();
            (h.targets(&kps, &rots, center_m), h.outputs())
        }
    };
    Ok((x, Tensor::f_of_slice(&targets)?.f_view([n, k])?))
}

/// The loss of a network on a batch.
fn batch_loss(
    net: &StageNet,
    batch: &Batch,
    train: bool,
    kind: Loss,
    rotation: Option<&RotationLoss>,
) -> Tensor {
    match (net.net.dense(), &batch.mask) {
        (Some(d), Some(mask)) => {
            let out = d.dense(&batch.x, train);
            let l = d.loss(&out, &batch.y, mask, kind);
            match (rotation, &batch.rotations) {
                (Some(r), Some(labels)) => {
                    l + dense::rotation_loss(&r.fitted(&out.joints, labels), &labels.rotations)
                        * r.weight
                }
                _ => l,
            }
        }
        _ => loss(net, &batch.x, &batch.y, train, kind),
    }
}

/// The loss of a holistic stage network on a batch.
pub fn loss(net: &StageNet, x: &Tensor, y: &Tensor, train: bool, kind: Loss) -> Tensor {
    let out = net.net.forward_t(x, train);
    match (net.meta.head, kind) {
        (None, Loss::Squared) => out.mse_loss(y, tch::Reduction::Mean),
        // the distance of the centre, in crop units
        (None, Loss::Distance) => kind.of_differences(&(out - y)),
        (Some(h), _) => h.loss(&out, y, kind),
    }
}

#[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
pub fn run(args: &Args) -> Result<()> {
    let (stage, head) = args.stage.stage_head();
    if !(args.shift_sigma_px >= 0.0 && args.shift_sigma_px.is_finite()) {
        bail!(
            "--shift-sigma-px {} must be a finite σ ≥ 0",
            args.shift_sigma_px
        );
    }
    if !(args.rotation_weight >= 0.0 && args.rotation_weight.is_finite()) {
        bail!(
            "--rotation-weight {} must be a finite weight ≥ 0",
            args.rotation_weight
        );
    }
    if args.rotation_weight > 0.0 && head != Some(Head::Dense) {
        bail!("--rotation-weight is the dense network's rotation loss: train --stage dense");
    }
    if args.palm_fit_weights.is_some() && head != Some(Head::Dense) {
        bail!("--palm-fit-weights weight the dense network's palm fit: train --stage dense");
    }
    if stage == Stage::Localization && args.align != Align::None {
        bail!("--align turns the pose stage's boxes; the localization stage has none to turn");
    }
    if stage == Stage::Localization && args.smooth_pose.is_some() {
        bail!("--smooth-pose smooths the pose stage's crops; train a pose network with it");
    }
    if args.seed >= 1_000_000 {
        bail!("--seed {} is in the held-out range (≥ 1 000 000) that evaluation uses; train with seeds < 1000", args.seed);
    }
    let config = args.sample_config()?;
    let progress_path = sidecar(&args.out, "train.json");
    let loss_path = sidecar(&args.out, "loss.csv");
    // before libtorch starts its worker threads, which inherit it
    flush_denormals();
    tch::set_num_threads(args.threads);
    tch::manual_seed(args.seed as i64);

    let mut meta = shape(
        ModelMeta::new(stage, head, config.preprocess, config.ray_relative),
        args,
    )?;
    if args.restart_schedule && !args.resume && args.widen_from.is_none() {
        bail!("--restart-schedule restarts the schedule of a resumed run: add --resume or --widen-from");
    }
    let (mut net, mut step, mut position, mut elapsed_before) = if let Some(from) = &args.widen_from
    {
        if from == &args.out {
            bail!(
                "--widen-from {} is --out: write the wider network to another file",
                from.display()
            );
        }
        if args.conv_kernels.is_some() || args.fc_width.is_some() {
            bail!(
                "--widen-from keeps the kernels of {}: give only --conv-channels",
                from.display()
            );
        }
        let source = StageNet::load(from, stage, head)?;
        let p = Progress::read(&sidecar(from, "train.json"), "--widen-from")?;
        let mut net = source
            .widened(&meta.conv_channels)
            .with_context(|| format!("--widen-from {}", from.display()))?;
        net.meta.preprocess.pose_align = config.preprocess.pose_align;
        net.meta.preprocess.pose_smoothing = config.preprocess.pose_smoothing;
        if let Some(dir) = args.out.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let from_log = sidecar(from, "loss.csv");
        std::fs::copy(&from_log, &loss_path)
            .with_context(|| format!("copying {}", from_log.display()))?;
        truncate_loss_log(&loss_path, p.step)?;
        println!(
            "widening {} from {:?} to {:?} channels at step {} ({:.0} s trained)",
            from.display(),
            source.meta.conv_channels,
            net.meta.conv_channels,
            p.step,
            p.elapsed_s
        );
        (net, p.step, p.stream_position, p.elapsed_s)
    } else if args.resume {
        let p = Progress::read(&progress_path, "--resume")?;
        let mut net = StageNet::load(&args.out, stage, head)?;
        let asked =
            args.conv_channels.is_some() || args.conv_kernels.is_some() || args.fc_width.is_some();
        let loaded = &net.meta;
        if asked
            && (&loaded.conv_channels, &loaded.conv_kernels, loaded.fc_width)
                != (&meta.conv_channels, &meta.conv_kernels, meta.fc_width)
        {
            bail!(
                "--resume: {} has convolutions {:?} (kernels {:?}) and fc {}, not the shape the flags ask for; leave the shape flags out to continue it",
                args.out.display(),
                loaded.conv_channels,
                loaded.conv_kernels,
                loaded.fc_width
            );
        }
        if net.meta.preprocess.pose_align != config.preprocess.pose_align {
            println!(
                "--align: {:?} boxes from here on (the checkpoint was trained on {:?})",
                config.preprocess.pose_align, net.meta.preprocess.pose_align
            );
            net.meta.preprocess.pose_align = config.preprocess.pose_align;
        }
        if net.meta.preprocess.pose_smoothing != config.preprocess.pose_smoothing {
            println!(
                "--smooth-pose: {:?} from here on (the checkpoint was trained on {:?})",
                config.preprocess.pose_smoothing, net.meta.preprocess.pose_smoothing
            );
            net.meta.preprocess.pose_smoothing = config.preprocess.pose_smoothing;
        }
        net.vs.unfreeze();
        truncate_loss_log(&loss_path, p.step)?;
        println!(
            "resuming {} at step {} ({:.0} s trained)",
            args.out.display(),
            p.step,
            p.elapsed_s
        );
        (net, p.step, p.stream_position, p.elapsed_s)
    } else {
        meta.training = serde_json::json!({});
        if meta.is_dense() {
            meta.canonical_joints = canonical_joints(&HandModel::embedded()?);
        }
        if let Some(dir) = args.out.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::write(&loss_path, "step,loss,lr,elapsed_s\n")
            .with_context(|| format!("writing {}", loss_path.display()))?;
        (StageNet::new(meta), 0, 0, 0.0)
    };
    if step >= args.steps {
        bail!(
            "{} is already trained for {} steps (of {})",
            args.out.display(),
            step,
            args.steps
        );
    }

    // Data generator: one thread, its own one-thread rayon pool, a short queue.
    let (tx, rx) = mpsc::sync_channel::<(Vec<Sample>, u64)>(3);
    let gen_config = config.clone();
    let batch = args.batch;
    let seed = args.seed;
    std::thread::spawn(move || {
        let Ok(model) = HandModel::embedded() else {
            return;
        };
        let Ok(pool) = rayon::ThreadPoolBuilder::new().num_threads(1).build() else {
            return;
        };
        pool.install(|| {
            let mut stream = SampleStream::new(gen_config, stage, seed, &model);
            stream.seek(position);
            loop {
                let samples = stream.next_batch(batch);
                if tx.send((samples, stream.position())).is_err() {
                    break;
                }
            }
        });
    });

    let mut opt = tch::nn::Adam {
        wd: args.weight_decay,
        ..Default::default()
    }
    .build(&net.vs, args.lr)?;
    if let Some(weights) = &args.palm_fit_weights {
        net.meta.palm_fit_weights = weights.clone();
        net.meta
            .validate()
            .map_err(|e| anyhow::anyhow!("--palm-fit-weights: {e}"))?;
    }
    let rotation = RotationLoss::new(&net.meta, args.rotation_weight)?;
    let bar = ProgressBar::new(args.steps);
    bar.set_style(ProgressStyle::with_template(
        "{bar:30} {pos}/{len} steps  {msg}  {per_sec}  eta {eta}",
    )?);
    bar.set_position(step);
    let start = Instant::now();
    // Adam's moments are not checkpointed, so a resumed run warms up again from where it resumed.
    let warmup_from = step;
    let mut log = OpenOptions::new()
        .append(true)
        .create(true)
        .open(&loss_path)?;
    let mut smoothed = f64::NAN;
    let mut skipped = 0u64;
    let mut pace = Throughput::default();
    while step < args.steps {
        let waiting = Instant::now();
        let (samples, pos) = rx.recv().context("the data generator stopped")?;
        pace.waited_s += waiting.elapsed().as_secs_f64();
        let computing = Instant::now();
        pace.samples += samples.len() as u64;
        position = pos;
        let batch = batch_tensors(&samples, head, &config)?;
        let warmup = 100.0;
        let t = match (args.time_schedule, args.minutes) {
            (true, Some(m)) => (start.elapsed().as_secs_f64() / (m * 60.0)).min(1.0),
            _ if args.restart_schedule => {
                (step - warmup_from) as f64 / (args.steps - warmup_from) as f64
            }
            _ => step as f64 / args.steps as f64,
        };
        let lr = scheduled_lr(args.lr, step - warmup_from, warmup, t);
        opt.set_lr(lr);
        let l = batch_loss(&net, &batch, true, args.loss, rotation.as_ref());
        opt.zero_grad();
        l.backward();
        // the rotation loss's SVD has no finite gradient where the voted palm's shape is
        // degenerate (two equal singular values): such a step is skipped, not taken
        if rotation.is_none() || gradients_finite(&net.vs) {
            opt.step();
        } else {
            skipped += 1;
        }
        let value = l.f_double_value(&[])?;
        pace.computed_s += computing.elapsed().as_secs_f64();
        if !value.is_finite() {
            bail!("loss became {value} at step {step}; lower --lr");
        }
        smoothed = if smoothed.is_nan() {
            value
        } else {
            0.98 * smoothed + 0.02 * value
        };
        step += 1;
        let elapsed = elapsed_before + start.elapsed().as_secs_f64();
        writeln!(log, "{step},{value:.6},{lr:.3e},{elapsed:.1}")?;
        if step % 10 == 0 {
            bar.set_message(format!("loss {smoothed:.4}"));
        }
        bar.set_position(step);
        let out_of_time = args
            .minutes
            .is_some_and(|m| elapsed - elapsed_before >= m * 60.0);
        if step % args.checkpoint_every == 0 || step == args.steps || out_of_time {
            checkpoint(
                &mut net,
                args,
                &progress_path,
                step,
                position,
                elapsed,
                &pace,
            )?;
        }
        if out_of_time {
            bar.abandon_with_message(format!(
                "time limit: stopped at step {step}, resume with --resume"
            ));
            println!("{}", pace.line());
            return Ok(());
        }
    }
    elapsed_before += start.elapsed().as_secs_f64();
    bar.finish_with_message(format!("loss {smoothed:.4}"));
    println!(
        "trained {} for {step} steps in {elapsed_before:.0} s; final smoothed loss {smoothed:.5}",
        args.out.display()
    );
    println!("{}", pace.line());
    if skipped > 0 {
        println!("{skipped} steps skipped: their rotation loss had no finite gradient");
    }
    Ok(())
}

/// Where this run's time went: waiting for the data generator, or computing a step (the
/// batch's tensors, forward, backward and update).
#[derive(Debug, Default)]
struct Throughput {
    samples: u64,
    waited_s: f64,
    computed_s: f64,
}

impl Throughput {
    fn samples_per_s(&self) -> f64 {
        self.samples as f64 / (self.waited_s + self.computed_s).max(1e-9)
    }

    fn waiting_share(&self) -> f64 {
        self.waited_s / (self.waited_s + self.computed_s).max(1e-9)
    }

    fn line(&self) -> String {
        format!(
            "{:.0} samples/s; {:.0} % of the time waiting for the data generator, {:.0} % computing steps",
            self.samples_per_s(),
            100.0 * self.waiting_share(),
            100.0 * (1.0 - self.waiting_share())
        )
    }
}

/// Drops the loss lines of steps after `step`: a run stopped between checkpoints logged steps
/// whose weights were never saved, and the resumed run logs them again.
fn truncate_loss_log(path: &Path, step: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, l)| {
            *i == 0
                || l.split(',')
                    .next()
                    .and_then(|s| s.parse::<u64>().ok())
                    .is_some_and(|s| s <= step)
        })
        .map(|(_, l)| l)
        .collect();
    if kept.len() < text.lines().count() {
        std::fs::write(path, kept.join("\n") + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// The learning rate `steps` after a (re)start with `warmup` steps of linear warm-up, at the
/// fraction `t` of the cosine schedule: from `peak` down to 5 % of it.
pub fn scheduled_lr(peak: f64, steps: u64, warmup: f64, t: f64) -> f64 {
    peak * (steps as f64 / warmup).min(1.0)
        * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
}

/// This run's command line as a model's metadata records it: the model's own file name after
/// `--out`, not the folder it was trained in.
pub fn recorded_command() -> String {
    crate::command_line()
        .split(' ')
        .scan(false, |after_out, a| {
            let a = if std::mem::replace(after_out, a == "--out") {
                Path::new(a)
                    .file_name()
                    .map_or(a.into(), |n| n.to_string_lossy())
            } else {
                a.into()
            };
            Some(a.into_owned())
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Saves weights, metadata (with how they were trained) and the run's progress.
fn checkpoint(
    net: &mut StageNet,
    args: &Args,
    progress_path: &Path,
    step: u64,
    position: u64,
    elapsed: f64,
    pace: &Throughput,
) -> Result<()> {
    net.meta.training = serde_json::json!({
        "command": recorded_command(),
        "seed": args.seed,
        "steps": step,
        "batch": args.batch,
        "lr": args.lr,
        "weight_decay": args.weight_decay,
        "noise_in_training": !args.clean,
        "wall_time_s": elapsed.round(),
        "libtorch_threads": args.threads,
        "loss": args.loss,
        "samples_per_s": (pace.samples_per_s() * 10.0).round() / 10.0,
        "data_wait_share": (pace.waiting_share() * 1000.0).round() / 1000.0,
    });
    if net.meta.head.is_some() {
        net.meta.training["shift_sigma_px"] = args.shift_sigma_px.into();
    }
    if net.meta.is_dense() {
        net.meta.training["rotation_weight"] = args.rotation_weight.into();
    }
    net.save(&args.out)?;
    let p = Progress {
        step,
        stream_position: position,
        elapsed_s: elapsed,
        args: args.clone(),
    };
    std::fs::write(progress_path, serde_json::to_string_pretty(&p)? + "\n")
        .with_context(|| format!("writing {}", progress_path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Kind;

    #[test]
    fn the_palm_of_the_true_joints_gives_the_true_rotation() {
        // the rotation loss compares the palm fit of the voted joints, in the frame the labels
        // are in, with the rotation label: on the labels themselves the two must agree (the palm
        // is nearly rigid; hand size and articulation move it a little). The training stream's
        // dense samples, on the principal-axis boxes of the shipped networks.
        let mut config = SampleConfig {
            dense_labels: true,
            ..SampleConfig::default()
        };
        config.preprocess.pose_align = PoseAlign::PrincipalAxis;
        let model = HandModel::embedded().unwrap();
        let samples = SampleStream::new(config.clone(), Stage::Pose, 5, &model).next_batch(64);
        let batch = batch_tensors(&samples, Some(Head::Dense), &config).unwrap();
        let labels = batch.rotations.as_ref().unwrap();
        let mut meta = ModelMeta::new(
            Stage::Pose,
            Some(Head::Dense),
            config.preprocess,
            config.ray_relative,
        );
        meta.canonical_joints = canonical_joints(&model);
        let mut wrist = vec![1.0; PALM_JOINTS.len()];
        wrist[0] = 8.0;
        for weights in [vec![], wrist] {
            meta.palm_fit_weights = weights;
            let fitted = RotationLoss::new(&meta, 1.0)
                .unwrap()
                .unwrap()
                .fitted(&batch.y, labels);
            let truth = &labels.rotations;
            // angle of Rᵀ·T from its trace
            let trace = fitted
                .transpose(1, 2)
                .matmul(truth)
                .diagonal(0, 1, 2)
                .sum_dim_intlist(Some([1i64].as_slice()), false, Kind::Float);
            let angles: Vec<f64> = Vec::<f32>::from(((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos())
                .iter()
                .map(|a| f64::from(*a).to_degrees())
                .collect();
            let mean = angles.iter().sum::<f64>() / angles.len() as f64;
            let max = angles.iter().cloned().fold(0.0, f64::max);
            println!(
                "weights {:?}: mean {mean:.2}° max {max:.2}°",
                meta.palm_fit_weights
            );
            assert!(mean < 2.0 && max < 6.0, "mean {mean:.2}°, max {max:.2}°");
        }
    }
}
