//! Where frames leave the control loop. The loop asks `FrameDemand` each
//! tick whether anyone watches (two atomics: open streams, and a lease that
//! single-frame requests extend) and replaces the latest `PublishedView` in
//! a `watch` without waiting for anyone. A demand flag rather than a
//! command: the loop needs to know "now", not a history of requests, and a
//! stream that dies without saying goodbye still ends its demand (the guard
//! is dropped with the connection).

use rover::vision::VisionView;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a single frame, detection or sample request keeps the loop
/// capturing: a page that polls every second or two keeps frames flowing.
pub const LEASE: Duration = Duration::from_secs(3);

#[derive(Debug)]
pub struct FrameDemand {
    streams: AtomicUsize,
    /// Milliseconds after `base` until which frames are wanted.
    lease_until_ms: AtomicU64,
    base: Instant,
}

impl Default for FrameDemand {
    fn default() -> Self {
        Self {
            streams: AtomicUsize::new(0),
            lease_until_ms: AtomicU64::new(0),
            base: Instant::now(),
        }
    }
}

impl FrameDemand {
    fn now_ms(&self) -> u64 {
        u64::try_from(self.base.elapsed().as_millis()).unwrap_or(u64::MAX)
    }

    /// Whether anyone wants frames now.
    pub fn wanted(&self) -> bool {
        self.streams.load(Ordering::Relaxed) > 0
            || self.now_ms() < self.lease_until_ms.load(Ordering::Relaxed)
    }

    /// Wants frames for `d` from now (or longer, if already leased longer).
    pub fn lease(&self, d: Duration) {
        let until = self.now_ms().saturating_add(d.as_millis() as u64);
        self.lease_until_ms.fetch_max(until, Ordering::Relaxed);
    }

    /// Open streams.
    pub fn streams(&self) -> usize {
        self.streams.load(Ordering::Relaxed)
    }

    /// Wants frames until the guard is dropped (a stream's lifetime).
    pub fn stream(self: &Arc<Self>) -> StreamGuard {
        self.streams.fetch_add(1, Ordering::Relaxed);
        StreamGuard(self.clone())
    }
}

/// Holds one stream's demand.
#[derive(Debug)]
pub struct StreamGuard(Arc<FrameDemand>);

impl Drop for StreamGuard {
    fn drop(&mut self) {
        self.0.streams.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A processed frame and when the loop published it (wall clock).
#[derive(Debug)]
pub struct PublishedView {
    pub view: VisionView,
    pub at: Instant,
}

impl PublishedView {
    /// Published less than `max_age` ago.
    pub fn fresh(&self, max_age: Duration) -> bool {
        self.at.elapsed() < max_age
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_and_leases_make_frames_wanted() {
        let d = Arc::new(FrameDemand::default());
        assert!(!d.wanted());
        let g = d.stream();
        let g2 = d.stream();
        assert!(d.wanted());
        drop(g);
        assert!(d.wanted(), "one stream still open");
        drop(g2);
        assert!(!d.wanted());
        d.lease(Duration::from_secs(60));
        assert!(d.wanted());
        // A shorter lease does not cut a longer one short.
        d.lease(Duration::ZERO);
        assert!(d.wanted());
    }
}
