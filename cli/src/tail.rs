//! The large errors by kind: of the hands answered beyond 45° (and 90°), why — the depth was
//! mostly holes, the centre sat on something else, the side was named wrong, the hand was
//! turned over about its finger axis (palm taken for back), turned about its palm normal, or
//! none of these — and how much of the mean each kind makes.
//!
//! The kinds are tried in that order and the first that applies names the hand: a crop of
//! holes or a centre off the hand explains any orientation, a wrong side explains a mirrored
//! one, and the two turns are told apart by the axis of the error in the hand's own frame.
//!
//! Beside the kinds, the ceiling of a check of each answer against its depth ([`depth_cost`]):
//! with the scene known exactly but for the hand's orientation (its articulation, the arm and
//! the room as rendered), does the hand rendered at the true orientation explain the observed
//! depth better than the hand rendered at the estimate? And on the hands answered well, does
//! the estimate explain it better than the estimate turned over about its fingers? A check
//! that fails these with the scene known cannot pass them with the scene estimated. The same
//! again with the articulation unknown: every hypothesis rendered as the flat, open hand at the
//! hand's centre and scale.

use std::collections::BTreeMap;

use estimator_core::crop::CropBox;
use estimator_core::pipeline::HandEstimate;
use estimator_core::DepthView;
use hand_synth::{HandModel, JointAngles, PlacedHand, Scene, Viewport};
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use serde::Serialize;

use crate::evaluation::{Tail, FAILURE_DEG};

/// A pixel's depth disagreement counts at most this (m): a pixel the hypothesis puts on
/// another surface costs the same however far that surface is.
pub const CHECK_TOLERANCE_M: f64 = 0.03;
/// The hands "answered well" for the check's false alarms (degrees).
pub const GOOD_DEG: f64 = 30.0;

/// The thresholds of the breakdown (degrees).
pub const TAIL_DEG: [f64; 2] = [45.0, 90.0];
/// A published centre farther than this from the hand's across the line of sight is on
/// something else (m): the detector's "found" radius. Along the line of sight the published
/// centre lies on the observed surface and moves with the depth noise, so only the offset
/// across it counts ([`across_sight_m`]).
pub const OFF_HAND_M: f64 = 0.04;
/// A crop whose centre half has more than this share of pixels without a reading is mostly
/// holes.
pub const HOLES_SHARE: f64 = 0.5;
/// A turn whose axis lies within this of a hand axis is a turn about that axis (degrees).
const AXIS_DEG: f64 = 30.0;
/// A turn about the finger axis beyond this swaps palm and back (degrees).
const TURNED_OVER_DEG: f64 = 120.0;

/// Why an answer is far off: the first of these that applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TailKind {
    /// No answer at all (it counts [`FAILURE_DEG`]).
    NoAnswer,
    /// More than [`HOLES_SHARE`] of the pose crop's centre half has no depth reading.
    Holes,
    /// The published centre lies more than [`OFF_HAND_M`] from the hand's across the line of
    /// sight.
    OffHand,
    /// The side the hand was estimated as is not its own.
    SideWrong,
    /// Turned by more than 120° about an axis within 30° of the fingers: palm taken for back.
    TurnedOver,
    /// Turned about an axis within 30° of the palm normal (an in-plane turn of the crop).
    AboutPalmNormal,
    Other,
}

impl TailKind {
    pub const ALL: [Self; 7] = [
        Self::NoAnswer,
        Self::Holes,
        Self::OffHand,
        Self::SideWrong,
        Self::TurnedOver,
        Self::AboutPalmNormal,
        Self::Other,
    ];

    /// The kind's column name in the reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::NoAnswer => "no answer",
            Self::Holes => "holes",
            Self::OffHand => "off the hand",
            Self::SideWrong => "side wrong",
            Self::TurnedOver => "turned over",
            Self::AboutPalmNormal => "about the palm normal",
            Self::Other => "other",
        }
    }
}

/// The error `camera_from_hand` → `estimate` as a turn in the hand's own frame: its unit axis
/// (hand x across the knuckles, y the fingers, z the palm normal) and angle (rad).
fn error_turn(estimate: &Rotation3<f64>, truth: &Rotation3<f64>) -> Option<([f64; 3], f64)> {
    (truth.inverse() * estimate)
        .axis_angle()
        .map(|(axis, angle)| ([axis.x, axis.y, axis.z], angle))
}

/// Whether `estimate` is `truth` turned over about its finger axis (palm for back).
pub fn is_turned_over(estimate: &Rotation3<f64>, truth: &Rotation3<f64>) -> bool {
    error_turn(estimate, truth).is_some_and(|(axis, angle)| {
        angle > TURNED_OVER_DEG.to_radians() && axis[1].abs() > AXIS_DEG.to_radians().cos()
    })
}

/// How far `published` lies from `truth` across the line of sight through `truth` (camera frame, m).
pub fn across_sight_m(published: &Point3<f64>, truth: &Point3<f64>) -> f64 {
    let d = published - truth;
    let ray = truth.coords.try_normalize(1e-12).unwrap_or_else(Vector3::z);
    (d - ray * d.dot(&ray)).norm()
}

/// What one answer looked like, for [`TailKind::of`].
#[derive(Debug, Clone, Copy)]
pub struct Answer {
    pub estimate: Rotation3<f64>,
    pub truth: Rotation3<f64>,
    /// The published centre's distance from the hand's across the line of sight (m,
    /// [`across_sight_m`]).
    pub centre_off_m: f64,
    /// The share of the pose crop's centre half without a reading ([`hole_share`]).
    pub holes: f64,
    pub side_wrong: bool,
}

impl TailKind {
    /// The kind of a far-off answer (`None`: no answer).
    pub fn of(answer: Option<&Answer>) -> Self {
        let Some(a) = answer else {
            return Self::NoAnswer;
        };
        if a.holes > HOLES_SHARE {
            Self::Holes
        } else if a.centre_off_m > OFF_HAND_M {
            Self::OffHand
        } else if a.side_wrong {
            Self::SideWrong
        } else if is_turned_over(&a.estimate, &a.truth) {
            Self::TurnedOver
        } else if error_turn(&a.estimate, &a.truth)
            .is_some_and(|(axis, _)| axis[2].abs() > AXIS_DEG.to_radians().cos())
        {
            Self::AboutPalmNormal
        } else {
            Self::Other
        }
    }
}

/// The share of the centre half of `crop_box` (where the hand lies) whose pixels have no depth
/// reading, a pixel beyond the image counting as one, on a 16 × 16 grid of its points.
pub fn hole_share(depth: &DepthView<'_>, crop_box: &CropBox) -> f64 {
    const N: usize = 16;
    let (c, s) = (crop_box.angle_rad.cos(), crop_box.angle_rad.sin());
    let mut holes = 0usize;
    for i in 0..N {
        for j in 0..N {
            // -0.25..0.25 of the box along its own axes
            let u = ((i as f64 + 0.5) / N as f64 - 0.5) * 0.5 * crop_box.size_px.x;
            let v = ((j as f64 + 0.5) / N as f64 - 0.5) * 0.5 * crop_box.size_px.y;
            let p = crop_box.center_px + Point2::new(c * u - s * v, s * u + c * v).coords;
            let (x, y) = (p.x.round() as i64, p.y.round() as i64);
            holes += usize::from(depth.depth_m(x, y).is_none());
        }
    }
    holes as f64 / (N * N) as f64
}

/// The mean disagreement of `rendered` (an exact z-buffer) with the `observed` depth over the
/// buffer's viewport, per observed pixel: `min(|rendered − observed|, CHECK_TOLERANCE_M)`, a
/// pixel the hypothesis leaves empty costing the tolerance; pixels without a reading say
/// nothing. Lower is better.
pub fn depth_cost(observed: &DepthView<'_>, rendered: &hand_synth::DepthBuffer) -> f64 {
    let vp = rendered.viewport;
    let (mut sum, mut n) = (0.0, 0usize);
    for j in 0..vp.height() {
        for i in 0..vp.width() {
            let (x, y) = (i64::from(vp.x0) + i as i64, i64::from(vp.y0) + j as i64);
            let Some(o) = observed.depth_m(x, y) else {
                continue;
            };
            let r = rendered.depth[j * vp.width() + i];
            sum += if r.is_finite() {
                f64::from((r - o).abs()).min(CHECK_TOLERANCE_M)
            } else {
                CHECK_TOLERANCE_M
            };
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// How the hypotheses of [`check_ceiling`] are rendered.
#[derive(Debug, Clone, Copy)]
pub enum Articulation<'a> {
    /// The scene's own hand, turned.
    Known,
    /// The flat, open hand of this model at the hand's side, centre and scale.
    Flat(&'a HandModel),
}

/// The ceiling of the depth check on one answer, as the module says: for a far-off answer
/// whether the true orientation explains the depth better than `estimate`; for a good one
/// whether `estimate` explains it better than `estimate` turned over about its fingers.
pub fn check_ceiling(
    scene: &Scene,
    observed: &DepthView<'_>,
    crop_box: &CropBox,
    estimate: &Rotation3<f64>,
    error_deg: f64,
    articulation: Articulation<'_>,
) -> Option<bool> {
    let (c, r) = (
        crop_box.center_px,
        0.5 * crop_box.size_px.x.max(crop_box.size_px.y),
    );
    let viewport = Viewport::around(scene.camera, c.x - r, c.y - r, c.x + r, c.y + r);
    let cost = |rotation: &Rotation3<f64>| {
        let rendered = match articulation {
            Articulation::Known => scene.rasterize_with_hand_at(rotation, viewport),
            Articulation::Flat(model) => {
                let h = &scene.hand;
                let flat = JointAngles::default();
                let placed = PlacedHand::new(model, &flat, h.side, h.scale, h.center, *rotation);
                scene.rasterize_with_hand(&placed.mesh, viewport)
            }
        };
        depth_cost(observed, &rendered)
    };
    if error_deg > TAIL_DEG[0] {
        Some(cost(&scene.hand.camera_from_hand) < cost(estimate))
    } else if error_deg < GOOD_DEG {
        let over = estimate * Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
        Some(cost(estimate) < cost(&over))
    } else {
        None
    }
}

/// One hand of a breakdown: its error (degrees), its kind, and [`check_ceiling`]'s answers
/// with the articulation known and flat.
#[derive(Debug, Clone, Copy)]
pub struct TailHand {
    pub error_deg: f64,
    pub kind: TailKind,
    pub check: Option<bool>,
    pub check_flat: Option<bool>,
}

/// Beyond one threshold: the share of hands, how many degrees of the mean they make, and each
/// kind's part of both.
#[derive(Debug, Clone, Serialize)]
pub struct Beyond {
    pub pct: f64,
    pub share_deg: f64,
    /// By [`TailKind::name`]: (share of all hands %, degrees of the mean).
    pub kinds: BTreeMap<&'static str, (f64, f64)>,
    /// Of these hands, the share whose true orientation the depth check prefers to the
    /// estimate, with the scene known but for it (%; [`check_ceiling`]).
    pub check_prefers_truth_pct: Option<f64>,
    /// The same with the articulation unknown (the flat hand).
    pub flat_check_prefers_truth_pct: Option<f64>,
}

/// The large errors of a set of hands by kind.
#[derive(Debug, Clone, Serialize)]
pub struct TailBreakdown {
    pub hands: usize,
    pub mean_deg: f64,
    /// By threshold (`"45"`, `"90"`).
    pub beyond: BTreeMap<String, Beyond>,
    /// Of the hands within [`GOOD_DEG`], the share whose estimate the depth check prefers to
    /// the estimate turned over about its fingers (%; [`check_ceiling`]).
    pub check_keeps_good_pct: Option<f64>,
    /// The same with the articulation unknown (the flat hand).
    pub flat_check_keeps_good_pct: Option<f64>,
}

/// The share of `Some(true)` among the `Some` answers (%).
fn share_true(answers: impl Iterator<Item = Option<bool>>) -> Option<f64> {
    let (yes, n) = answers
        .flatten()
        .fold((0usize, 0usize), |(y, n), a| (y + usize::from(a), n + 1));
    (n > 0).then(|| 100.0 * yes as f64 / n as f64)
}

/// The breakdown of `hands`.
pub fn breakdown(hands: &[TailHand]) -> TailBreakdown {
    let n = hands.len().max(1) as f64;
    let beyond = TAIL_DEG
        .iter()
        .map(|&t| {
            let over: Vec<&TailHand> = hands.iter().filter(|h| h.error_deg > t).collect();
            let kinds = TailKind::ALL
                .iter()
                .map(|&k| {
                    let of: Vec<f64> = over
                        .iter()
                        .filter(|h| h.kind == k)
                        .map(|h| h.error_deg)
                        .collect();
                    // + 0.0: the sum of nothing is -0.0
                    let part = (
                        100.0 * of.len() as f64 / n,
                        of.iter().sum::<f64>() / n + 0.0,
                    );
                    (k.name(), part)
                })
                .collect();
            let b = Beyond {
                pct: 100.0 * over.len() as f64 / n,
                share_deg: over.iter().map(|h| h.error_deg).sum::<f64>() / n + 0.0,
                kinds,
                check_prefers_truth_pct: share_true(over.iter().map(|h| h.check)),
                flat_check_prefers_truth_pct: share_true(over.iter().map(|h| h.check_flat)),
            };
            (format!("{t:.0}"), b)
        })
        .collect();
    let good = hands.iter().filter(|h| h.error_deg < GOOD_DEG);
    TailBreakdown {
        hands: hands.len(),
        mean_deg: hands.iter().map(|h| h.error_deg).sum::<f64>() / n,
        beyond,
        check_keeps_good_pct: share_true(good.clone().map(|h| h.check)),
        flat_check_keeps_good_pct: share_true(good.map(|h| h.check_flat)),
    }
}

/// The tail's record of one answered hand: its error, its kind and the check's ceiling.
pub fn tail_hand(
    scene: &Scene,
    observed: &DepthView<'_>,
    est: &HandEstimate,
    rotation: &Rotation3<f64>,
    thesis: f64,
    model: &HandModel,
) -> TailHand {
    let answer = Answer {
        estimate: *rotation,
        truth: scene.hand.camera_from_hand,
        centre_off_m: across_sight_m(&est.center_in_camera, &scene.hand.center),
        holes: hole_share(observed, &est.pose_input.crop_box),
        side_wrong: est.side != scene.hand.side,
    };
    let crop = &est.pose_input.crop_box;
    let check = |a| check_ceiling(scene, observed, crop, rotation, thesis, a);
    TailHand {
        error_deg: thesis,
        kind: TailKind::of(Some(&answer)),
        check: check(Articulation::Known),
        check_flat: check(Articulation::Flat(model)),
    }
}

/// A hand without an answer in a breakdown.
pub fn no_answer() -> TailHand {
    TailHand {
        error_deg: FAILURE_DEG,
        kind: TailKind::NoAnswer,
        check: None,
        check_flat: None,
    }
}

/// The pose stage's large errors (the crops cut at the true centre, so only the two turns
/// apply): the share of hands beyond 45° and 90°, how much of the mean they make, and how
/// many of those beyond 90° are turned over about the finger axis.
pub fn pose_stage_tail(pred: &[Rotation3<f64>], truth: &[Rotation3<f64>], thesis: &[f64]) -> Tail {
    let n = thesis.len().max(1) as f64;
    let over = |t: f64| {
        thesis
            .iter()
            .filter(|&&e| e > t)
            .fold((0usize, 0.0), |(k, sum), e| (k + 1, sum + e))
    };
    let ((n45, sum45), (n90, sum90)) = (over(45.0), over(90.0));
    let flips = pred
        .iter()
        .zip(truth)
        .zip(thesis)
        .filter(|((p, t), &e)| e > 90.0 && is_turned_over(p, t))
        .count();
    Tail {
        over_45_pct: 100.0 * n45 as f64 / n,
        over_45_share_deg: sum45 / n,
        over_90_pct: 100.0 * n90 as f64 / n,
        over_90_share_deg: sum90 / n,
        over_90_finger_axis_flip_pct: if n90 == 0 {
            f64::NAN
        } else {
            100.0 * flips as f64 / n90 as f64
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::metrics::orientation_error_rad;
    use nalgebra::Vector2;

    /// In the hand frame: small, a flip about y (fingers), the same about x, 80° about y,
    /// 100° about z.
    fn turns() -> (Vec<Rotation3<f64>>, Vec<Rotation3<f64>>, Vec<f64>) {
        let truth = vec![Rotation3::from_euler_angles(0.4, -0.9, 2.0); 5];
        let turns = [
            Rotation3::from_euler_angles(0.1, 0.0, 0.0),
            Rotation3::from_euler_angles(0.0, 3.0, 0.0),
            Rotation3::from_euler_angles(3.0, 0.0, 0.0),
            Rotation3::from_euler_angles(0.0, 1.4, 0.0),
            Rotation3::from_euler_angles(0.0, 0.0, 1.75),
        ];
        let pred: Vec<_> = truth.iter().zip(&turns).map(|(t, d)| t * d).collect();
        let thesis: Vec<f64> = pred
            .iter()
            .zip(&truth)
            .map(|(p, t)| orientation_error_rad(p, t).to_degrees())
            .collect();
        (pred, truth, thesis)
    }

    #[test]
    fn the_pose_stage_tail_counts_large_errors_and_tells_palm_for_back_flips_from_other_turns() {
        let (pred, truth, thesis) = turns();
        let (pred, truth, thesis) = (&pred[..4], &truth[..4], &thesis[..4]);
        let t = pose_stage_tail(pred, truth, thesis);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(t.over_45_pct, 75.0), "{thesis:?}");
        assert!(close(t.over_90_pct, 50.0), "{thesis:?}");
        assert!(close(t.over_90_share_deg, (thesis[1] + thesis[2]) / 4.0));
        assert!(
            close(t.over_90_finger_axis_flip_pct, 50.0),
            "the flip about x is no palm-for-back flip"
        );
    }

    #[test]
    fn each_far_answer_gets_the_first_kind_that_applies_and_the_kinds_add_up() {
        let (pred, truth, thesis) = turns();
        let answer = |i: usize| Answer {
            estimate: pred[i],
            truth: truth[i],
            centre_off_m: 0.01,
            holes: 0.1,
            side_wrong: false,
        };
        let kinds: Vec<TailKind> = (0..5).map(|i| TailKind::of(Some(&answer(i)))).collect();
        use TailKind::*;
        assert_eq!(kinds, [Other, TurnedOver, Other, Other, AboutPalmNormal]);
        // holes before an off centre before a wrong side before the turn
        let mut a = answer(1);
        a.side_wrong = true;
        assert_eq!(TailKind::of(Some(&a)), SideWrong);
        a.centre_off_m = 0.05;
        assert_eq!(TailKind::of(Some(&a)), OffHand);
        a.holes = 0.6;
        assert_eq!(TailKind::of(Some(&a)), Holes);
        assert_eq!(TailKind::of(None), NoAnswer);

        let mut hands: Vec<TailHand> = thesis
            .iter()
            .zip(kinds)
            .enumerate()
            .map(|(i, (&error_deg, kind))| TailHand {
                error_deg,
                kind,
                check: Some(i % 2 == 0),
                check_flat: None,
            })
            .collect();
        hands.push(no_answer());
        let b = breakdown(&hands);
        assert_eq!(b.hands, 6);
        for beyond in b.beyond.values() {
            let pct: f64 = beyond.kinds.values().map(|k| k.0).sum();
            let deg: f64 = beyond.kinds.values().map(|k| k.1).sum();
            assert!((pct - beyond.pct).abs() < 1e-9 && (deg - beyond.share_deg).abs() < 1e-9);
        }
        let over_90 = &b.beyond["90"];
        // the two flips (about y and about x) only: the thesis metric puts the 100° turn about
        // z at 67°, and a failure counts 90°
        assert!((over_90.pct - 200.0 / 6.0).abs() < 1e-9, "{thesis:?}");
        assert!(
            (b.beyond["45"].pct - 500.0 / 6.0).abs() < 1e-9,
            "{thesis:?}"
        );
        assert!((b.beyond["45"].kinds["no answer"].0 - 100.0 / 6.0).abs() < 1e-9);
        assert!(over_90.kinds["turned over"].0 > 0.0 && over_90.kinds["no answer"].0 == 0.0);
        // the check: hands 1 and 2 beyond 90° (one yes), hand 0 the only good one (yes); the
        // failure has no answer of the check
        assert_eq!(over_90.check_prefers_truth_pct, Some(50.0));
        assert_eq!(b.check_keeps_good_pct, Some(100.0));
        assert_eq!(b.flat_check_keeps_good_pct, None);
    }

    #[test]
    fn only_the_offset_across_the_line_of_sight_puts_a_centre_off_the_hand() {
        let truth = Point3::new(0.0, 0.0, 2.0);
        assert!(across_sight_m(&Point3::new(0.0, 0.0, 2.3), &truth) < 1e-12);
        assert!((across_sight_m(&Point3::new(0.03, 0.04, 1.9), &truth) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn holes_are_the_centre_halfs_pixels_without_a_reading() {
        // left half of a 40×40 image has no reading
        let mm: Vec<u16> = (0..40 * 40)
            .map(|i| if i % 40 < 20 { 0 } else { 1000 })
            .collect();
        let depth = DepthView::millimetres(40, 40, &mm).unwrap();
        let at = |x: f64, size: f64| CropBox {
            center_px: Point2::new(x, 20.0),
            size_px: Vector2::new(size, size),
            angle_rad: 0.0,
        };
        assert!((hole_share(&depth, &at(19.5, 20.0)) - 0.5).abs() < 1e-9);
        assert!(hole_share(&depth, &at(30.0, 16.0)) < 1e-12);
        assert!(hole_share(&depth, &at(8.0, 16.0)) > 1.0 - 1e-12);
        // beyond the image counts as a hole
        assert!(hole_share(&depth, &at(60.0, 8.0)) > 1.0 - 1e-12);
    }
}
