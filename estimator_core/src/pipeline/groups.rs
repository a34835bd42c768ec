//! One frame's hands split into groups that run side by side, each on its share of the
//! intra-op threads.

use super::*;

/// The estimator lent to the threads of one [`Estimator::estimate_timed`] call.
///
/// tch's `Tensor` is `Send` but not `Sync`, because in-place operations can write a tensor
/// through a shared handle. These threads only run forwards without gradients: they read the
/// weights (which nothing writes while the call borrows the estimator) and write tensors of
/// their own. libtorch supports forwards on several threads that read the same weights (the
/// way PyTorch serves one model from many threads).
#[derive(Clone, Copy)]
struct ReadOnlyEstimator<'a>(&'a Estimator);

// SAFETY: see `ReadOnlyEstimator`: the threads it is sent to only read the estimator's tensors, and
// the scope they run in ends before the borrow does.
#[allow(unsafe_code)]
unsafe impl Send for ReadOnlyEstimator<'_> {}

impl Estimator {
    /// [`Estimator::estimate`], adding the time of each stage to `times`.
    ///
    /// With `t` intra-op threads ([`crate::model::set_threads`]) and several hands, the hands
    /// are split into up to `t` groups that run the whole pipeline side by side, each on
    /// `t / groups` threads: two one-thread forwards of two hands take less time than one
    /// two-thread forward of four (these networks are too small for OpenMP to split well,
    /// docs/performance.md). The answers are the same. `times` then gets, stage by stage, the
    /// slowest group's time (the stage's wall time).
    pub fn estimate_timed(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guesses: &[HandGuess],
        times: &mut StageTimes,
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        self.estimate_on(
            depth,
            camera,
            guesses,
            times,
            usize::try_from(crate::model::threads()).unwrap_or(0),
        )
    }

    /// [`Estimator::estimate_timed`] on `threads` intra-op threads.
    pub(super) fn estimate_on(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        guesses: &[HandGuess],
        times: &mut StageTimes,
        threads: usize,
    ) -> Vec<Result<HandEstimate, EstimateError>> {
        if guesses.len() > MAX_HANDS {
            // the first MAX_HANDS are answered; each one beyond gets its own error
            let mut results =
                self.estimate_on(depth, camera, &guesses[..MAX_HANDS], times, threads);
            results.extend(
                (MAX_HANDS..guesses.len())
                    .map(|_| Err(EstimateError::TooManyHands { max: MAX_HANDS })),
            );
            return results;
        }
        let groups = threads.min(guesses.len());
        if guesses.len() == 1 && threads != 1 {
            // one hand's crops are too little work to split: a second intra-op thread only
            // waits for its core (bench, 2 threads against 1 for one hand: 2.58 against 2.60 ms
            // on a quiet 2-core machine, 6.3 against 2.7 ms on a busy one)
            return crate::model::with_threads(1, || {
                self.estimate_group(depth, camera, guesses, times)
            });
        }
        if groups < 2 {
            // on `threads` whatever another thread sets meanwhile (0: libtorch's own count)
            let mut run = || self.estimate_group(depth, camera, guesses, times);
            return match i32::try_from(threads) {
                Ok(t) if t > 0 => crate::model::with_threads(t, run),
                _ => run(),
            };
        }
        let per_group = i32::try_from(threads / groups).unwrap_or(1);
        let size = guesses.len().div_ceil(groups);
        let run = |this: ReadOnlyEstimator<'_>, g: &[HandGuess]| {
            let mut t = StageTimes::default();
            let r = crate::model::with_threads(per_group, || {
                this.0.estimate_group(depth, camera, g, &mut t)
            });
            (r, t)
        };
        let parts: Vec<_> = std::thread::scope(|s| {
            let shared = ReadOnlyEstimator(self);
            let others: Vec<_> = guesses
                .chunks(size)
                .skip(1)
                .map(|g| s.spawn(move || run(shared, g)))
                .collect();
            let first = run(shared, &guesses[..size]);
            std::iter::once(first)
                .chain(
                    others
                        .into_iter()
                        .map(|h| h.join().expect("an estimate thread panicked")),
                )
                .collect()
        });
        let mut slowest = StageTimes::default();
        let mut results = Vec::with_capacity(guesses.len());
        for (r, t) in parts {
            slowest.max_with(&t);
            results.extend(r);
        }
        times.add(&slowest);
        results
    }
}
