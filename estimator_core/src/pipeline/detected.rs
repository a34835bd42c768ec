//! The hands the detector finds, as the product reports them: each detection moved onto its
//! hand by the localization stage.
//!
//! ```text
//!  Detector ──detections (strongest first)──► localize (one batched forward)
//!    ──► each detection's pixel := the refined centre pixel, its depth kept
//!    ──► of two refined hands nearer than SAME_HAND_M the weaker dropped
//! ```
//! The detector's own centre is a cell's guess, a few centimetres beside the hand across the
//! ray (docs/detector.md); the stage that refines a tracker's guess does the same for it.

use crate::detect::{DetectError, Detection, SAME_HAND_M};
use crate::pipeline::{Estimator, HandGuess, StageTimes};
use crate::tracking::{HandTracker, TrackedHand};
use crate::{DepthView, PinholeCamera};

impl Estimator {
    /// Every hand the detector finds in the frame, strongest first, each moved by the
    /// localization stage ([`Estimator::refine_detections`]).
    ///
    /// Both run on one intra-op thread whatever [`crate::model::set_threads`] says: on a
    /// quiet 2-core machine a second thread made them slower, not faster (`bench --detector`:
    /// the detector 5.0 ms on two threads against 3.6 ms on one, the localization stage moving
    /// its detections about 2 ms either way).
    pub fn detect(
        &self,
        view: &DepthView<'_>,
        camera: &PinholeCamera,
    ) -> Result<Vec<Detection>, DetectError> {
        let Some(detector) = self.detector() else {
            return Err(DetectError::NotLoaded);
        };
        crate::model::with_threads(1, || {
            let found = detector.detect(view, camera)?;
            Ok(self.refine_detections(view, camera, found))
        })
    }

    /// `found` (strongest first) moved by the localization stage: each detection's pixel
    /// becomes the stage's centre pixel at the detection's depth (a detection the stage cannot
    /// crop keeps its own), and a detection within [`SAME_HAND_M`] of a stronger one, moved,
    /// is dropped. With the refinement off ([`Estimator::set_refine`]) `found` is returned
    /// as it is.
    pub fn refine_detections(
        &self,
        view: &DepthView<'_>,
        camera: &PinholeCamera,
        found: Vec<Detection>,
    ) -> Vec<Detection> {
        if !self.refine() || found.is_empty() {
            return found;
        }
        let guesses: Vec<HandGuess> = found.iter().map(Detection::guess).collect();
        let centres = self.localize(view, camera, &guesses, &mut StageTimes::default());
        let mut kept: Vec<Detection> = Vec::with_capacity(found.len());
        for (d, centre) in found.into_iter().zip(centres) {
            let moved = match centre {
                Ok(pixel) => Detection {
                    pixel,
                    position_in_camera: camera.unproject(&pixel, d.position_in_camera.z),
                    ..d
                },
                Err(_) => d,
            };
            let apart = |k: &Detection| {
                (k.position_in_camera - moved.position_in_camera).norm() >= SAME_HAND_M
            };
            if kept.iter().all(apart) {
                kept.push(moved);
            }
        }
        kept
    }

    /// Frame `stamp_s`'s hands as the tracks report them ([`HandTracker::update`] of
    /// [`Self::detect`]'s detections), and the detections (for checking a tracker's sides):
    /// what the node, replay and Python publish from a stream.
    pub fn detect_tracked(
        &self,
        view: &DepthView<'_>,
        camera: &PinholeCamera,
        tracks: &mut HandTracker,
        stamp_s: f64,
    ) -> Result<(Vec<Detection>, Vec<TrackedHand>), DetectError> {
        let found = self.detect(view, camera)?;
        let hands = tracks.update(stamp_s, &found);
        Ok((found, hands))
    }
}
