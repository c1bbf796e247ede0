//! A stepped clock for tests: a mission loop given a `Stepper` runs a tick
//! only when the test grants one. What a test then checks is counted in
//! ticks and mission time, never in wall time: a busy machine makes such a
//! test slower, never wrong. The one wall-clock bound left is the patience
//! of a wait, which fails saying "timed out waiting for …".

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The test's end and the loop's end of a stepped clock. Cheap to clone;
/// every clone is the same clock.
#[derive(Debug, Clone, Default)]
pub struct Stepper {
    shared: Arc<Shared>,
}

#[derive(Debug, Default)]
struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

#[derive(Debug, Default)]
struct State {
    /// Ticks the loop may run in all.
    granted: u64,
    /// Ticks the loop has finished (their telemetry published).
    done: u64,
    /// Released: the loop runs without waiting for grants.
    free: bool,
    /// The mission's loop has ended (or never started).
    ended: bool,
}

/// Why a wait for ticks came back without them.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    #[error("timed out waiting for tick {want}: the loop has finished {done}")]
    TimedOut { want: u64, done: u64 },
    #[error("the mission ended after {done} ticks, before tick {want}")]
    Ended { want: u64, done: u64 },
}

impl Stepper {
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panicking test thread poisons nothing we rely on: the counters
        // stay consistent under the lock.
        self.shared
            .state
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Lets `n` more ticks run and returns at once, with the tick count the
    /// loop will then stop at.
    pub fn grant(&self, n: u64) -> u64 {
        let mut s = self.lock();
        s.granted = s.granted.max(s.done) + n;
        self.shared.changed.notify_all();
        s.granted
    }

    /// Ticks the loop has finished.
    pub fn done(&self) -> u64 {
        self.lock().done
    }

    /// Whether the mission's loop has ended.
    pub fn ended(&self) -> bool {
        self.lock().ended
    }

    /// Waits until the loop has finished `tick` ticks. `patience` is wall
    /// time, only so that a loop that stopped ticking fails the test
    /// instead of hanging it.
    pub fn wait_done(&self, tick: u64, patience: Duration) -> Result<u64, StepError> {
        let end = Instant::now() + patience;
        let mut s = self.lock();
        loop {
            if s.done >= tick {
                return Ok(s.done);
            }
            if s.ended {
                return Err(StepError::Ended {
                    want: tick,
                    done: s.done,
                });
            }
            let Some(left) = end.checked_duration_since(Instant::now()) else {
                return Err(StepError::TimedOut {
                    want: tick,
                    done: s.done,
                });
            };
            s = self
                .shared
                .changed
                .wait_timeout(s, left)
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .0;
        }
    }

    /// Grants `n` ticks and waits until they have run (see `wait_done`).
    pub fn step(&self, n: u64, patience: Duration) -> Result<u64, StepError> {
        let target = self.grant(n);
        self.wait_done(target, patience)
    }

    /// From now on the loop runs without waiting (as fast as it can): how a
    /// test lets its mission reach an abort it sent.
    pub fn release(&self) {
        let mut s = self.lock();
        s.free = true;
        self.shared.changed.notify_all();
    }

    /// The loop's side, at the top of each tick: `done` ticks are finished;
    /// blocks until one more is granted.
    pub(crate) fn await_tick(&self, done: u64) {
        let mut s = self.lock();
        s.done = done;
        self.shared.changed.notify_all();
        while !s.free && s.granted <= done {
            s = self
                .shared
                .changed
                .wait(s)
                .unwrap_or_else(|poisoned| poisoned.into_inner());
        }
    }

    /// The loop's side, once it has ended after `done` ticks (None: the
    /// mission never started).
    pub(crate) fn finish(&self, done: Option<u64>) {
        let mut s = self.lock();
        if let Some(done) = done {
            s.done = done;
        }
        s.ended = true;
        self.shared.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATIENCE: Duration = Duration::from_secs(30);

    /// A toy loop on its own thread, counting its ticks like the mission loop.
    fn toy_loop(stepper: Stepper, ticks: u64) -> std::thread::JoinHandle<()> {
        std::thread::spawn(move || {
            for done in 0..ticks {
                stepper.await_tick(done);
            }
            stepper.finish(Some(ticks));
        })
    }

    #[test]
    fn the_loop_runs_exactly_the_ticks_granted() {
        let stepper = Stepper::new();
        let handle = toy_loop(stepper.clone(), 100);
        assert_eq!(stepper.step(3, PATIENCE), Ok(3));
        assert_eq!(stepper.done(), 3, "no tick beyond the grant");
        assert_eq!(stepper.step(10, PATIENCE), Ok(13));
        assert!(!stepper.ended());
        stepper.release();
        handle.join().expect("toy loop");
        assert!(stepper.ended());
        assert_eq!(stepper.done(), 100);
    }

    #[test]
    fn waiting_past_the_end_says_the_mission_ended() {
        let stepper = Stepper::new();
        let handle = toy_loop(stepper.clone(), 5);
        assert_eq!(
            stepper.step(8, PATIENCE),
            Err(StepError::Ended { want: 8, done: 5 })
        );
        handle.join().expect("toy loop");
    }

    #[test]
    fn a_loop_that_never_ticks_times_out_by_name() {
        let stepper = Stepper::new();
        stepper.grant(1);
        let e = stepper
            .wait_done(1, Duration::from_millis(1))
            .expect_err("nothing ticks");
        assert_eq!(e, StepError::TimedOut { want: 1, done: 0 });
        assert!(e.to_string().starts_with("timed out waiting for tick 1"));
    }
}
