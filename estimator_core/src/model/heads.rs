//! Output heads of the pose stage: keypoints, quaternion, continuous 6-D rotation.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use tch::Tensor;

/// What the pose network outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Head {
    /// Wrist, index root, pinkie root: (x, y) in crop coordinates and depth (thesis §4.2.1).
    Keypoint,
    /// A unit quaternion (w, x, y, z) with loss `1 − ⟨q, p⟩²` (thesis §4.2.2).
    Quaternion,
    /// Two 3-vectors orthonormalised by Gram–Schmidt into a rotation (Zhou et al. 2019).
    Rot6d,
}

impl Head {
    pub const ALL: [Head; 3] = [Head::Quaternion, Head::Keypoint, Head::Rot6d];

    pub fn outputs(self) -> i64 {
        match self {
            Head::Keypoint => 9,
            Head::Quaternion => 4,
            Head::Rot6d => 6,
        }
    }

    /// The head called `name` ("keypoint", "quaternion", "rot6d").
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|h| h.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Head::Keypoint => "keypoint",
            Head::Quaternion => "quaternion",
            Head::Rot6d => "rot6d",
        }
    }

    /// Training targets of this head for a batch, `[n, outputs]`, from the samples' labels.
    pub fn targets(self, keypoints: &[[f32; 9]], rotations: &[Rotation3<f64>], depth_center_m: f32) -> Vec<f32> {
        match self {
            Head::Keypoint => keypoints.iter().flat_map(|k| keypoint_to_raw(k, depth_center_m)).collect(),
            Head::Quaternion => rotations
                .iter()
                .flat_map(|r| {
                    let q = UnitQuaternion::from_rotation_matrix(r);
                    [q.w, q.i, q.j, q.k].map(|v| v as f32)
                })
                .collect(),
            // the first two columns of the rotation matrix
            Head::Rot6d => rotations
                .iter()
                .flat_map(|r| {
                    let m = r.matrix();
                    [m[(0, 0)], m[(1, 0)], m[(2, 0)], m[(0, 1)], m[(1, 1)], m[(2, 1)]].map(|v| v as f32)
                })
                .collect(),
        }
    }

    /// The loss of raw network outputs against targets (both `[n, outputs]`), a scalar.
    pub fn loss(self, raw: &Tensor, targets: &Tensor) -> Tensor {
        match self {
            Head::Keypoint => raw.mse_loss(targets, tch::Reduction::Mean),
            Head::Quaternion => {
                let q = normalise(raw);
                let dot = (q * targets).sum_dim_intlist(Some([1i64].as_slice()), false, tch::Kind::Float);
                let one_minus: Tensor = 1.0 - dot.square();
                one_minus.mean(tch::Kind::Float)
            }
            Head::Rot6d => {
                // Frobenius distance of the Gram–Schmidt matrices' first two columns
                let a = gram_schmidt_2(raw);
                (a - targets).square().sum_dim_intlist(Some([1i64].as_slice()), false, tch::Kind::Float).mean(tch::Kind::Float)
            }
        }
    }

    /// One sample's raw outputs as a result.
    pub fn decode(self, raw: &[f32], depth_center_m: f32) -> HeadOutput {
        match self {
            Head::Keypoint => HeadOutput::Keypoints(keypoint_from_raw(raw, depth_center_m)),
            Head::Quaternion => {
                let q = Quaternion::new(f64::from(raw[0]), f64::from(raw[1]), f64::from(raw[2]), f64::from(raw[3]));
                let q = if q.norm() > 1e-9 { UnitQuaternion::from_quaternion(q) } else { UnitQuaternion::identity() };
                HeadOutput::Rotation(q.to_rotation_matrix())
            }
            Head::Rot6d => {
                let a = Vector3::new(f64::from(raw[0]), f64::from(raw[1]), f64::from(raw[2]));
                let b = Vector3::new(f64::from(raw[3]), f64::from(raw[4]), f64::from(raw[5]));
                HeadOutput::Rotation(rotation_from_6d(&a, &b))
            }
        }
    }
}

/// A decoded pose output, in the network's (crop, mirrored) frame.
#[derive(Debug, Clone, PartialEq)]
pub enum HeadOutput {
    /// `[w, i, p]` as `[x, y, depth in window units]` each.
    Keypoints([f64; 9]),
    Rotation(Rotation3<f64>),
}

/// Keypoint depths are regressed as `(z − centre) / KEYPOINT_DEPTH_SCALE_M`, like x and y about ±1.
pub const KEYPOINT_DEPTH_SCALE_M: f32 = 0.1;

fn keypoint_to_raw(k: &[f32; 9], center: f32) -> [f32; 9] {
    let mut out = *k;
    for j in [2, 5, 8] {
        out[j] = (k[j] - center) / KEYPOINT_DEPTH_SCALE_M;
    }
    out
}

fn keypoint_from_raw(raw: &[f32], center: f32) -> [f64; 9] {
    std::array::from_fn(|j| {
        let v = raw[j];
        f64::from(if j % 3 == 2 { v * KEYPOINT_DEPTH_SCALE_M + center } else { v })
    })
}

fn normalise(raw: &Tensor) -> Tensor {
    let norm = raw.square().sum_dim_intlist(Some([1i64].as_slice()), true, tch::Kind::Float).sqrt().clamp_min(1e-8);
    raw / norm
}

/// `[n, 6]` → the first two columns of the Gram–Schmidt rotation, `[n, 6]`.
fn gram_schmidt_2(raw: &Tensor) -> Tensor {
    let a = raw.narrow(1, 0, 3);
    let b = raw.narrow(1, 3, 3);
    let b1 = normalise(&a);
    let proj = (&b1 * &b).sum_dim_intlist(Some([1i64].as_slice()), true, tch::Kind::Float);
    let b2 = normalise(&(b - &b1 * proj));
    Tensor::cat(&[b1, b2], 1)
}

/// Gram–Schmidt of two column vectors into a rotation `[b1, b2, b1 × b2]`.
pub fn rotation_from_6d(a: &Vector3<f64>, b: &Vector3<f64>) -> Rotation3<f64> {
    let b1 = a.try_normalize(1e-12).unwrap_or_else(Vector3::x);
    let b2 = (b - b1 * b1.dot(b)).try_normalize(1e-12).unwrap_or_else(|| b1.cross(&Vector3::z()).try_normalize(1e-12).unwrap_or_else(Vector3::y));
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b1.cross(&b2)]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn targets_decode_back_to_their_rotation() {
        let r = Rotation3::from_euler_angles(0.3, -1.2, 2.5);
        for head in [Head::Quaternion, Head::Rot6d] {
            let t = head.targets(&[[0.0; 9]], &[r], 0.27);
            let HeadOutput::Rotation(back) = head.decode(&t, 0.27) else { panic!("{head:?}") };
            assert_relative_eq!(back, r, epsilon = 1e-6);
        }
        let k = [0.1, -0.2, 0.3, 0.4, 0.5, 0.22, -0.7, 0.8, 0.31];
        let t = Head::Keypoint.targets(&[k], &[r], 0.27);
        let HeadOutput::Keypoints(back) = Head::Keypoint.decode(&t, 0.27) else { panic!() };
        for (a, b) in back.iter().zip(k) {
            assert_relative_eq!(*a, f64::from(b), epsilon = 1e-6);
        }
    }

    #[test]
    fn losses_are_zero_at_the_target_and_positive_elsewhere() {
        let r = Rotation3::from_euler_angles(0.3, -1.2, 2.5);
        let other = Rotation3::from_euler_angles(-0.5, 0.1, 0.4);
        for head in Head::ALL {
            let t = Tensor::of_slice(&head.targets(&[[0.3; 9]], &[r], 0.27)).view([1, head.outputs()]);
            let o = Tensor::of_slice(&head.targets(&[[0.1; 9]], &[other], 0.27)).view([1, head.outputs()]);
            assert!(head.loss(&t, &t).double_value(&[]) < 1e-6, "{head:?}");
            assert!(head.loss(&o, &t).double_value(&[]) > 1e-3, "{head:?}");
        }
        // q and −q are the same rotation: no loss
        let t = Tensor::of_slice(&Head::Quaternion.targets(&[[0.0; 9]], &[r], 0.27)).view([1, 4]);
        assert!(Head::Quaternion.loss(&(-&t * 3.0), &t).double_value(&[]) < 1e-6);
    }

    #[test]
    fn gram_schmidt_makes_rotations_from_any_two_vectors() {
        let r = rotation_from_6d(&Vector3::new(2.0, 0.1, -0.3), &Vector3::new(0.5, 1.0, 0.2));
        assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(r.matrix().transpose() * r.matrix(), Matrix3::identity(), epsilon = 1e-12);
        let degenerate = rotation_from_6d(&Vector3::new(1.0, 0.0, 0.0), &Vector3::new(2.0, 0.0, 0.0));
        assert_relative_eq!(degenerate.matrix().determinant(), 1.0, epsilon = 1e-12);
    }
}
