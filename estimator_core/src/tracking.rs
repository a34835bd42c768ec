//! Ids that persist while a detected hand stays in view: association by position with a
//! constant-velocity motion model, a short memory for missed frames, and a side that follows the
//! detector's votes rather than any one frame.
//!
//! ```text
//!  detections of frame t ──predict every track to t (position + velocity·dt)──►
//!     pairs by distance (nearest first, within the gate) ──► matched: update position,
//!     velocity and side votes; unmatched detections: new tracks; unmatched tracks: one more
//!     miss (forgotten after `max_missed_s`)
//!  a track is reported from its `confirm_hits`-th detection on, while detected this frame
//! ```

use nalgebra::{Point3, Vector3};

use crate::detect::Detection;
use crate::Side;

/// How tracks are kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerSettings {
    /// A detection farther than this from a track's predicted position starts a new track (m).
    pub gate_m: f64,
    /// A track not detected for this long is forgotten (s).
    pub max_missed_s: f64,
    /// Detections a new track needs before it is reported (1: at once).
    pub confirm_hits: u32,
    /// Weight of the newest detection in the track's side vote, in (0, 1].
    pub side_rate: f64,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            gate_m: 0.2,
            max_missed_s: 0.5,
            confirm_hits: 2,
            side_rate: 0.3,
        }
    }
}

/// The most tracks kept: beyond it, new detections start no track.
pub const MAX_TRACKS: usize = 64;
/// Track ids run from 1 to this, then start again at 1 (skipping ids in use).
pub const MAX_ID: u32 = 255;

/// One tracked hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// 1 to [`MAX_ID`]; no two tracks kept share one.
    pub id: u32,
    pub side: Side,
    pub position: Point3<f64>,
    velocity: Vector3<f64>,
    /// Running vote for "right" in [0, 1].
    right_vote: f64,
    hits: u32,
    last_seen_s: f64,
}

/// A hand reported this frame: its track and this frame's detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedHand {
    pub id: u32,
    /// The track's side (its votes so far), not necessarily this detection's.
    pub side: Side,
    pub detection: Detection,
}

impl TrackedHand {
    /// This frame's detection named with the track's side: the hand the pose stages get and
    /// the node publishes.
    pub fn hand(&self) -> Detection {
        Detection {
            side: self.side,
            ..self.detection
        }
    }
}

/// The tracks of one camera.
#[derive(Debug, Clone, Default)]
pub struct HandTracker {
    pub settings: TrackerSettings,
    tracks: Vec<Track>,
    next_id: u32,
    last_s: Option<f64>,
}

impl HandTracker {
    pub fn new(settings: TrackerSettings) -> Self {
        Self {
            settings,
            ..Self::default()
        }
    }

    /// The tracks kept now.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Forgets every track (a camera that restarted, time that went backwards).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.last_s = None;
    }

    /// Takes frame `stamp_s`'s detections; returns the confirmed hands detected in it.
    pub fn update(&mut self, stamp_s: f64, detections: &[Detection]) -> Vec<TrackedHand> {
        if !stamp_s.is_finite() || self.last_s.is_some_and(|t| stamp_s < t - 1.0) {
            self.reset();
        }
        let s = self.settings;
        self.tracks
            .retain(|t| stamp_s - t.last_seen_s <= s.max_missed_s);
        let predicted: Vec<Point3<f64>> = self
            .tracks
            .iter()
            .map(|t| {
                let dt = (stamp_s - t.last_seen_s).clamp(0.0, s.max_missed_s);
                t.position + t.velocity * dt
            })
            .collect();
        // every pair within the gate, nearest first
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (ti, p) in predicted.iter().enumerate() {
            for (di, d) in detections.iter().enumerate() {
                let dist = (d.position_in_camera - p).norm();
                if dist <= s.gate_m {
                    pairs.push((dist, ti, di));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut track_taken = vec![false; self.tracks.len()];
        let mut detection_of: Vec<Option<usize>> = vec![None; detections.len()];
        for (_, ti, di) in pairs {
            if !track_taken[ti] && detection_of[di].is_none() {
                track_taken[ti] = true;
                detection_of[di] = Some(ti);
            }
        }
        let mut out = Vec::new();
        for (di, d) in detections.iter().enumerate() {
            let vote = if d.side == Side::Right { 1.0 } else { 0.0 };
            let ti = match detection_of[di] {
                Some(ti) => {
                    let t = &mut self.tracks[ti];
                    let dt = stamp_s - t.last_seen_s;
                    if dt > 1e-3 {
                        let v = (d.position_in_camera - t.position) / dt;
                        t.velocity = t.velocity * 0.5 + v * 0.5;
                    }
                    t.position = d.position_in_camera;
                    t.right_vote += s.side_rate * (vote - t.right_vote);
                    t.hits = t.hits.saturating_add(1);
                    t.last_seen_s = stamp_s;
                    ti
                }
                None => {
                    if self.tracks.len() >= MAX_TRACKS {
                        continue;
                    }
                    // ids cycle through 1–255 (they fit the message's user id), never one in
                    // use: with at most MAX_TRACKS tracks a free one is always near
                    loop {
                        self.next_id = self.next_id % MAX_ID + 1;
                        if self.tracks.iter().all(|t| t.id != self.next_id) {
                            break;
                        }
                    }
                    self.tracks.push(Track {
                        id: self.next_id,
                        side: d.side,
                        position: d.position_in_camera,
                        velocity: Vector3::zeros(),
                        right_vote: vote,
                        hits: 1,
                        last_seen_s: stamp_s,
                    });
                    self.tracks.len() - 1
                }
            };
            let t = &mut self.tracks[ti];
            // the side changes only when the votes have clearly moved
            if t.right_vote > 0.7 {
                t.side = Side::Right;
            } else if t.right_vote < 0.3 {
                t.side = Side::Left;
            }
            if t.hits >= s.confirm_hits {
                out.push(TrackedHand {
                    id: t.id,
                    side: t.side,
                    detection: *d,
                });
            }
        }
        self.last_s = Some(stamp_s);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn det(side: Side, x: f64, z: f64) -> Detection {
        Detection {
            side,
            score: 0.9,
            pixel: Point2::new(0.0, 0.0),
            position_in_camera: Point3::new(x, 0.0, z),
        }
    }

    #[test]
    fn two_moving_hands_keep_their_ids_through_a_missed_frame() {
        let mut tracker = HandTracker::new(TrackerSettings::default());
        let mut ids = std::collections::BTreeSet::new();
        for k in 0..30 {
            let t = k as f64 / 30.0;
            // hands moving 1 m/s towards each other's side but 0.3 m apart at the closest
            let (a, b) = (-0.5 + t * 0.3, 0.5 - t * 0.3);
            let frame = if k == 10 {
                vec![det(Side::Left, a, 2.0)] // the right hand missed
            } else {
                vec![det(Side::Left, a, 2.0), det(Side::Right, b, 2.0)]
            };
            let out = tracker.update(t, &frame);
            if k >= 1 {
                assert_eq!(out.len(), frame.len(), "frame {k}");
            } else {
                assert!(out.is_empty(), "a new track waits for its second detection");
            }
            ids.extend(out.iter().map(|h| h.id));
        }
        assert_eq!(ids.len(), 2, "{ids:?}");
    }

    #[test]
    fn one_flipped_side_does_not_flip_the_track_and_a_lost_hand_gets_a_new_id() {
        let mut tracker = HandTracker::new(TrackerSettings::default());
        tracker.update(0.0, &[det(Side::Left, 0.0, 1.0)]);
        let out = tracker.update(0.033, &[det(Side::Right, 0.0, 1.0)]);
        assert_eq!(out[0].side, Side::Left);
        let id = out[0].id;
        // gone for a second: forgotten
        tracker.update(1.1, &[det(Side::Left, 0.0, 1.0)]);
        let out = tracker.update(1.133, &[det(Side::Left, 0.0, 1.0)]);
        assert_ne!(out[0].id, id);
    }

    #[test]
    fn tracks_are_bounded_and_time_going_back_starts_afresh() {
        let mut tracker = HandTracker::new(TrackerSettings::default());
        let many: Vec<Detection> = (0..200).map(|i| det(Side::Left, i as f64, 1.0)).collect();
        tracker.update(0.0, &many);
        assert_eq!(tracker.tracks().len(), MAX_TRACKS);
        // ids stay within 1-255 and unique however many tracks come and go
        for k in 0..20 {
            tracker.update(10.0 * f64::from(k + 1), &many);
            let mut ids: Vec<u32> = tracker.tracks().iter().map(|t| t.id).collect();
            assert!(ids.iter().all(|&i| (1..=MAX_ID).contains(&i)));
            ids.sort_unstable();
            ids.dedup();
            assert_eq!(ids.len(), MAX_TRACKS);
        }
        tracker.update(-5.0, &many[..1]);
        assert_eq!(tracker.tracks().len(), 1);
        tracker.update(f64::NAN, &many[..1]);
        assert!(tracker.tracks().len() <= 1);
    }
}
