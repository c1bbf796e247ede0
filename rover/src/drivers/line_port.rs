//! A line-oriented device link: the transport (while attached), its framing
//! and the link's counters, shared by every driver whose device talks in
//! lines (the GPS, the beacon, the compass and arm boards). Bytes skipped
//! while resynchronising and lines that cannot be used (too long, cut,
//! not printable ASCII) are counted here, once; the driver gets whole
//! lines as text and decides what they mean.

use super::line_reader::{ascii_text, Framed, LineReader};
use super::link_stats::{LinkStats, Refusal};
use super::serial::{io_error, read_some};
use crate::devices::{DeviceError, DeviceErrorKind};
use std::io::{Read, Write};
use std::sync::Arc;

/// One framed line: its text, or why it was refused (already counted).
pub type Line = Result<String, (Refusal, String)>;

#[derive(Debug)]
pub struct LinePort<T> {
    device: &'static str,
    /// What a line is called in refusal messages ("line", "reply", ...).
    unit: &'static str,
    io: Option<T>,
    reader: LineReader,
    stats: Arc<LinkStats>,
    framed: Vec<Framed>,
    buf: Vec<u8>,
}

impl<T: Read + Write> LinePort<T> {
    pub fn new(
        device: &'static str,
        unit: &'static str,
        transport: T,
        reader: LineReader,
        stats: Arc<LinkStats>,
    ) -> Self {
        Self {
            device,
            unit,
            io: Some(transport),
            reader,
            stats,
            framed: Vec::new(),
            buf: vec![0; 512],
        }
    }

    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Takes a reopened transport; a partial line from the old one is forgotten.
    pub fn attach(&mut self, transport: T) {
        self.io = Some(transport);
        self.reader.reset();
    }

    /// Lets the transport go after a failure.
    pub fn detach(&mut self) {
        self.io = None;
    }

    /// Forgets a partial line (before a request whose answer must be fresh).
    pub fn forget_partial(&mut self) {
        self.reader.reset();
    }

    fn io(&mut self) -> Result<&mut T, DeviceError> {
        self.io
            .as_mut()
            .ok_or_else(|| DeviceError::new(self.device, DeviceErrorKind::Io, "port closed"))
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), DeviceError> {
        let device = self.device;
        self.io()?
            .write_all(bytes)
            .map_err(|e| io_error(device, "write", &e))
    }

    /// One read (it waits at most the port's read timeout) and the lines
    /// it completed. Bytes that arrived before a port error are still framed.
    pub fn read_lines(&mut self) -> Result<Vec<Line>, DeviceError> {
        let device = self.device;
        let mut buf = std::mem::take(&mut self.buf);
        let n = read_some(self.io()?, &mut buf).map_err(|e| io_error(device, "read", &e));
        let lines = match n {
            Ok(n) => self.push(&buf[..n]),
            Err(_) => Vec::new(),
        };
        self.buf = buf;
        n.map(|_| lines)
    }

    /// Frames `bytes` as if they had been read.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Line> {
        let mut framed = std::mem::take(&mut self.framed);
        framed.clear();
        self.reader.push(bytes, &mut framed);
        let mut lines = Vec::with_capacity(framed.len());
        for f in framed.drain(..) {
            let line = match f {
                Framed::Discarded(n) => {
                    self.stats.discard(n);
                    continue;
                }
                Framed::Refused(reason, n) => {
                    self.stats.discard(n);
                    Err((reason, format!("{n}-byte {}", self.unit)))
                }
                Framed::Line(line) => match ascii_text(&line) {
                    Ok(text) => Ok(text.to_string()),
                    Err(i) => Err((
                        Refusal::NotAscii,
                        format!("byte 0x{:02X} at column {}", line[i], i + 1),
                    )),
                },
            };
            if let Err((reason, detail)) = &line {
                self.stats.refuse(*reason, detail);
            }
            lines.push(line);
        }
        self.framed = framed;
        lines
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn lines_come_out_as_text_and_bad_ones_are_counted_once() {
        let stats = Arc::new(LinkStats::new());
        let mut port = LinePort::new(
            "test",
            "line",
            Cursor::new(Vec::new()),
            LineReader::with_start(10, b'$'),
            stats.clone(),
        );
        let lines = port.push(b"junk$OK\r\n$\xC1BAD\r\n$TOOLONGTOOLONG\r\n$AB$CD\r\n");
        assert_eq!(
            lines,
            vec![
                Ok("$OK".to_string()),
                Err((Refusal::NotAscii, "byte 0xC1 at column 2".to_string())),
                Err((Refusal::TooLong, "15-byte line".to_string())),
                Err((Refusal::Cut, "3-byte line".to_string())),
                Ok("$CD".to_string()),
            ]
        );
        let snap = stats.snapshot();
        assert_eq!(snap.refused, 3);
        assert!(snap.bytes_discarded >= 4 + 15 + 3, "{snap:?}");
    }
}
