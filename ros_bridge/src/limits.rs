//! What a ROS peer may announce and hold open in this process: the largest message a
//! connection may announce, how many connections the XML-RPC server (the slave API, under the
//! patched tiny_http) and each topic (the patched rosrust) serve at once, and how long one may
//! sit idle. Connections beyond the limit are closed at once and counted.

use std::time::Duration;

/// The limits; [`PeerLimits::apply`] sets them for the whole process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerLimits {
    /// The largest message (MiB) a connection may announce before it is cut (1 to 4096).
    pub max_message_mb: usize,
    /// The most connections the XML-RPC server serves at once, each on a thread of its own,
    /// and the most subscribers a topic serves (1 to 4096).
    pub max_connections: usize,
    /// A connection whose peer sends nothing (a subscriber: reads nothing) this long is closed
    /// (s, 0.1 to 3600; not finite: the default).
    pub idle_timeout_s: f64,
}

impl Default for PeerLimits {
    fn default() -> Self {
        Self {
            // a sender may announce up to 4 GiB per message; refuse beyond twice a 4096² float
            // image
            max_message_mb: 128,
            max_connections: 16,
            idle_timeout_s: 10.0,
        }
    }
}

impl PeerLimits {
    /// The node's limits: `~max_message_mb`, `~max_connections` and `~idle_timeout`, each the
    /// default where it is not set.
    pub fn from_params() -> Self {
        let d = Self::default();
        Self {
            max_message_mb: crate::param("~max_message_mb", d.max_message_mb),
            max_connections: crate::param("~max_connections", d.max_connections),
            idle_timeout_s: crate::param("~idle_timeout", d.idle_timeout_s),
        }
    }

    /// The limits within their ranges: the largest message (bytes), the connections at once
    /// and the idle timeout.
    pub fn clamped(&self) -> (usize, usize, Duration) {
        let idle = if self.idle_timeout_s.is_finite() {
            self.idle_timeout_s.clamp(0.1, 3600.0)
        } else {
            Self::default().idle_timeout_s
        };
        (
            self.max_message_mb.clamp(1, 4096) << 20,
            self.max_connections.clamp(1, 4096),
            Duration::from_secs_f64(idle),
        )
    }

    /// Sets the limits for the connections accepted and the messages read after this call.
    pub fn apply(&self) {
        let (bytes, max, idle) = self.clamped();
        rosrust::set_max_message_len(bytes);
        tiny_http::limits::set_max_connections(max);
        tiny_http::limits::set_idle_timeout(idle);
        rosrust::set_max_connections(max);
        rosrust::set_idle_timeout(idle);
    }
}

/// The connections served at once at most, as last applied.
pub fn max_connections() -> usize {
    tiny_http::limits::max_connections()
}

/// Connections refused so far for being beyond [`max_connections`].
pub fn refused_connections() -> u64 {
    tiny_http::limits::refused_total() + rosrust::refused_total()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_out_of_range_are_clamped_and_a_timeout_that_is_no_number_is_the_default() {
        let odd = PeerLimits {
            max_message_mb: 0,
            max_connections: 0,
            idle_timeout_s: f64::NAN,
        };
        assert_eq!(odd.clamped(), (1 << 20, 1, Duration::from_secs(10)));
        let huge = PeerLimits {
            max_message_mb: usize::MAX,
            max_connections: usize::MAX,
            idle_timeout_s: 1e300,
        };
        assert_eq!(
            huge.clamped(),
            (4096 << 20, 4096, Duration::from_secs(3600))
        );
        assert_eq!(
            PeerLimits::default().clamped(),
            (128 << 20, 16, Duration::from_secs(10))
        );
    }
}
