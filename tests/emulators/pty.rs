//! A pseudo-terminal that can be unplugged and plugged back, named by a
//! stable symlink, the way udev names a USB serial adapter
//! (`/dev/serial/by-id/...`): a rover config names `<dir>/<name>`; the
//! emulator holds the pty's master side; the driver opens the link.
//!
//! Unplugging removes the link and closes the master, so the driver's
//! reads end and its reopen attempts find nothing. The link is removed
//! rather than left dangling because pty numbers are reused: a dangling
//! `/dev/pts/N` may soon belong to somebody else's terminal. Plugging back
//! makes a new pair and points the link at it atomically (a symlink under
//! a temporary name, then a rename over the link).
//!
//! When the driver closes the port, the emulator renews the pty (see
//! `renew`).
//!
//! The slave side that `TTYPort::pair` opens is closed at once: a second
//! open slave would keep the line up while the driver is away (the master
//! would never see the hang-up) and would share the driver's input.

use serialport::{SerialPort, StopBits, TTYPort};
use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How long one read or write on the master may wait; the emulator loop
/// runs at least this often.
pub const POLL: Duration = Duration::from_millis(5);

/// The line settings the driver asked for, as the master sees them. A
/// Linux pty keeps the baud rate and the stop bits but forces 8 data bits
/// without parity, so those two cannot be checked here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineSettings {
    pub baud: u32,
    pub stop_bits: u8,
}

/// One pty pair behind a stable link.
#[derive(Debug)]
pub struct PluggablePort {
    link: PathBuf,
    master: Option<TTYPort>,
    slave_name: Option<String>,
    /// How many times it has been plugged in (the first time included).
    plugs: u32,
}

impl PluggablePort {
    /// Makes `<dir>/<name>` and plugs it in.
    pub fn new(dir: &Path, name: &str) -> io::Result<Self> {
        let mut port = Self {
            link: dir.join(name),
            master: None,
            slave_name: None,
            plugs: 0,
        };
        port.plug()?;
        Ok(port)
    }

    /// The stable path a config names.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// The pty the link points at now (`/dev/pts/N`), when plugged.
    pub fn slave_name(&self) -> Option<&str> {
        self.slave_name.as_deref()
    }

    pub fn is_plugged(&self) -> bool {
        self.master.is_some()
    }

    pub fn plugs(&self) -> u32 {
        self.plugs
    }

    /// A new pty behind the link (a no-op when already plugged).
    pub fn plug(&mut self) -> io::Result<()> {
        if self.master.is_some() {
            return Ok(());
        }
        let (mut master, slave) = TTYPort::pair().map_err(io::Error::from)?;
        let name = slave
            .name()
            .ok_or_else(|| io::Error::other("the pty's slave side has no name"))?;
        drop(slave);
        master.set_timeout(POLL).map_err(io::Error::from)?;
        set_nonblocking(&master)?;
        let tmp = self.link.with_file_name(format!(
            ".{}.plugging",
            self.link
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("port")
        ));
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&name, &tmp)?;
        std::fs::rename(&tmp, &self.link)?;
        self.master = Some(master);
        self.slave_name = Some(name);
        self.plugs += 1;
        Ok(())
    }

    /// A fresh pty behind the link, swapped in atomically, the old one
    /// closed. A real port forgets its driver's `TIOCEXCL` when the driver
    /// closes it; a pty whose master stays open does not, and refuses an
    /// unprivileged driver's reopen (EBUSY). A new pty after each close
    /// keeps the reopen working as it would on a real port.
    pub fn renew(&mut self) -> io::Result<()> {
        let old = self.master.take();
        self.slave_name = None;
        let result = self.plug();
        drop(old);
        result
    }

    /// Removes the link, then closes the pty: the driver's side hangs up.
    pub fn unplug(&mut self) {
        let _ = std::fs::remove_file(&self.link);
        self.master = None;
        self.slave_name = None;
    }

    /// The master side, when plugged.
    pub fn master(&mut self) -> Option<&mut TTYPort> {
        self.master.as_mut()
    }

    /// What the driver set on its side of the line (None when unplugged or
    /// when the pty will not say).
    pub fn line_settings(&self) -> Option<LineSettings> {
        let m = self.master.as_ref()?;
        let baud = m.baud_rate().ok()?;
        let stop_bits = match m.stop_bits().ok()? {
            StopBits::One => 1,
            StopBits::Two => 2,
        };
        Some(LineSettings { baud, stop_bits })
    }
}

impl Drop for PluggablePort {
    fn drop(&mut self) {
        self.unplug();
    }
}

/// What one attempt to read the master gave.
#[derive(Debug)]
pub enum ReadOutcome {
    Data(usize),
    /// Nothing within `POLL`.
    Nothing,
    /// No one has the slave side open (the driver is away): reads and
    /// writes fail until it opens the port again.
    NoPeer,
    Unplugged,
}

/// Puts the master side in non-blocking mode. The port's timeout only
/// bounds the wait for the fd to become writable; the `write` after it
/// blocks until all of its bytes fit, and once the driver has closed its
/// side nothing drains the pty, so an emulator writing a flood would wait
/// forever (seen: a test's emulator thread stuck in `write`, the test
/// stuck in the join). Non-blocking, a full pty says `WouldBlock` and the
/// loop tries again on its next turn.
fn set_nonblocking(master: &TTYPort) -> io::Result<()> {
    use nix::fcntl::{fcntl, FcntlArg, OFlag};
    use std::os::fd::AsRawFd;
    let fd = master.as_raw_fd();
    let flags = OFlag::from_bits_truncate(fcntl(fd, FcntlArg::F_GETFL)?);
    fcntl(fd, FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK))?;
    Ok(())
}

/// Reads what the driver sent, waiting at most `POLL`.
pub fn read_some(port: &mut PluggablePort, buf: &mut [u8]) -> ReadOutcome {
    let Some(master) = port.master() else {
        return ReadOutcome::Unplugged;
    };
    match io::Read::read(master, buf) {
        Ok(0) => ReadOutcome::NoPeer,
        Ok(n) => ReadOutcome::Data(n),
        Err(e) if e.kind() == io::ErrorKind::TimedOut => ReadOutcome::Nothing,
        Err(e) if e.kind() == io::ErrorKind::WouldBlock => ReadOutcome::Nothing,
        Err(e) if e.kind() == io::ErrorKind::Interrupted => ReadOutcome::Nothing,
        // BrokenPipe (POLLHUP) or EIO: the slave side is closed.
        Err(_) => ReadOutcome::NoPeer,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::test_support::scratch;
    use std::io::{Read, Write};

    fn open(link: &Path, baud: u32) -> serialport::Result<TTYPort> {
        serialport::new(link.to_string_lossy(), baud)
            .stop_bits(StopBits::Two)
            .timeout(Duration::from_millis(500))
            .open_native()
    }

    #[test]
    fn the_link_reaches_the_pty_both_ways_and_shows_the_line_settings() {
        let dir = scratch("link");
        let mut port = PluggablePort::new(&dir, "gps").expect("pty");
        let target = std::fs::read_link(port.link()).expect("a symlink");
        assert_eq!(target.to_str(), port.slave_name());
        let mut driver = open(port.link(), 4800).expect("driver opens the link");
        driver.write_all(b"C\r\n").expect("write");
        let mut buf = [0u8; 16];
        let mut got = Vec::new();
        while got.len() < 3 {
            match read_some(&mut port, &mut buf) {
                ReadOutcome::Data(n) => got.extend_from_slice(&buf[..n]),
                ReadOutcome::Nothing => {}
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(got, b"C\r\n");
        port.master()
            .expect("plugged")
            .write_all(b"$CMP")
            .expect("write");
        let mut back = [0u8; 4];
        driver.read_exact(&mut back).expect("read");
        assert_eq!(&back, b"$CMP");
        assert_eq!(
            port.line_settings(),
            Some(LineSettings {
                baud: 4800,
                stop_bits: 2
            })
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn unplugged_the_driver_hangs_up_and_cannot_reopen_until_plugged_back() {
        let dir = scratch("unplug");
        let mut port = PluggablePort::new(&dir, "compass").expect("pty");
        let mut driver = open(port.link(), 9600).expect("open");
        let mut buf = [0u8; 8];
        // With the driver present and silent, a read just times out.
        assert!(matches!(
            read_some(&mut port, &mut buf),
            ReadOutcome::Nothing
        ));
        let first = port.slave_name().expect("plugged").to_string();
        port.unplug();
        assert!(!port.is_plugged());
        assert!(driver.read(&mut buf).is_err() || driver.read(&mut buf).ok() == Some(0));
        assert!(open(port.link(), 9600).is_err(), "the link is gone");
        assert!(std::fs::symlink_metadata(port.link()).is_err());
        port.plug().expect("plug back");
        assert_eq!(port.plugs(), 2);
        let mut again = open(port.link(), 9600).expect("reopens through the same link");
        again.write_all(b"3").expect("write");
        let mut got = 0;
        for _ in 0..100 {
            if let ReadOutcome::Data(n) = read_some(&mut port, &mut buf) {
                got = n;
                break;
            }
        }
        assert_eq!((got, buf[0]), (1, b'3'));
        // The driver went away: the master sees no peer.
        drop(again);
        assert!(matches!(
            read_some(&mut port, &mut buf),
            ReadOutcome::NoPeer
        ));
        // Renewed, the link leads to a new pty that opens even after the
        // driver's exclusive open of the old one.
        let before = port.slave_name().expect("plugged").to_string();
        port.renew().expect("renew");
        assert_ne!(port.slave_name(), Some(before.as_str()));
        assert_eq!(
            std::fs::read_link(port.link()).expect("link").to_str(),
            port.slave_name()
        );
        open(port.link(), 9600).expect("opens the renewed pty");
        eprintln!("first pty {first}, now {:?}", port.slave_name());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
