//! Where the hands come from: a skeleton tracker's tf frames (openni_tracker's names and
//! sides), the hand detector, or both; and the check of the tracker's sides against the
//! detector's.

use estimator_core::Side;

use crate::tf::frame_id;

/// The openni_tracker conventions, and what to do with them.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Parent of the tracker's hand frames (openni_tracker: `openni_depth_frame`).
    pub parent: String,
    /// Hand frame names with `{side}` (left / right) and `{user}` (1..=max_users).
    pub pattern: String,
    pub max_users: u8,
    /// An explicit list of hand frames instead of the pattern (side from "left"/"right" in the name).
    pub frames: Vec<String>,
    /// Exchange left and right (for trackers that mirror the user).
    pub swap_sides: bool,
    /// How far (s) the newest tracker transform may be from the image stamp.
    pub tolerance_s: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            parent: "openni_depth_frame".into(),
            pattern: "{side}_hand_{user}".into(),
            max_users: 15,
            frames: Vec::new(),
            swap_sides: false,
            tolerance_s: 0.1,
        }
    }
}

/// One tracker hand frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrackerFrame {
    pub name: String,
    pub side: Side,
    pub user: u8,
}

impl TrackerConfig {
    /// Every frame the tracker may publish.
    pub fn candidates(&self) -> Vec<TrackerFrame> {
        let flip = |s: Side| if self.swap_sides { s.mirrored() } else { s };
        if !self.frames.is_empty() {
            return self
                .frames
                .iter()
                .filter_map(|f| {
                    let side = if f.contains("left") {
                        Side::Left
                    } else if f.contains("right") {
                        Side::Right
                    } else {
                        return None;
                    };
                    let user = f
                        .rsplit('_')
                        .next()
                        .and_then(|u| u.parse().ok())
                        .unwrap_or(0);
                    Some(TrackerFrame {
                        name: frame_id(f).to_string(),
                        side: flip(side),
                        user,
                    })
                })
                .collect();
        }
        let mut out = Vec::new();
        for user in 1..=self.max_users {
            for side in [Side::Left, Side::Right] {
                let name = self
                    .pattern
                    .replace("{side}", side.as_str())
                    .replace("{user}", &user.to_string());
                out.push(TrackerFrame {
                    name,
                    side: flip(side),
                    user,
                });
            }
        }
        out
    }
}

/// Where the hands to estimate come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HandsFrom {
    /// A skeleton tracker's hand frames on /tf (openni_tracker and the like).
    #[default]
    Tracker,
    /// The whole-frame hand detector alone: a depth camera is enough.
    Detector,
    /// The tracker's hands, and the detector's where the tracker has none.
    Both,
}

impl HandsFrom {
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "tracker" => Ok(Self::Tracker),
            "detector" => Ok(Self::Detector),
            "both" => Ok(Self::Both),
            _ => Err(format!(
                "hands_from must be tracker, detector or both, not {text:?}"
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Tracker => "tracker",
            Self::Detector => "detector",
            Self::Both => "both",
        }
    }
}

/// The detector's frame names: `{side}` and `{id}` (the track's id, 1–255).
pub const DETECTOR_PATTERN: &str = "{side}_hand_{id}";
/// Beside a tracker, the detector's own hands get names a tracker does not use.
pub const DETECTOR_PATTERN_BESIDE_TRACKER: &str = "{side}_hand_detected_{id}";
/// A tracker hand and a detection nearer than this are the same hand (m).
pub const SAME_HAND_M: f64 = estimator_core::frame::SAME_AS_GIVEN_M;
/// Pairs of a tracker hand and a detection the side check counts before it decides.
pub const SIDE_CHECK_PAIRS: u32 = 30;

/// The comparison of the tracker's sides with the detector's (`~swap_sides: auto`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SideCheck {
    pub agree: u32,
    pub disagree: u32,
    /// `Some(true)`: the tracker names the sides mirrored.
    pub decided: Option<bool>,
}

impl SideCheck {
    /// Counts one pair; decides once [`SIDE_CHECK_PAIRS`] pairs agree or disagree by four to one
    /// (or by the majority after ten times as many).
    pub(super) fn count(&mut self, same_side: bool) -> Option<bool> {
        if self.decided.is_some() {
            return None;
        }
        if same_side {
            self.agree += 1;
        } else {
            self.disagree += 1;
        }
        let n = self.agree + self.disagree;
        if n < SIDE_CHECK_PAIRS {
            return None;
        }
        let swapped = if self.disagree * 5 >= n * 4 {
            true
        } else if self.agree * 5 >= n * 4 {
            false
        } else if n >= 10 * SIDE_CHECK_PAIRS {
            self.disagree > self.agree
        } else {
            return None;
        };
        self.decided = Some(swapped);
        self.decided
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_side_check_decides_once_on_a_clear_majority_and_waits_otherwise() {
        let mut c = SideCheck::default();
        for _ in 0..SIDE_CHECK_PAIRS - 1 {
            assert_eq!(c.count(false), None);
        }
        assert_eq!(c.count(false), Some(true));
        assert_eq!(c.count(true), None, "decided once");
        // an even split waits, then the majority decides after ten times as many pairs
        let mut c = SideCheck::default();
        let mut verdict = None;
        for k in 0..10 * SIDE_CHECK_PAIRS {
            verdict = verdict.or(c.count(k % 5 < 3));
        }
        assert_eq!(verdict, Some(false));
        assert_eq!(c.agree + c.disagree, 10 * SIDE_CHECK_PAIRS);
        assert!(HandsFrom::parse("detector").is_ok() && HandsFrom::parse("camera").is_err());
    }

    #[test]
    fn candidates_follow_openni_tracker_names_and_explicit_lists() {
        let c = TrackerConfig::default().candidates();
        assert_eq!(c.len(), 30);
        assert_eq!(
            c[0],
            TrackerFrame {
                name: "left_hand_1".into(),
                side: Side::Left,
                user: 1
            }
        );
        assert_eq!(
            c[3],
            TrackerFrame {
                name: "right_hand_2".into(),
                side: Side::Right,
                user: 2
            }
        );
        let swapped = TrackerConfig {
            swap_sides: true,
            ..Default::default()
        }
        .candidates();
        assert_eq!(swapped[0].side, Side::Right);
        let listed = TrackerConfig {
            frames: vec!["/mocap_left_hand_7".into(), "nonsense".into()],
            ..Default::default()
        }
        .candidates();
        assert_eq!(
            listed,
            vec![TrackerFrame {
                name: "mocap_left_hand_7".into(),
                side: Side::Left,
                user: 7
            }]
        );
    }
}
