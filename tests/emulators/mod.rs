//! Device emulators for hardware-in-the-loop tests, written from the byte
//! exchanges in docs/devices.md (not from our drivers): a RoboteQ AX2550,
//! a Garmin NMEA GPS, the CMPS03 compass board, the arm board, the
//! MaxStream beacon, and a camera serving raw frames on a Unix socket.
//!
//! Each serial emulator runs on its own thread behind a pseudo-terminal
//! named by a stable symlink (`pty`), so the real serial code runs against
//! it, and it can be unplugged and plugged back. `world_loop` closes the
//! loop through a simulated world: the motor commands the AX2550 receives
//! move the simulated rover, and the other devices report that world.

pub mod arm_board;
pub mod ax2550;
pub mod beacon;
pub mod camera_stream;
pub mod compass_board;
pub mod gps;
pub mod nmea;
pub mod pty;
pub mod rover_config;
pub mod runner;
pub mod world_loop;

pub use runner::{Emulator, LinkStats, SerialDevice};

/// Helpers for the emulators' own tests: a scratch directory and the
/// driver's side of a line, opened through the link like a driver would.
#[cfg(test)]
pub(crate) mod test_support {
    use serialport::TTYPort;
    use std::io::{Read, Write};
    use std::path::{Path, PathBuf};
    use std::time::{Duration, Instant};

    pub fn scratch(label: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("comeback-emu-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    /// The PC's end of a serial line.
    pub struct Client {
        pub port: TTYPort,
        /// Bytes read past the end of the last `read_until`.
        pending: Vec<u8>,
    }

    /// Long enough for a loaded machine; a test that needs it has failed.
    const PATIENCE: Duration = Duration::from_secs(10);

    impl Client {
        pub fn open(link: &Path, baud: u32) -> Self {
            let port = serialport::new(link.to_string_lossy(), baud)
                .timeout(Duration::from_millis(20))
                .open_native()
                .unwrap_or_else(|e| panic!("open {}: {e}", link.display()));
            // The emulator notices the new peer at its next poll.
            std::thread::sleep(Duration::from_millis(30));
            Self {
                port,
                pending: Vec::new(),
            }
        }

        pub fn send(&mut self, bytes: &[u8]) {
            self.port.write_all(bytes).expect("write to the emulator");
        }

        fn fill(&mut self) -> bool {
            let mut buf = [0u8; 4096];
            match self.port.read(&mut buf) {
                Ok(n) if n > 0 => {
                    self.pending.extend_from_slice(&buf[..n]);
                    true
                }
                _ => false,
            }
        }

        /// Everything up to and including the first `end`; panics after
        /// `PATIENCE` without it.
        pub fn read_until(&mut self, end: &[u8]) -> Vec<u8> {
            let deadline = Instant::now() + PATIENCE;
            loop {
                if let Some(i) = self.pending.windows(end.len()).position(|w| w == end) {
                    let rest = self.pending.split_off(i + end.len());
                    return std::mem::replace(&mut self.pending, rest);
                }
                assert!(
                    Instant::now() < deadline,
                    "timed out waiting for {:?} ({PATIENCE:?}); got {:?}",
                    String::from_utf8_lossy(end),
                    String::from_utf8_lossy(&self.pending)
                );
                self.fill();
            }
        }

        /// One `\r\n`-ended line, without its end.
        pub fn read_line(&mut self) -> String {
            let line = self.read_until(b"\r\n");
            String::from_utf8_lossy(&line[..line.len() - 2]).into_owned()
        }

        /// Everything that arrives within `d`.
        pub fn read_for(&mut self, d: Duration) -> Vec<u8> {
            let deadline = Instant::now() + d;
            while Instant::now() < deadline {
                self.fill();
            }
            std::mem::take(&mut self.pending)
        }
    }
}
