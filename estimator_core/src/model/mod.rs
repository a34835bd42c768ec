//! The two stages' networks (thesis ch. 4, tch / libtorch) and their outputs.
//!
//! ```text
//!  localization  64² ─conv5·12─pool─conv3·24─pool─conv3·32─pool─conv3·48─pool─fc256─fc2  → centre (x, y)
//!  pose          64² ─conv5·24─pool─conv3·32─pool─conv3·48─pool─fc256─head
//!                    head: keypoint 9 (MSE) | quaternion 4 → normalise (1 − ⟨q, p⟩²) | rot6d 6 → Gram–Schmidt
//!  dense         64² ─conv5·16─pool─conv3·32─pool─conv3·64─conv3·64 (dil 2)─conv3·80 (dil 4)
//!                    ─1×1 conv: per 16² cell and joint an offset and a weight → voted joints
//! ```
//! The shipped shapes (each model's metadata can give others). Convolutions are zero-padded to
//! keep their size, each followed by batch norm and ReLU;
//! pools are 2×2 max-pools. Inference is batched: every hand of a frame in one forward.

pub mod archive;
pub mod dense;
mod heads;
mod inference;
mod meta;
pub(crate) mod net;
mod shipped;

pub use dense::DenseNet;
pub use heads::{Head, HeadOutput, KEYPOINT_DEPTH_SCALE_M};
pub use inference::InferenceNet;
pub use meta::{MetaError, ModelError, ModelMeta};
pub use net::{Holistic, Network, StageNet};
// the stages are the preprocessing's (each cuts its own crop); the networks are built per stage
pub use crate::preprocess::Stage;
pub use shipped::{find_shipped_models, shipped_models_dir, shipped_models_dir_with};

use std::cell::Cell;
use std::sync::atomic::{AtomicI32, Ordering};

/// The intra-op thread count asked for; 0: not set (libtorch's default).
static THREADS: AtomicI32 = AtomicI32::new(0);

thread_local! {
    /// What this thread last gave OpenMP.
    static APPLIED: Cell<i32> = const { Cell::new(0) };
    /// A count for this thread only, in place of [`THREADS`] (0: none; see [`with_threads`]).
    static OVERRIDE: Cell<i32> = const { Cell::new(0) };
}

/// libtorch's intra-op threads for inference, for every thread that runs the networks.
///
/// OpenMP keeps the thread count per calling thread: a thread that never set it (a ROS
/// subscriber callback, a Python worker thread) would run oneDNN with one OpenMP thread per core
/// and leave them spinning between frames. So the count is recorded here and applied by each
/// thread on its next forward ([`apply_threads`]).
pub fn set_threads(n: i32) {
    THREADS.store(n.clamp(1, max_threads()), Ordering::Relaxed);
    apply_threads();
}

/// The intra-op threads the node, replay, bench and the Python module use unless told: the cores
/// available, at most 2. Two threads bring a frame of four hands from about 8.6 ms to 4.9 ms on
/// 2 cores (docs/performance.md); more were not measured to help. Between frames the workers
/// sleep (`OMP_WAIT_POLICY=PASSIVE`, which the binaries set: `ros_bridge::openmp`), so the
/// camera driver on the same cores loses only the frame's own compute time.
pub fn default_threads() -> i32 {
    i32::try_from(cores().min(2)).unwrap_or(1)
}

/// The cores this process may run on (1 where that is unknown).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// The most intra-op threads accepted: four per core available (more only add switching, and
/// each costs a stack).
pub fn max_threads() -> i32 {
    i32::try_from(cores().saturating_mul(4)).unwrap_or(i32::MAX)
}

/// `n` as a thread count, if it is one from 1 to [`max_threads`].
pub fn checked_threads(n: i64) -> Result<i32, ThreadsError> {
    let max = max_threads();
    i32::try_from(n)
        .ok()
        .filter(|n| (1..=max).contains(n))
        .ok_or(ThreadsError { asked: n, max })
}

/// A thread count out of its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("threads must be 1 to {max} (4 per core available), not {asked}")]
pub struct ThreadsError {
    pub asked: i64,
    pub max: i32,
}

/// The count [`set_threads`] recorded (0: never set).
pub fn threads() -> i32 {
    THREADS.load(Ordering::Relaxed)
}

/// Applies the [`set_threads`] count (or this thread's [`with_threads`] count) on the calling
/// thread if it has not yet (cheap otherwise).
pub fn apply_threads() {
    let n = match OVERRIDE.with(Cell::get) {
        0 => THREADS.load(Ordering::Relaxed),
        n => n,
    };
    if n > 0 && APPLIED.with(Cell::get) != n {
        tch::set_num_threads(n);
        APPLIED.with(|a| a.set(n));
    }
}

/// Runs `f` with `n` intra-op threads for the networks it runs on this thread (the
/// [`set_threads`] count applies again afterwards).
pub fn with_threads<R>(n: i32, f: impl FnOnce() -> R) -> R {
    let before = OVERRIDE.with(|o| o.replace(n.max(1)));
    let out = f();
    OVERRIDE.with(|o| o.set(before));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_that_run_the_networks_use_the_count_set_on_another_thread() {
        set_threads(1);
        let (fresh, applied) = std::thread::spawn(|| {
            // OpenMP's default on a new thread (one per core), whatever the main thread set
            let fresh = tch::get_num_threads();
            apply_threads();
            (fresh, tch::get_num_threads())
        })
        .join()
        .unwrap();
        assert_eq!(applied, 1, "a new thread had {fresh}");
    }
}
