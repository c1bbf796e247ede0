//! The control-loop watchdog: a thread of its own that commands zero drive
//! when no tick has completed for [`STALL`] of wall time. A tick can stall
//! (a device read that blocks, a page fault storm, a bug); the motors must
//! not keep the last command meanwhile. The AX2550's own 1 s serial
//! watchdog stays the second line behind this one.
//!
//! The drive is shared: the loop commands it through [`WatchedDrive`] (a
//! [`Drive`] like any other) and the watchdog reaches the same driver when
//! it trips. Time comes from a [`WallClock`], so tests stall a tick on a
//! clock they step instead of sleeping.

use crate::devices::{DeviceError, Drive, DriveCommand, MissionTime};
use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

/// No completed tick for this long stops the motors.
pub const STALL: Duration = Duration::from_millis(300);
/// How often the watchdog thread looks.
pub const POLL: Duration = Duration::from_millis(25);

/// Wall time for the watchdog: real, or stepped by a test.
pub trait WallClock: Send + Sync {
    /// Time since some fixed start.
    fn now(&self) -> Duration;
}

/// The real monotonic clock.
#[derive(Debug)]
pub struct SystemClock(Instant);

impl Default for SystemClock {
    fn default() -> Self {
        Self(Instant::now())
    }
}

impl WallClock for SystemClock {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
}

/// A clock a test steps by hand.
#[derive(Debug, Default)]
pub struct SteppedClock(Mutex<Duration>);

impl SteppedClock {
    pub fn advance(&self, by: Duration) {
        let mut t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        *t += by;
    }
}

impl WallClock for SteppedClock {
    fn now(&self) -> Duration {
        *self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The loop's drive, shared with the watchdog.
pub struct WatchedDrive {
    inner: Arc<Mutex<Box<dyn Drive>>>,
}

impl std::fmt::Debug for WatchedDrive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("WatchedDrive")
    }
}

impl std::fmt::Debug for TickWatchdog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TickWatchdog")
            .field("trips", &self.trips())
            .finish()
    }
}

impl Drive for WatchedDrive {
    fn command(&mut self, cmd: DriveCommand, now: MissionTime) -> Result<(), DeviceError> {
        self.inner
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .command(cmd, now)
    }
}

struct State {
    last_tick: Duration,
    /// The last mission time the loop reported, for the stop command.
    mission_time: MissionTime,
    tripped: bool,
    trips: u64,
}

/// The watchdog's handle: the loop calls [`TickWatchdog::tick_done`]
/// after every tick; [`TickWatchdog::check`] is what the thread runs.
pub struct TickWatchdog {
    drive: Arc<Mutex<Box<dyn Drive>>>,
    clock: Arc<dyn WallClock>,
    state: Mutex<State>,
}

impl TickWatchdog {
    /// Wraps `drive`; the loop gets the [`WatchedDrive`], the watchdog
    /// keeps the other end.
    pub fn new(drive: Box<dyn Drive>, clock: Arc<dyn WallClock>) -> (Arc<Self>, WatchedDrive) {
        let inner = Arc::new(Mutex::new(drive));
        let now = clock.now();
        let dog = Arc::new(Self {
            drive: inner.clone(),
            clock,
            state: Mutex::new(State {
                last_tick: now,
                mission_time: 0.0,
                tripped: false,
                trips: 0,
            }),
        });
        (dog, WatchedDrive { inner })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A tick completed at mission time `now`.
    pub fn tick_done(&self, now: MissionTime) {
        let mut s = self.state();
        if s.tripped {
            tracing::warn!(target: "mission", "control loop ticking again after a stall; the watchdog releases the drive");
        }
        s.last_tick = self.clock.now();
        s.mission_time = now;
        s.tripped = false;
    }

    /// How many stalls stopped the motors.
    pub fn trips(&self) -> u64 {
        self.state().trips
    }

    /// Stops the motors when no tick completed for [`STALL`]; once per
    /// stall. Returns whether it tripped now.
    pub fn check(&self) -> bool {
        let (stalled_for, mission_time) = {
            let s = self.state();
            if s.tripped {
                return false;
            }
            (self.clock.now().saturating_sub(s.last_tick), s.mission_time)
        };
        if stalled_for < STALL {
            return false;
        }
        // A loop stalled inside the driver holds it: try again next poll
        // rather than block behind it (the AX2550's own watchdog covers that).
        let Ok(mut drive) = self.drive.try_lock() else {
            return false;
        };
        let result = drive.stop(mission_time);
        drop(drive);
        let mut s = self.state();
        s.tripped = true;
        s.trips += 1;
        tracing::error!(
            target: "mission",
            stalled_ms = stalled_for.as_millis() as u64,
            stopped = result.is_ok(),
            "control loop stalled: the watchdog commanded zero drive"
        );
        true
    }

    /// Runs [`TickWatchdog::check`] every [`POLL`] on its own thread until
    /// the last handle is dropped.
    pub fn spawn(dog: &Arc<Self>) -> std::io::Result<()> {
        let weak: Weak<Self> = Arc::downgrade(dog);
        std::thread::Builder::new()
            .name("loop-watchdog".into())
            .spawn(move || loop {
                std::thread::sleep(POLL);
                match weak.upgrade() {
                    Some(dog) => {
                        dog.check();
                    }
                    None => return,
                }
            })
            .map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drive that records what it was told.
    struct Recorder(Arc<Mutex<Vec<DriveCommand>>>);

    impl Drive for Recorder {
        fn command(&mut self, cmd: DriveCommand, _now: MissionTime) -> Result<(), DeviceError> {
            self.0.lock().expect("lock").push(cmd);
            Ok(())
        }
    }

    #[test]
    fn a_stalled_tick_stops_the_motors_once_and_ticking_releases_them() {
        let sent = Arc::new(Mutex::new(Vec::new()));
        let clock = Arc::new(SteppedClock::default());
        let (dog, mut drive) = TickWatchdog::new(Box::new(Recorder(sent.clone())), clock.clone());
        let forward = DriveCommand {
            speed: 1.0,
            turn: 0.0,
        };
        // Ticking every 100 ms: never trips.
        for i in 0..5 {
            drive.command(forward, f64::from(i) * 0.1).expect("drive");
            clock.advance(Duration::from_millis(100));
            dog.tick_done(f64::from(i) * 0.1);
            assert!(!dog.check());
        }
        // The next tick stalls (the test hook: no tick_done while time passes).
        clock.advance(Duration::from_millis(299));
        assert!(!dog.check(), "299 ms is not a stall");
        assert_eq!(sent.lock().expect("lock").last(), Some(&forward));
        clock.advance(Duration::from_millis(2));
        assert!(dog.check(), "301 ms is");
        assert_eq!(sent.lock().expect("lock").last(), Some(&DriveCommand::STOP));
        clock.advance(Duration::from_secs(5));
        assert!(!dog.check(), "once per stall");
        assert_eq!(dog.trips(), 1);
        // The loop comes back: it drives again, and a new stall trips again.
        dog.tick_done(1.0);
        drive.command(forward, 1.0).expect("drive");
        assert!(!dog.check());
        clock.advance(STALL);
        assert!(dog.check());
        assert_eq!(dog.trips(), 2);
    }
}
