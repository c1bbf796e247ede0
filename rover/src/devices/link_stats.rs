//! What a device's link has carried: good messages, refused ones by reason,
//! bytes thrown away while resynchronising, timeouts, port errors and
//! reopens, plus the few device values the traits have no room for
//! (battery volts, GPS accuracy). The driver thread writes, telemetry reads:
//! one `Arc<LinkStats>` shared by both, counters are atomics so neither
//! side ever waits on the other for long.

use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Why a message was refused. Each reason has its own counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Refusal {
    /// The checksum did not match.
    Checksum,
    /// A sentence that must carry a checksum had none (or a cut one).
    NoChecksum,
    /// Longer than the protocol allows.
    TooLong,
    /// Interrupted by the start of the next message.
    Cut,
    /// Bytes outside printable ASCII: line noise, or a 7E1 line read as 8N1.
    NotAscii,
    /// Fields missing, unparseable or in the wrong order.
    Malformed,
    /// A value outside what the device can report.
    OutOfRange,
    /// A value the device could report but the rover cannot believe
    /// (beacon jumps, packet counts going backwards).
    Implausible,
    /// The device's echo differed from what was sent.
    Echo,
    /// The device said it received the command with errors.
    Nak,
    /// An answer that does not belong to the question asked.
    Unexpected,
    /// The device answered with an error report of its own.
    DeviceError,
}

impl Refusal {
    pub const ALL: [Refusal; 12] = [
        Refusal::Checksum,
        Refusal::NoChecksum,
        Refusal::TooLong,
        Refusal::Cut,
        Refusal::NotAscii,
        Refusal::Malformed,
        Refusal::OutOfRange,
        Refusal::Implausible,
        Refusal::Echo,
        Refusal::Nak,
        Refusal::Unexpected,
        Refusal::DeviceError,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Refusal::Checksum => "checksum",
            Refusal::NoChecksum => "no_checksum",
            Refusal::TooLong => "too_long",
            Refusal::Cut => "cut",
            Refusal::NotAscii => "not_ascii",
            Refusal::Malformed => "malformed",
            Refusal::OutOfRange => "out_of_range",
            Refusal::Implausible => "implausible",
            Refusal::Echo => "echo",
            Refusal::Nak => "nak",
            Refusal::Unexpected => "unexpected",
            Refusal::DeviceError => "device_error",
        }
    }

    fn index(self) -> usize {
        Refusal::ALL
            .iter()
            .position(|r| *r == self)
            .unwrap_or_default()
    }
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How many of the latest messages the recent error rate looks at.
pub const RECENT_WINDOW: u32 = 100;

/// The outcomes of the latest `RECENT_WINDOW` messages, one bit each
/// (1 = refused), newest in bit 0.
#[derive(Debug, Default)]
struct Window {
    bits: u128,
    len: u32,
}

impl Window {
    fn push(&mut self, refused: bool) {
        self.bits = (self.bits << 1) | u128::from(refused);
        self.len = (self.len + 1).min(RECENT_WINDOW);
    }

    fn rate(&self) -> f64 {
        if self.len == 0 {
            return 0.0;
        }
        let mask = if self.len >= 128 {
            u128::MAX
        } else {
            (1u128 << self.len) - 1
        };
        f64::from((self.bits & mask).count_ones()) / f64::from(self.len)
    }
}

/// Counters of one device link.
#[derive(Debug, Default)]
pub struct LinkStats {
    good: AtomicU64,
    refused: [AtomicU64; Refusal::ALL.len()],
    ignored: AtomicU64,
    bytes_discarded: AtomicU64,
    timeouts: AtomicU64,
    io_errors: AtomicU64,
    reopens: AtomicU64,
    window: Mutex<Window>,
    last_refusal: Mutex<Option<String>>,
    values: Mutex<BTreeMap<&'static str, f64>>,
}

/// A copy of the counters for telemetry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkStatsSnapshot {
    pub good: u64,
    /// Refused messages, all reasons together.
    pub refused: u64,
    /// Refused messages by reason (reasons that occurred only).
    pub refused_by_reason: BTreeMap<&'static str, u64>,
    /// Well-formed messages the driver has no use for (GSV, GLL, ...).
    pub ignored: u64,
    /// refused / (good + refused) over the latest `RECENT_WINDOW` messages.
    pub error_rate: f64,
    /// refused / (good + refused) since the link opened.
    pub error_rate_total: f64,
    pub bytes_discarded: u64,
    pub timeouts: u64,
    pub io_errors: u64,
    pub reopens: u64,
    /// The latest refusal: reason and what was wrong.
    pub last_refusal: Option<String>,
    /// Device values beyond its trait (`battery_v`, `hpe_m`, ...).
    pub values: BTreeMap<&'static str, f64>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic elsewhere must not take telemetry down with it: the data
    // behind the lock are plain counters, valid at every step.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl LinkStats {
    pub fn new() -> Self {
        Self::default()
    }

    /// A message that made sense.
    pub fn good(&self) {
        self.good.fetch_add(1, Ordering::Relaxed);
        lock(&self.window).push(false);
    }

    /// A message that was refused; `detail` says what was wrong with it.
    pub fn refuse(&self, reason: Refusal, detail: &str) {
        self.refused[reason.index()].fetch_add(1, Ordering::Relaxed);
        lock(&self.window).push(true);
        let mut text = format!("{reason}: {detail}");
        if text.len() > 160 {
            let mut cut = 157;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text.truncate(cut);
            text.push_str("...");
        }
        *lock(&self.last_refusal) = Some(text);
    }

    /// A well-formed message the driver does not use.
    pub fn ignore(&self) {
        self.ignored.fetch_add(1, Ordering::Relaxed);
    }

    pub fn discard(&self, bytes: usize) {
        if bytes > 0 {
            self.bytes_discarded
                .fetch_add(bytes as u64, Ordering::Relaxed);
        }
    }

    pub fn timeout(&self) {
        self.timeouts.fetch_add(1, Ordering::Relaxed);
    }

    pub fn io_error(&self) {
        self.io_errors.fetch_add(1, Ordering::Relaxed);
    }

    pub fn reopened(&self) {
        self.reopens.fetch_add(1, Ordering::Relaxed);
    }

    /// Publishes a device value (`battery_v`, `hpe_m`, ...).
    pub fn set_value(&self, name: &'static str, value: f64) {
        if value.is_finite() {
            lock(&self.values).insert(name, value);
        }
    }

    pub fn good_count(&self) -> u64 {
        self.good.load(Ordering::Relaxed)
    }

    pub fn refused_count(&self, reason: Refusal) -> u64 {
        self.refused[reason.index()].load(Ordering::Relaxed)
    }

    pub fn refused_total(&self) -> u64 {
        self.refused.iter().map(|c| c.load(Ordering::Relaxed)).sum()
    }

    pub fn snapshot(&self) -> LinkStatsSnapshot {
        let good = self.good_count();
        let refused_by_reason: BTreeMap<&'static str, u64> = Refusal::ALL
            .iter()
            .map(|r| (r.name(), self.refused_count(*r)))
            .filter(|(_, n)| *n > 0)
            .collect();
        let refused: u64 = refused_by_reason.values().sum();
        let total = good + refused;
        LinkStatsSnapshot {
            good,
            refused,
            refused_by_reason,
            ignored: self.ignored.load(Ordering::Relaxed),
            error_rate: lock(&self.window).rate(),
            error_rate_total: if total == 0 {
                0.0
            } else {
                refused as f64 / total as f64
            },
            bytes_discarded: self.bytes_discarded.load(Ordering::Relaxed),
            timeouts: self.timeouts.load(Ordering::Relaxed),
            io_errors: self.io_errors.load(Ordering::Relaxed),
            reopens: self.reopens.load(Ordering::Relaxed),
            last_refusal: lock(&self.last_refusal).clone(),
            values: lock(&self.values).clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_count_refusals_over_the_window_and_since_start() {
        let s = LinkStats::new();
        assert_eq!(s.snapshot().error_rate, 0.0);
        for _ in 0..100 {
            s.refuse(Refusal::Checksum, "*00 but computed *4F");
        }
        let snap = s.snapshot();
        assert_eq!(snap.refused, 100);
        assert_eq!(snap.error_rate, 1.0);
        assert_eq!(snap.refused_by_reason.get("checksum"), Some(&100));
        assert!(snap.last_refusal.unwrap().starts_with("checksum: "));
        // A hundred good messages push the bad ones out of the window but
        // not out of the total.
        for _ in 0..100 {
            s.good();
        }
        let snap = s.snapshot();
        assert_eq!(snap.error_rate, 0.0);
        assert_eq!(snap.error_rate_total, 0.5);
        for _ in 0..25 {
            s.refuse(Refusal::TooLong, "90 bytes");
        }
        assert_eq!(s.snapshot().error_rate, 0.25);
    }

    #[test]
    fn values_and_counters_show_in_the_snapshot() {
        let s = LinkStats::new();
        s.set_value("battery_v", 24.5);
        s.set_value("nan_is_dropped", f64::NAN);
        s.discard(12);
        s.timeout();
        s.io_error();
        s.reopened();
        s.ignore();
        s.refuse(Refusal::NotAscii, &"x".repeat(500));
        let snap = s.snapshot();
        assert_eq!(snap.values.get("battery_v"), Some(&24.5));
        assert!(!snap.values.contains_key("nan_is_dropped"));
        assert_eq!(
            (
                snap.bytes_discarded,
                snap.timeouts,
                snap.io_errors,
                snap.reopens,
                snap.ignored
            ),
            (12, 1, 1, 1, 1)
        );
        assert!(snap.last_refusal.unwrap().len() <= 160);
    }
}
