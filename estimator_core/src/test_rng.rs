//! libtorch has one random generator for the whole process, and the unit tests run side by
//! side. A test that draws from it (a network's initial weights, a random input) draws inside
//! [`seeded`], which seeds the generator and holds it for the test until the drawing is done:
//! no test beside it draws in between, so its networks are the same in every run.

use std::sync::Mutex;

static GENERATOR: Mutex<()> = Mutex::new(());

/// Runs `draw` with libtorch's generator seeded with `seed` and held for the caller alone.
/// `draw` must not call `seeded` itself (the lock is not reentrant).
pub(crate) fn seeded<T>(seed: i64, draw: impl FnOnce() -> T) -> T {
    let _held = GENERATOR
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    tch::manual_seed(seed);
    draw()
}
