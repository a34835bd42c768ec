//! One frame's path, the same for every door: the node, the replay, Python, eval and bench call
//! [`FramePath::process`] and only convert messages and arrays, so one frame gets one answer.
//!
//! ```text
//!  depth + camera + distortion ──Undistorter (kept while the camera stays)──► pinhole depth
//!  given hands (a tracker's, in the camera frame) ───────────────────────────────┐
//!  Detector ──refined detections──► HandTracker (ids; sides voted over frames) ──┤ a detection
//!                                       (or each detection alone, untracked)      │ within
//!                                                                                 │ SAME_AS_GIVEN_M
//!                                                                                 │ of a given hand
//!                                                                                 ▼ is that hand
//!  Estimator::estimate_timed (every hand batched) ──► distinct_hands ──► FrameHand per hand
//! ```
//! The given hands come first and are always answered (with an estimate or its error); a
//! detected hand the pose stage puts within [`DISTINCT_HANDS_M`] of a hand answered before it
//! is that hand, and is left out.

use std::time::Instant;

use crate::detect::{DetectError, Detection};
use crate::geometry::{Distortion, HandGuess, Undistorter};
use crate::pipeline::{
    distinct_hands, ms_since, EstimateError, Estimator, HandEstimate, StageTimes, DISTINCT_HANDS_M,
};
use crate::tracking::{HandTracker, TrackedHand, TrackerSettings};
use crate::{DepthImage, DepthView, PinholeCamera};

/// A given hand and a detection nearer than this are the same hand (m): the detection is not
/// estimated again.
pub const SAME_AS_GIVEN_M: f64 = 0.12;

/// What the detector does for a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Detect {
    /// Not run: the given hands only.
    #[default]
    Off,
    /// Run, its detections returned for comparison ([`FrameOutput::detections`]) but not
    /// estimated (checking a tracker's sides).
    Compare,
    /// Each detection estimated on its own: the frame is an image of its own (a dataset's), the
    /// tracks are left as they were, every detected hand has track id 0 and its own side.
    Untracked,
    /// The detections go through the stream's tracks: ids that persist, sides voted over
    /// frames (a camera's stream).
    Tracked,
}

/// One frame as it arrives.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    pub depth: DepthView<'a>,
    pub camera: PinholeCamera,
    /// The image's lens distortion ([`Distortion::None`] for rectified depth).
    pub distortion: Distortion,
    /// The frame's time (s), for the tracks.
    pub stamp_s: f64,
    /// Hands given with the frame (a skeleton tracker's), in the camera frame.
    pub given: &'a [HandGuess],
    pub detect: Detect,
}

/// Where a hand of the frame came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandOrigin {
    /// [`FrameInput::given`]'s hand of this index.
    Given(usize),
    /// The detector's: its track's id (0 untracked) and the detection's score.
    Detected { track_id: u32, score: f64 },
}

/// One hand of the frame: where it came from, the position the stages started from (its side
/// is the one published), and the estimate or why there is none.
#[derive(Debug)]
pub struct FrameHand {
    pub origin: HandOrigin,
    pub guess: HandGuess,
    pub estimate: Result<HandEstimate, EstimateError>,
}

/// Wall time of each step of [`FramePath::process`] (ms).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FrameStepTimes {
    pub undistort_ms: f64,
    /// The detector, the localization stage moving its detections, and the tracks.
    pub detect_ms: f64,
    pub estimate: StageTimes,
}

/// What one frame gave.
#[derive(Debug, Default)]
pub struct FrameOutput {
    /// The given hands in their order, then the detected ones, strongest first.
    pub hands: Vec<FrameHand>,
    /// The detector's detections of the frame, moved by the localization stage (empty where it
    /// did not run).
    pub detections: Vec<Detection>,
    /// Whether the detector reached its cap of [`crate::detect::MAX_DETECTIONS`] hands: weaker
    /// ones may have been left out (a frame full of hand-like shapes).
    pub detections_capped: bool,
    pub times: FrameStepTimes,
}

/// Why a frame could not be used at all.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("the distorted image cannot be undistorted: {0}")]
    Undistort(#[source] crate::Error),
    #[error("the hand detector failed: {0}")]
    Detector(#[from] DetectError),
}

/// A hand to estimate: where it came from and the position to start from.
type Candidate = (HandOrigin, HandGuess);

/// The state one camera's stream keeps between frames: its undistortion map and its tracks.
#[derive(Debug, Default)]
pub struct FramePath {
    undistorter: Option<Undistorter>,
    tracks: HandTracker,
    /// A detected hand answered with a lower [`HandEstimate::confidence`] is not published.
    min_confidence: f64,
}

impl FramePath {
    pub fn new(tracking: TrackerSettings) -> Self {
        Self {
            undistorter: None,
            tracks: HandTracker::new(tracking),
            min_confidence: 0.0,
        }
    }

    /// The confidence below which a detected hand is not published (0, the default: every
    /// one is). A given (tracker's) hand is always published, with its confidence.
    pub fn set_min_confidence(&mut self, min: f64) -> Result<(), crate::pipeline::ConfigError> {
        if !(0.0..=1.0).contains(&min) {
            return Err(crate::pipeline::ConfigError::MinConfidence(min.to_string()));
        }
        self.min_confidence = min;
        Ok(())
    }

    pub fn min_confidence(&self) -> f64 {
        self.min_confidence
    }

    /// The stream's tracks of detected hands.
    pub fn tracks(&self) -> &HandTracker {
        &self.tracks
    }

    pub fn tracks_mut(&mut self) -> &mut HandTracker {
        &mut self.tracks
    }

    /// `input` resampled onto its pinhole camera where it is distorted (`None`: it is not).
    pub fn undistort(&mut self, input: &FrameInput<'_>) -> Result<Option<DepthImage>, FrameError> {
        if input.distortion.is_none() {
            return Ok(None);
        }
        let u = match self.undistorter.take() {
            Some(u) if u.is_for(&input.camera, &input.distortion) => u,
            _ => Undistorter::new(input.camera, input.distortion),
        };
        let out = u.apply(&input.depth).map_err(FrameError::Undistort);
        self.undistorter = Some(u);
        out.map(Some)
    }

    /// Every hand of one frame: the given ones and, as `input.detect` says, the detector's.
    pub fn process(
        &mut self,
        estimator: &Estimator,
        input: &FrameInput<'_>,
    ) -> Result<FrameOutput, FrameError> {
        let mut times = FrameStepTimes::default();
        let started = Instant::now();
        let undistorted = self.undistort(input)?;
        let depth = undistorted.as_ref().map_or(input.depth, DepthImage::view);
        times.undistort_ms = ms_since(started);

        let started = Instant::now();
        let (detections, detected, detections_capped) = self.detected(estimator, &depth, input)?;
        times.detect_ms = ms_since(started);

        let mut hands: Vec<Candidate> = input
            .given
            .iter()
            .enumerate()
            .map(|(i, g)| (HandOrigin::Given(i), *g))
            .collect();
        hands.extend(detected.into_iter().filter(|(_, d)| {
            input
                .given
                .iter()
                .all(|g| (g.position_in_camera - d.position_in_camera).norm() >= SAME_AS_GIVEN_M)
        }));
        let guesses: Vec<HandGuess> = hands.iter().map(|(_, g)| *g).collect();
        let results = if guesses.is_empty() {
            Vec::new()
        } else {
            estimator.estimate_timed(&depth, &input.camera, &guesses, &mut times.estimate)
        };
        let centres: Vec<_> = results
            .iter()
            .map(|r| r.as_ref().ok().map(|e| e.center_in_camera))
            .collect();
        let droppable: Vec<bool> = hands
            .iter()
            .map(|(o, _)| matches!(o, HandOrigin::Detected { .. }))
            .collect();
        let distinct = distinct_hands(&centres, &droppable, DISTINCT_HANDS_M);
        let hands = hands
            .into_iter()
            .zip(results)
            .zip(distinct)
            .filter(|(((origin, _), estimate), keep)| {
                *keep && (matches!(origin, HandOrigin::Given(_)) || self.confident(estimate))
            })
            .map(|(((origin, guess), estimate), _)| FrameHand {
                origin,
                guess,
                estimate,
            })
            .collect();
        Ok(FrameOutput {
            hands,
            detections,
            detections_capped,
            times,
        })
    }

    /// Whether a detected hand's answer is published: an error always is (it says why), an
    /// estimate where its confidence reaches [`Self::set_min_confidence`].
    fn confident(&self, estimate: &Result<HandEstimate, EstimateError>) -> bool {
        estimate
            .as_ref()
            .map_or(true, |e| e.confidence() >= self.min_confidence)
    }

    /// The detector's hands of one frame, not estimated: undistorted as [`Self::process`]
    /// undistorts it, then as `input.detect` says (`Off`: none; `Compare` and `Untracked`: each
    /// detection on its own, track id 0; `Tracked`: through the stream's tracks).
    /// `input.given` is not looked at.
    pub fn detect(
        &mut self,
        estimator: &Estimator,
        input: &FrameInput<'_>,
    ) -> Result<Vec<TrackedHand>, FrameError> {
        let undistorted = self.undistort(input)?;
        let depth = undistorted.as_ref().map_or(input.depth, DepthImage::view);
        let detect = match input.detect {
            Detect::Compare => Detect::Untracked,
            d => d,
        };
        Ok(self.detections(estimator, &depth, input, detect)?.hands)
    }

    /// The detector's detections of `depth` (moved by the localization stage), the hands
    /// they give as `detect` says ([`Self::detect`]; `Compare`: none), and whether the
    /// detector reached its cap.
    fn detections(
        &mut self,
        estimator: &Estimator,
        depth: &DepthView<'_>,
        input: &FrameInput<'_>,
        detect: Detect,
    ) -> Result<Detected, FrameError> {
        if detect == Detect::Off {
            return Ok(Detected::default());
        }
        let (found, capped) = estimator.detect_capped(depth, &input.camera)?;
        let hands = match detect {
            Detect::Off | Detect::Compare => Vec::new(),
            Detect::Untracked => found
                .iter()
                .map(|d| TrackedHand {
                    id: 0,
                    side: d.side,
                    detection: *d,
                })
                .collect(),
            Detect::Tracked => self.tracks.update(input.stamp_s, &found),
        };
        Ok(Detected {
            found,
            hands,
            capped,
        })
    }

    /// The detector's detections, the hands to estimate from them, and whether the detector
    /// reached its cap.
    fn detected(
        &mut self,
        estimator: &Estimator,
        depth: &DepthView<'_>,
        input: &FrameInput<'_>,
    ) -> Result<(Vec<Detection>, Vec<Candidate>, bool), FrameError> {
        let d = self.detections(estimator, depth, input, input.detect)?;
        let hands = d
            .hands
            .iter()
            .map(|t| {
                let origin = HandOrigin::Detected {
                    track_id: t.id,
                    score: t.detection.score,
                };
                (origin, t.hand().guess())
            })
            .collect();
        Ok((d.found, hands, d.capped))
    }
}

/// What the detector gave one frame: its detections, the hands to estimate (tracked or
/// not), and whether it reached its cap.
#[derive(Debug, Default)]
struct Detected {
    found: Vec<Detection>,
    hands: Vec<TrackedHand>,
    capped: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::tests::{blobs, estimator};
    use crate::Side;
    use nalgebra::Point3;

    fn same(a: &[Result<HandEstimate, EstimateError>], b: &[&FrameHand]) -> bool {
        a.len() == b.len()
            && a.iter().zip(b).all(|(a, b)| match (a, &b.estimate) {
                (Ok(a), Ok(b)) => {
                    a.heads.len() == b.heads.len()
                        && a.heads.iter().zip(&b.heads).all(|(x, y)| {
                            (x.camera_from_hand.matrix() - y.camera_from_hand.matrix()).norm()
                                < 1e-9
                        })
                        && (a.center_in_camera - b.center_in_camera).norm() < 1e-9
                }
                (Err(a), Err(b)) => a.to_string() == b.to_string(),
                _ => false,
            })
    }

    #[test]
    fn given_hands_get_the_estimators_answers_in_order_and_a_distorted_frame_its_pinhole_ones() {
        let b = blobs(&[Point3::new(0.1, -0.05, 1.2), Point3::new(-0.3, 0.1, 1.6)]);
        let est = estimator();
        let given: Vec<HandGuess> = [
            (Side::Left, b.centres[0]),
            (Side::Right, b.centres[1]),
            // behind the camera: its own error, in its place
            (Side::Left, Point3::new(0.0, 0.0, -1.0)),
        ]
        .map(|(side, position_in_camera)| HandGuess {
            side,
            position_in_camera,
        })
        .to_vec();
        let mut path = FramePath::default();
        let input = FrameInput {
            depth: b.image.view(),
            camera: b.camera,
            distortion: Distortion::None,
            stamp_s: 0.0,
            given: &given,
            detect: Detect::Off,
        };
        let out = path.process(&est, &input).unwrap();
        let direct = est.estimate(&b.image.view(), &b.camera, &given);
        assert!(direct[2].is_err());
        let hands: Vec<&FrameHand> = out.hands.iter().collect();
        assert!(same(&direct, &hands));
        for (i, h) in out.hands.iter().enumerate() {
            assert_eq!((h.origin, h.guess), (HandOrigin::Given(i), given[i]));
        }
        assert!(out.detections.is_empty());

        // a distorted frame is answered as its undistorted image would be
        let distortion = Distortion::from_camera_info(
            "rational_polynomial",
            &[0.2, -0.05, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
        )
        .unwrap();
        let distorted = FrameInput {
            distortion,
            ..input
        };
        let out = path.process(&est, &distorted).unwrap();
        let pinhole = Undistorter::new(b.camera, distortion)
            .apply(&b.image.view())
            .unwrap();
        let direct = est.estimate(&pinhole.view(), &b.camera, &given);
        let hands: Vec<&FrameHand> = out.hands.iter().collect();
        assert!(same(&direct, &hands));
        let plain = est.estimate(&b.image.view(), &b.camera, &given);
        assert!(!same(&plain, &hands), "the distortion changed nothing");

        // without a detector a detecting frame fails as a whole, and says why
        let detecting = FrameInput {
            detect: Detect::Tracked,
            ..input
        };
        assert!(matches!(
            path.process(&est, &detecting),
            Err(FrameError::Detector(DetectError::NotLoaded))
        ));
        assert!(matches!(
            path.detect(&est, &detecting),
            Err(FrameError::Detector(DetectError::NotLoaded))
        ));
        // without the detector on, nothing is looked for
        assert!(path.detect(&est, &input).unwrap().is_empty());
    }

    #[test]
    fn a_frame_in_which_the_detector_reaches_its_cap_says_so() {
        use crate::detect::{Detector, MAX_DETECTIONS};
        use crate::pipeline::EstimatorSettings;
        let settings = EstimatorSettings {
            detector: true,
            threads: 1,
            ..EstimatorSettings::default()
        };
        let mut est = settings.build().unwrap();
        let b = blobs(&[Point3::new(0.1, -0.05, 1.2), Point3::new(-0.3, 0.1, 1.6)]);
        let input = FrameInput {
            depth: b.image.view(),
            camera: b.camera,
            distortion: Distortion::None,
            stamp_s: 0.0,
            given: &[],
            detect: Detect::Untracked,
        };
        let mut path = FramePath::default();
        let out = path.process(&est, &input).unwrap();
        assert!(out.detections.len() < MAX_DETECTIONS);
        assert!(!out.detections_capped);
        // at a threshold every local maximum passes: far more peaks than the cap
        let file = crate::model::shipped_models_dir().join(crate::detect::DETECTOR_FILE);
        let mut loose = Detector::load(&file).unwrap();
        loose.threshold = 1e-6;
        est.set_detector(Some(loose));
        let out = path.process(&est, &input).unwrap();
        assert!(out.detections_capped);
        assert!(out.detections.len() <= MAX_DETECTIONS);
        assert!(out.hands.len() <= MAX_DETECTIONS);
    }
}
