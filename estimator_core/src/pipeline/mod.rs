//! The estimator: tracker guesses in, hand centres and orientations out (thesis ch. 4).
//!
//! ```text
//!  guesses ──localization_input (each)──► one batched forward ──► centre px (un-mirrored)
//!          ──hand depth at the centre──► pose_input (each) ──► one batched forward per head
//!          ──► camera_from_hand per head (un-mirrored, ray-relative undone), keypoints
//! ```
//! With K test-time views ([`Estimator::set_views`]) every crop is cut K times, turned in the
//! image plane, within the same forwards, and each hand's K answers are averaged. With one
//! view, a hand whose heads disagree by more than [`Estimator::set_second_view_above`] gets a
//! second pose crop, turned by 180°, in one more batched forward per head.
//! A model folder may hold a pose head's variant for one family of cameras (active stereo, time
//! of flight), which their frames go through instead ([`CameraKind`]).
//! A hand whose input cannot be built (behind the camera, off the image, no valid depth at the
//! centre) gets an error of its own; the other hands of the frame are still estimated.

use std::path::Path;
use std::time::Instant;

use nalgebra::{Point2, Point3, Rotation3};

use crate::check::HandShape;
use crate::detect::Detector;
use crate::geometry::joints::{
    align_rotation, canonical_for_side, INDEX_ROOT, MIDDLE_ROOT, PALM_JOINTS, PINKIE_ROOT,
    RING_ROOT, WRIST,
};
pub use crate::geometry::HandGuess;
use crate::metrics::largest_angle_rad;
use crate::model::Stage;
use crate::model::{Head, HeadOutput, ModelError, ModelMeta, StageNet};
use crate::preprocess::{PoseAlign, Preprocess, StageInput};
use crate::{DepthView, HandKeypoints, PinholeCamera, Side};

mod camera_kind;
mod checked;
mod detected;
mod estimate;
mod groups;
mod published;
mod settings;
#[cfg(test)]
pub(crate) mod tests;
mod timing;

pub use crate::model::shipped_models_dir;
pub use camera_kind::{variant_model_file, CameraFamily, CameraKind, STEREO_SIZES, TOF_SIZES};
pub use checked::{Calibration, CALIBRATION_FILE, MARGIN_LIMIT_MM};
pub use detected::{distinct_hands, DISTINCT_HANDS_M};
pub use estimate::{decode_head, palm_rotation, voted_center, HandEstimate, HeadEstimate};
use estimate::{dense_joints, disagreement_rad, fuse_views, transpose};
pub use published::*;
pub use settings::{EstimatorSettings, SetupError};
pub use timing::{ms_since, StageTimes};

/// A second-view angle as the node's parameter and the command line take it: a negative value
/// means never (`None`); NaN stays a value, for the setter to refuse.
pub fn never_if_negative(degrees: f64) -> Option<f64> {
    let never = degrees.partial_cmp(&0.0) == Some(std::cmp::Ordering::Less);
    (!never).then_some(degrees)
}

/// Why a hand got no estimate.
#[derive(Debug, thiserror::Error)]
pub enum EstimateError {
    #[error(transparent)]
    Input(#[from] crate::Error),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{model} network failed: {reason}")]
    Inference { model: String, reason: String },
    #[error("no pose model loaded")]
    NoPoseModel,
    #[error("more than {max} hands in one frame: this one is not estimated")]
    TooManyHands { max: usize },
    #[error("the {head} head's joints fit no rotation (they coincide or lie on a line): this hand is not estimated")]
    DegenerateFit { head: &'static str },
}

/// The most hands estimated in one frame (15 tracked users have 30): the crops of one frame's
/// hands are batched, so their number bounds the memory a call may take.
pub const MAX_HANDS: usize = 64;

fn inference_failed(net: &StageNet, e: &ModelError) -> EstimateError {
    EstimateError::Inference {
        model: net.meta.kind(),
        reason: e.to_string(),
    }
}

/// The two stages with their networks.
#[derive(Debug)]
pub struct Estimator {
    localization: StageNet,
    pose: Vec<StageNet>,
    /// Per camera family (in [`CameraFamily::ALL`]'s order), per pose head, its variant where
    /// one was loaded ([`Self::set_variants`]).
    variants: [Vec<Option<StageNet>>; CameraFamily::ALL.len()],
    /// Which frames each family's variants see.
    camera_kind: CameraKind,
    /// The pose heads' shared preprocessing (aligned where one head is); none without heads.
    pose_preprocess: Option<Preprocess>,
    views: usize,
    /// With one view: the heads' disagreement (degrees) beyond which a hand gets the second
    /// view.
    second_view_above_deg: Option<f64>,
    /// The rotation published: its heads' disagreement decides the second view, a degenerate
    /// fit of one of them fails the hand, and the depth check checks it.
    published: Published,
    /// The depth check's hand ([`crate::check`]); `None`: no check.
    check: Option<HandShape>,
    /// The published confidence's calibration, where the model folder has one.
    calibration: Option<Calibration>,
    refine: bool,
    /// The whole-frame hand detector, where loaded ([`Estimator::set_detector`]).
    detector: Option<Detector>,
}

/// The heads' disagreement (degrees) beyond which a hand's pose stage also cuts its crop
/// turned by 180° and averages the two answers, by default: about a fifth of the hands. Chosen
/// for 0.8° less end-to-end error on fresh validation seeds with earlier networks
/// (models/SELECTION.md; docs/evaluation.md has
/// the report's figures, docs/performance.md the cost).
pub const DEFAULT_SECOND_VIEW_ABOVE_DEG: Option<f64> = Some(30.0);

/// The most in-plane views [`Estimator::set_views`] takes.
pub const MAX_VIEWS: usize = 16;

/// File name of a model inside a model folder: the localization net, or a pose head's.
pub fn model_file(head: Option<Head>) -> String {
    match head {
        None => "localization.ot".into(),
        Some(h) => format!("pose_{}.ot", h.name()),
    }
}

impl Estimator {
    /// Loads `localization.ot` and `pose_<head>.ot` for each head from `dir`, and each head's
    /// variants `pose_<head>.stereo.ot` and `pose_<head>.tof.ot` where the folder has them
    /// ([`CameraKind`]).
    pub fn load(dir: &Path, heads: &[Head]) -> Result<Self, ModelError> {
        let localization = StageNet::load(&dir.join(model_file(None)), Stage::Localization, None)?;
        let pose = heads
            .iter()
            .map(|&h| StageNet::load(&dir.join(model_file(Some(h))), Stage::Pose, Some(h)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut this = Self::new(localization, pose)?;
        this.calibration = Calibration::load(dir)?;
        for family in CameraFamily::ALL {
            this.set_variants(family, camera_kind::load_variants(dir, heads, family)?)?;
        }
        Ok(this)
    }

    /// Gives each pose head (in loading order) its variant for the cameras of `family`, or
    /// none; a variant must be its head's and share its preprocessing but for the smoothing of its
    /// crops (the frames it serves are cut with its own).
    pub fn set_variants(
        &mut self,
        family: CameraFamily,
        variants: Vec<Option<StageNet>>,
    ) -> Result<(), ModelError> {
        if variants.len() != self.pose.len() {
            return Err(ModelError::Mismatch {
                path: format!("pose models' {} variants", family.suffix()).into(),
                found: format!("{} variants", variants.len()),
                expected: format!("one per pose head ({})", self.pose.len()),
            });
        }
        // a variant may smooth its crops where its head does not (it was trained so); the rest
        // of the preprocessing is its head's
        let unsmoothed = |p: &StageNet| Preprocess {
            pose_smoothing: None,
            ..p.meta.preprocess
        };
        for (net, variant) in self.pose.iter().zip(&variants) {
            if let (Some(v), Some(head)) = (variant, net.meta.head) {
                if v.meta.head != net.meta.head || unsmoothed(v) != unsmoothed(net) {
                    return Err(ModelError::Mismatch {
                        path: variant_model_file(head, family).into(),
                        found: format!("{} with its own preprocessing", v.meta.kind()),
                        expected: format!(
                            "{} with the preprocessing of {}",
                            net.meta.kind(),
                            model_file(Some(head))
                        ),
                    });
                }
            }
        }
        self.variants[family.index()] = variants;
        Ok(())
    }

    /// The heads that have a variant for the cameras of `family`.
    pub fn variant_heads(&self, family: CameraFamily) -> Vec<Head> {
        self.pose
            .iter()
            .zip(&self.variants[family.index()])
            .filter(|(_, v)| v.is_some())
            .filter_map(|(n, _)| n.meta.head)
            .collect()
    }

    /// Which frames go through which family's variants (default [`CameraKind::Auto`]: by the
    /// image size).
    pub fn set_camera_kind(&mut self, kind: CameraKind) {
        self.camera_kind = kind;
    }

    pub fn camera_kind(&self) -> CameraKind {
        self.camera_kind
    }

    /// The family whose variants frames of `camera` go through: the camera kind takes the
    /// camera for one, and the folder has variants for it (of [`Self::variant_heads`]).
    pub fn variants_serving(&self, camera: &PinholeCamera) -> Option<CameraFamily> {
        self.camera_kind
            .family(camera)
            .filter(|f| self.variants[f.index()].iter().any(Option::is_some))
    }

    /// The pose stage's preprocessing for frames of `camera`: the pose heads', with the
    /// smoothing of the first variant that serves the camera where one does (a net that
    /// smooths otherwise gets its crops cut again, [`Self::pose_heads`]).
    fn pose_preprocess_for(&self, camera: &PinholeCamera) -> Option<Preprocess> {
        let pre = self.pose_preprocess?;
        Some(match self.variants_serving(camera) {
            Some(family) => Preprocess {
                pose_smoothing: (0..self.pose.len())
                    .find_map(|i| self.variants[family.index()][i].as_ref())
                    .and_then(|v| v.meta.preprocess.pose_smoothing),
                ..pre
            },
            None => pre,
        })
    }

    /// Pose head `i`'s network for frames of `camera`: its variant for the camera's family
    /// where it has one and the variants serve the camera, else the one model.
    fn pose_net(&self, i: usize, camera: &PinholeCamera) -> &StageNet {
        self.variants_serving(camera)
            .and_then(|f| self.variants[f.index()][i].as_ref())
            .unwrap_or(&self.pose[i])
    }

    /// From loaded networks; the pose heads must share their preprocessing, except its
    /// [`PoseAlign`]: where one head was trained on aligned boxes, every head sees them (a head
    /// trained on upright boxes learnt every in-plane rotation, so aligned boxes are among its
    /// inputs).
    pub fn new(localization: StageNet, pose: Vec<StageNet>) -> Result<Self, ModelError> {
        let unaligned = |p: &StageNet| Preprocess {
            pose_align: PoseAlign::None,
            ..p.meta.preprocess
        };
        if let Some(first) = pose.first() {
            for p in &pose[1..] {
                if unaligned(p) != unaligned(first) {
                    return Err(ModelError::Mismatch {
                        path: "pose models".into(),
                        found: format!("{} with other preprocessing", p.meta.kind()),
                        expected: format!("the preprocessing of {}", first.meta.kind()),
                    });
                }
            }
        }
        let pose_preprocess = pose.first().map(|first| Preprocess {
            pose_align: pose
                .iter()
                .map(|p| p.meta.preprocess.pose_align)
                .find(|&a| a != PoseAlign::None)
                .unwrap_or_default(),
            ..first.meta.preprocess
        });
        Ok(Self {
            localization,
            variants: CameraFamily::ALL.map(|_| pose.iter().map(|_| None).collect()),
            camera_kind: CameraKind::Auto,
            pose,
            pose_preprocess,
            views: 1,
            second_view_above_deg: DEFAULT_SECOND_VIEW_ABOVE_DEG,
            published: Published::default(),
            check: Some(HandShape::embedded()?),
            calibration: None,
            refine: true,
            detector: None,
        })
    }

    /// Gives the estimator a whole-frame hand detector (`None` takes it away).
    pub fn set_detector(&mut self, detector: Option<Detector>) {
        self.detector = detector;
    }

    /// The hand detector, where one was given.
    pub fn detector(&self) -> Option<&Detector> {
        self.detector.as_ref()
    }

    /// Floating-point operations of one hand through every loaded network.
    pub fn flops_per_hand(&self) -> f64 {
        self.localization.meta.flops() + self.pose_flops_per_crop()
    }

    /// Floating-point operations of one pose crop through every pose network (what a second
    /// view costs).
    pub fn pose_flops_per_crop(&self) -> f64 {
        self.pose.iter().map(|p| p.meta.flops()).sum()
    }

    /// Whether every network runs on oneDNN (see [`crate::model::InferenceNet`]).
    pub fn onednn(&self) -> bool {
        std::iter::once(&self.localization)
            .chain(&self.pose)
            .chain(self.variants.iter().flatten().flatten())
            .all(|n| n.inference().is_some_and(|f| f.onednn()))
    }

    pub fn heads(&self) -> Vec<Head> {
        self.pose.iter().filter_map(|p| p.meta.head).collect()
    }

    /// Test-time in-plane views: each stage cuts every hand's crop `views` times, turned by
    /// 360°·j/`views` about its centre (the rotations the networks were trained with; a pose
    /// stage on aligned boxes, [`PoseAlign::PrincipalAxis`], has two: its box and the box
    /// turned by 180°, and cuts `min(views, 2)`), runs
    /// them in the same batched forward and averages the answers in the image and camera
    /// frames: centres as points, rotations as the nearest rotation to their mean matrix,
    /// keypoints as points. 1 (the default) is the plain pipeline; `views` times the network
    /// work buys accuracy (docs/evaluation.md has the figures, docs/performance.md the cost).
    pub fn set_views(&mut self, views: usize) -> Result<(), ConfigError> {
        if !(1..=MAX_VIEWS).contains(&views) {
            return Err(ConfigError::Views(views));
        }
        self.views = views;
        Ok(())
    }

    pub fn views(&self) -> usize {
        self.views
    }

    /// With one view: a hand whose published heads ([`Self::set_published_heads`]) disagree
    /// by more than `degrees` (the largest angle between two of their rotations) also gets the
    /// second view, its pose crop turned by 180° about its centre, and each head's two answers
    /// are averaged as [`Self::set_views`] does; `None` never (one forward per head). Only the
    /// hands that need it pay for it: one more batched forward per head for all of them.
    pub fn set_second_view_above(&mut self, degrees: Option<f64>) -> Result<(), ConfigError> {
        if let Some(d) = degrees.filter(|d| !(d.is_finite() && (0.0..=180.0).contains(d))) {
            return Err(ConfigError::SecondView(d.to_string()));
        }
        self.second_view_above_deg = degrees;
        Ok(())
    }

    /// [`Self::set_second_view_above`] as the node's parameter and the command line take it:
    /// a negative value means never (NaN stays a value, and is refused).
    pub fn set_second_view_above_or_never(&mut self, degrees: f64) -> Result<(), ConfigError> {
        self.set_second_view_above(never_if_negative(degrees))
    }

    /// See [`Self::set_second_view_above`].
    pub fn second_view_above(&self) -> Option<f64> {
        self.second_view_above_deg
    }

    /// The disagreement beyond which a hand gets the second view, where one can: with one view
    /// and at least two published heads loaded (one head never disagrees with itself).
    pub fn second_view_runs_above(&self) -> Option<f64> {
        let published = self
            .pose
            .iter()
            .filter(|n| {
                n.meta
                    .head
                    .is_some_and(|h| self.published.heads().contains(&h))
            })
            .count();
        self.second_view_above_deg
            .filter(|_| self.views == 1 && published >= 2)
    }

    /// The heads whose rotations are published (by default the default's,
    /// [`DEFAULT_PUBLISHED`]): their disagreement decides the second view (fewer than two of
    /// them loaded: no second view), and a hand where one of them fits no rotation is an
    /// [`EstimateError::DegenerateFit`]. Heads run beside them for diagnosis count for neither.
    pub fn set_published_heads(&mut self, heads: &[Head]) {
        self.published = Published::of(heads);
    }

    /// [`Self::set_published_heads`] with the heads' weights.
    pub fn set_published(&mut self, published: Published) {
        self.published = published;
    }

    /// Whether the localization stage refines each hand position (the default). Off, the pose
    /// stage is centred on the given positions themselves: for callers whose hand positions are
    /// already exact (motion capture, a marker, labels).
    pub fn set_refine(&mut self, refine: bool) {
        self.refine = refine;
    }

    pub fn refine(&self) -> bool {
        self.refine
    }

    /// `first` and its `views − 1` in-plane turns (by 360°/`views`) about the same centre, cut
    /// as `stage`'s input.
    fn views_of(
        first: StageInput,
        views: usize,
        depth: &DepthView<'_>,
        pre: &Preprocess,
        stage: Stage,
    ) -> Vec<StageInput> {
        let turns: Vec<StageInput> = (1..views)
            .map(|j| {
                let angle = std::f64::consts::TAU * j as f64 / views as f64;
                Self::turned(&first, angle, depth, pre, stage)
            })
            .collect();
        std::iter::once(first).chain(turns).collect()
    }

    /// `input`'s crop turned by `angle` about its centre, cut as `stage`'s input.
    fn turned(
        input: &StageInput,
        angle: f64,
        depth: &DepthView<'_>,
        pre: &Preprocess,
        stage: Stage,
    ) -> StageInput {
        pre.cut(
            depth,
            input.crop_box.rotated(angle),
            input.reference_depth_m,
            stage,
            input.side,
        )
    }

    /// Stage 1 for all guesses: the refined centre pixel of each (or why not).
    pub fn localize(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guesses: &[HandGuess],
        times: &mut StageTimes,
    ) -> Vec<Result<Point2<f64>, EstimateError>> {
        let started = Instant::now();
        let pre = &self.localization.meta.preprocess;
        let inputs: Vec<Result<Vec<StageInput>, EstimateError>> = guesses
            .iter()
            .map(|g| {
                Ok(Self::views_of(
                    pre.localization_input(depth, camera, &g.position_in_camera, g.side)?,
                    self.views,
                    depth,
                    pre,
                    Stage::Localization,
                ))
            })
            .collect();
        let ok: Vec<&StageInput> = inputs
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .flatten()
            .collect();
        let pixels: Vec<f32> = ok.iter().flat_map(|i| i.pixels.iter().copied()).collect();
        times.localization_input_ms += ms_since(started);
        let started = Instant::now();
        let raw = if ok.is_empty() {
            Ok(Vec::new())
        } else {
            self.localization.infer(&pixels)
        };
        times.localization_forward_ms += ms_since(started);
        let raw = match raw {
            Ok(r) => r,
            Err(e) => {
                return guesses
                    .iter()
                    .map(|_| Err(inference_failed(&self.localization, &e)))
                    .collect()
            }
        };
        let mut k = 0;
        inputs
            .into_iter()
            .map(|r| {
                r.map(|views| {
                    let mut sum = nalgebra::Vector2::zeros();
                    for input in &views {
                        sum += input
                            .crop_to_image(&Point2::new(
                                f64::from(raw[2 * k]),
                                f64::from(raw[2 * k + 1]),
                            ))
                            .coords;
                        k += 1;
                    }
                    Point2::from(sum / views.len() as f64)
                })
            })
            .collect()
    }

    /// Stage 2 for hands with known centre pixels.
    pub fn orient(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        hands: &[(Side, Point2<f64>, f64)],
        times: &mut StageTimes,
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        let started = Instant::now();
        let Some(pre) = self.pose_preprocess_for(camera) else {
            return hands
                .iter()
                .map(|_| Err(EstimateError::NoPoseModel))
                .collect();
        };
        let views = match pre.pose_align {
            PoseAlign::None => self.views,
            PoseAlign::PrincipalAxis => self.views.min(2),
        };
        let inputs: Vec<Result<(Vec<StageInput>, f64), EstimateError>> = hands
            .iter()
            .map(|&(side, center_px, approx_depth_m)| {
                let depth_m = pre.hand_depth_m(depth, camera, &center_px, approx_depth_m)?;
                Ok((
                    Self::views_of(
                        pre.pose_input(depth, camera, center_px, depth_m, side)?,
                        views,
                        depth,
                        &pre,
                        Stage::Pose,
                    ),
                    depth_m,
                ))
            })
            .collect();
        let crops: Vec<&StageInput> = inputs
            .iter()
            .filter_map(|r| r.as_ref().ok().map(|(v, _)| v))
            .flatten()
            .collect();
        times.pose_input_ms += ms_since(started);
        let failed = |(i, e): (usize, ModelError)| {
            let net = self.pose_net(i, camera);
            hands
                .iter()
                .map(|_| Err(inference_failed(net, &e)))
                .collect()
        };
        let mut answers = match self.pose_heads(&crops, depth, camera, &pre, times) {
            Ok(a) => a.into_iter(),
            Err(e) => return failed(e),
        };
        // per hand: its views and, per view, each head's answer
        type Views = (Vec<StageInput>, f64, Vec<Vec<HeadEstimate>>);
        let mut per_hand: Vec<Result<Views, EstimateError>> = inputs
            .into_iter()
            .map(|r| {
                let (views, depth_m) = r?;
                let each = answers.by_ref().take(views.len()).collect();
                Ok((views, depth_m, each))
            })
            .collect();
        // the second view, for the hands whose heads disagree
        if let Some(limit) = self.second_view_above_deg.filter(|_| views == 1) {
            let started = Instant::now();
            let wanted: Vec<usize> = per_hand
                .iter()
                .enumerate()
                .filter_map(|(i, r)| {
                    let (_, _, each) = r.as_ref().ok()?;
                    let among = each[0]
                        .iter()
                        .filter(|h| self.published.heads().contains(&h.head));
                    (disagreement_rad(among).to_degrees() > limit).then_some(i)
                })
                .collect();
            let turned: Vec<StageInput> = wanted
                .iter()
                .filter_map(|&i| per_hand[i].as_ref().ok())
                .map(|(v, _, _)| {
                    Self::turned(&v[0], std::f64::consts::PI, depth, &pre, Stage::Pose)
                })
                .collect();
            times.pose_input_ms += ms_since(started);
            times.second_views += turned.len();
            let crops: Vec<&StageInput> = turned.iter().collect();
            let second = match self.pose_heads(&crops, depth, camera, &pre, times) {
                Ok(a) => a,
                Err(e) => return failed(e),
            };
            for ((i, input), answer) in wanted.into_iter().zip(turned).zip(second) {
                if let Ok((views, _, each)) = &mut per_hand[i] {
                    views.push(input);
                    each.push(answer);
                }
            }
        }
        let started = Instant::now();
        let estimates: Vec<_> = per_hand
            .into_iter()
            .map(|r| {
                let (views, depth_m, each) = r?;
                let side = views[0].side;
                let heads: Vec<HeadEstimate> = transpose(each)
                    .into_iter()
                    .map(|per_view| fuse_views(per_view, side))
                    .collect();
                // a published head without a rotation: no answer rather than the identity
                if let Some(h) = heads
                    .iter()
                    .find(|h| h.fit_failed && self.published.heads().contains(&h.head))
                {
                    return Err(EstimateError::DegenerateFit {
                        head: h.head.name(),
                    });
                }
                let input = views
                    .into_iter()
                    .next()
                    .unwrap_or_else(|| unreachable!("views_of gives at least one view"));
                let crop_center = input.crop_box.center_px;
                let (center_px, center_in_camera) = self
                    .voted_center(&heads, camera)
                    .unwrap_or_else(|| (crop_center, camera.unproject(&crop_center, depth_m)));
                Ok(HandEstimate {
                    side: input.side,
                    center_px,
                    center_in_camera,
                    disagreement_rad: disagreement_rad(&heads),
                    heads,
                    pose_input: input,
                    check: None,
                    calibration: self.calibration,
                })
            })
            .collect();
        times.decode_ms += ms_since(started);
        self.check_all(estimates, depth, camera, times)
    }

    /// Every pose head's answer for each of `crops` (per crop, the heads in loading order), in
    /// one batched forward per head; or the index of the network that failed and why. `crops`
    /// were cut from `depth` with `pre`; a network trained with other smoothing gets them cut
    /// again with its own.
    fn pose_heads(
        &self,
        crops: &[&StageInput],
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        pre: &Preprocess,
        times: &mut StageTimes,
    ) -> Result<Vec<Vec<HeadEstimate>>, (usize, ModelError)> {
        let mut out: Vec<Vec<HeadEstimate>> = crops
            .iter()
            .map(|_| Vec::with_capacity(self.pose.len()))
            .collect();
        if crops.is_empty() {
            return Ok(out);
        }
        let started = Instant::now();
        let pixels: Vec<f32> = crops
            .iter()
            .flat_map(|i| i.pixels.iter().copied())
            .collect();
        times.pose_input_ms += ms_since(started);
        for i in 0..self.pose.len() {
            let net = self.pose_net(i, camera);
            let smoothing = net.meta.preprocess.pose_smoothing;
            let recut: Vec<f32>;
            let pixels = if smoothing == pre.pose_smoothing {
                &pixels
            } else {
                let started = Instant::now();
                let own = Preprocess {
                    pose_smoothing: smoothing,
                    ..*pre
                };
                recut = crops
                    .iter()
                    .flat_map(|c| {
                        own.cut(depth, c.crop_box, c.reference_depth_m, Stage::Pose, c.side)
                            .pixels
                    })
                    .collect();
                times.pose_input_ms += ms_since(started);
                &recut
            };
            let started = Instant::now();
            let raw = net.infer(pixels).map_err(|e| (i, e))?;
            let Some(head) = net.meta.head else { continue };
            times.combine_pose_forward(head, ms_since(started), |a, b| a + b);
            let started = Instant::now();
            let n = head.outputs() as usize;
            for (k, (input, answers)) in crops.iter().zip(&mut out).enumerate() {
                answers.push(decode_head(
                    head,
                    &net.meta,
                    &raw[k * n..(k + 1) * n],
                    input,
                    camera,
                ));
            }
            times.decode_ms += ms_since(started);
        }
        Ok(out)
    }

    /// The hand centre as the dense head voted it (the midpoint of the middle and ring
    /// fingers' roots), in pixels and in the camera frame, where that head ran, the
    /// localization stage refined the centre (with `refine` off, the caller's positions stay
    /// the centres) and the centre is in the image. It is nearer the true centre than the
    /// localization's (`eval` reports both: `end_to_end.center_mean_px` and
    /// `end_to_end.dense_voted_center_mean_px`).
    fn voted_center(
        &self,
        heads: &[HeadEstimate],
        camera: &PinholeCamera,
    ) -> Option<(Point2<f64>, Point3<f64>)> {
        if !self.refine {
            return None;
        }
        let center = voted_center(dense_joints(heads)?);
        let px = camera
            .project(&center)
            .ok()
            .filter(|p| camera.contains(p))?;
        Some((px, center))
    }

    /// Both stages for every guess of one frame: two batched forwards plus one per extra head.
    pub fn estimate(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guesses: &[HandGuess],
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        self.estimate_timed(depth, camera, guesses, &mut StageTimes::default())
    }

    /// [`Estimator::estimate_timed`] for one group of hands on the calling thread.
    pub(super) fn estimate_group(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guesses: &[HandGuess],
        times: &mut StageTimes,
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        let centers = if self.refine {
            self.localize(depth, camera, guesses, times)
        } else {
            guesses
                .iter()
                .map(|g| {
                    let px = camera.project(&g.position_in_camera)?;
                    if !camera.contains(&px) {
                        return Err(EstimateError::Input(crate::Error::CropOutsideImage {
                            u: px.x,
                            v: px.y,
                            width: camera.width,
                            height: camera.height,
                        }));
                    }
                    Ok(px)
                })
                .collect()
        };
        let hands: Vec<(Side, Point2<f64>, f64)> = guesses
            .iter()
            .zip(&centers)
            .filter_map(|(g, c)| {
                c.as_ref()
                    .ok()
                    .map(|px| (g.side, *px, g.position_in_camera.z))
            })
            .collect();
        // `orient` answers each located hand in order
        let mut oriented = self.orient(depth, camera, &hands, times).into_iter();
        centers
            .into_iter()
            .map(|c| match c {
                Ok(_) => oriented.next().unwrap_or(Err(EstimateError::NoPoseModel)),
                Err(e) => Err(e),
            })
            .collect()
    }
}
