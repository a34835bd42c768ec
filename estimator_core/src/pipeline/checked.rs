//! The depth check of each published answer ([`crate::check`]) and the confidence calibrated on
//! it.

use std::path::Path;
use std::time::Instant;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::{ms_since, EstimateError, Estimator, HandEstimate, StageTimes};
use crate::check::DepthCheck;
use crate::model::ModelError;
use crate::{DepthView, PinholeCamera};

/// The calibration's file in a model folder.
pub const CALIBRATION_FILE: &str = "confidence.json";
/// The check's margin counts at most this much either way (mm): beyond it the hypotheses are
/// told apart anyway, and a hand half off the image must not dominate.
pub const MARGIN_LIMIT_MM: f64 = 10.0;
/// The steps of [`Calibration::fit`]'s Newton iteration.
const FIT_STEPS: usize = 50;

/// The published confidence as a probability: a logistic function of the vote confidence
/// ([`HandEstimate::vote_confidence`]) and the depth check's margin
/// ([`DepthCheck::margin_m`], in mm, within ±[`MARGIN_LIMIT_MM`]), fitted by maximum
/// likelihood to whether each held-out hand's published rotation was within
/// [`Self::within_deg`] of the truth (`hand_orientation eval-sensors --fit-confidence`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// What the probability is of: an error within this (degrees).
    pub within_deg: f64,
    pub intercept: f64,
    /// Weight of the vote confidence.
    pub vote_confidence: f64,
    /// Weight of the check's margin (per mm).
    pub margin_per_mm: f64,
}

impl Calibration {
    /// The probability that the answer is within [`Self::within_deg`].
    pub fn probability(&self, vote_confidence: f64, check: &DepthCheck) -> f64 {
        self.probability_of(vote_confidence, check.margin_m())
    }

    /// [`Self::probability`] from the check's margin itself (m).
    pub fn probability_of(&self, vote_confidence: f64, margin_m: f64) -> f64 {
        sigmoid(self.logit(&features(vote_confidence, margin_m)))
    }

    fn logit(&self, x: &[f64; 3]) -> f64 {
        self.intercept * x[0] + self.vote_confidence * x[1] + self.margin_per_mm * x[2]
    }

    /// Reads `dir`'s [`CALIBRATION_FILE`]; `None` where the folder has none.
    pub fn load(dir: &Path) -> Result<Option<Self>, ModelError> {
        let path = dir.join(CALIBRATION_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let bytes = crate::files::read_bounded(&path, crate::files::MAX_METADATA_BYTES)
            .map_err(|e| ModelError::of_file_check(&path, e))?;
        let c: Self = serde_json::from_slice(&bytes).map_err(|e| ModelError::file(&path, e))?;
        let weights = [
            c.within_deg,
            c.intercept,
            c.vote_confidence,
            c.margin_per_mm,
        ];
        if !weights.iter().all(|w| w.is_finite()) || c.within_deg <= 0.0 {
            return Err(ModelError::file(
                &path,
                "weights must be finite, within_deg above 0",
            ));
        }
        Ok(Some(c))
    }

    /// The maximum-likelihood fit to `hands`: per hand its vote confidence, the check's margin
    /// (m) and whether it was within `within_deg`. `None` with fewer than ten hands or without
    /// both outcomes among them.
    pub fn fit(within_deg: f64, hands: &[(f64, f64, bool)]) -> Option<Self> {
        let good = hands.iter().filter(|h| h.2).count();
        if hands.len() < 10 || good == 0 || good == hands.len() {
            return None;
        }
        let rows: Vec<([f64; 3], f64)> = hands
            .iter()
            .map(|&(v, m, ok)| (features(v, m), f64::from(u8::from(ok))))
            .collect();
        let mut c = Self {
            within_deg,
            intercept: 0.0,
            vote_confidence: 0.0,
            margin_per_mm: 0.0,
        };
        // Newton–Raphson on the log-likelihood, with a little ridge for separable data
        for _ in 0..FIT_STEPS {
            let mut grad = nalgebra::Vector3::zeros();
            let mut hess = nalgebra::Matrix3::identity() * 1e-6;
            for (x, y) in &rows {
                let p = sigmoid(c.logit(x));
                let x = nalgebra::Vector3::from(*x);
                grad += x * (y - p);
                hess += x * x.transpose() * (p * (1.0 - p));
            }
            let step = hess.try_inverse()? * grad;
            c.intercept += step[0];
            c.vote_confidence += step[1];
            c.margin_per_mm += step[2];
            if step.norm() < 1e-10 {
                break;
            }
        }
        [c.intercept, c.vote_confidence, c.margin_per_mm]
            .iter()
            .all(|w| w.is_finite())
            .then_some(c)
    }
}

fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// The calibration's inputs: 1, the vote confidence, the margin in mm within its limit.
fn features(vote_confidence: f64, margin_m: f64) -> [f64; 3] {
    let margin = (1000.0 * margin_m).clamp(-MARGIN_LIMIT_MM, MARGIN_LIMIT_MM);
    [
        1.0,
        vote_confidence,
        if margin.is_nan() { 0.0 } else { margin },
    ]
}

impl Estimator {
    /// Whether each answer is checked against its depth (on by default): off, no answer has a
    /// [`HandEstimate::check`] and the confidence is the vote confidence.
    pub fn set_check(&mut self, on: bool) -> Result<(), ModelError> {
        self.check = if on {
            Some(crate::check::HandShape::embedded()?)
        } else {
            None
        };
        Ok(())
    }

    /// Whether the check bends its hand's fingers to the dense head's voted joints
    /// ([`crate::check::HandShape::articulated`]); no effect without the check.
    pub fn set_check_bent(&mut self, bent: bool) {
        if let Some(shape) = self.check.as_mut() {
            shape.articulated = bent;
        }
    }

    /// Whether answers are checked ([`Self::set_check`]).
    pub fn checks(&self) -> bool {
        self.check.is_some()
    }

    /// Replaces the confidence's calibration (`None`: the vote confidence is published).
    pub fn set_calibration(&mut self, calibration: Option<Calibration>) {
        self.calibration = calibration;
    }

    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// `estimates` with the depth check of each, its time added to `times`.
    pub(super) fn check_all(
        &self,
        mut estimates: Vec<Result<HandEstimate, EstimateError>>,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        times: &mut StageTimes,
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        let started = Instant::now();
        for e in estimates.iter_mut().flatten() {
            e.check = self.check_of(e, depth, camera);
        }
        times.check_ms += ms_since(started);
        estimates
    }

    /// The depth check of `estimate`'s published rotation.
    fn check_of(
        &self,
        estimate: &HandEstimate,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
    ) -> Option<DepthCheck> {
        let shape = self.check.as_ref()?;
        let rotation = self.published.rotation(estimate)?;
        // the open hand needs no joints: none are copied for it
        let joints: Option<Vec<Point3<f64>>> = estimate
            .joints()
            .filter(|_| shape.articulated)
            .map(|j| j.iter().map(|(p, _)| *p).collect());
        shape.check(
            depth,
            camera,
            &estimate.pose_input.crop_box,
            estimate.side,
            &estimate.center_in_camera,
            &rotation,
            joints.as_deref(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_calibration_and_its_file_round_trips() {
        let truth = Calibration {
            within_deg: 30.0,
            intercept: -1.0,
            vote_confidence: 3.0,
            margin_per_mm: 0.8,
        };
        // xorshift64*: uniform draws in [0, 1)
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let hands: Vec<(f64, f64, bool)> = (0..4000)
            .map(|_| {
                let v = uniform();
                let m = (uniform() - 0.5) * 0.008;
                let check = DepthCheck {
                    cost_m: 0.01,
                    turned_over_cost_m: 0.01 + m,
                };
                (v, m, uniform() < truth.probability(v, &check))
            })
            .collect();
        let fit = Calibration::fit(30.0, &hands).unwrap();
        assert!((fit.vote_confidence - 3.0).abs() < 0.5, "{fit:?}");
        assert!((fit.margin_per_mm - 0.8).abs() < 0.15, "{fit:?}");
        assert!(Calibration::fit(30.0, &hands[..5]).is_none());
        let all_good: Vec<_> = hands.iter().map(|&(v, m, _)| (v, m, true)).collect();
        assert!(Calibration::fit(30.0, &all_good).is_none());

        let dir = std::env::temp_dir().join(format!("calibration-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(Calibration::load(&dir).unwrap(), None);
        let file = dir.join(CALIBRATION_FILE);
        std::fs::write(&file, serde_json::to_vec(&fit).unwrap()).unwrap();
        assert_eq!(Calibration::load(&dir).unwrap(), Some(fit));
        std::fs::write(&file, br#"{"within_deg": 30, "intercept": 1e999}"#).unwrap();
        assert!(Calibration::load(&dir).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
