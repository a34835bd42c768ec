//! Depth normalisation of a crop before it enters a network (thesis §4.2.1.1).
//!
//! The pose stage shifts the crop's depths so that the hand centre sits at 0.27 m and sets
//! everything outside 0.1–0.4 m to 1.0: the hand becomes a depth relief of fixed offset, the
//! background a constant.
//!
//! **Invalid pixels become the background value (1.0).** On a structured-light sensor a
//! missing measurement happens at silhouettes, grazing surfaces and in IR shadow — places where
//! the pattern did not come back from a surface the camera could see, which is what the
//! background value also says ("no hand surface here"). A third value would let a network key
//! on the noise model's hole pattern, the least transferable part of synthetic data, and would
//! make hand edges look different on real sensors with other hole statistics. The thesis's
//! own pipeline thresholded with comparisons that are false for NaN, leaving holes undefined;
//! we make the choice explicit.

use serde::{Deserialize, Serialize};

/// A depth window: `value = z − z_hand + center_m`, kept where `near_m ≤ value ≤ far_m`,
/// `background` elsewhere and where invalid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthWindow {
    pub center_m: f32,
    pub near_m: f32,
    pub far_m: f32,
    pub background: f32,
}

impl Default for DepthWindow {
    fn default() -> Self {
        Self::THESIS_POSE
    }
}

impl DepthWindow {
    /// The pose stage of the thesis: centre at 0.27 m, window 0.1–0.4 m, background 1.0.
    pub const THESIS_POSE: Self = Self {
        center_m: 0.27,
        near_m: 0.1,
        far_m: 0.4,
        background: 1.0,
    };

    /// Applies the window in place to a crop in metres (`NaN` invalid), relative to `hand_depth_m`.
    pub fn apply(&self, crop: &mut [f32], hand_depth_m: f32) {
        let shift = self.center_m - hand_depth_m;
        for z in crop.iter_mut() {
            let value = *z + shift;
            // NaN fails both comparisons and so becomes background too.
            *z = if value >= self.near_m && value <= self.far_m {
                value
            } else {
                self.background
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn thesis_window_shifts_the_hand_to_027_and_clips_the_rest() {
        let mut crop = [
            1.50f32,
            1.45,
            1.60,
            1.00,
            2.50,
            f32::NAN,
            f32::INFINITY,
            1.28,
            1.64,
        ];
        DepthWindow::THESIS_POSE.apply(&mut crop, 1.5);
        let expected = [0.27, 0.22, 0.37, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        for (got, want) in crop.iter().zip(expected) {
            assert_relative_eq!(*got, want, epsilon = 1e-6);
        }
    }

    #[test]
    fn window_edges_are_inclusive() {
        // Exactly representable values, so the test is about the comparison, not rounding.
        let w = DepthWindow {
            center_m: 0.25,
            near_m: 0.125,
            far_m: 0.5,
            background: 1.0,
        };
        let mut crop = [1.875f32, 2.25, 1.8749, 2.2501];
        w.apply(&mut crop, 2.0);
        assert_eq!(crop[..2], [0.125, 0.5]);
        assert_eq!(crop[2..], [1.0, 1.0]);
    }
}
