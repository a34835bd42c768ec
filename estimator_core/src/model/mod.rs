//! The two stages' networks (thesis ch. 4, tch / libtorch) and their outputs.
//!
//! ```text
//!  localization  64² ─conv5·12─pool─conv5·24─pool─conv3·32─pool─conv3·48─pool─fc256─fc2  → centre (x, y)
//!  pose          64² ─conv5·24─pool─conv3·32─pool─conv3·48─pool─fc256─head
//!                    head: keypoint 9 (MSE) | quaternion 4 → normalise (1 − ⟨q, p⟩²) | rot6d 6 → Gram–Schmidt
//! ```
//! Convolutions are zero-padded to keep their size, each followed by batch norm and ReLU;
//! pools are 2×2 max-pools. Inference is batched: every hand of a frame in one forward.

mod heads;
mod net;

pub use heads::{Head, HeadOutput};
pub use net::{InferenceNet, ModelError, ModelMeta, Network, StageNet};

/// libtorch's intra-op threads for inference (process-wide).
pub fn set_threads(n: i32) {
    tch::set_num_threads(n.max(1));
}
