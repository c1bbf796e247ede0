//! The thread behind every serial emulator: it owns one `PluggablePort`,
//! feeds what the driver sends to the device model, writes what the model
//! answers, and obeys the test's controls (inject bytes, unplug, plug
//! back, stop). The model sits behind a mutex the test can lock to read or
//! change its state (the AX2550's channels, the GPS's fix, ...).
//!
//! When the driver closes the port the pty is renewed behind the same
//! link (`PluggablePort::renew`), so its reopen works as on a real port.
//!
//! Output is queued and written as the line takes it. While nobody has the
//! port open the queue is dropped: bytes sent down a wire with no one
//! listening are gone, and a driver that opens the port later must not
//! read a backlog of stale sentences.

use super::pty::{read_some, LineSettings, PluggablePort, ReadOutcome, POLL};
use std::collections::VecDeque;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Queued output beyond this is dropped, oldest first (a flood that the
/// driver does not read must not eat the test's memory).
const MAX_QUEUED: usize = 1 << 20;
/// Written per loop at most, so controls and reads stay responsive.
const WRITE_CHUNK: usize = 4096;
/// How often the driver's line settings are read back.
const LINE_CHECK: Duration = Duration::from_millis(50);

/// A device model: bytes in, bytes out, and output of its own accord.
pub trait SerialDevice: Send + 'static {
    /// What the driver sent; the device's answer goes into `out`.
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Vec<u8>);
    /// Called on every loop (every few milliseconds), driver or not: the
    /// place for periodic output (sentences, watchdog reports).
    fn tick(&mut self, _now: Instant, _out: &mut Vec<u8>) {}
    /// A driver opened the port (the first time or again).
    fn connected(&mut self, _now: Instant) {}
}

/// Byte counts and line events, for tests and reports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkStats {
    pub bytes_received: u64,
    pub bytes_sent: u64,
    pub bytes_injected: u64,
    /// Output dropped because no one was listening or the queue overflowed.
    pub bytes_dropped: u64,
    /// Times a driver opened the port.
    pub connections: u32,
    /// Times the pty was renewed after the driver closed it.
    pub renewals: u32,
    /// Whether a driver has the port open now.
    pub peer: bool,
    pub plugged: bool,
    /// The line settings the driver asked for, read back while it has the
    /// port open.
    pub line: Option<LineSettings>,
}

enum Control {
    Inject(Vec<u8>),
    Unplug(Sender<()>),
    Plug(Sender<io::Result<()>>),
    /// Waits until everything queued so far has been written (or dropped).
    Drain(Sender<()>),
    Stop,
}

/// A running emulator. Dropping it stops the thread and removes the link.
#[derive(Debug)]
pub struct Emulator<D: SerialDevice> {
    name: String,
    link: PathBuf,
    device: Arc<Mutex<D>>,
    stats: Arc<Mutex<LinkStats>>,
    control: Sender<Control>,
    thread: Option<JoinHandle<()>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A test that panicked while holding the lock leaves a usable model.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl<D: SerialDevice> Emulator<D> {
    /// Creates `<dir>/<name>` and runs `device` behind it.
    pub fn spawn(dir: &Path, name: &str, device: D) -> io::Result<Self> {
        let port = PluggablePort::new(dir, name)?;
        let link = port.link().to_path_buf();
        let device = Arc::new(Mutex::new(device));
        let stats = Arc::new(Mutex::new(LinkStats {
            plugged: true,
            ..LinkStats::default()
        }));
        let (control, rx) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name(format!("emu-{name}"))
            .spawn({
                let device = device.clone();
                let stats = stats.clone();
                move || Loop::new(port, device, stats, rx).run()
            })?;
        Ok(Self {
            name: name.to_string(),
            link,
            device,
            stats,
            control,
            thread: Some(thread),
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The stable path to put in a config.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// The device model, shared (for a thread that follows it).
    pub fn shared(&self) -> Arc<Mutex<D>> {
        self.device.clone()
    }

    /// The device model, locked: read or change its state.
    pub fn device(&self) -> MutexGuard<'_, D> {
        lock(&self.device)
    }

    pub fn stats(&self) -> LinkStats {
        lock(&self.stats).clone()
    }

    /// Sends raw bytes down the line, in order with the device's own output
    /// (garbage, cut lines, high-bit bytes, floods).
    pub fn inject(&self, bytes: &[u8]) {
        let _ = self.control.send(Control::Inject(bytes.to_vec()));
    }

    /// Waits until everything queued so far (answers, injections) has been
    /// written or dropped.
    pub fn drain(&self) {
        let (tx, rx) = mpsc::channel();
        if self.control.send(Control::Drain(tx)).is_ok() {
            let _ = rx.recv_timeout(Duration::from_secs(10));
        }
    }

    /// Pulls the plug: the link disappears and the pty closes.
    pub fn unplug(&self) {
        let (tx, rx) = mpsc::channel();
        if self.control.send(Control::Unplug(tx)).is_ok() {
            let _ = rx.recv_timeout(Duration::from_secs(5));
        }
    }

    /// Plugs it back: a new pty behind the same link.
    pub fn plug(&self) -> io::Result<()> {
        let (tx, rx) = mpsc::channel();
        self.control
            .send(Control::Plug(tx))
            .map_err(|_| io::Error::other(format!("{}: emulator stopped", self.name)))?;
        rx.recv_timeout(Duration::from_secs(5))
            .map_err(|_| io::Error::other(format!("{}: emulator did not answer", self.name)))?
    }

    /// Stops the thread (also done on drop).
    pub fn stop(&mut self) {
        let _ = self.control.send(Control::Stop);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl<D: SerialDevice> Drop for Emulator<D> {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The emulator thread's state.
struct Loop<D> {
    port: PluggablePort,
    device: Arc<Mutex<D>>,
    stats: Arc<Mutex<LinkStats>>,
    controls: Receiver<Control>,
    queue: VecDeque<u8>,
    drains: Vec<Sender<()>>,
    peer: bool,
    line_checked: Option<Instant>,
}

impl<D: SerialDevice> Loop<D> {
    fn new(
        port: PluggablePort,
        device: Arc<Mutex<D>>,
        stats: Arc<Mutex<LinkStats>>,
        controls: Receiver<Control>,
    ) -> Self {
        Self {
            port,
            device,
            stats,
            controls,
            queue: VecDeque::new(),
            drains: Vec::new(),
            peer: false,
            line_checked: None,
        }
    }

    fn run(mut self) {
        let mut buf = vec![0u8; 4096];
        let mut out = Vec::new();
        loop {
            if !self.obey_controls() {
                return;
            }
            let now = Instant::now();
            let outcome = read_some(&mut self.port, &mut buf);
            match outcome {
                ReadOutcome::Data(n) => {
                    self.set_peer(true, now);
                    self.check_line(now);
                    lock(&self.stats).bytes_received += n as u64;
                    lock(&self.device).receive(&buf[..n], now, &mut out);
                }
                ReadOutcome::Nothing => {
                    self.set_peer(true, now);
                    self.check_line(now);
                }
                ReadOutcome::NoPeer | ReadOutcome::Unplugged => {
                    let hung_up = self.peer && matches!(outcome, ReadOutcome::NoPeer);
                    self.set_peer(false, now);
                    if hung_up {
                        // The driver closed the port: a fresh line for its
                        // reopen, as a real port would give (see `renew`).
                        if let Err(e) = self.port.renew() {
                            eprintln!("emulator: cannot renew the pty: {e}");
                        }
                        let mut s = lock(&self.stats);
                        s.plugged = self.port.is_plugged();
                        s.renewals += 1;
                    }
                    // Nothing to wait on: the master polls as hung up.
                    if self.wait_for_control(POLL).is_err() {
                        return;
                    }
                }
            }
            lock(&self.device).tick(Instant::now(), &mut out);
            self.enqueue(&out);
            out.clear();
            self.write_some();
        }
    }

    /// Reads the line settings the driver set, now and then.
    fn check_line(&mut self, now: Instant) {
        if self
            .line_checked
            .is_some_and(|t| now.duration_since(t) < LINE_CHECK)
        {
            return;
        }
        self.line_checked = Some(now);
        if let Some(line) = self.port.line_settings() {
            lock(&self.stats).line = Some(line);
        }
    }

    fn set_peer(&mut self, peer: bool, now: Instant) {
        if peer == self.peer {
            return;
        }
        self.peer = peer;
        let mut s = lock(&self.stats);
        s.peer = peer;
        if peer {
            s.connections += 1;
            drop(s);
            lock(&self.device).connected(now);
        }
    }

    /// Applies waiting controls; false when told to stop.
    fn obey_controls(&mut self) -> bool {
        loop {
            match self.controls.try_recv() {
                Ok(c) => {
                    if !self.apply(c) {
                        return false;
                    }
                }
                Err(mpsc::TryRecvError::Empty) => return true,
                Err(mpsc::TryRecvError::Disconnected) => return false,
            }
        }
    }

    /// Sleeps up to `d`, waking for a control. Err when told to stop.
    fn wait_for_control(&mut self, d: Duration) -> Result<(), ()> {
        match self.controls.recv_timeout(d) {
            Ok(c) => {
                if self.apply(c) {
                    Ok(())
                } else {
                    Err(())
                }
            }
            Err(RecvTimeoutError::Timeout) => Ok(()),
            Err(RecvTimeoutError::Disconnected) => Err(()),
        }
    }

    fn apply(&mut self, c: Control) -> bool {
        match c {
            Control::Inject(bytes) => {
                lock(&self.stats).bytes_injected += bytes.len() as u64;
                self.enqueue(&bytes);
            }
            Control::Unplug(ack) => {
                self.port.unplug();
                self.drop_queue();
                lock(&self.stats).plugged = false;
                let _ = ack.send(());
            }
            Control::Plug(ack) => {
                let r = self.port.plug();
                lock(&self.stats).plugged = self.port.is_plugged();
                let _ = ack.send(r);
            }
            Control::Drain(ack) => {
                if self.queue.is_empty() {
                    let _ = ack.send(());
                } else {
                    self.drains.push(ack);
                }
            }
            Control::Stop => return false,
        }
        true
    }

    fn enqueue(&mut self, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        if !self.peer {
            lock(&self.stats).bytes_dropped += bytes.len() as u64;
            self.finish_drains();
            return;
        }
        self.queue.extend(bytes);
        let excess = self.queue.len().saturating_sub(MAX_QUEUED);
        if excess > 0 {
            self.queue.drain(..excess);
            lock(&self.stats).bytes_dropped += excess as u64;
        }
    }

    fn drop_queue(&mut self) {
        lock(&self.stats).bytes_dropped += self.queue.len() as u64;
        self.queue.clear();
        self.finish_drains();
    }

    fn finish_drains(&mut self) {
        if self.queue.is_empty() {
            for d in self.drains.drain(..) {
                let _ = d.send(());
            }
        }
    }

    fn write_some(&mut self) {
        if self.queue.is_empty() {
            return;
        }
        let Some(master) = self.port.master() else {
            self.drop_queue();
            return;
        };
        let (a, b) = self.queue.as_slices();
        let chunk = if a.is_empty() { b } else { a };
        let chunk = &chunk[..chunk.len().min(WRITE_CHUNK)];
        match master.write(chunk) {
            Ok(n) => {
                self.queue.drain(..n);
                lock(&self.stats).bytes_sent += n as u64;
            }
            // The driver is not reading fast enough: try again next loop.
            Err(e) if e.kind() == io::ErrorKind::TimedOut => {}
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            // Hung up: nobody listens (the next read sees it too).
            Err(_) => self.drop_queue(),
        }
        self.finish_drains();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::test_support::{scratch, Client};

    /// Answers every byte with the same byte, upper-cased.
    struct Shout;
    impl SerialDevice for Shout {
        fn receive(&mut self, bytes: &[u8], _now: Instant, out: &mut Vec<u8>) {
            out.extend(bytes.iter().map(u8::to_ascii_uppercase));
        }
    }

    fn wait_for(emu: &Emulator<Shout>, what: impl Fn(&LinkStats) -> bool) {
        let deadline = Instant::now() + Duration::from_secs(10);
        while !what(&emu.stats()) {
            assert!(
                Instant::now() < deadline,
                "timed out waiting for the link stats: {:?}",
                emu.stats()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn injected_bytes_arrive_in_order_with_the_devices_answers() {
        let dir = scratch("runner-inject");
        let emu = Emulator::spawn(&dir, "dev", Shout).expect("emulator");
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"ab");
        assert_eq!(c.read_until(b"AB"), b"AB");
        emu.inject(b"\xFFgarbage\x00");
        emu.drain();
        c.send(b"c");
        assert_eq!(c.read_until(b"C"), b"\xFFgarbage\x00C");
        let flood = vec![b'x'; 100_000];
        emu.inject(&flood);
        assert_eq!(c.read_until(&[b'x'; 1000]).len(), 1000);
        let s = emu.stats();
        assert_eq!((s.bytes_received, s.bytes_injected), (3, 100_009));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn unplugged_through_the_handle_and_plugged_back_behind_the_same_link() {
        let dir = scratch("runner-plug");
        let emu = Emulator::spawn(&dir, "dev", Shout).expect("emulator");
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"q");
        c.read_until(b"Q");
        emu.unplug();
        assert!(!emu.stats().plugged);
        assert!(
            std::fs::symlink_metadata(emu.link()).is_err(),
            "no link while unplugged"
        );
        // Output while unplugged is lost, not saved for later.
        emu.inject(b"stale");
        emu.plug().expect("plug");
        drop(c);
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"z");
        assert_eq!(c.read_until(b"Z"), b"Z");
        assert_eq!(emu.stats().connections, 2);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_driver_that_closes_and_reopens_gets_a_fresh_pty_behind_the_same_link() {
        let dir = scratch("runner-renew");
        let emu = Emulator::spawn(&dir, "dev", Shout).expect("emulator");
        let first = std::fs::read_link(emu.link()).expect("link");
        // serialport opens exclusively (TIOCEXCL) by default.
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"a");
        c.read_until(b"A");
        drop(c);
        wait_for(&emu, |s| s.renewals == 1);
        let second = std::fs::read_link(emu.link()).expect("link");
        assert_ne!(first, second, "a new pty");
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"b");
        assert_eq!(c.read_until(b"B"), b"B");
        assert_eq!(emu.stats().connections, 2);
        let _ = std::fs::remove_dir_all(dir);
    }
}
