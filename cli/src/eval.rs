//! `hand_orientation eval`: the experiments of thesis chapter 5 on held-out synthetic data,
//! for every head, plus the end-to-end pipeline and the ablations; JSON, Markdown and PNG.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use estimator_core::geometry::chordal_mean;
use estimator_core::geometry::joints::PALM_JOINTS;
use estimator_core::metrics::{
    geodesic_angle_rad, largest_angle_rad, localization_error_px, orientation_error_rad,
};
use estimator_core::model::{Head, StageNet};
use estimator_core::pipeline::{
    decode_head, model_file, voted_center, Estimator, HandGuess, Published, StageTimes,
    BLEND_PUBLISHED, DEFAULT_PUBLISHED, DEFAULT_SECOND_VIEW_ABOVE_DEG, MAX_VIEWS,
};
use estimator_core::preprocess::{PoseAlign, Preprocess};
use estimator_core::{PinholeCamera, CROP_SIZE};
use hand_synth::samples::visible_hand_pixels;
use hand_synth::{
    item_seed, HandModel, Sample, SampleConfig, SampleMeta, SampleStream, Scene, Stage, Viewport,
};
use nalgebra::{Point2, Rotation3};
use rayon::prelude::*;

use crate::evaluation::{
    Ablation, Bin, Breakdowns, ByShift, EndToEnd, EndToEndHead, Evaluation, Group, JointFigures,
    Localization, Paired, PoseFigures, Row, Summary, TestSetCounts, TrainingRecord, VotedCenter,
    FAILURE_DEG, SHIFTS,
};
use crate::plot;
use crate::stats::{mean, mean_of, median, median_se, sigma, spearman};
use crate::tail::{breakdown, no_answer, pose_stage_tail, tail_hand};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder with `localization.ot` and `pose_<head>.ot` (and `ablation/` for the ablations).
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    /// Write all figures as JSON here.
    #[arg(long)]
    pub json: PathBuf,
    /// Write the Markdown report here (plots go beside it).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Test samples per experiment (per shift, end to end, each ablation arm).
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
    /// Held-out seed (training seeds are < 1000).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Leave out the ablation models (CI's quick check).
    #[arg(long)]
    pub skip_ablations: bool,
    /// Also run the end-to-end experiment with these numbers of test-time in-plane views
    /// (`Estimator::set_views`; the plain pipeline, 1 view, always runs). Comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [2])]
    pub views: Vec<usize>,
}

impl Args {
    /// The command that regenerates this run's JSON and report, as the report prints it.
    pub fn regenerate_command(&self) -> String {
        format!(
            "hand_orientation eval --models {} --json {} --report {} --samples {} --seed {}",
            self.models.display(),
            self.json.display(),
            self.report
                .as_ref()
                .map_or(String::new(), |r| r.display().to_string()),
            self.samples,
            self.seed
        )
    }
}

/// Test samples: one per scene, no augmentation, optional fixed diagonal shift.
fn test_set(
    config: &SampleConfig,
    stage: Stage,
    seed: u64,
    n: usize,
    shift: Option<f64>,
    model: &HandModel,
) -> Vec<Sample> {
    let config = SampleConfig {
        samples_per_scene: 1,
        test_shift_px: shift,
        ..config.clone()
    };
    SampleStream::new(config, stage, seed, model).next_batch(n)
}

/// One shift's test set: the shift (px) and each scene's sample (`None`: no crop there).
type ShiftSet = (u32, Vec<Option<Sample>>);

/// Per head of the blend, per shift, per scene: its rotation (`None` where its set has no crop).
type HeadPreds = Vec<Vec<Vec<Option<Rotation3<f64>>>>>;

/// Thesis-metric and geodesic errors (degrees) and the rotations they were measured on.
type SetErrors = (Vec<f64>, Vec<f64>, Vec<Rotation3<f64>>);

/// The pose stage's test sets, one per shift, of the same scenes: the first `n` scenes of
/// stream `seed` that give a shift-0 sample, each shifted by every shift in the same diagonal
/// direction. A scene whose shifted crop cannot be made at some shift (no depth near the
/// shifted centre) is `None` there: that shift's failure. Returns the scenes' shift-0 samples'
/// metadata (the truth of every set) and the sets.
fn shift_sets(
    config: &SampleConfig,
    seed: u64,
    n: usize,
    model: &HandModel,
) -> (Vec<SampleMeta>, Vec<ShiftSet>) {
    let at = |shift: u32, index: u64| {
        let c = SampleConfig {
            samples_per_scene: 1,
            test_shift_px: Some(f64::from(shift)),
            ..config.clone()
        };
        c.scene_samples(Stage::Pose, seed, index, model)
            .into_iter()
            .next()
    };
    let mut scenes = Vec::with_capacity(n);
    let mut first = 0u64;
    while scenes.len() < n {
        let chunk: Vec<(u64, Sample)> = (first..first + 256)
            .into_par_iter()
            .filter_map(|i| at(0, i).map(|s| (i, s)))
            .collect();
        scenes.extend(chunk);
        first += 256;
    }
    scenes.truncate(n);
    let truth = scenes.iter().map(|(_, s)| s.meta.clone()).collect();
    let sets = SHIFTS
        .iter()
        .map(|&shift| {
            let set = if shift == 0 {
                scenes.iter().map(|(_, s)| Some(s.clone())).collect()
            } else {
                scenes.par_iter().map(|(i, _)| at(shift, *i)).collect()
            };
            (shift, set)
        })
        .collect();
    (truth, sets)
}

/// Errors (degrees, thesis metric and geodesic) of `net` on a shift set against `truth`,
/// [`FAILURE_DEG`] for a scene without a crop; with the predictions (the truth for failures).
fn set_errors(
    net: &StageNet,
    set: &[Option<Sample>],
    truth: &[SampleMeta],
    cam: &PinholeCamera,
) -> Result<SetErrors> {
    let made: Vec<Sample> = set.iter().flatten().cloned().collect();
    let mut pred = predict_rotations(net, &made, cam)?.into_iter();
    Ok(scored(
        set.iter().map(|s| s.as_ref().and_then(|_| pred.next())),
        truth,
    ))
}

/// Errors (degrees, thesis metric and geodesic) of one prediction per scene against `truth`,
/// [`FAILURE_DEG`] where there is none; with the predictions (the truth for failures).
fn scored(
    predictions: impl Iterator<Item = Option<Rotation3<f64>>>,
    truth: &[SampleMeta],
) -> SetErrors {
    let (mut thesis, mut geo, mut rotations) = (Vec::new(), Vec::new(), Vec::new());
    for (p, t) in predictions.zip(truth) {
        let (r, (e, g)) = match p {
            Some(r) => (r, error_deg(&r, &t.camera_from_hand)),
            None => (t.camera_from_hand, (FAILURE_DEG, FAILURE_DEG)),
        };
        thesis.push(e);
        geo.push(g);
        rotations.push(r);
    }
    (thesis, geo, rotations)
}

fn inputs(samples: &[Sample]) -> Vec<f32> {
    samples
        .iter()
        .flat_map(|s| s.input.pixels.iter().copied())
        .collect()
}

/// The blend's heads' predictions on the shift sets with its second view:
/// where the heads' first answers disagree by more than `limit_deg`, each head also answers
/// the crop turned by 180° (the sample's crop reversed: the runtime's turned box samples the
/// same points, `crop.rs` tests it) and its two answers are averaged. `preds`: per head, per
/// shift, per scene; `sets`: each head's own shift sets.
fn with_second_view(
    nets: &[&StageNet],
    sets: &[&Vec<ShiftSet>],
    preds: &HeadPreds,
    limit_deg: f64,
    base: &SampleConfig,
) -> Result<HeadPreds> {
    let mut out = preds.to_vec();
    for k in 0..SHIFTS.len() {
        let scenes = preds.first().map_or(0, |p| p[k].len());
        let wanted: Vec<usize> = (0..scenes)
            .filter(|&i| {
                let each: Option<Vec<&Rotation3<f64>>> =
                    preds.iter().map(|p| p[k][i].as_ref()).collect();
                // the runtime's criterion (`Estimator::set_second_view_above`)
                each.is_some_and(|r| largest_angle_rad(r).to_degrees() > limit_deg)
            })
            .collect();
        for (h, net) in nets.iter().enumerate() {
            let turned: Vec<Sample> = wanted
                .iter()
                .filter_map(|&i| sets[h][k].1[i].clone())
                .map(|mut s| {
                    s.input.pixels.reverse();
                    s.input.crop_box = s.input.crop_box.rotated(std::f64::consts::PI);
                    s
                })
                .collect();
            let second = predict_rotations(net, &turned, &base.scene.camera)?;
            for (&i, r) in wanted.iter().zip(second) {
                if let Some(first) = out[h][k][i] {
                    out[h][k][i] = chordal_mean([(&first, 1.0), (&r, 1.0)]);
                }
            }
        }
    }
    Ok(out)
}

/// Camera-frame rotations a pose network predicts for `samples` (rendered by `cam`).
fn predict_rotations(
    net: &StageNet,
    samples: &[Sample],
    cam: &PinholeCamera,
) -> Result<Vec<Rotation3<f64>>> {
    let head = net.meta.head.context("not a pose model")?;
    let raw = net.infer(&inputs(samples))?;
    let n = head.outputs() as usize;
    Ok(samples
        .iter()
        .enumerate()
        .map(|(k, s)| {
            decode_head(head, &net.meta, &raw[k * n..(k + 1) * n], &s.input, cam).camera_from_hand
        })
        .collect())
}

/// Errors (degrees) of predictions against the samples' truth: thesis metric and geodesic.
fn errors_deg(pred: &[Rotation3<f64>], samples: &[Sample]) -> (Vec<f64>, Vec<f64>) {
    pred.iter()
        .zip(samples)
        .map(|(r, s)| error_deg(r, &s.meta.camera_from_hand))
        .unzip()
}

/// The thesis-metric and geodesic errors (degrees) of one prediction.
fn error_deg(pred: &Rotation3<f64>, truth: &Rotation3<f64>) -> (f64, f64) {
    (
        orientation_error_rad(pred, truth).to_degrees(),
        geodesic_angle_rad(pred, truth).to_degrees(),
    )
}

fn summary(thesis: &[f64], geodesic: &[f64]) -> Summary {
    Summary {
        mean_deg: mean(thesis),
        median_deg: median(thesis),
        median_se_deg: median_se(thesis),
        sd_deg: sigma(thesis),
        geodesic_mean_deg: mean(geodesic),
        samples: thesis.len(),
    }
}

/// The breakdowns of the heads' (and the blend's) errors on the shift sets,
/// with the series of the plots.
struct BreakdownBuilder<'a> {
    truth: &'a [SampleMeta],
    truth_rotations: &'a [Rotation3<f64>],
    /// Each test hand's pose class and side.
    labels: &'a [[String; 2]],
    shift_series: Vec<plot::Series>,
    palm_series: Vec<plot::Series>,
    distance_series: Vec<plot::Series>,
    hist5: Vec<(String, Vec<f64>)>,
}

impl BreakdownBuilder<'_> {
    /// The breakdowns of `name`'s errors: `at_0` (errors and predictions) at 0 px, `at_12` the
    /// errors at 12 px.
    fn figures(
        &mut self,
        name: &str,
        at_0: (&[f64], &[Rotation3<f64>]),
        at_12: &[f64],
    ) -> Breakdowns {
        let truth = self.truth;
        let (thesis, pred) = at_0;
        let palm_edges: Vec<f64> = (0..=18).map(|k| 10.0 * f64::from(k)).collect();
        let palm: Vec<f64> = truth
            .iter()
            .map(|m| m.palm_angle_rad.to_degrees())
            .collect();
        let mut by_palm = |shift: u32, errors: &[f64]| {
            let g = grouped(errors, &palm, &palm_edges);
            self.palm_series.push((
                format!("{name} shift {shift}"),
                g.iter().map(|b| (b.from + 5.0, b.mean_deg)).collect(),
            ));
            g
        };
        let by_palm_angle_shift_0 = by_palm(0, thesis);
        let by_palm_angle_shift_12 = by_palm(12, at_12);
        let distance_edges: Vec<f64> = (0..=10).map(|k| 0.8 + 0.27 * f64::from(k)).collect();
        let dist: Vec<f64> = truth.iter().map(|m| m.distance_m).collect();
        let by_distance = grouped(thesis, &dist, &distance_edges);
        self.distance_series.push((
            name.to_string(),
            by_distance
                .iter()
                .map(|b| ((b.from + b.to) / 2.0, b.mean_deg))
                .collect(),
        ));
        let group_by = |pick: usize| {
            let mut groups: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            for (e, l) in thesis.iter().zip(self.labels) {
                groups.entry(l[pick].clone()).or_default().push(*e);
            }
            groups
                .into_iter()
                .map(|(k, v)| {
                    (
                        k,
                        Group {
                            mean_deg: mean(&v),
                            samples: v.len(),
                        },
                    )
                })
                .collect()
        };
        let (by_pose_class, by_side) = (group_by(0), group_by(1));
        let beyond_3: Vec<f64> = thesis
            .iter()
            .zip(&dist)
            .filter(|(_, &d)| d > 3.0)
            .map(|(e, _)| *e)
            .collect();
        self.hist5.push((name.to_string(), thesis.to_vec()));
        Breakdowns {
            by_palm_angle_shift_0,
            by_palm_angle_shift_12,
            by_distance,
            by_pose_class,
            by_side,
            tail_shift_0: pose_stage_tail(pred, self.truth_rotations, thesis),
            beyond_3m_mean_deg: mean(&beyond_3),
            beyond_3m_sd_deg: sigma(&beyond_3),
            beyond_3m_samples: beyond_3.len(),
        }
    }
}

/// Mean error of the samples falling in each group of `key` (edges `edges`).
fn grouped(errors: &[f64], keys: &[f64], edges: &[f64]) -> Vec<Bin> {
    edges
        .windows(2)
        .map(|w| {
            let e: Vec<f64> = errors
                .iter()
                .zip(keys)
                .filter(|(_, &k)| k >= w[0] && k < w[1])
                .map(|(e, _)| *e)
                .collect();
            Bin {
                from: w[0],
                to: w[1],
                mean_deg: mean(&e),
                samples: e.len(),
            }
        })
        .collect()
}

/// The figures of one set of predictions on the shift sets (`per_shift`: each shift's thesis
/// and geodesic errors and predictions, in [`SHIFTS`] order); its curves go into `breakdowns`
/// for the plots, so every set the report names has its line in each of them.
fn pose_figures(
    breakdowns: &mut BreakdownBuilder,
    name: &str,
    per_shift: &[(u32, SetErrors)],
) -> PoseFigures {
    let at = |shift: u32| {
        per_shift
            .iter()
            .find(|(s, _)| *s == shift)
            .map(|(_, e)| e)
            .unwrap_or_else(|| unreachable!("SHIFTS has 0 and 12"))
    };
    let (zero, twelve) = (at(0), at(12));
    breakdowns.shift_series.push((
        name.to_string(),
        per_shift
            .iter()
            .map(|(s, e)| (f64::from(*s), mean(&e.0)))
            .collect(),
    ));
    PoseFigures {
        by_shift: ByShift(
            per_shift
                .iter()
                .map(|(s, (thesis, geo, _))| (*s, summary(thesis, geo)))
                .collect(),
        ),
        breakdowns: breakdowns.figures(name, (&zero.0, &zero.2), &twelve.0),
        training_scenes_shift_0: None,
    }
}

/// Runs every experiment, writes the JSON (and the plots where a report is asked for) and
/// returns the figures.
/// The pose stage alone on the shift sets: every head, and the blend users can choose (its
/// heads' rotations averaged, with the second view where they disagree, and with one view).
struct PoseStage {
    orientation: BTreeMap<String, PoseFigures>,
    pose_test_sets: ByShift<TestSetCounts>,
    /// The breakdowns' plot series.
    shift_series: Vec<plot::Series>,
    palm_series: Vec<plot::Series>,
    distance_series: Vec<plot::Series>,
    hist5: Vec<(String, Vec<f64>)>,
    /// The quaternion head's errors at every shift.
    shifts_hist: Vec<(String, Vec<f64>)>,
}

/// How many of each set's hands were kept although the depth read at their shifted centre is
/// not the hand's, and how many got no crop at all.
fn test_set_counts(sets: &[ShiftSet]) -> ByShift<TestSetCounts> {
    ByShift(
        sets.iter()
            .map(|(shift, set)| {
                let off = set
                    .iter()
                    .flatten()
                    .filter(|s| s.meta.depth_off_hand)
                    .count();
                let counts = TestSetCounts {
                    scenes: set.len(),
                    depth_off_hand: off,
                    depth_off_hand_pct: 100.0 * off as f64 / set.len().max(1) as f64,
                    no_crop: set.iter().filter(|s| s.is_none()).count(),
                };
                (*shift, counts)
            })
            .collect(),
    )
}

fn eval_pose_stage(
    args: &Args,
    base: &SampleConfig,
    heads: &[(Head, StageNet)],
    model: &HandModel,
) -> Result<PoseStage> {
    let mut orientation = BTreeMap::new();
    let mut shifts_hist = Vec::new();
    // the same scenes and shifts, upright and, for heads trained on them, in aligned boxes
    let aligned_config = SampleConfig {
        preprocess: Preprocess {
            pose_align: PoseAlign::PrincipalAxis,
            ..base.preprocess
        },
        ..base.clone()
    };
    let config_of = |net: &StageNet| match net.meta.preprocess.pose_align {
        PoseAlign::None => base,
        PoseAlign::PrincipalAxis => &aligned_config,
    };
    let (truth, upright_sets) = shift_sets(base, args.seed + 10, args.samples, model);
    let aligned_sets = heads
        .iter()
        .any(|(_, n)| n.meta.preprocess.pose_align == PoseAlign::PrincipalAxis)
        .then(|| shift_sets(&aligned_config, args.seed + 10, args.samples, model).1);
    let sets_of = |net: &StageNet| match (net.meta.preprocess.pose_align, &aligned_sets) {
        (PoseAlign::PrincipalAxis, Some(a)) => a,
        _ => &upright_sets,
    };
    let pose_test_sets = test_set_counts(&upright_sets);
    // hand pose and side of the test scenes' hands (their labels, sampled again from the
    // seeds), for the breakdowns of every head
    let labels: Vec<[String; 2]> = truth
        .iter()
        .map(|m| {
            let hand = Scene::sample(m.scene_seed, &base.scene, model).hand;
            [
                format!("{:?}", hand.pose_class).to_lowercase(),
                hand.side.as_str().to_string(),
            ]
        })
        .collect();
    let truth_rotations: Vec<Rotation3<f64>> = truth.iter().map(|m| m.camera_from_hand).collect();
    let mut breakdowns = BreakdownBuilder {
        truth: &truth,
        truth_rotations: &truth_rotations,
        labels: &labels,
        shift_series: Vec::new(),
        palm_series: Vec::new(),
        distance_series: Vec::new(),
        hist5: Vec::new(),
    };
    // the blend of heads users can choose: each of its heads' predictions per shift, kept to
    // combine below
    let blend = Published::parse(BLEND_PUBLISHED)?;
    let mut blend_preds: HeadPreds = Vec::new();
    let mut blend_nets: Vec<&StageNet> = Vec::new();
    let mut blend_weights: Vec<f64> = Vec::new();
    for (head, net) in heads {
        let mut per_shift = Vec::new();
        for (shift, set) in sets_of(net) {
            let errors = set_errors(net, set, &truth, &base.scene.camera)?;
            if *head == Head::Quaternion {
                shifts_hist.push((format!("shift {shift} px"), errors.0.clone()));
            }
            per_shift.push((*shift, errors));
        }
        let mut figures = pose_figures(&mut breakdowns, head.name(), &per_shift);
        if blend.heads().contains(head) {
            let made = |set: &[Option<Sample>], pred: &[Rotation3<f64>]| {
                set.iter()
                    .zip(pred)
                    .map(|(s, r)| s.as_ref().map(|_| *r))
                    .collect()
            };
            blend_preds.push(
                sets_of(net)
                    .iter()
                    .zip(&per_shift)
                    .map(|((_, set), (_, e))| made(set, &e.2))
                    .collect(),
            );
            blend_nets.push(net);
            blend_weights.push(blend.weight(*head));
        }
        // the fit check: scenes of the head's own training stream (rendered without the
        // training augmentation) against the held-out ones above
        if let Some(train_seed) = net.meta.training["seed"].as_u64() {
            let seen = test_set(
                config_of(net),
                Stage::Pose,
                train_seed,
                args.samples,
                Some(0.0),
                model,
            );
            let (thesis, geo) =
                errors_deg(&predict_rotations(net, &seen, &base.scene.camera)?, &seen);
            figures.training_scenes_shift_0 = Some(summary(&thesis, &geo));
        }
        orientation.insert(Row::Head(*head).key(), figures);
    }
    // the weighted chordal mean of the blend's heads' rotations on the same hands; as its
    // pipeline does, with the second view where the heads disagree (and, beside it, with one
    // view only)
    if blend.heads().len() > 1 && blend_preds.len() == blend.heads().len() {
        let combined = |preds: &HeadPreds| -> Vec<(u32, SetErrors)> {
            SHIFTS
                .iter()
                .enumerate()
                .map(|(k, &shift)| {
                    let fused = (0..truth.len()).map(|i| {
                        let each: Option<Vec<&Rotation3<f64>>> =
                            preds.iter().map(|p| p[k][i].as_ref()).collect();
                        chordal_mean(each?.into_iter().zip(blend_weights.iter().copied()))
                    });
                    (shift, scored(fused, &truth))
                })
                .collect()
        };
        let one_view = combined(&blend_preds);
        if let Some(limit) = DEFAULT_SECOND_VIEW_ABOVE_DEG {
            let sets: Vec<&Vec<ShiftSet>> = blend_nets.iter().map(|n| sets_of(n)).collect();
            let two = with_second_view(&blend_nets, &sets, &blend_preds, limit, base)?;
            orientation.insert(
                Row::Blend(BLEND_PUBLISHED).key(),
                pose_figures(&mut breakdowns, BLEND_PUBLISHED, &combined(&two)),
            );
            let name = Row::BlendOneView(BLEND_PUBLISHED).key();
            orientation.insert(
                name.clone(),
                pose_figures(&mut breakdowns, &name, &one_view),
            );
        } else {
            orientation.insert(
                Row::Blend(BLEND_PUBLISHED).key(),
                pose_figures(&mut breakdowns, BLEND_PUBLISHED, &one_view),
            );
        }
    }
    Ok(PoseStage {
        orientation,
        pose_test_sets,
        shift_series: breakdowns.shift_series,
        palm_series: breakdowns.palm_series,
        distance_series: breakdowns.distance_series,
        hist5: breakdowns.hist5,
        shifts_hist,
    })
}

/// The pose stage's plots (thesis figs. 5.5–5.8) into `dir`.
fn plot_pose_stage(dir: &Path, pose: &PoseStage) -> Result<()> {
    plot::lines(
        &dir.join("eval_shift.png"),
        "Orientation error vs centre shift (thesis fig. 5.5)",
        "shift (image px, diagonal)",
        "mean error (deg, eq. 5.5)",
        &pose.shift_series,
        false,
    )?;
    plot::lines(
        &dir.join("eval_palm_angle.png"),
        "Error by hand orientation (thesis fig. 5.6)",
        "angle between hand z and camera z (deg)",
        "mean error (deg)",
        &pose.palm_series,
        false,
    )?;
    plot::lines(
        &dir.join("eval_distance.png"),
        "Error by distance, shift 0 (thesis fig. 5.9)",
        "distance (m)",
        "mean error (deg)",
        &pose.distance_series,
        false,
    )?;
    plot::histogram(
        &dir.join("eval_hist_5deg.png"),
        "Error histogram, shift 0, 5° bins (thesis fig. 5.7)",
        "error (deg)",
        5.0,
        120.0,
        &pose.hist5,
    )?;
    plot::histogram(
        &dir.join("eval_hist_10deg.png"),
        "Error histogram, shift 0, 10° bins (thesis fig. 5.7)",
        "error (deg)",
        10.0,
        120.0,
        &pose.hist5,
    )?;
    plot::histogram(
        &dir.join("eval_hist_shifts.png"),
        "Quaternion head, all shifts (thesis fig. 5.8)",
        "error (deg)",
        10.0,
        120.0,
        &pose.shifts_hist,
    )?;
    Ok(())
}

/// Simulated tracker guesses through the whole pipeline: the blend's run (the second view
/// where its heads disagree), every head's own (one view, no second view) with the blend's row
/// added, and the same hands with more test-time views.
fn eval_end_to_end_runs(
    args: &Args,
    base: &SampleConfig,
    estimator: &mut Estimator,
    model: &HandModel,
) -> Result<(EndToEnd, Option<f64>, BTreeMap<usize, EndToEnd>)> {
    let blend = Published::parse(BLEND_PUBLISHED)?;
    // every run scores the same hands
    let run_e2e =
        |e: &Estimator| eval_end_to_end(e, &blend, base, args.seed + 100, args.samples, model);
    // the blend's pipeline: the second view where its heads disagree
    estimator.set_published_heads(blend.heads());
    let blend_run = run_e2e(estimator)?;
    // the same hands without it: every single head's own pipeline, the default's among them
    let second_view_above = estimator.second_view_above();
    estimator.set_second_view_above(None)?;
    let mut end_to_end = run_e2e(estimator)?;
    with_blend(&mut end_to_end, &blend_run, BLEND_PUBLISHED);
    // the same hands with test-time in-plane views
    let mut end_to_end_views = BTreeMap::new();
    for &views in args.views.iter().filter(|&&v| v != 1) {
        estimator
            .set_views(views)
            .map_err(anyhow::Error::msg)
            .context("--views")?;
        end_to_end_views.insert(views, run_e2e(estimator)?);
    }
    Ok((end_to_end, second_view_above, end_to_end_views))
}

pub fn run(args: &Args) -> Result<Evaluation> {
    if let Some(bad) = args.views.iter().find(|v| !(1..=MAX_VIEWS).contains(v)) {
        anyhow::bail!("--views: each count must be 1 to {MAX_VIEWS}, not {bad}");
    }
    let model = HandModel::embedded()?;
    let base = SampleConfig::default();
    let plots_dir = args
        .report
        .as_ref()
        .and_then(|r| r.parent().map(Path::to_path_buf))
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or_else(|| PathBuf::from("."));
    if args.report.is_some() {
        std::fs::create_dir_all(&plots_dir)
            .with_context(|| format!("creating {}", plots_dir.display()))?;
    }

    // --- localization ---
    let loc = StageNet::load(
        &args.models.join(model_file(None)),
        Stage::Localization,
        None,
    )?;
    let localization = eval_localization(&loc, &base, args.seed + 1, args.samples, &model)?;
    if args.report.is_some() {
        plot::histogram(
            &plots_dir.join("eval_localization_hist.png"),
            "Localization error (synthetic test set)",
            "error (image px, eq. 5.1)",
            1.0,
            30.0,
            &[("metric box".into(), localization.errors_px.clone())],
        )?;
    }

    // --- pose stage, every head, every shift ---
    let heads: Vec<(Head, StageNet)> = Head::ALL
        .iter()
        .filter_map(|&h| {
            StageNet::load(&args.models.join(model_file(Some(h))), Stage::Pose, Some(h))
                .ok()
                .map(|n| (h, n))
        })
        .collect();
    anyhow::ensure!(
        !heads.is_empty(),
        "no pose models in {}",
        args.models.display()
    );
    // how each evaluated model was trained (the report states the budget from this)
    let record = |net: &StageNet| -> TrainingRecord {
        serde_json::from_value(net.meta.training.clone()).unwrap_or_default()
    };
    let mut models = BTreeMap::new();
    models.insert("localization".to_string(), record(&loc));
    for (h, n) in &heads {
        models.insert(Row::Head(*h).key(), record(n));
    }
    let pose = eval_pose_stage(args, &base, &heads, &model)?;
    if args.report.is_some() {
        plot_pose_stage(&plots_dir, &pose)?;
    }
    let mut estimator = Estimator::new(loc, heads.into_iter().map(|(_, n)| n).collect())?;
    let (end_to_end, second_view_above, end_to_end_views) =
        eval_end_to_end_runs(args, &base, &mut estimator, &model)?;

    // --- ablations ---
    let ablation_dir = args.models.join("ablation");
    let ablation = if ablation_dir.is_dir() && !args.skip_ablations {
        eval_ablations(&ablation_dir, &base, args.seed + 200, args.samples, &model)?
    } else {
        BTreeMap::new()
    };

    if args.report.is_some() {
        plot_losses(&args.models, &plots_dir)?;
    }
    let out = Evaluation {
        synthetic: true,
        command: crate::command_line(),
        seed: args.seed,
        samples: args.samples,
        localization,
        models,
        pose_test_sets: pose.pose_test_sets,
        orientation: pose.orientation,
        end_to_end,
        second_view_above_deg: second_view_above,
        end_to_end_views,
        ablation,
    };
    if let Some(dir) = args.json.parent() {
        std::fs::create_dir_all(dir).ok();
    }
    std::fs::write(&args.json, serde_json::to_string_pretty(&out)? + "\n")
        .with_context(|| format!("writing {}", args.json.display()))?;
    Ok(out)
}

fn eval_localization(
    net: &StageNet,
    base: &SampleConfig,
    seed: u64,
    n: usize,
    model: &HandModel,
) -> Result<Localization> {
    let config = SampleConfig {
        preprocess: net.meta.preprocess,
        ..base.clone()
    };
    let samples = test_set(&config, Stage::Localization, seed, n, None, model);
    let raw = net.infer(&inputs(&samples))?;
    let mut image_px = Vec::with_capacity(samples.len());
    let mut crop_px = Vec::with_capacity(samples.len());
    for (k, s) in samples.iter().enumerate() {
        let p = s.input.crop_to_image(&Point2::new(
            f64::from(raw[2 * k]),
            f64::from(raw[2 * k + 1]),
        ));
        let e = localization_error_px(&p, &s.meta.center_px);
        image_px.push(e);
        crop_px.push(e * CROP_SIZE as f64 / s.input.crop_box.size_px.x);
    }
    let within = 100.0 * image_px.iter().filter(|&&e| e <= 8.0).count() as f64
        / image_px.len().max(1) as f64;
    Ok(Localization {
        mean_px: mean(&image_px),
        sigma_px: sigma(&image_px),
        median_px: median(&image_px),
        within_8px_pct: within,
        mean_crop_px: mean(&crop_px),
        samples: image_px.len(),
        crop_box: format!("{:?}", net.meta.preprocess.localization_box),
        errors_px: image_px,
    })
}

/// The scenes of `seed` at `indexes` whose hand shows (rendered in parallel, in index order):
/// the part of the image around the tracker's guess each.
fn visible_scenes(
    base: &SampleConfig,
    seed: u64,
    indexes: std::ops::Range<u64>,
    model: &HandModel,
) -> Vec<(Scene, estimator_core::DepthImage)> {
    indexes
        .into_par_iter()
        .filter_map(|i| {
            let scene = Scene::sample(item_seed(seed, i), &base.scene, model);
            let cam = scene.camera;
            // every visible hand counts, its guess beyond the image's border too (the
            // pipeline moves the search into the image, `Preprocess::localization_start`)
            let guess_px = cam.nearest_inside(&cam.project(&scene.hand.tracker_guess).ok()?);
            let r = cam.focal_px() * 0.75 / scene.hand.tracker_guess.z + 70.0;
            let (image, buffer) = scene.render(Viewport::around(
                cam,
                guess_px.x - r,
                guess_px.y - r,
                guess_px.x + r + 60.0,
                guess_px.y + r,
            ));
            (visible_hand_pixels(&image, &buffer) >= base.min_hand_pixels).then_some((scene, image))
        })
        .collect()
}

/// `estimator` on `n` scenes from `seed`: a row per head it runs and one for `blend`, the
/// weighted mean of some of them; the centre and the confidence are the default pipeline's.
pub(crate) fn eval_end_to_end(
    estimator: &Estimator,
    blend: &Published,
    base: &SampleConfig,
    seed: u64,
    n: usize,
    model: &HandModel,
) -> Result<EndToEnd> {
    let default = Published::default();
    let blend_name = blend.name();
    let mut per_head: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    // heads with joints: per hand the mean joint error (mm), the mean spread of the palm's votes
    // and the orientation error, to rank the spread against the error
    let mut joints: BTreeMap<&'static str, Vec<(f64, f64, f64)>> = BTreeMap::new();
    let mut confidence_and_error = Vec::new();
    // the default's vote confidence, depth check margin (m) and error, for the calibration
    let mut checked = Vec::new();
    // the default's error and its kind, hand by hand (crate::tail)
    let mut tail = Vec::new();
    let mut center_px = Vec::new();
    // the hand centre as the dense head votes it (midpoint of the middle and ring roots)
    let mut voted_center_px = Vec::new();
    let (mut attempted, mut failed) = (0usize, 0usize);
    // counts the hands that got the second view
    let mut times = StageTimes::default();
    let mut index = 0u64;
    while attempted < n {
        // render a chunk of scenes in parallel, estimate them one frame at a time; no bigger
        // than the hands still wanted need (a few scenes fail the visibility filter), so that
        // a small set does not render scenes it throws away. Which scenes are used does not
        // depend on the chunks: they are taken in index order.
        let wanted = n - attempted;
        let size = (wanted + wanted / 4 + 2).min(64) as u64;
        let chunk = visible_scenes(base, seed, index..index + size, model);
        index += size;
        for (scene, image) in chunk {
            if attempted >= n {
                break;
            }
            attempted += 1;
            let guess = HandGuess {
                side: scene.hand.side,
                position_in_camera: scene.hand.tracker_guess,
            };
            match estimator
                .estimate_timed(&image.view(), &scene.camera, &[guess], &mut times)
                .into_iter()
                .next()
            {
                Some(Ok(est)) => {
                    // the localization stage's centre (the pose crop's): the published
                    // centre where the dense head did not run
                    if let Ok(true_px) = scene.camera.project(&scene.hand.center) {
                        let refined = est.pose_input.crop_box.center_px;
                        center_px.push(localization_error_px(&refined, &true_px));
                    }
                    for h in &est.heads {
                        let e = per_head.entry(Row::Head(h.head).key()).or_default();
                        let error = orientation_error_rad(
                            &h.camera_from_hand,
                            &scene.hand.camera_from_hand,
                        )
                        .to_degrees();
                        e.0.push(error);
                        if let Some(j) = &h.joints {
                            let voted = voted_center(j);
                            if let (Ok(px), Ok(true_px)) = (
                                scene.camera.project(&voted),
                                scene.camera.project(&scene.hand.center),
                            ) {
                                voted_center_px.push(localization_error_px(&px, &true_px));
                            }
                            let truth = &scene.hand.joints;
                            let d = mean_of(j.iter().zip(truth).map(|((p, _), t)| (p - t).norm()));
                            let spread = mean_of(PALM_JOINTS.iter().map(|&k| j[k].1));
                            joints.entry(h.head.name()).or_default().push((
                                1000.0 * d,
                                spread,
                                error,
                            ));
                        }
                        e.1.push(
                            geodesic_angle_rad(&h.camera_from_hand, &scene.hand.camera_from_hand)
                                .to_degrees(),
                        );
                    }
                    // the blend's row
                    if let Some(rotation) = blend.rotation(&est).filter(|_| blend.heads().len() > 1)
                    {
                        let (thesis, geodesic) = error_deg(&rotation, &scene.hand.camera_from_hand);
                        let e = per_head.entry(blend_name.clone()).or_default();
                        e.0.push(thesis);
                        e.1.push(geodesic);
                    }
                    // the default's confidence (as a pipeline running only its heads gives it)
                    // ranked against its error
                    if let Some(rotation) = default.rotation(&est) {
                        let (thesis, _) = error_deg(&rotation, &scene.hand.camera_from_hand);
                        let votes = est.confidence_among(default.heads());
                        confidence_and_error.push((votes, thesis));
                        if let Some(check) = &est.check {
                            checked.push((votes, check.margin_m(), thesis));
                        }
                        tail.push(tail_hand(
                            &scene,
                            &image.view(),
                            &est,
                            &rotation,
                            thesis,
                            model,
                        ));
                    }
                }
                _ => {
                    failed += 1;
                    tail.push(no_answer());
                }
            }
        }
    }
    // a hand without an answer is a failure of every head
    for (thesis, geo) in per_head.values_mut() {
        thesis.extend(std::iter::repeat(FAILURE_DEG).take(failed));
        geo.extend(std::iter::repeat(FAILURE_DEG).take(failed));
    }
    let within_8 =
        |e: &[f64]| 100.0 * e.iter().filter(|&&e| e <= 8.0).count() as f64 / e.len().max(1) as f64;
    let default_errors = per_head.get(DEFAULT_PUBLISHED).map(|(t, _)| t.clone());
    let heads = per_head
        .into_iter()
        .map(|(name, (thesis, geo))| {
            // paired with what is published by default, hand by hand: its standard error is
            // what tells a difference from the sample's noise
            let minus_default = default_errors.as_ref().and_then(|d| paired(&thesis, d));
            let joints = joints.get(name.as_str()).map(|j| {
                let error_mm: Vec<f64> = j.iter().map(|t| t.0).collect();
                let pairs: Vec<(f64, f64)> = j.iter().map(|t| (t.1, t.2)).collect();
                JointFigures {
                    joint_error_mean_mm: mean(&error_mm),
                    joint_error_median_mm: median(&error_mm),
                    joint_error_sd_mm: sigma(&error_mm),
                    joint_error_median_se_mm: median_se(&error_mm),
                    spread_error_spearman: spearman(&pairs),
                }
            });
            let figures = EndToEndHead {
                summary: summary(&thesis, &geo),
                minus_default,
                joints,
                errors_deg: thesis,
            };
            (name, figures)
        })
        .collect();
    Ok(EndToEnd {
        samples: attempted,
        failed_pct: 100.0 * failed as f64 / attempted.max(1) as f64,
        second_view_pct: 100.0 * times.second_views as f64 / attempted.max(1) as f64,
        center_mean_px: mean(&center_px),
        center_sd_px: sigma(&center_px),
        center_within_8px_pct: within_8(&center_px),
        confidence_error_spearman: spearman(&confidence_and_error),
        dense_voted_center: (!voted_center_px.is_empty()).then(|| VotedCenter {
            mean_px: mean(&voted_center_px),
            sd_px: sigma(&voted_center_px),
            within_8px_pct: within_8(&voted_center_px),
        }),
        tail: (!tail.is_empty()).then(|| breakdown(&tail)),
        heads,
        checked,
    })
}

/// `a − b` hand by hand (the same hands in the same order): the mean difference and its standard
/// error, which is what tells a difference from the sample's noise. None for runs of different
/// hands.
fn paired(a: &[f64], b: &[f64]) -> Option<Paired> {
    (a.len() == b.len()).then(|| {
        let diff: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
        Paired {
            mean_deg: mean(&diff),
            se_deg: sigma(&diff) / (diff.len().max(1) as f64).sqrt(),
        }
    })
}

/// Adds the blend's rows to `own`, the run of every head's own pipeline (one view and no
/// second view, which is what publishing a single head gives: one head cannot disagree with
/// itself; the default's among them): the blend's row there becomes `"<blend>, one view"`,
/// and its row of `blend_run` (the same hands with the second view where the blend's heads
/// disagree) becomes `"<blend>"`. Every row is then paired with the default's. Only the blend's
/// row is taken from `blend_run`: there a single head's rotation is averaged over the second
/// view that the other head's disagreement bought it, which no pipeline publishing that head
/// alone does.
fn with_blend(own: &mut EndToEnd, blend_run: &EndToEnd, blend: &str) {
    if let Some(one_view) = own.heads.remove(&Row::Blend(blend).key()) {
        own.heads.insert(Row::BlendOneView(blend).key(), one_view);
    }
    if let Some(row) = blend_run.heads.get(&Row::Blend(blend).key()) {
        own.heads.insert(Row::Blend(blend).key(), row.clone());
    }
    own.second_view_pct = blend_run.second_view_pct;
    let default = own
        .heads
        .get(DEFAULT_PUBLISHED)
        .map(|h| h.errors_deg.clone());
    for row in own.heads.values_mut() {
        row.minus_default = default.as_ref().and_then(|d| paired(&row.errors_deg, d));
    }
}

fn eval_ablations(
    dir: &Path,
    base: &SampleConfig,
    seed: u64,
    n: usize,
    model: &HandModel,
) -> Result<BTreeMap<String, Ablation>> {
    let mut out = BTreeMap::new();
    let pose_set = test_set(base, Stage::Pose, seed, n, Some(0.0), model);
    for name in [
        "pose_quaternion_ray",
        "pose_quaternion_camera",
        "pose_quaternion_clean",
    ] {
        let path = dir.join(format!("{name}.ot"));
        if let Ok(net) = StageNet::load(&path, Stage::Pose, Some(Head::Quaternion)) {
            let (thesis, geo) = errors_deg(
                &predict_rotations(&net, &pose_set, &base.scene.camera)?,
                &pose_set,
            );
            out.insert(name.into(), Ablation::Pose(summary(&thesis, &geo)));
        }
    }
    // the width comparison at the full budget (10 000 steps each, the same data stream): the
    // shape shipped before against the shipped shape, on the same test set as the other arms
    for name in [
        "localization_metric",
        "localization_fixed",
        "localization_narrow",
        "localization_wide",
        "localization_narrow_10k",
    ] {
        let path = dir.join(format!("{name}.ot"));
        if let Ok(net) = StageNet::load(&path, Stage::Localization, None) {
            let v = eval_localization(&net, base, seed + 1, n, model)?;
            out.insert(name.into(), Ablation::Localization(v));
        }
    }
    Ok(out)
}

/// Training loss curves of every model in `models` (running mean over 50 steps).
fn plot_losses(models: &Path, out_dir: &Path) -> Result<()> {
    let mut series: Vec<plot::Series> = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(models)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for path in entries
        .iter()
        .filter(|p| p.to_string_lossy().ends_with(".loss.csv"))
    {
        let text = std::fs::read_to_string(path)?;
        let rows: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .filter_map(|l| {
                let mut it = l.split(',');
                Some((it.next()?.parse().ok()?, it.next()?.parse().ok()?))
            })
            .collect();
        let smoothed: Vec<(f64, f64)> = rows
            .windows(50.min(rows.len().max(1)))
            .step_by(10)
            .map(|w| {
                (
                    w[w.len() - 1].0,
                    w.iter().map(|r| r.1).sum::<f64>() / w.len() as f64,
                )
            })
            .collect();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("?")
            .trim_end_matches(".loss.csv")
            .to_string();
        series.push((name, smoothed));
    }
    if !series.is_empty() {
        plot::lines(
            &out_dir.join("train_loss.png"),
            "Training loss (running mean of 50 steps)",
            "step",
            "loss",
            &series,
            true,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rows: &[(&str, &[f64])]) -> EndToEnd {
        let heads = rows
            .iter()
            .map(|&(name, errors)| {
                let row = EndToEndHead {
                    summary: summary(errors, errors),
                    minus_default: None,
                    joints: None,
                    errors_deg: errors.to_vec(),
                };
                (name.to_string(), row)
            })
            .collect();
        EndToEnd {
            samples: 3,
            failed_pct: 0.0,
            second_view_pct: 0.0,
            center_mean_px: 3.0,
            center_sd_px: 1.0,
            center_within_8px_pct: 90.0,
            confidence_error_spearman: None,
            dense_voted_center: None,
            tail: None,
            heads,
            checked: Vec::new(),
        }
    }

    #[test]
    fn the_blends_rows_come_from_its_own_run_and_every_row_is_paired_with_the_default() {
        // in the blend's run the dense head got the second view the disagreement bought
        let blend_run = run(&[
            ("dense", &[10.0, 20.0, 30.0]),
            ("rot6d", &[12.0, 30.0, 40.0]),
            (BLEND_PUBLISHED, &[10.0, 18.0, 26.0]),
        ]);
        let mut own = run(&[
            ("dense", &[10.0, 24.0, 32.0]),
            ("rot6d", &[12.0, 34.0, 44.0]),
            (BLEND_PUBLISHED, &[10.0, 22.0, 30.0]),
        ]);
        with_blend(&mut own, &blend_run, BLEND_PUBLISHED);
        assert_eq!(
            DEFAULT_PUBLISHED, "dense",
            "the default is a single head's own pipeline"
        );
        let dense = &own.heads["dense"];
        assert_eq!(dense.errors_deg, [10.0, 24.0, 32.0], "its own pipeline");
        assert!((dense.summary.mean_deg - 22.0).abs() < 1e-12);
        assert_eq!(own.heads[BLEND_PUBLISHED].errors_deg, [10.0, 18.0, 26.0]);
        let one_view = &own.heads[&Row::BlendOneView(BLEND_PUBLISHED).key()];
        assert_eq!(one_view.errors_deg, [10.0, 22.0, 30.0]);
        let diff = |name: &str| own.heads[name].minus_default.expect("paired");
        assert!((diff(BLEND_PUBLISHED).mean_deg + 4.0).abs() < 1e-12);
        assert!((diff("rot6d").mean_deg - 8.0).abs() < 1e-12);
        assert!(diff("dense").mean_deg.abs() < 1e-12);
        // runs of other hands are not paired
        assert!(paired(&[1.0, 2.0], &[1.0]).is_none());
    }
}
