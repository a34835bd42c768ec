//! What the estimator gives per hand and head, and how network outputs become it.

use super::*;
use crate::check::DepthCheck;

/// One head's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadEstimate {
    pub head: Head,
    pub camera_from_hand: Rotation3<f64>,
    /// The keypoint head's keypoints (the dense head's wrist, index and pinkie roots) in the
    /// camera frame.
    pub keypoints: Option<HandKeypoints>,
    /// The dense head: every joint in the camera frame ([`crate::JOINT_NAMES`] order) and the
    /// spread of its votes (m).
    pub joints: Option<Vec<(Point3<f64>, f64)>>,
    /// The keypoints or joints fit no rotation (coincident or collinear points): then
    /// `camera_from_hand` is the identity and means nothing, and where the head is published
    /// the hand is [`EstimateError::DegenerateFit`].
    pub fit_failed: bool,
}

/// Everything estimated for one hand.
#[derive(Debug, Clone)]
pub struct HandEstimate {
    pub side: Side,
    /// Refined hand centre in image pixels, and in the camera frame: where the dense head ran,
    /// its voted centre (the midpoint of the middle and ring fingers' roots); else the
    /// localization stage's, at the hand's surface depth.
    pub center_px: Point2<f64>,
    pub center_in_camera: Point3<f64>,
    pub heads: Vec<HeadEstimate>,
    /// The largest geodesic angle between two heads' rotations (0 with one head).
    pub disagreement_rad: f64,
    pub pose_input: StageInput,
    /// The depth check of the published rotation ([`crate::check`]), where it ran.
    pub check: Option<DepthCheck>,
    /// The calibration [`Self::confidence`] applies, where the model folder has one.
    pub calibration: Option<Calibration>,
}

impl HandEstimate {
    /// The published confidence: with a calibration and a depth check, the probability that
    /// the published rotation is within [`Calibration::within_deg`] of the truth, as
    /// calibrated on held-out scenes from [`Self::vote_confidence`] and the check's margin
    /// ([`Calibration::probability`]); without them, the vote confidence itself.
    pub fn confidence(&self) -> f64 {
        let votes = self.vote_confidence();
        match (&self.calibration, &self.check) {
            (Some(c), Some(check)) => c.probability(votes, check),
            _ => votes,
        }
    }

    /// A heuristic in [0, 1]: how much of the pose crop holds depth inside the hand's window
    /// (a hand fills about a quarter of it), times how well the heads agree (1 with one head),
    /// times, where the dense head ran, how tightly its palm votes cluster
    /// (`exp(-spread / 2 cm)`, the spread averaged over the palm joints).
    pub fn vote_confidence(&self) -> f64 {
        self.confidence_with(self.disagreement_rad)
    }

    /// [`Self::vote_confidence`] as a pipeline that runs only `heads` would give it: their
    /// disagreement, not that of every head that ran (the evaluation runs every head at once).
    pub fn confidence_among(&self, heads: &[Head]) -> f64 {
        self.confidence_with(disagreement_rad(
            self.heads.iter().filter(|h| heads.contains(&h.head)),
        ))
    }

    fn confidence_with(&self, disagreement_rad: f64) -> f64 {
        let px = &self.pose_input.pixels;
        let foreground = px.iter().filter(|v| **v < 1.0).count() as f64 / px.len().max(1) as f64;
        let agreement = (-disagreement_rad / 45f64.to_radians()).exp();
        let votes = self.joints().map_or(1.0, |j| {
            let spread =
                PALM_JOINTS.iter().map(|&k| j[k].1).sum::<f64>() / PALM_JOINTS.len() as f64;
            (-spread / PALM_SPREAD_SCALE_M).exp()
        });
        (foreground / 0.25).min(1.0) * agreement * votes
    }

    /// The dense head's joints and their vote spreads, where it ran.
    pub fn joints(&self) -> Option<&[(Point3<f64>, f64)]> {
        dense_joints(&self.heads)
    }

    /// The answer of `head`, if it was run.
    pub fn head(&self, head: Head) -> Option<&HeadEstimate> {
        self.heads.iter().find(|h| h.head == head)
    }
}

/// The joints (and spreads) of the first head among `heads` that voted all of them.
pub(super) fn dense_joints(heads: &[HeadEstimate]) -> Option<&[(Point3<f64>, f64)]> {
    heads
        .iter()
        .find_map(|h| h.joints.as_deref())
        .filter(|j| j.len() == crate::JOINTS)
}

/// The hand centre voted joints (all [`crate::JOINTS`]) give: the midpoint of the middle and
/// ring fingers' roots.
pub fn voted_center(joints: &[(Point3<f64>, f64)]) -> Point3<f64> {
    nalgebra::center(&joints[MIDDLE_ROOT].0, &joints[RING_ROOT].0)
}

/// The palm spread (m) at which the dense head's votes take a factor 1/e off the confidence.
const PALM_SPREAD_SCALE_M: f64 = 0.02;

/// One pose head's raw output for one crop → its estimate in the camera frame (un-mirrored,
/// ray-relative undone; keypoints turned into the hand frame; the dense head's palm aligned
/// with the canonical one of `meta`, the metadata of the network that gave `raw`).
pub fn decode_head(
    head: Head,
    meta: &ModelMeta,
    raw: &[f32],
    input: &StageInput,
    camera: &PinholeCamera,
) -> HeadEstimate {
    let window = &meta.preprocess.pose_window;
    match head.decode(raw, window.center_m) {
        HeadOutput::Rotation(r) => HeadEstimate {
            head,
            camera_from_hand: input.rotation_from_network(camera, &r, meta.ray_relative),
            keypoints: None,
            joints: None,
            fit_failed: false,
        },
        HeadOutput::Keypoints(v) => {
            let at = |j: usize| {
                input.keypoint_from_network(camera, window, &[v[3 * j], v[3 * j + 1], v[3 * j + 2]])
            };
            let kp = HandKeypoints {
                wrist: at(0),
                index_root: at(1),
                pinkie_root: at(2),
            };
            let r = kp.frame(input.side).ok();
            HeadEstimate {
                head,
                camera_from_hand: r.unwrap_or_else(Rotation3::identity),
                keypoints: Some(kp),
                joints: None,
                fit_failed: r.is_none(),
            }
        }
        HeadOutput::Joints { joints, spread_m } => {
            let points: Vec<Point3<f64>> = joints
                .iter()
                .map(|k| input.keypoint_from_network(camera, window, k))
                .collect();
            let r = palm_rotation(
                &meta.canonical_joints,
                &meta.palm_weights(),
                &points,
                input.side,
            );
            let kp = HandKeypoints {
                wrist: points[WRIST],
                index_root: points[INDEX_ROOT],
                pinkie_root: points[PINKIE_ROOT],
            };
            HeadEstimate {
                head,
                camera_from_hand: r.unwrap_or_else(Rotation3::identity),
                keypoints: Some(kp),
                joints: Some(points.into_iter().zip(spread_m).collect()),
                fit_failed: r.is_none(),
            }
        }
    }
}

/// The rotation (hand → camera) that aligns the canonical palm (`canonical`, a left hand in its
/// hand frame) with the observed palm joints `joints` (camera frame) of a `side` hand, each palm
/// joint weighted by `weights` ([`PALM_JOINTS`] order).
pub fn palm_rotation(
    canonical: &[[f64; 3]],
    weights: &[f64; PALM_JOINTS.len()],
    joints: &[Point3<f64>],
    side: Side,
) -> Option<Rotation3<f64>> {
    if canonical.len() != crate::JOINTS || joints.len() != crate::JOINTS {
        return None;
    }
    let from: Vec<Point3<f64>> = PALM_JOINTS
        .iter()
        .map(|&j| canonical_for_side(&Point3::from(canonical[j]), side))
        .collect();
    let to: Vec<Point3<f64>> = PALM_JOINTS.iter().map(|&j| joints[j]).collect();
    align_rotation(&from, &to, weights)
}

/// One head's answers for the in-plane views of one hand (all in the camera frame) as one:
/// keypoints averaged as points and the frame made from them (the rotation mean where that
/// frame is degenerate); rotations as the nearest rotation to their mean matrix.
pub(super) fn fuse_views(mut views: Vec<HeadEstimate>, side: Side) -> HeadEstimate {
    if views.len() == 1 {
        return views.remove(0);
    }
    let n = views.len() as f64;
    let rotation = crate::geometry::chordal_mean(views.iter().map(|v| (&v.camera_from_hand, 1.0)))
        .unwrap_or_else(|| unreachable!("two or more views of weight 1"));
    let keypoints = views
        .iter()
        .map(|v| v.keypoints)
        .collect::<Option<Vec<HandKeypoints>>>()
        .map(|kps| {
            let avg = |f: fn(&HandKeypoints) -> Point3<f64>| {
                Point3::from(
                    kps.iter()
                        .map(|k| f(k).coords)
                        .sum::<nalgebra::Vector3<f64>>()
                        / n,
                )
            };
            HandKeypoints {
                wrist: avg(|k| k.wrist),
                index_root: avg(|k| k.index_root),
                pinkie_root: avg(|k| k.pinkie_root),
            }
        });
    let joints = views
        .iter()
        .map(|v| v.joints.clone())
        .collect::<Option<Vec<_>>>()
        .map(|all| {
            (0..all[0].len())
                .map(|j| {
                    (
                        Point3::from(
                            all.iter()
                                .map(|v| v[j].0.coords)
                                .sum::<nalgebra::Vector3<f64>>()
                                / n,
                        ),
                        all.iter().map(|v| v[j].1).sum::<f64>() / n,
                    )
                })
                .collect::<Vec<_>>()
        });
    // the dense head's answer is the rotation mean: the keypoints' frame ignores its palm
    let camera_from_hand = if joints.is_some() {
        rotation
    } else {
        keypoints
            .and_then(|k| k.frame(side).ok())
            .unwrap_or(rotation)
    };
    HeadEstimate {
        head: views[0].head,
        camera_from_hand,
        keypoints,
        joints,
        // a view without a rotation would pull the mean towards the identity
        fit_failed: views.iter().any(|v| v.fit_failed),
    }
}

/// The largest angle (rad) between two of the heads' rotations; 0 for fewer than two.
pub(super) fn disagreement_rad<'a>(heads: impl IntoIterator<Item = &'a HeadEstimate>) -> f64 {
    largest_angle_rad(heads.into_iter().map(|h| &h.camera_from_hand))
}

/// Rows of columns → columns of rows (`rows` all of one length).
pub(super) fn transpose<T>(rows: Vec<Vec<T>>) -> Vec<Vec<T>> {
    let width = rows.first().map_or(0, Vec::len);
    let mut columns: Vec<Vec<T>> = (0..width).map(|_| Vec::with_capacity(rows.len())).collect();
    for row in rows {
        for (column, v) in columns.iter_mut().zip(row) {
            column.push(v);
        }
    }
    columns
}
