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
//! Two detections still apart after the localization stage may be put on one hand by the pose
//! stage: [`distinct_hands`] publishes that hand once.

use nalgebra::Point3;

use crate::detect::{DetectError, Detection, MAX_DETECTIONS, SAME_HAND_M};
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
        Ok(self.detect_capped(view, camera)?.0)
    }

    /// [`Self::detect`], and whether the detector reached its cap of [`MAX_DETECTIONS`] (then
    /// weaker hands of the frame may have been left out).
    pub fn detect_capped(
        &self,
        view: &DepthView<'_>,
        camera: &PinholeCamera,
    ) -> Result<(Vec<Detection>, bool), DetectError> {
        let Some(detector) = self.detector() else {
            return Err(DetectError::NotLoaded);
        };
        crate::model::with_threads(1, || {
            let found = detector.detect(view, camera)?;
            let capped = found.len() >= MAX_DETECTIONS;
            Ok((self.refine_detections(view, camera, found), capped))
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

/// Hands of one frame whose estimated centres lie nearer than this are one hand (m): the one
/// later in the frame's list, if it came from the detector, is not published
/// ([`distinct_hands`]; 0: every hand is). Chosen by the rule in models/SELECTION.md.
pub const DISTINCT_HANDS_M: f64 = 0.04;

/// Which of one frame's estimated hands to publish, in the order they were estimated (a
/// tracker's hands first, then the detector's, strongest first): each hand whose `centres`
/// entry lies within `radius_m` of a published hand's before it is dropped where `droppable`
/// (a detector's hand; a tracker's hand is always published). A hand without a centre (its
/// estimate failed) is kept, for its error to be reported, and keeps no other hand out.
pub fn distinct_hands(
    centres: &[Option<Point3<f64>>],
    droppable: &[bool],
    radius_m: f64,
) -> Vec<bool> {
    let mut published: Vec<Point3<f64>> = Vec::with_capacity(centres.len());
    centres
        .iter()
        .enumerate()
        .map(|(i, centre)| {
            let Some(c) = centre else {
                return true;
            };
            let near = published.iter().any(|p| (p - c).norm() < radius_m);
            let keep = !(near && droppable.get(i).copied().unwrap_or(false));
            if keep {
                published.push(*c);
            }
            keep
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_detected_hand_on_a_published_hand_is_dropped_and_a_trackers_never_is() {
        let p = |x: f64| Some(Point3::new(x, 0.0, 1.0));
        // a tracker's hand, a detection 3 cm from it, one 30 cm away, a failed estimate, a
        // detection 2 cm from the far one, and a tracker's hand 1 cm from the first
        let centres = [p(0.0), p(0.03), p(0.3), None, p(0.32), p(0.01)];
        let droppable = [false, true, true, true, true, false];
        assert_eq!(
            distinct_hands(&centres, &droppable, 0.04),
            [true, false, true, true, false, true]
        );
        // nearer than the radius only
        assert_eq!(
            distinct_hands(&centres, &droppable, 0.015),
            [true, true, true, true, true, true]
        );
        assert!(distinct_hands(&centres, &droppable, 0.0).iter().all(|&k| k));
        // a dropped hand keeps no other out: the third lies 3 cm from the dropped second only
        let chain = [p(0.0), p(0.03), p(0.06)];
        assert_eq!(
            distinct_hands(&chain, &[true; 3], 0.04),
            [true, false, true]
        );
    }
}
