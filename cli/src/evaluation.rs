//! The figures of `hand_orientation eval`: what it writes as JSON (`docs/evaluation.json`) and
//! what the Markdown report is made from. `eval` fills them, `eval_report` reads them; neither
//! knows the other.
//!
//! Degrees are the thesis metric (eq. 5.5) unless a field says geodesic; pixels are image
//! pixels. A mean of no values is NaN, written `null`.

use std::collections::BTreeMap;

use serde::ser::SerializeMap;
use serde::{Deserialize, Serialize, Serializer};

/// The diagonal centre shifts (image px) of the pose stage's test sets.
pub const SHIFTS: [u32; 5] = [0, 4, 8, 12, 16];

/// The error (degrees) a hand without an answer counts: what a guess at random would score
/// on average (the mean angle between two random directions).
pub const FAILURE_DEG: f64 = 90.0;

/// A row of the orientation and end-to-end tables (its key in the JSON): one head's own
/// pipeline, a blend of heads with the second view where they disagree, or the same blend with
/// one view only (`"dense:16+rot6d, one view"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Row<'a> {
    Head(estimator_core::model::Head),
    Blend(&'a str),
    BlendOneView(&'a str),
}

impl std::fmt::Display for Row<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Row::Head(h) => f.write_str(h.name()),
            Row::Blend(b) => f.write_str(b),
            Row::BlendOneView(b) => write!(f, "{b}, one view"),
        }
    }
}

impl Row<'_> {
    /// The row's key in the JSON's maps.
    pub fn key(&self) -> String {
        self.to_string()
    }
}

/// Everything one `eval` run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// Always true: every figure is on rendered data.
    pub synthetic: bool,
    /// The command line that produced it.
    pub command: String,
    /// The held-out seed.
    pub seed: u64,
    /// Test samples per experiment.
    pub samples: usize,
    pub localization: Localization,
    /// How each evaluated model was trained, by stage or head name.
    pub models: BTreeMap<String, TrainingRecord>,
    /// The pose stage's test sets, one per shift.
    pub pose_test_sets: ByShift<TestSetCounts>,
    /// The pose stage alone on the shift sets, by head name and for the blend (`BLEND_PUBLISHED`).
    pub orientation: BTreeMap<String, PoseFigures>,
    /// Simulated tracker guess → localization → pose: each head's own pipeline (one view, the
    /// default's among them, whose centre and confidence these are), and the blend with the
    /// second view for hands whose heads disagree by more than `second_view_above_deg` (and,
    /// as `"<blend>, one view"`, without it).
    pub end_to_end: EndToEnd,
    /// The blend's disagreement beyond which a hand gets the second view (degrees).
    pub second_view_above_deg: Option<f64>,
    /// The same hands with more test-time views, by the number of views.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub end_to_end_views: BTreeMap<usize, EndToEnd>,
    /// The ablation models, by file stem.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub ablation: BTreeMap<String, Ablation>,
}

/// One value per test shift, written as `shift_<px>` keys.
#[derive(Debug, Clone, PartialEq)]
pub struct ByShift<T>(pub Vec<(u32, T)>);

impl<T> ByShift<T> {
    /// The value at `shift` px.
    pub fn at(&self, shift: u32) -> Option<&T> {
        self.0.iter().find(|(s, _)| *s == shift).map(|(_, v)| v)
    }
}

impl<T> Default for ByShift<T> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<T: Serialize> Serialize for ByShift<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (shift, v) in &self.0 {
            map.serialize_entry(&format!("shift_{shift}"), v)?;
        }
        map.end()
    }
}

/// The localization network on its test set.
#[derive(Debug, Clone, Serialize)]
pub struct Localization {
    pub mean_px: f64,
    pub sigma_px: f64,
    pub median_px: f64,
    pub within_8px_pct: f64,
    /// The mean in the 64² crop's pixels.
    pub mean_crop_px: f64,
    pub samples: usize,
    /// The box the network was trained on (`LocalizationBox`).
    #[serde(rename = "box")]
    pub crop_box: String,
    /// Each hand's error (the histogram's data; not written).
    #[serde(skip)]
    pub errors_px: Vec<f64>,
}

/// The mean, spread and median of a set of orientation errors.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Summary {
    pub mean_deg: f64,
    pub median_deg: f64,
    /// The median's standard error (`stats::median_se`).
    pub median_se_deg: f64,
    pub sd_deg: f64,
    pub geodesic_mean_deg: f64,
    pub samples: usize,
}

/// How many of a shift set's scenes were kept although the depth at their shifted centre is
/// not the hand's, and how many got no crop.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TestSetCounts {
    pub scenes: usize,
    pub depth_off_hand: usize,
    pub depth_off_hand_pct: f64,
    pub no_crop: usize,
}

/// A head's (or the published combination's) errors on the shift sets.
#[derive(Debug, Clone, Serialize)]
pub struct PoseFigures {
    #[serde(flatten)]
    pub by_shift: ByShift<Summary>,
    #[serde(flatten)]
    pub breakdowns: Breakdowns,
    /// Scenes of the head's own training stream at 0 px (the fit check; heads only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub training_scenes_shift_0: Option<Summary>,
}

/// The breakdowns of a set of errors: by palm angle at 0 and 12 px; at 0 px by distance, hand
/// pose, side, the large errors and beyond 3 m.
#[derive(Debug, Clone, Serialize)]
pub struct Breakdowns {
    pub by_palm_angle_shift_0: Vec<Bin>,
    pub by_palm_angle_shift_12: Vec<Bin>,
    pub by_distance: Vec<Bin>,
    pub by_pose_class: BTreeMap<String, Group>,
    pub by_side: BTreeMap<String, Group>,
    pub tail_shift_0: Tail,
    pub beyond_3m_mean_deg: f64,
    pub beyond_3m_sd_deg: f64,
    pub beyond_3m_samples: usize,
}

/// The mean error of the hands whose key lies in `[from, to)`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Bin {
    pub from: f64,
    pub to: f64,
    pub mean_deg: f64,
    pub samples: usize,
}

/// The mean error of a named group of hands.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Group {
    pub mean_deg: f64,
    pub samples: usize,
}

/// The large errors: the share of hands beyond 45° and 90°, how much of the mean they make,
/// and the share of those beyond 90° that are a palm-for-back flip.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Tail {
    pub over_45_pct: f64,
    pub over_45_share_deg: f64,
    pub over_90_pct: f64,
    pub over_90_share_deg: f64,
    pub over_90_finger_axis_flip_pct: f64,
}

/// The end-to-end experiment at one number of views.
#[derive(Debug, Clone, Serialize)]
pub struct EndToEnd {
    /// Hands attempted.
    pub samples: usize,
    /// Hands without an answer (each counts [`FAILURE_DEG`] in every head's figures).
    pub failed_pct: f64,
    /// Hands that got the second view in the blend's pipeline (its heads disagreed beyond the
    /// estimator's limit; a single head never gets one).
    pub second_view_pct: f64,
    /// The localization stage's refined centre.
    pub center_mean_px: f64,
    pub center_sd_px: f64,
    pub center_within_8px_pct: f64,
    /// Spearman's rank correlation of the published confidence with the published error.
    pub confidence_error_spearman: Option<f64>,
    /// The dense head's voted centre, where it ran.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub dense_voted_center: Option<VotedCenter>,
    /// The default's large errors by kind ([`crate::tail`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tail: Option<crate::tail::TailBreakdown>,
    /// By head name and for the published combination.
    #[serde(flatten)]
    pub heads: BTreeMap<String, EndToEndHead>,
    /// Per hand the default answered and checked: its vote confidence, the depth check's
    /// margin (m) and its error (degrees), for the confidence's calibration.
    #[serde(skip)]
    pub checked: Vec<(f64, f64, f64)>,
}

/// The dense head's voted hand centre (midpoint of the middle and ring roots) against the truth.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct VotedCenter {
    #[serde(rename = "dense_voted_center_mean_px")]
    pub mean_px: f64,
    #[serde(rename = "dense_voted_center_sd_px")]
    pub sd_px: f64,
    #[serde(rename = "dense_voted_center_within_8px_pct")]
    pub within_8px_pct: f64,
}

/// One head's (or the published combination's) end-to-end errors.
#[derive(Debug, Clone, Serialize)]
pub struct EndToEndHead {
    #[serde(flatten)]
    pub summary: Summary,
    /// Hand by hand against what is published by default: the mean difference and its
    /// standard error.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub minus_default: Option<Paired>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub joints: Option<JointFigures>,
    /// Every hand's error (eq. 5.5, a failure counting [`FAILURE_DEG`]), in the run's order: what
    /// pairs this row with another run's on the same hands.
    #[serde(skip)]
    pub errors_deg: Vec<f64>,
}

/// A paired difference of errors: its mean and standard error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Paired {
    #[serde(rename = "minus_default_mean_deg")]
    pub mean_deg: f64,
    #[serde(rename = "minus_default_se_deg")]
    pub se_deg: f64,
}

/// A head with joints: their error and how the spread of its votes ranks its orientation error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct JointFigures {
    pub joint_error_mean_mm: f64,
    pub joint_error_median_mm: f64,
    pub joint_error_sd_mm: f64,
    pub joint_error_median_se_mm: f64,
    pub spread_error_spearman: Option<f64>,
}

/// An ablation model's figures.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Ablation {
    Pose(Summary),
    Localization(Localization),
}

impl Ablation {
    /// The figure a comparison row shows: the pose mean (°) or the localization mean (px).
    pub fn mean(&self) -> f64 {
        match self {
            Self::Pose(s) => s.mean_deg,
            Self::Localization(l) => l.mean_px,
        }
    }
}

/// What a model's training record says of its run (the fields the report reads; the rest is
/// kept as it was written).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TrainingRecord {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The pose heads' training centre shift (px; records from before the option lack it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_sigma_px: Option<f64>,
    #[serde(flatten)]
    pub other: serde_json::Map<String, serde_json::Value>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(mean: f64) -> Summary {
        Summary {
            mean_deg: mean,
            median_deg: mean,
            median_se_deg: 0.1,
            sd_deg: 1.0,
            geodesic_mean_deg: mean,
            samples: 3,
        }
    }

    #[test]
    fn figures_are_written_under_the_keys_the_threshold_script_reads() {
        let mut heads = BTreeMap::new();
        heads.insert(
            "dense".to_string(),
            EndToEndHead {
                summary: summary(20.0),
                minus_default: Some(Paired {
                    mean_deg: 1.0,
                    se_deg: 0.5,
                }),
                joints: None,
                errors_deg: vec![20.0; 3],
            },
        );
        let e2e = EndToEnd {
            samples: 3,
            failed_pct: 0.0,
            second_view_pct: 0.0,
            center_mean_px: 3.0,
            center_sd_px: 1.0,
            center_within_8px_pct: f64::NAN,
            confidence_error_spearman: Some(-0.5),
            tail: None,
            dense_voted_center: Some(VotedCenter {
                mean_px: 2.5,
                sd_px: 1.0,
                within_8px_pct: 95.0,
            }),
            heads,
            checked: Vec::new(),
        };
        let v = serde_json::to_value(&e2e).unwrap();
        assert_eq!(v["dense"]["mean_deg"], 20.0);
        assert_eq!(v["dense"]["minus_default_se_deg"], 0.5);
        assert!(v["dense"].get("joint_error_mean_mm").is_none());
        assert_eq!(v["dense_voted_center_mean_px"], 2.5);
        assert!(v["center_within_8px_pct"].is_null(), "NaN is written null");
        let shifts = ByShift(vec![(0, summary(10.0)), (12, summary(30.0))]);
        let v = serde_json::to_value(&shifts).unwrap();
        assert_eq!(v["shift_12"]["mean_deg"], 30.0);
        assert_eq!(
            Row::BlendOneView("dense:16+rot6d").key(),
            "dense:16+rot6d, one view"
        );
        assert_eq!(Row::Head(estimator_core::model::Head::Rot6d).key(), "rot6d");
        assert_eq!(shifts.at(0).map(|s| s.mean_deg), Some(10.0));
        let record: TrainingRecord =
            serde_json::from_value(serde_json::json!({"steps": 9000, "batch": 64, "lr": 1e-3}))
                .unwrap();
        assert_eq!((record.steps, record.batch), (Some(9000), Some(64)));
        assert_eq!(serde_json::to_value(&record).unwrap()["lr"], 1e-3);
    }
}
