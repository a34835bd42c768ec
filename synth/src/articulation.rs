//! Random, anatomically plausible hand articulations.
//!
//! A pose class (open, relaxed, fist, pointing, pinch, grasp) sets each finger's flexion
//! level; every joint then gets its level within anatomical limits plus jitter. Distal joints
//! follow the proximal interphalangeal joint (DIP ≈ ⅔·PIP), as tendons couple them in real hands.

use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::hand_model::JointAngles;

/// Sign of a rotation about a WebXR joint's x axis that curls the finger towards the palm.
pub const FLEX_SIGN: f64 = -1.0;

/// The kinds of hand shape sampled, roughly as often as a person at a robot makes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseClass {
    Open,
    Relaxed,
    Fist,
    Pointing,
    Pinch,
    Grasp,
}

impl PoseClass {
    pub const ALL: [Self; 6] = [
        Self::Open,
        Self::Relaxed,
        Self::Fist,
        Self::Pointing,
        Self::Pinch,
        Self::Grasp,
    ];

    pub fn sample(rng: &mut impl Rng) -> Self {
        // open and relaxed hands dominate interaction; the others are frequent gestures
        let weights = [0.22, 0.26, 0.14, 0.12, 0.12, 0.14];
        let mut x: f64 = rng.gen();
        for (class, w) in Self::ALL.iter().zip(weights) {
            if x < w {
                return *class;
            }
            x -= w;
        }
        Self::Relaxed
    }

    /// Flexion level in [0, 1] of (thumb, index, middle, ring, pinky) before jitter.
    fn levels(self) -> [f64; 5] {
        match self {
            Self::Open => [0.0, 0.0, 0.0, 0.0, 0.0],
            Self::Relaxed => [0.25, 0.25, 0.3, 0.35, 0.4],
            Self::Fist => [0.8, 1.0, 1.0, 1.0, 1.0],
            Self::Pointing => [0.7, 0.0, 1.0, 1.0, 1.0],
            Self::Pinch => [0.6, 0.55, 0.3, 0.3, 0.3],
            Self::Grasp => [0.55, 0.55, 0.6, 0.6, 0.6],
        }
    }
}

/// Joint limits in radians: (MCP flexion, PIP flexion, DIP flexion) at level 1.
const LONG_FINGER_MAX: [f64; 3] = [1.45, 1.75, 1.15];
const SPREAD_MAX: f64 = 0.26;

/// Random joint angles for one hand of class `class`.
pub fn sample_angles(class: PoseClass, rng: &mut impl Rng) -> JointAngles {
    let levels = class.levels();
    let mut rotations = Vec::with_capacity(16);
    let jitter = |rng: &mut dyn rand::RngCore, level: f64| {
        (level + rng.gen_range(-0.15..0.15)).clamp(-0.08, 1.0)
    };
    // A common spread for the hand (open hands spread more), alternating per finger.
    let spread = rng.gen_range(0.0..1.0) * SPREAD_MAX * (1.0 - levels[2]);
    for (k, finger) in [
        "index-finger",
        "middle-finger",
        "ring-finger",
        "pinky-finger",
    ]
    .iter()
    .enumerate()
    {
        let level = jitter(rng, levels[k + 1]);
        let pip = jitter(rng, level).max(0.0);
        let mcp = FLEX_SIGN * level * LONG_FINGER_MAX[0];
        let pip_angle = FLEX_SIGN * pip * LONG_FINGER_MAX[1];
        let dip_angle = pip_angle * rng.gen_range(0.55..0.75);
        // spread: index and pinky away from the middle finger
        let side = [-1.0, -0.3, 0.4, 1.0][k];
        let y = spread * side + rng.gen_range(-0.05..0.05);
        rotations.push((
            format!("{finger}-phalanx-proximal"),
            Vector3::new(mcp, y, 0.0),
        ));
        rotations.push((
            format!("{finger}-phalanx-intermediate"),
            Vector3::new(pip_angle, 0.0, 0.0),
        ));
        rotations.push((
            format!("{finger}-phalanx-distal"),
            Vector3::new(dip_angle, 0.0, 0.0),
        ));
    }
    // Thumb: opposition at the carpometacarpal joint swings it across the palm, then flexion.
    let t = jitter(rng, levels[0]).max(0.0);
    let opposition = t * rng.gen_range(0.5..0.9);
    rotations.push((
        "thumb-metacarpal".into(),
        Vector3::new(FLEX_SIGN * 0.35 * t, opposition, 0.0),
    ));
    rotations.push((
        "thumb-phalanx-proximal".into(),
        Vector3::new(FLEX_SIGN * 0.8 * t, 0.0, 0.0),
    ));
    rotations.push((
        "thumb-phalanx-distal".into(),
        Vector3::new(FLEX_SIGN * 0.9 * t * rng.gen_range(0.6..1.0), 0.0, 0.0),
    ));
    JointAngles { rotations }
}
