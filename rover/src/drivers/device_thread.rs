//! The background thread behind every hardware device, so the control loop
//! never waits on a port. The thread owns the transport and runs the
//! device's exchange (`Exchange`) turn after turn; it keeps only the newest
//! reading, takes commands through a channel, and when the device fails
//! (port error, silence beyond its timeout, too many bad answers) it marks
//! itself failed, lets the port go and reopens it by its configured path
//! every second (a symlink may point at a new device after a replug) until
//! the device answers again.
//!
//! The handle (`DeviceHandle`) implements the device traits: `read()` and
//! `command()` only touch a mutex the thread holds for a few instructions,
//! and return the failure while there is one, so the `Robot`'s health
//! tracker marks the device failed and the controller degrades. Dropping
//! the handle stops the thread (after the exchange's last words: the
//! AX2550 commands zero on both channels).

use super::link_stats::LinkStats;
use crate::devices::{
    Arm, ArmCommand, ArmPosition, Beacon, BeaconReport, Camera, Compass, CompassReading,
    DeviceError, DeviceErrorKind, Drive, DriveCommand, Frame, Gps, GpsFix, MissionTime, Reading,
};
use std::fmt;
use std::io::{Read, Write};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often a failed device's port is reopened.
pub const REOPEN_EVERY: Duration = Duration::from_secs(1);

/// What one turn of an exchange gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Turn<R> {
    /// Nothing usable arrived (or nothing was due).
    Quiet,
    /// The device answered (an acknowledgement, a sentence without a
    /// reading): it is alive.
    Answered,
    /// A fresh reading, with the device's own verdict on it.
    Reading { value: R, valid: bool },
}

/// One device's protocol as its thread runs it. Implementations are the
/// protocol cores (`Ax2550`, `NmeaGps`, ...), generic over their transport
/// so tests drive them with an in-memory one.
pub trait Exchange: Send + 'static {
    type Transport: Read + Write + Send + 'static;
    type Command: Send + 'static;
    type Reading: Send + 'static;

    /// Takes a freshly reopened transport in place of the failed one
    /// (partial input is forgotten; what the device told before is kept).
    fn attach(&mut self, transport: Self::Transport, now: Instant);

    /// Greets the device on its (re)opened transport if it needs it (the
    /// AX2550's ten carriage returns).
    fn start(&mut self, _now: Instant) -> Result<(), DeviceError> {
        Ok(())
    }

    /// Lets the transport go after a failure.
    fn detach(&mut self);

    /// One turn: sends `command` (the newest one that arrived since the
    /// last turn) if any, talks to the device, says what it learned. An
    /// `Err` marks the device failed and starts the reopening.
    fn turn(
        &mut self,
        command: Option<Self::Command>,
        now: Instant,
    ) -> Result<Turn<Self::Reading>, DeviceError>;

    /// How long the thread may wait for a command before the next turn
    /// (zero for streams: their reads wait).
    fn idle(&self, now: Instant) -> Duration;

    /// Last words before the thread ends, while the transport is attached.
    fn shutdown(&mut self) {}
}

/// Opens the device's transport again (by its configured path).
pub type Opener<T> = Box<dyn FnMut() -> Result<T, DeviceError> + Send>;

struct Latest<R> {
    value: R,
    valid: bool,
    at: Instant,
}

struct Slot<R> {
    latest: Option<Latest<R>>,
    failure: Option<DeviceError>,
}

enum Msg<C> {
    Command(C),
    Stop,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // The slot holds plain values, valid at every step: a panic elsewhere
    // must not turn every later read into one.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A hardware device as the `Robot` holds it.
pub struct DeviceHandle<E: Exchange> {
    name: String,
    slot: Arc<Mutex<Slot<E::Reading>>>,
    tx: mpsc::Sender<Msg<E::Command>>,
    thread: Option<JoinHandle<()>>,
    stats: Arc<LinkStats>,
}

impl<E: Exchange> fmt::Debug for DeviceHandle<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DeviceHandle")
            .field("name", &self.name)
            .field("failure", &lock(&self.slot).failure)
            .finish_non_exhaustive()
    }
}

impl<E: Exchange> DeviceHandle<E> {
    /// Starts the device's thread; `exchange` holds the opened transport,
    /// `opener` opens it again after a failure.
    pub fn spawn(
        name: &str,
        exchange: E,
        opener: Opener<E::Transport>,
        stats: Arc<LinkStats>,
    ) -> Result<Self, DeviceError> {
        let slot = Arc::new(Mutex::new(Slot {
            latest: None,
            failure: None,
        }));
        let (tx, rx) = mpsc::channel();
        let runner = Runner {
            name: name.to_string(),
            exchange,
            opener,
            slot: Arc::clone(&slot),
            stats: Arc::clone(&stats),
            rx,
            reported_open_failure: false,
        };
        // The thread logs into the run log of whoever opened the device.
        let dispatch = tracing::dispatcher::get_default(|d| d.clone());
        let thread = std::thread::Builder::new()
            .name(format!("dev-{name}"))
            .spawn(move || {
                tracing::dispatcher::with_default(&dispatch, || runner.run());
            })
            .map_err(|e| {
                DeviceError::new(
                    name,
                    DeviceErrorKind::Fault,
                    format!("cannot start its thread: {e}"),
                )
            })?;
        Ok(Self {
            name: name.to_string(),
            slot,
            tx,
            thread: Some(thread),
            stats,
        })
    }

    pub fn stats(&self) -> &Arc<LinkStats> {
        &self.stats
    }

    fn thread_gone(&self) -> Option<DeviceError> {
        self.thread.as_ref().filter(|t| t.is_finished()).map(|_| {
            DeviceError::new(
                &self.name,
                DeviceErrorKind::Fault,
                "its driver thread ended",
            )
        })
    }

    /// The newest reading not yet taken, stamped with the mission time it
    /// arrived at; the failure while there is one.
    pub fn take_reading(
        &self,
        now: MissionTime,
    ) -> Result<Option<Reading<E::Reading>>, DeviceError> {
        if let Some(e) = self.thread_gone() {
            return Err(e);
        }
        let mut slot = lock(&self.slot);
        if let Some(e) = &slot.failure {
            return Err(e.clone());
        }
        Ok(slot.latest.take().map(|l| Reading {
            value: l.value,
            stamp: now - l.at.elapsed().as_secs_f64(),
            valid: l.valid,
        }))
    }

    /// Queues a command for the thread; the failure while there is one.
    pub fn send(&self, command: E::Command) -> Result<(), DeviceError> {
        if let Some(e) = self.thread_gone() {
            return Err(e);
        }
        if let Some(e) = &lock(&self.slot).failure {
            return Err(e.clone());
        }
        self.tx.send(Msg::Command(command)).map_err(|_| {
            DeviceError::new(
                &self.name,
                DeviceErrorKind::Fault,
                "its driver thread ended",
            )
        })
    }

    /// The current failure, if any.
    pub fn failure(&self) -> Option<DeviceError> {
        self.thread_gone()
            .or_else(|| lock(&self.slot).failure.clone())
    }
}

impl<E: Exchange> Drop for DeviceHandle<E> {
    fn drop(&mut self) {
        let _ = self.tx.send(Msg::Stop);
        if let Some(t) = self.thread.take() {
            // Bounded: a turn lasts at most a few of the device's timeouts,
            // and the reopening waits listen for the stop.
            let _ = t.join();
        }
    }
}

/// The thread's side.
struct Runner<E: Exchange> {
    name: String,
    exchange: E,
    opener: Opener<E::Transport>,
    slot: Arc<Mutex<Slot<E::Reading>>>,
    stats: Arc<LinkStats>,
    rx: mpsc::Receiver<Msg<E::Command>>,
    reported_open_failure: bool,
}

impl<E: Exchange> Runner<E> {
    fn run(mut self) {
        let mut attached = match self.exchange.start(Instant::now()) {
            Ok(()) => true,
            Err(e) => {
                self.fail(e);
                self.exchange.detach();
                false
            }
        };
        let mut last_open = Instant::now();
        loop {
            if attached {
                let wait = self.exchange.idle(Instant::now());
                let Some(command) = self.receive(wait) else {
                    break;
                };
                match self.exchange.turn(command, Instant::now()) {
                    Ok(Turn::Quiet) => {}
                    Ok(Turn::Answered) => self.heal(),
                    Ok(Turn::Reading { value, valid }) => {
                        let mut slot = lock(&self.slot);
                        slot.latest = Some(Latest {
                            value,
                            valid,
                            at: Instant::now(),
                        });
                        drop(slot);
                        self.heal();
                    }
                    Err(e) => {
                        self.fail(e);
                        self.exchange.detach();
                        attached = false;
                        last_open = Instant::now();
                    }
                }
            } else {
                let wait = (last_open + REOPEN_EVERY).saturating_duration_since(Instant::now());
                // Commands to a failed device are refused by the handle;
                // any that slipped in are stale by now.
                if self.receive(wait).is_none() {
                    break;
                }
                if Instant::now() < last_open + REOPEN_EVERY {
                    continue;
                }
                last_open = Instant::now();
                attached = self.reopen();
            }
        }
        if attached {
            self.exchange.shutdown();
        }
        tracing::debug!(target: "drivers", device = %self.name, "driver thread stops");
    }

    /// Waits up to `wait` for commands; `None` when told to stop (or the
    /// handle is gone), else the newest command that arrived.
    fn receive(&mut self, wait: Duration) -> Option<Option<E::Command>> {
        let mut newest = None;
        match self.rx.recv_timeout(wait) {
            Ok(Msg::Command(c)) => newest = Some(c),
            Ok(Msg::Stop) | Err(RecvTimeoutError::Disconnected) => return None,
            Err(RecvTimeoutError::Timeout) => {}
        }
        loop {
            match self.rx.try_recv() {
                Ok(Msg::Command(c)) => newest = Some(c),
                Ok(Msg::Stop) | Err(mpsc::TryRecvError::Disconnected) => return None,
                Err(mpsc::TryRecvError::Empty) => return Some(newest),
            }
        }
    }

    fn reopen(&mut self) -> bool {
        match (self.opener)() {
            Ok(transport) => {
                self.stats.reopened();
                self.reported_open_failure = false;
                tracing::info!(target: "drivers", device = %self.name, "port reopened; waiting for the device to answer");
                self.exchange.attach(transport, Instant::now());
                match self.exchange.start(Instant::now()) {
                    Ok(()) => true,
                    Err(e) => {
                        self.fail(e);
                        self.exchange.detach();
                        false
                    }
                }
            }
            Err(e) => {
                if !self.reported_open_failure {
                    tracing::warn!(target: "drivers", device = %self.name, error = %e, "cannot reopen the port; trying every second");
                    self.reported_open_failure = true;
                }
                lock(&self.slot).failure = Some(e);
                false
            }
        }
    }

    fn fail(&mut self, e: DeviceError) {
        match e.kind() {
            DeviceErrorKind::Timeout => self.stats.timeout(),
            DeviceErrorKind::Io => self.stats.io_error(),
            DeviceErrorKind::Protocol | DeviceErrorKind::Fault => {}
        }
        tracing::warn!(target: "drivers", device = %self.name, error = %e, "device failed; reopening its port every second");
        let mut slot = lock(&self.slot);
        slot.latest = None;
        slot.failure = Some(e);
    }

    fn heal(&mut self) {
        let mut slot = lock(&self.slot);
        if slot.failure.take().is_some() {
            drop(slot);
            tracing::info!(target: "drivers", device = %self.name, "device answers again");
        }
    }
}

impl<E: Exchange<Command = DriveCommand>> Drive for DeviceHandle<E> {
    fn command(&mut self, cmd: DriveCommand, _now: MissionTime) -> Result<(), DeviceError> {
        self.send(cmd)
    }
}

impl<E: Exchange<Reading = GpsFix>> Gps for DeviceHandle<E> {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<GpsFix>>, DeviceError> {
        self.take_reading(now)
    }
}

impl<E: Exchange<Reading = CompassReading>> Compass for DeviceHandle<E> {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<CompassReading>>, DeviceError> {
        self.take_reading(now)
    }
}

impl<E: Exchange<Reading = BeaconReport>> Beacon for DeviceHandle<E> {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BeaconReport>>, DeviceError> {
        self.take_reading(now)
    }
}

impl<E: Exchange<Command = ArmCommand, Reading = ArmPosition>> Arm for DeviceHandle<E> {
    fn command(&mut self, cmd: ArmCommand, _now: MissionTime) -> Result<(), DeviceError> {
        self.send(cmd)
    }

    fn status(&mut self, now: MissionTime) -> Result<Option<Reading<ArmPosition>>, DeviceError> {
        self.take_reading(now)
    }
}

impl<E: Exchange<Reading = Frame>> Camera for DeviceHandle<E> {
    fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
        self.take_reading(now)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::test_transport::Scripted;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A toy device: every line it sends is a reading; "bad" fails the
    /// device; commands are written back as lines.
    struct Toy {
        io: Option<Scripted>,
        buf: Vec<u8>,
    }

    impl Exchange for Toy {
        type Transport = Scripted;
        type Command = String;
        type Reading = String;

        fn attach(&mut self, t: Scripted, _now: Instant) {
            self.io = Some(t);
        }

        fn detach(&mut self) {
            self.io = None;
        }

        fn turn(
            &mut self,
            cmd: Option<String>,
            _now: Instant,
        ) -> Result<Turn<String>, DeviceError> {
            let io = self.io.as_mut().expect("attached");
            if let Some(c) = cmd {
                io.write_all(c.as_bytes()).expect("write");
            }
            let mut b = [0u8; 64];
            let n = crate::drivers::serial::read_some(io, &mut b)
                .map_err(|e| DeviceError::new("toy", DeviceErrorKind::Io, e.to_string()))?;
            self.buf.extend_from_slice(&b[..n]);
            if let Some(i) = self.buf.iter().position(|&c| c == b'\n') {
                let line: Vec<u8> = self.buf.drain(..=i).collect();
                let text = String::from_utf8_lossy(&line[..i]).to_string();
                if text == "bad" {
                    return Err(DeviceError::new(
                        "toy",
                        DeviceErrorKind::Timeout,
                        "said bad",
                    ));
                }
                return Ok(Turn::Reading {
                    value: text,
                    valid: true,
                });
            }
            Ok(Turn::Quiet)
        }

        fn idle(&self, _now: Instant) -> Duration {
            Duration::ZERO
        }
    }

    fn wait_for<T>(mut f: impl FnMut() -> Option<T>) -> T {
        for _ in 0..2000 {
            if let Some(v) = f() {
                return v;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("condition not reached within 10 s");
    }

    #[test]
    fn readings_arrive_once_failures_show_and_a_reopen_heals() {
        let (first, first_ctl) = Scripted::new(|_| Vec::new());
        let opens = Arc::new(AtomicUsize::new(0));
        let (second, second_ctl) = Scripted::new(|_| Vec::new());
        let mut spare = Some(second);
        let counter = Arc::clone(&opens);
        let opener: Opener<Scripted> = Box::new(move || {
            counter.fetch_add(1, Ordering::SeqCst);
            spare
                .take()
                .ok_or_else(|| DeviceError::new("toy", DeviceErrorKind::Io, "unplugged"))
        });
        let stats = Arc::new(LinkStats::new());
        let handle = DeviceHandle::spawn(
            "toy",
            Toy {
                io: Some(first),
                buf: Vec::new(),
            },
            opener,
            Arc::clone(&stats),
        )
        .unwrap();

        first_ctl.feed(b"one\n");
        let r = wait_for(|| handle.take_reading(10.0).unwrap());
        assert_eq!(r.value, "one");
        assert!(r.stamp <= 10.0 && r.valid);
        assert_eq!(handle.take_reading(10.0).unwrap(), None, "taken once");

        first_ctl.feed(b"bad\n");
        let e = wait_for(|| handle.take_reading(11.0).err());
        assert_eq!(e.kind(), DeviceErrorKind::Timeout);
        assert!(
            handle.send("x".into()).is_err(),
            "a failed device refuses commands"
        );
        assert_eq!(stats.snapshot().timeouts, 1);

        // The reopen gives the second transport; the failure stays until
        // the device says something.
        wait_for(|| (opens.load(Ordering::SeqCst) >= 1).then_some(()));
        assert!(handle.failure().is_some());
        second_ctl.feed(b"two\n");
        let r = wait_for(|| handle.take_reading(12.0).ok().flatten());
        assert_eq!(r.value, "two");
        assert_eq!(stats.snapshot().reopens, 1);

        handle.send("hello".into()).unwrap();
        wait_for(|| (second_ctl.written() == b"hello").then_some(()));
        drop(handle);
    }

    #[test]
    fn a_device_that_cannot_be_reopened_stays_failed_and_drop_returns() {
        let (first, ctl) = Scripted::new(|_| Vec::new());
        let opener: Opener<Scripted> =
            Box::new(|| Err(DeviceError::new("toy", DeviceErrorKind::Io, "no such file")));
        let handle = DeviceHandle::spawn(
            "toy",
            Toy {
                io: Some(first),
                buf: Vec::new(),
            },
            opener,
            Arc::new(LinkStats::new()),
        )
        .unwrap();
        ctl.break_link();
        let e = wait_for(|| handle.failure());
        assert_eq!(e.kind(), DeviceErrorKind::Io);
        let e = wait_for(|| {
            handle
                .failure()
                .filter(|e| e.message.contains("no such file"))
        });
        assert!(handle.take_reading(1.0).is_err(), "{e}");
        drop(handle);
    }
}
