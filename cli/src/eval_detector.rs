//! `hand_orientation eval-detector`: the whole-frame hand detector on held-out frames of every
//! sensor profile: recall, precision and side by distance bin and by people in view, the
//! orientation end to end from detected hands against a tracker's guesses of the same hands,
//! the detector's time per frame, a threshold sweep and a gallery.
//!
//! A hand counts when the sensor measured at least 30 of its pixels and its centre is on the
//! image; a detection is right when it lies within 4 cm (3-D) of such a hand's centre. A
//! detection near a hand that does not count (hidden, off the image) is neither right nor wrong.
//! The tables judge the hands the product publishes: each detection moved by the localization
//! stage ([`estimator_core::pipeline::Estimator::refine_detections`]) and estimated, at the
//! pose stage's centre, where the node's tf frame puts it (a detection whose estimate fails is
//! not published). The moved detections before the pose stage, and the detector's own, are
//! judged beside them. With `--clips`, streams of people are judged too, tracked as the node
//! tracks them ([`Stream`]).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use serde::Serialize;

use estimator_core::detect::{Detection, Detector, Grid, DETECTOR_FILE};
use estimator_core::metrics::orientation_error_rad;
use estimator_core::pipeline::{distinct_hands, EstimatorSettings, Published, DISTINCT_HANDS_M};
use estimator_core::pipeline::{EstimateError, Estimator, HandEstimate, HandGuess};
use estimator_core::tracking::{HandTracker, TrackedHand, TrackerSettings};
use hand_synth::{DetectionFrame, FrameKind, HandModel, HandTruth};
use hand_training::detector::MIN_VISIBLE_PX;

use crate::stats::{mean, median};

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    /// The detector (default: `detector.ot` in `--models`).
    #[arg(long)]
    pub detector: Option<PathBuf>,
    #[arg(long, default_value_t = 400)]
    pub frames: u64,
    /// Held-out seed (the report's is 1 000 000, validation 3 000 000).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a Markdown table here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Skip the orientation from a tracker's guesses of the detected hands (the detections still
    /// go through both stages, to be published where the pose stage puts them).
    #[arg(long)]
    pub skip_orientation: bool,
    /// Draw the first 12 frames with their hands and detections into this PNG.
    #[arg(long)]
    pub gallery: Option<PathBuf>,
    /// Streams of people judged as the node publishes them, tracked (0: none).
    #[arg(long, default_value_t = 0)]
    pub clips: u64,
    /// Frames of each stream, at 30 frames per second.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(2..=300))]
    pub clip_frames: u64,
    /// Also judge the published hands with each of these radii for dropping a second hand on
    /// one hand (m, comma-separated; the product's is `DISTINCT_HANDS_M`), on the same frames.
    #[arg(long, value_delimiter = ',', value_parser = radius_m)]
    pub distinct_m: Vec<f64>,
}

/// A radius of `--distinct-m`: 0 to 1 m.
fn radius_m(s: &str) -> Result<f64, String> {
    let r: f64 = s.trim().parse().map_err(|e| format!("{s}: {e}"))?;
    if (0.0..=1.0).contains(&r) {
        Ok(r)
    } else {
        Err(format!("{s}: a radius from 0 to 1 m"))
    }
}

/// The published hands judged with one radius of `--distinct-m`.
#[derive(Debug, Clone, Serialize)]
pub struct DistinctCandidate {
    pub radius_m: f64,
    /// Single frames at 0.3–3.5 m, at the detector's threshold.
    pub frames: Row,
    /// The streams, where `--clips` asked for them.
    pub streams: Option<Row>,
}

/// `shown` (strongest first) and their estimates' indexes `from`, less each hand within
/// `radius_m` of one before it ([`distinct_hands`]).
fn distinct(shown: &[Detection], from: &[usize], radius_m: f64) -> (Vec<Detection>, Vec<usize>) {
    let centres: Vec<_> = shown.iter().map(|d| Some(d.position_in_camera)).collect();
    let keep = distinct_hands(&centres, &vec![true; shown.len()], radius_m);
    shown
        .iter()
        .zip(from)
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|((d, f), _)| (*d, *f))
        .unzip()
}

/// Frames per second of the streams.
pub const CLIP_FPS: f64 = 30.0;

/// Hands within this of a detection are found by it (m).
pub const MATCH_M: f64 = 0.04;
/// The orientation and the published centre are measured on the hands a detection lies within
/// this of (m): every hand a user gets a frame for, the localization stage refining the rest.
pub const NEAR_M: f64 = 0.10;
/// Distance bins (m).
pub const BINS: [(&str, f64, f64); 5] = [
    ("0.3-0.8", 0.3, 0.8),
    ("0.8-1.5", 0.8, 1.5),
    ("1.5-2.5", 1.5, 2.5),
    ("2.5-3.5", 2.5, 3.5),
    ("3.5-4.5", 3.5, 4.5),
];
/// The range the targets are stated for (m).
pub const TARGET_RANGE_M: (f64, f64) = (0.3, 3.5);
/// Thresholds of the sweep.
pub const SWEEP: [f64; 11] = [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7];

#[derive(Debug, Clone, Default, Serialize)]
pub struct Counts {
    pub hands: usize,
    pub found: usize,
    pub side_right: usize,
    pub detections: usize,
    pub false_detections: usize,
}

impl Counts {
    pub fn recall(&self) -> f64 {
        self.found as f64 / self.hands.max(1) as f64
    }
    pub fn precision(&self) -> f64 {
        1.0 - self.false_detections as f64 / self.detections.max(1) as f64
    }
    pub fn side_accuracy(&self) -> f64 {
        self.side_right as f64 / self.found.max(1) as f64
    }
    fn add(&mut self, o: &Counts) {
        self.hands += o.hands;
        self.found += o.found;
        self.side_right += o.side_right;
        self.detections += o.detections;
        self.false_detections += o.false_detections;
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub group: String,
    pub hands: usize,
    pub recall: f64,
    pub precision: f64,
    pub side_accuracy: f64,
}

fn row(group: String, c: &Counts) -> Row {
    Row {
        group,
        hands: c.hands,
        recall: c.recall(),
        precision: c.precision(),
        side_accuracy: c.side_accuracy(),
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Orientation {
    /// Hands both ways estimated (a published hand within 10 cm, and a tracker guess).
    pub hands: usize,
    /// The share of the counted hands at 0.3–3.5 m with a published hand within 10 cm.
    pub near_recall: f64,
    /// The published centre of those hands: median error (m) and the share
    /// within 4 cm.
    pub centre_median_m: f64,
    pub centre_within_4cm: f64,
    pub from_detections_mean_deg: f64,
    pub from_detections_median_deg: f64,
    pub from_tracker_mean_deg: f64,
    pub from_tracker_median_deg: f64,
}

/// Where the detected positions go wrong: on the hands a detection lies within 10 cm of, its
/// error across the ray (at the hand's depth) and along it.
#[derive(Debug, Clone, Serialize)]
pub struct PositionError {
    pub hands: usize,
    pub across_median_m: f64,
    pub along_median_m: f64,
    /// Signed: the detection's depth less the hand centre's (m).
    pub along_signed_median_m: f64,
    pub across_within_4cm: f64,
    pub along_within_4cm: f64,
}

impl PositionError {
    fn of(errors: &[(f64, f64)]) -> Option<Self> {
        let across: Vec<f64> = errors.iter().map(|e| e.0).collect();
        let along: Vec<f64> = errors.iter().map(|e| e.1.abs()).collect();
        let signed: Vec<f64> = errors.iter().map(|e| e.1).collect();
        let share = |v: &[f64]| v.iter().filter(|&&d| d <= MATCH_M).count() as f64 / v.len() as f64;
        (!errors.is_empty()).then(|| PositionError {
            hands: errors.len(),
            across_median_m: median(&across),
            along_median_m: median(&along),
            along_signed_median_m: median(&signed),
            across_within_4cm: share(&across),
            along_within_4cm: share(&along),
        })
    }
}

/// A detection's error across the ray through the hand centre (at its depth) and along it (m).
fn position_error(d: &Detection, h: &HandTruth) -> (f64, f64) {
    let p = d.position_in_camera;
    let c = h.center;
    let across = ((p.x / p.z - c.x / c.z).hypot(p.y / p.z - c.y / c.z)) * c.z;
    (across, p.z - c.z)
}

#[derive(Debug, Clone, Serialize)]
pub struct DetectorEvaluation {
    pub command: String,
    pub detector: String,
    pub seed: u64,
    pub frames: u64,
    pub threshold: f64,
    /// The published hands (the moved detections, estimated, at the pose stage's centre) at
    /// 0.3–3.5 m, every frame.
    pub target_range: Row,
    /// The detections moved by the localization stage, before the pose stage, at 0.3–3.5 m.
    pub moved: Row,
    /// The moved detections' position error, as [`DetectorEvaluation::position`].
    pub moved_position: Option<PositionError>,
    /// The detector's own detections at 0.3–3.5 m, every frame.
    pub detections: Row,
    /// (threshold, recall, precision) of the detector's own detections at 0.3–3.5 m.
    pub detections_sweep: Vec<(f64, f64, f64)>,
    /// The detector's own positions' error, as [`DetectorEvaluation::position`].
    pub detections_position: Option<PositionError>,
    pub by_distance: Vec<Row>,
    pub by_people: Vec<Row>,
    pub by_sensor: Vec<Row>,
    /// (threshold, recall, precision) at 0.3–3.5 m.
    pub sweep: Vec<(f64, f64, f64)>,
    /// The threshold of the sweep with the largest smaller of recall and precision.
    pub best_threshold: f64,
    /// Detections in frames with nobody in view, per frame.
    pub empty_room_detections_per_frame: f64,
    /// The published hands at 0.3–3.5 m that lie within 4 cm of no hand, by what the camera
    /// sees at their pixel: (what, share of them), the most common first.
    pub false_hands_on: Vec<(String, f64)>,
    /// The published positions' error on the hands a published hand lies within 10 cm of, at
    /// 0.3–3.5 m.
    pub position: Option<PositionError>,
    pub orientation: Option<Orientation>,
    /// Detector time per frame (grid, network, decoding), one thread, by sensor (ms).
    pub ms_per_frame: Vec<(String, f64)>,
    /// The localization stage's time per frame moving the detections, one thread (median ms).
    pub refine_ms_per_frame: f64,
    /// Streams of people, tracked as the node tracks them.
    pub streams: Option<Stream>,
    /// The radius within which a second published hand on one hand is dropped, as the
    /// product does (m; `DISTINCT_HANDS_M`).
    pub distinct_m: f64,
    /// The figures with each radius of `--distinct-m`.
    pub distinct_candidates: Vec<DistinctCandidate>,
}

/// Streams of people ([`DetectionFrame::people_clip`]) judged frame by frame as the node
/// publishes them: tracked ([`Estimator::detect_tracked`], the node's track settings), each
/// tracked hand estimated and placed where the pose stage puts it, with its
/// track's side; from each stream's second frame on (a track is published from its second
/// detection), every published hand judged at 0.3–3.5 m.
#[derive(Debug, Clone, Serialize)]
pub struct Stream {
    pub clips: u64,
    pub frames_per_clip: u64,
    pub counts: Row,
    /// As [`DetectorEvaluation::false_hands_on`].
    pub false_hands_on: Vec<(String, f64)>,
}

/// The counts of one frame's detections against its hands (within `range` m for the hands;
/// detections judged wherever they are, except near hands outside the range).
fn judge(
    hands: &[HandTruth],
    found: &[Detection],
    threshold: f64,
    range: (f64, f64),
    match_m: f64,
) -> (Counts, Vec<(usize, usize)>, Vec<usize>) {
    let counted = |h: &HandTruth| {
        h.visible_px >= MIN_VISIBLE_PX && h.pixel.is_some() && {
            let p = h.pixel.unwrap_or_default();
            p.x.is_finite() && p.y.is_finite()
        }
    };
    let dets: Vec<&Detection> = found.iter().filter(|d| d.score >= threshold).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (hi, h) in hands.iter().enumerate() {
        for (di, d) in dets.iter().enumerate() {
            let dist = (d.position_in_camera - h.center).norm();
            if dist <= match_m {
                pairs.push((dist, hi, di));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut hand_of = vec![None; dets.len()];
    let mut taken = vec![false; hands.len()];
    for (_, hi, di) in pairs {
        if !taken[hi] && hand_of[di].is_none() {
            taken[hi] = true;
            hand_of[di] = Some(hi);
        }
    }
    let in_range = |h: &HandTruth| h.center.z >= range.0 && h.center.z < range.1;
    let mut c = Counts::default();
    let (mut matched, mut false_at) = (Vec::new(), Vec::new());
    let index_of = |d: &Detection| {
        found
            .iter()
            .position(|f| std::ptr::eq(f, d))
            .unwrap_or_default()
    };
    for h in hands.iter() {
        if counted(h) && in_range(h) {
            c.hands += 1;
        }
    }
    for (di, d) in dets.iter().enumerate() {
        match hand_of[di] {
            Some(hi) => {
                let h = &hands[hi];
                if !in_range(h) {
                    continue;
                }
                if counted(h) {
                    c.detections += 1;
                    c.found += 1;
                    if d.side == h.side {
                        c.side_right += 1;
                    }
                    matched.push((hi, index_of(d)));
                }
            }
            None => {
                // a detection near a hand that does not count (hidden, barely visible) is not
                // false; one near nothing is
                let near_uncounted = hands
                    .iter()
                    .any(|h| (d.position_in_camera - h.center).norm() < 0.15 && !counted(h));
                let z = d.position_in_camera.z;
                if !near_uncounted && z >= range.0 && z < range.1 {
                    c.detections += 1;
                    c.false_detections += 1;
                    false_at.push(index_of(d));
                }
            }
        }
    }
    (c, matched, false_at)
}

/// What a false hand lies on: the simulator's object at its pixel, in words.
fn surface(id: u8) -> &'static str {
    use hand_synth::scene::object;
    match id {
        object::HAND => "a hand, beyond 10 cm of its centre",
        id if id >= hand_synth::HAND_IDS => "a hand, beyond 10 cm of its centre",
        object::ARM => "an arm",
        object::BODY => "a torso",
        object::HEAD => "a head or neck",
        object::LEG => "a leg or foot",
        object::OCCLUDER => "furniture or an object",
        object::ROOM => "the wall or the floor",
        _ => "no surface (a hole, or out of range)",
    }
}

/// Adds the false hands `false_at` of `shown` in `frame` to `tally`, by what they lie on.
fn tally_surfaces(
    tally: &mut std::collections::BTreeMap<&'static str, usize>,
    frame: &DetectionFrame,
    shown: &[Detection],
    false_at: &[usize],
) {
    for &i in false_at {
        let at = shown[i].position_in_camera;
        let nearest = frame
            .hands
            .iter()
            .map(|h| (h.center - at).norm())
            .fold(f64::INFINITY, f64::min);
        let what = if nearest <= MATCH_M {
            "a hand another published hand was matched to"
        } else if nearest <= NEAR_M {
            "within 10 cm of a hand's centre"
        } else {
            surface(frame.object_at(&shown[i].pixel))
        };
        *tally.entry(what).or_default() += 1;
    }
}

/// `tally` as (what, share of the false hands), the most common first.
fn surface_shares(tally: &std::collections::BTreeMap<&'static str, usize>) -> Vec<(String, f64)> {
    let total = tally.values().sum::<usize>().max(1) as f64;
    let mut out: Vec<(String, f64)> = tally
        .iter()
        .map(|(k, &n)| (k.to_string(), n as f64 / total))
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

/// One list of detections judged frame by frame: the sweep, the counts at the threshold (within
/// 4 cm), the counts within 10 cm and those hands' position errors.
struct Tally {
    sweep: Vec<Counts>,
    at_threshold: Counts,
    near: Counts,
    position_errors: Vec<(f64, f64)>,
}

impl Tally {
    fn new() -> Self {
        Tally {
            sweep: vec![Counts::default(); SWEEP.len()],
            at_threshold: Counts::default(),
            near: Counts::default(),
            position_errors: Vec::new(),
        }
    }

    /// Adds one frame's `found` against its `hands`; gives the frame's counts at `threshold`
    /// and its hands paired with a detection within 10 cm (hand, detection index).
    fn add(
        &mut self,
        hands: &[HandTruth],
        found: &[Detection],
        threshold: f64,
    ) -> (Counts, Vec<(usize, usize)>, Vec<usize>) {
        for (i, &t) in SWEEP.iter().enumerate() {
            self.sweep[i].add(&judge(hands, found, t, TARGET_RANGE_M, MATCH_M).0);
        }
        let (c, _, false_at) = judge(hands, found, threshold, TARGET_RANGE_M, MATCH_M);
        let (near, matched, _) = judge(hands, found, threshold, TARGET_RANGE_M, NEAR_M);
        self.at_threshold.add(&c);
        self.near.add(&near);
        self.position_errors.extend(
            matched
                .iter()
                .map(|&(h, d)| position_error(&found[d], &hands[h])),
        );
        (c, matched, false_at)
    }

    /// (threshold, recall, precision) of the sweep.
    fn sweep(&self) -> Vec<(f64, f64, f64)> {
        SWEEP
            .iter()
            .zip(&self.sweep)
            .map(|(&t, c)| (t, c.recall(), c.precision()))
            .collect()
    }
}

#[allow(clippy::too_many_lines)] // held at its size by scripts/check_layers.py
pub fn run(args: &Args) -> Result<DetectorEvaluation> {
    let path = args
        .detector
        .clone()
        .unwrap_or_else(|| args.models.join(DETECTOR_FILE));
    let detector = Detector::load(&path).with_context(|| format!("loading {}", path.display()))?;
    estimator_core::model::set_threads(1);
    let estimator = EstimatorSettings {
        models: args.models.clone(),
        threads: 1,
        detector: args.clips > 0,
        detector_file: Some(path.clone()),
        ..EstimatorSettings::default()
    }
    .build()?;
    let published = Published::default();
    let model = HandModel::embedded()?;
    let low = SWEEP[0].min(detector.threshold);
    let (mut reported, mut moved, mut own) = (Tally::new(), Tally::new(), Tally::new());
    let mut by_bin = vec![Counts::default(); BINS.len()];
    let mut by_people: std::collections::BTreeMap<String, Counts> = Default::default();
    let mut by_sensor: std::collections::BTreeMap<String, Counts> = Default::default();
    let mut refine_ms = Vec::new();
    let mut times: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let (mut empty_frames, mut empty_detections) = (0usize, 0usize);
    let (mut from_det, mut from_tracker) = (Vec::new(), Vec::new());
    let mut centre_m = Vec::new();
    let mut tiles = Vec::new();
    let mut false_on = Default::default();
    let mut single_candidates = vec![Counts::default(); args.distinct_m.len()];
    for k in 0..args.frames {
        let frame = DetectionFrame::sample(hand_synth::item_seed(args.seed, k), &[], &model);
        let view = frame.image.view();
        let started = Instant::now();
        let grid = Grid::new(&view, &frame.camera)?;
        let raw = detector.detect_grid_at(&grid, &frame.camera, low)?;
        times
            .entry(frame.sensor.name().into())
            .or_default()
            .push(started.elapsed().as_secs_f64() * 1e3);
        let started = Instant::now();
        let found = estimator.refine_detections(&view, &frame.camera, raw.clone());
        refine_ms.push(started.elapsed().as_secs_f64() * 1e3);
        own.add(&frame.hands, &raw, detector.threshold);
        moved.add(&frame.hands, &found, detector.threshold);
        let guesses: Vec<HandGuess> = found.iter().map(Detection::guess).collect();
        let estimates = estimator.estimate(&view, &frame.camera, &guesses);
        let (all, all_from) = published_at(&found, &estimates, &published);
        for (c, &r) in single_candidates.iter_mut().zip(&args.distinct_m) {
            let (s, _) = distinct(&all, &all_from, r);
            c.add(
                &judge(
                    &frame.hands,
                    &s,
                    detector.threshold,
                    TARGET_RANGE_M,
                    MATCH_M,
                )
                .0,
            );
        }
        let (shown, from) = distinct(&all, &all_from, DISTINCT_HANDS_M);
        if args.gallery.is_some() && tiles.len() < 12 {
            tiles.push(tile(&frame, &shown, detector.threshold));
        }
        let (c, matched, false_at) = reported.add(&frame.hands, &shown, detector.threshold);
        tally_surfaces(&mut false_on, &frame, &shown, &false_at);
        by_sensor
            .entry(frame.sensor.name().into())
            .or_default()
            .add(&c);
        let people = match frame.kind {
            FrameKind::People(1) => "1 person".into(),
            FrameKind::People(n) => format!("{n} people"),
            FrameKind::OneHand => "one hand".into(),
            FrameKind::Empty => "empty room".into(),
        };
        by_people.entry(people).or_default().add(&c);
        for (b, (_, lo, hi)) in BINS.iter().enumerate() {
            by_bin[b].add(
                &judge(
                    &frame.hands,
                    &shown,
                    detector.threshold,
                    (*lo, *hi),
                    MATCH_M,
                )
                .0,
            );
        }
        if frame.kind == FrameKind::Empty {
            empty_frames += 1;
            empty_detections += shown
                .iter()
                .filter(|d| d.score >= detector.threshold)
                .count();
        }
        if !args.skip_orientation {
            let hands: Vec<&HandTruth> = matched.iter().map(|(h, _)| &frame.hands[*h]).collect();
            let tracked: Vec<HandGuess> = hands
                .iter()
                .map(|h| HandGuess {
                    side: h.side,
                    position_in_camera: h.tracker_guess,
                })
                .collect();
            let a = matched.iter().map(|(_, d)| &estimates[from[*d]]);
            let b = estimator.estimate(&view, &frame.camera, &tracked);
            for ((h, a), b) in hands.iter().zip(a).zip(&b) {
                let rot = |e: &Result<_, _>| e.as_ref().ok().and_then(|e| published.rotation(e));
                if let Ok(e) = a {
                    centre_m.push((e.center_in_camera - h.center).norm());
                }
                if let (Some(ra), Some(rb)) = (rot(a), rot(b)) {
                    from_det.push(orientation_error_rad(&ra, &h.camera_from_hand).to_degrees());
                    from_tracker.push(orientation_error_rad(&rb, &h.camera_from_hand).to_degrees());
                }
            }
        }
    }
    let (streams, stream_candidates) = if args.clips > 0 {
        let (st, c) = streams(args, &estimator, &published, &model)?;
        (Some(st), Some(c))
    } else {
        (None, None)
    };
    let distinct_candidates = args
        .distinct_m
        .iter()
        .enumerate()
        .map(|(i, &radius_m)| DistinctCandidate {
            radius_m,
            frames: row("0.3-3.5 m".into(), &single_candidates[i]),
            streams: stream_candidates
                .as_ref()
                .map(|c: &Vec<Counts>| row("0.3-3.5 m".into(), &c[i])),
        })
        .collect();
    let sweep = reported.sweep();
    let best_threshold = sweep
        .iter()
        .max_by(|a, b| a.1.min(a.2).total_cmp(&b.1.min(b.2)))
        .map_or(detector.threshold, |s| s.0);
    let out = DetectorEvaluation {
        command: crate::command_line(),
        detector: path.display().to_string(),
        seed: args.seed,
        frames: args.frames,
        threshold: detector.threshold,
        target_range: row("0.3-3.5 m".into(), &reported.at_threshold),
        moved: row("0.3-3.5 m".into(), &moved.at_threshold),
        moved_position: PositionError::of(&moved.position_errors),
        detections: row("0.3-3.5 m".into(), &own.at_threshold),
        detections_sweep: own.sweep(),
        detections_position: PositionError::of(&own.position_errors),
        by_distance: BINS
            .iter()
            .zip(&by_bin)
            .map(|((name, _, _), c)| row(format!("{name} m"), c))
            .collect(),
        by_people: by_people.iter().map(|(k, c)| row(k.clone(), c)).collect(),
        by_sensor: by_sensor.iter().map(|(k, c)| row(k.clone(), c)).collect(),
        sweep,
        best_threshold,
        empty_room_detections_per_frame: empty_detections as f64 / empty_frames.max(1) as f64,
        false_hands_on: surface_shares(&false_on),
        position: PositionError::of(&reported.position_errors),
        orientation: (!from_det.is_empty()).then(|| Orientation {
            hands: from_det.len(),
            near_recall: reported.near.recall(),
            centre_median_m: median(&centre_m),
            centre_within_4cm: centre_m.iter().filter(|&&d| d <= MATCH_M).count() as f64
                / centre_m.len().max(1) as f64,
            from_detections_mean_deg: mean(&from_det),
            from_detections_median_deg: median(&from_det),
            from_tracker_mean_deg: mean(&from_tracker),
            from_tracker_median_deg: median(&from_tracker),
        }),
        ms_per_frame: times.iter().map(|(k, v)| (k.clone(), median(v))).collect(),
        refine_ms_per_frame: median(&refine_ms),
        streams,
        distinct_m: DISTINCT_HANDS_M,
        distinct_candidates,
    };
    if let Some(path) = &args.gallery {
        ros_bridge::draw::sheet(&tiles, 4)
            .save(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let text = serde_json::to_string_pretty(&out)? + "\n";
    if let Some(json) = &args.json {
        std::fs::write(json, &text).with_context(|| format!("writing {}", json.display()))?;
    }
    if let Some(report) = &args.report {
        std::fs::write(report, markdown(&out))
            .with_context(|| format!("writing {}", report.display()))?;
    }
    println!("{}", headline(&out));
    Ok(out)
}

/// The hands published from `found`: each whose estimate succeeded, where the pose stage puts
/// it, with `found`'s side and score (`from`: its estimate's index).
fn published_at(
    found: &[Detection],
    estimates: &[Result<HandEstimate, EstimateError>],
    published: &Published,
) -> (Vec<Detection>, Vec<usize>) {
    found
        .iter()
        .zip(estimates)
        .enumerate()
        .filter_map(|(i, (d, e))| {
            let e = e
                .as_ref()
                .ok()
                .filter(|e| published.rotation(e).is_some())?;
            let at = Detection {
                pixel: e.center_px,
                position_in_camera: e.center_in_camera,
                ..*d
            };
            Some((at, i))
        })
        .unzip()
}

/// [`Stream`]: `args.clips` streams of `args.clip_frames` frames.
fn streams(
    args: &Args,
    estimator: &Estimator,
    published: &Published,
    model: &HandModel,
) -> Result<(Stream, Vec<Counts>)> {
    let mut counts = Counts::default();
    let mut candidates = vec![Counts::default(); args.distinct_m.len()];
    let mut false_on = Default::default();
    for k in 0..args.clips {
        // seeds of their own, apart from the single frames'
        let clip = DetectionFrame::people_clip(
            hand_synth::item_seed(args.seed + 500_000, k),
            &[],
            CLIP_FPS,
        );
        let mut tracks = HandTracker::new(TrackerSettings::default());
        for i in 0..args.clip_frames {
            let frame = clip.frame(i, model);
            let view = frame.image.view();
            let (_, tracked) =
                estimator.detect_tracked(&view, &frame.camera, &mut tracks, i as f64 / CLIP_FPS)?;
            let hands: Vec<Detection> = tracked.iter().map(TrackedHand::hand).collect();
            let guesses: Vec<HandGuess> = hands.iter().map(Detection::guess).collect();
            let estimates = estimator.estimate(&view, &frame.camera, &guesses);
            let (all, all_from) = published_at(&hands, &estimates, published);
            if i == 0 {
                continue;
            }
            for (c, &r) in candidates.iter_mut().zip(&args.distinct_m) {
                let (s, _) = distinct(&all, &all_from, r);
                c.add(&judge(&frame.hands, &s, 0.0, TARGET_RANGE_M, MATCH_M).0);
            }
            let (shown, _) = distinct(&all, &all_from, DISTINCT_HANDS_M);
            let (c, _, false_at) = judge(&frame.hands, &shown, 0.0, TARGET_RANGE_M, MATCH_M);
            counts.add(&c);
            tally_surfaces(&mut false_on, &frame, &shown, &false_at);
        }
    }
    let stream = Stream {
        clips: args.clips,
        frames_per_clip: args.clip_frames,
        counts: row("0.3-3.5 m".into(), &counts),
        false_hands_on: surface_shares(&false_on),
    };
    Ok((stream, candidates))
}

/// One line: the target range's figures.
pub fn headline(e: &DetectorEvaluation) -> String {
    let r = &e.target_range;
    let mut s = format!(
        "detector at {:.2}: recall {:.1} %, precision {:.1} %, side {:.1} % ({} hands at 0.3-3.5 m; its own detections {:.1} %, {:.1} %); best threshold {:.2}",
        e.threshold,
        100.0 * r.recall,
        100.0 * r.precision,
        100.0 * r.side_accuracy,
        r.hands,
        100.0 * e.detections.recall,
        100.0 * e.detections.precision,
        e.best_threshold
    );
    if let Some(o) = &e.orientation {
        let _ = write!(
            s,
            "; within 10 cm {:.1} %, published centre within 4 cm {:.1} %, end to end {:.1} deg from detections, {:.1} deg from the tracker ({} hands)",
            100.0 * o.near_recall,
            100.0 * o.centre_within_4cm,
            o.from_detections_mean_deg,
            o.from_tracker_mean_deg,
            o.hands
        );
    }
    if let Some(st) = &e.streams {
        let _ = write!(
            s,
            "; streams, tracked: recall {:.1} %, precision {:.1} %, side {:.1} %",
            100.0 * st.counts.recall,
            100.0 * st.counts.precision,
            100.0 * st.counts.side_accuracy
        );
    }
    for c in &e.distinct_candidates {
        let _ = write!(
            s,
            "; a second hand dropped within {:.2} m: recall {:.1} %, precision {:.1} %",
            c.radius_m,
            100.0 * c.frames.recall,
            100.0 * c.frames.precision
        );
        if let Some(st) = &c.streams {
            let _ = write!(
                s,
                ", streams {:.1} %, {:.1} %",
                100.0 * st.recall,
                100.0 * st.precision
            );
        }
    }
    s
}

/// The report's tables.
pub fn markdown(e: &DetectorEvaluation) -> String {
    let mut s = format!(
        "# The hand detector on held-out frames\n\nGenerated by `{}`: {} frames of seed {}, every sensor profile; threshold {:.2}.\n\n",
        e.command, e.frames, e.seed, e.threshold
    );
    let table = |s: &mut String, title: &str, rows: &[Row]| {
        let _ = writeln!(
            s,
            "| {title} | hands | recall | precision | side |\n|---|---|---|---|---|"
        );
        for r in rows {
            let _ = writeln!(
                s,
                "| {} | {} | {:.1} % | {:.1} % | {:.1} % |",
                r.group,
                r.hands,
                100.0 * r.recall,
                100.0 * r.precision,
                100.0 * r.side_accuracy
            );
        }
        s.push('\n');
    };
    let _ = writeln!(
        s,
        "The tables judge the hands the product publishes: each detection moved by the localization stage and estimated, at the pose stage's centre, where the node's tf frame puts it. At 0.3–3.5 m, the moved detections before the pose stage: recall {:.1} %, precision {:.1} %; the detector's own detections: recall {:.1} %, precision {:.1} %, side {:.1} %.\n",
        100.0 * e.moved.recall,
        100.0 * e.moved.precision,
        100.0 * e.detections.recall,
        100.0 * e.detections.precision,
        100.0 * e.detections.side_accuracy
    );
    table(&mut s, "distance", &e.by_distance);
    table(&mut s, "frame", &e.by_people);
    table(&mut s, "sensor", &e.by_sensor);
    for (what, p) in [
        ("published hand", &e.position),
        ("moved detection", &e.moved_position),
        ("detection of the detector's own", &e.detections_position),
    ] {
        if let Some(p) = p {
            let _ = writeln!(
                s,
                "On the {} hands a {what} lies within 10 cm of, its position is {:.1} cm off across the ray (median; {:.1} % within 4 cm) and {:.1} cm along it ({:.1} % within 4 cm; {:+.1} cm signed, positive beyond the hand).\n",
                p.hands,
                100.0 * p.across_median_m,
                100.0 * p.across_within_4cm,
                100.0 * p.along_median_m,
                100.0 * p.along_within_4cm,
                100.0 * p.along_signed_median_m
            );
        }
    }
    if let Some(o) = &e.orientation {
        let _ = writeln!(
            s,
            "A published hand lies within 10 cm of {:.1} % of the hands at 0.3–3.5 m. On those {} hands: the published centre {:.1} cm from the truth (median), {:.1} % within 4 cm; end to end {:.1}° mean ({:.1}° median) from the detector's positions, {:.1}° ({:.1}°) from a tracker's guesses of the same hands.\n",
            100.0 * o.near_recall,
            o.hands,
            100.0 * o.centre_median_m,
            100.0 * o.centre_within_4cm,
            o.from_detections_mean_deg,
            o.from_detections_median_deg,
            o.from_tracker_mean_deg,
            o.from_tracker_median_deg
        );
    }
    if let Some(st) = &e.streams {
        let r = &st.counts;
        let _ = writeln!(
            s,
            "Streams of people ({} streams of {} frames at 30 frames per second, seeds of their own, every sensor profile), judged as the node publishes them: tracked, each tracked hand estimated at the pose stage's centre with its track's side, a track published from its second detection; every frame from each stream's second on, at 0.3–3.5 m: {} hands, recall {:.1} %, precision {:.1} %, side {:.1} %.\n",
            st.clips,
            st.frames_per_clip,
            r.hands,
            100.0 * r.recall,
            100.0 * r.precision,
            100.0 * r.side_accuracy
        );
    }
    let shares = |v: &[(String, f64)]| {
        v.iter()
            .map(|(k, f)| format!("{k} {:.0} %", 100.0 * f))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = write!(
        s,
        "What the published hands at 0.3–3.5 m that lie within 4 cm of no hand lie on (the simulator's object at their pixel): in single frames {}",
        shares(&e.false_hands_on)
    );
    if let Some(st) = &e.streams {
        let _ = write!(s, "; in the streams {}", shares(&st.false_hands_on));
    }
    let _ = writeln!(s, ".\n");
    let _ = writeln!(
        s,
        "Detections per empty room: {:.2}. Detector time per frame, one thread (median ms): {}; the localization stage moving its detections {:.2} ms more.",
        e.empty_room_detections_per_frame,
        e.ms_per_frame
            .iter()
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect::<Vec<_>>()
            .join(", "),
        e.refine_ms_per_frame
    );
    s
}

/// Tile size of the gallery (px).
const TILE: (u32, u32) = (320, 256);

/// A frame in colour (near red, far blue) scaled into a tile: each counted hand a white
/// square, a hand that does not count a grey one; each detection a dot, orange for a left
/// hand and cyan for a right one, its size its score.
fn tile(frame: &DetectionFrame, found: &[Detection], threshold: f64) -> image::RgbImage {
    use image::{Rgb, RgbImage};
    use ros_bridge::draw::{colour_depth, dot};
    let (w, h) = (frame.camera.width, frame.camera.height);
    let view = frame.image.view();
    let scale = (f64::from(TILE.0) / f64::from(w)).min(f64::from(TILE.1) / f64::from(h));
    let mut img = RgbImage::from_pixel(TILE.0, TILE.1, Rgb([255, 255, 255]));
    let (tw, th) = ((f64::from(w) * scale) as u32, (f64::from(h) * scale) as u32);
    for y in 0..th {
        for x in 0..tw {
            let d = view
                .depth_m((f64::from(x) / scale) as i64, (f64::from(y) / scale) as i64)
                .unwrap_or(f32::NAN);
            img.put_pixel(x, y, colour_depth(d, 0.3, 4.5));
        }
    }
    let at = |p: &nalgebra::Point2<f64>| nalgebra::Point2::new(p.x * scale, p.y * scale);
    for hand in &frame.hands {
        let Some(p) = hand.pixel else { continue };
        let c = if hand.visible_px >= MIN_VISIBLE_PX {
            Rgb([255, 255, 255])
        } else {
            Rgb([140, 140, 140])
        };
        let q = at(&p);
        let corner = |sx: f64, sy: f64| nalgebra::Point2::new(q.x + 5.0 * sx, q.y + 5.0 * sy);
        let square = [
            (-1.0, -1.0),
            (1.0, -1.0),
            (1.0, 1.0),
            (-1.0, 1.0),
            (-1.0, -1.0),
        ];
        for pair in square.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            ros_bridge::draw::line(&mut img, corner(a.0, a.1), corner(b.0, b.1), c, 1);
        }
    }
    for d in found.iter().filter(|d| d.score >= threshold) {
        let c = if d.side == estimator_core::Side::Left {
            Rgb([255, 150, 0])
        } else {
            Rgb([0, 230, 255])
        };
        dot(&mut img, at(&d.pixel), c, 1 + (2.0 * d.score) as i64);
    }
    img
}
