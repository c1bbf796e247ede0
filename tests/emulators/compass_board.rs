//! The CMPS03 compass on its BS2pe bridge board (docs/devices.md): the PC
//! asks `C\r\n`, the board answers `$CMP,bbbb*hh\r\n` with the bearing in
//! tenths of a degree, or `$ERR,I2C*hh\r\n` when the compass does not
//! answer on its bus. Other requests get no answer (the firmware only
//! knows `C`), and a line longer than the board's buffer is thrown away.

use super::nmea::checksum;
use super::runner::SerialDevice;
use std::time::Instant;

/// The BS2pe's serial input buffer.
const MAX_LINE: usize = 16;

#[derive(Debug, Default)]
pub struct CompassBoard {
    /// The bearing the compass reads, degrees clockwise from magnetic
    /// north; None: the compass is off its I2C bus.
    pub bearing_deg: Option<f64>,
    /// While true the board answers nothing (a hung firmware).
    pub silent: bool,
    line: Vec<u8>,
    overflow: bool,
    /// Requests answered.
    pub answered: u64,
    /// Lines that were not a request.
    pub ignored: u64,
}

impl CompassBoard {
    pub fn new(bearing_deg: Option<f64>) -> Self {
        Self {
            bearing_deg,
            ..Self::default()
        }
    }

    fn answer(&self) -> String {
        let body = match self.bearing_deg {
            Some(b) => {
                let tenths = (b.rem_euclid(360.0) * 10.0).round() as u32 % 3600;
                format!("CMP,{tenths:04}")
            }
            None => "ERR,I2C".to_string(),
        };
        format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
    }
}

impl SerialDevice for CompassBoard {
    fn receive(&mut self, bytes: &[u8], _now: Instant, out: &mut Vec<u8>) {
        for &b in bytes {
            if b != b'\n' {
                if self.line.len() < MAX_LINE {
                    self.line.push(b);
                } else {
                    self.overflow = true;
                }
                continue;
            }
            let line = std::mem::take(&mut self.line);
            let request = line.strip_suffix(b"\r").unwrap_or(&line);
            if request == b"C" && !std::mem::take(&mut self.overflow) {
                if !self.silent {
                    out.extend_from_slice(self.answer().as_bytes());
                    self.answered += 1;
                }
            } else {
                self.overflow = false;
                self.ignored += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::runner::Emulator;
    use crate::emulators::test_support::{scratch, Client};
    use std::time::Duration;

    #[test]
    fn answers_the_bearing_in_tenths_with_a_checksum() {
        let dir = scratch("compass");
        let emu = Emulator::spawn(&dir, "compass", CompassBoard::new(Some(123.45))).expect("emu");
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"C\r\n");
        assert_eq!(c.read_line(), "$CMP,1235*77");
        emu.device().bearing_deg = Some(359.97);
        c.send(b"C\r\n");
        assert!(
            c.read_line().starts_with("$CMP,0000*"),
            "359.97 rounds to 0"
        );
        emu.device().bearing_deg = Some(-90.0);
        c.send(b"C\r\n");
        assert!(c.read_line().starts_with("$CMP,2700*"));
        emu.device().bearing_deg = None;
        c.send(b"C\r\n");
        assert_eq!(c.read_line(), "$ERR,I2C*51");
        assert_eq!(emu.device().answered, 4);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn other_requests_and_overlong_lines_get_no_answer() {
        let dir = scratch("compass-bad");
        let emu = Emulator::spawn(&dir, "compass", CompassBoard::new(Some(10.0))).expect("emu");
        let mut c = Client::open(emu.link(), 9600);
        c.send(b"X\r\n");
        c.send(b"CC\r\n");
        c.send(&[b'C'; 40]);
        c.send(b"\r\n");
        assert_eq!(c.read_for(Duration::from_millis(200)), b"");
        // A bare `C\n` is still a request; the board goes on answering.
        c.send(b"C\n");
        assert!(c.read_line().starts_with("$CMP,0100*"));
        assert_eq!(emu.device().ignored, 3);
        emu.device().silent = true;
        c.send(b"C\r\n");
        assert_eq!(c.read_for(Duration::from_millis(200)), b"");
        let _ = std::fs::remove_dir_all(dir);
    }
}
