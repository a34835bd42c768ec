//! Wall time per stage of one estimate.

use super::*;

/// Wall time of each stage of one [`Estimator::estimate_timed`] call, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// Projecting the guesses and cutting the localization crops.
    pub localization_input_ms: f64,
    pub localization_forward_ms: f64,
    /// The hand depth at each refined centre and the pose crops.
    pub pose_input_ms: f64,
    /// One batched forward per pose head, in the order they run.
    pub pose_forward_ms: Vec<(Head, f64)>,
    /// Network outputs → rotations in the camera frame, keypoints, disagreement.
    pub decode_ms: f64,
    /// The depth check of each published answer ([`crate::check`]).
    pub check_ms: f64,
    /// Hands that got the second view ([`Estimator::set_second_view_above`]): a count, summed
    /// over the hands' groups.
    pub second_views: usize,
}

impl StageTimes {
    /// Adds `other`'s times to these.
    pub fn add(&mut self, other: &StageTimes) {
        self.combine(other, |a, b| a + b);
    }

    /// Each stage's time the larger of these and `other`'s.
    pub fn max_with(&mut self, other: &StageTimes) {
        self.combine(other, f64::max);
    }

    fn combine(&mut self, other: &StageTimes, f: impl Fn(f64, f64) -> f64) {
        self.localization_input_ms = f(self.localization_input_ms, other.localization_input_ms);
        self.localization_forward_ms =
            f(self.localization_forward_ms, other.localization_forward_ms);
        self.pose_input_ms = f(self.pose_input_ms, other.pose_input_ms);
        for &(head, ms) in &other.pose_forward_ms {
            self.combine_pose_forward(head, ms, &f);
        }
        self.decode_ms = f(self.decode_ms, other.decode_ms);
        self.check_ms = f(self.check_ms, other.check_ms);
        self.second_views += other.second_views;
    }

    /// `head`'s forward time combined with `ms` by `f` (`ms` alone if `head` has none yet).
    pub(super) fn combine_pose_forward(
        &mut self,
        head: Head,
        ms: f64,
        f: impl Fn(f64, f64) -> f64,
    ) {
        match self.pose_forward_ms.iter_mut().find(|(h, _)| *h == head) {
            Some((_, total)) => *total = f(*total, ms),
            None => self.pose_forward_ms.push((head, ms)),
        }
    }
}

/// Milliseconds since `t`.
pub fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
