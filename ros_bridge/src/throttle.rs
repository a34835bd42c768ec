//! Log lines throttled per kind of problem: rosrust's throttle is per source line, which would
//! hide a second kind of bad input behind the first.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Mutex;
use std::time::Instant;

/// When each key last logged. `K` must be a closed set (an enum of kinds, never what a sender
/// sends), so the map stays as small as the set.
#[derive(Debug)]
pub struct Throttle<K>(Mutex<HashMap<K, Instant>>);

impl<K> Default for Throttle<K> {
    fn default() -> Self {
        Self(Mutex::new(HashMap::new()))
    }
}

impl<K: Hash + Eq> Throttle<K> {
    /// Whether `key` may log now: not within `period_s` of its last line (which this call
    /// becomes when it may).
    pub fn due(&self, key: K, period_s: f64) -> bool {
        let Ok(mut last) = self.0.lock() else {
            return true;
        };
        let now = Instant::now();
        match last.get(&key) {
            Some(t) if now.duration_since(*t).as_secs_f64() < period_s => false,
            _ => {
                last.insert(key, now);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_key_logs_once_per_period_and_another_key_is_not_held_back() {
        let t = Throttle::default();
        assert!(t.due("dropped", 60.0));
        assert!(!t.due("dropped", 60.0));
        assert!(t.due("malformed", 60.0));
        assert!(t.due("dropped", 0.0));
    }
}
