//! Framing of line-oriented device protocols: bytes in, whole lines out.
//! A line ends at `\r` or `\n` (so `\r\n`, `\r` and `\n` all work; empty
//! lines are skipped). A line longer than the protocol allows is refused
//! and the rest of it skipped up to the next line end; when the protocol
//! has a start byte (`$` in NMEA), bytes before it are discarded and a
//! start byte in the middle of a line cuts that line off and begins the
//! next. So any amount of garbage costs counters, never the next good line.

use super::link_stats::Refusal;

/// What the reader made of the bytes so far.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Framed {
    /// A complete line, without its line end.
    Line(Vec<u8>),
    /// A line that cannot be used, and how many bytes it had.
    Refused(Refusal, usize),
    /// Bytes skipped while looking for the start of a line.
    Discarded(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Between lines: waiting for a start byte (or any byte without one).
    Between,
    /// Collecting a line.
    InLine,
    /// Skipping the rest of an overlong line.
    Skipping,
}

#[derive(Debug, Clone)]
pub struct LineReader {
    buf: Vec<u8>,
    max_len: usize,
    start: Option<u8>,
    restart_on: Option<u8>,
    state: State,
    skipped: usize,
}

impl LineReader {
    /// Lines of at most `max_len` bytes (line end not counted), beginning
    /// anywhere.
    pub fn new(max_len: usize) -> Self {
        Self {
            buf: Vec::with_capacity(max_len + 1),
            max_len,
            start: None,
            restart_on: None,
            state: State::Between,
            skipped: 0,
        }
    }

    /// Lines must begin with `start`; bytes before it are discarded and a
    /// `start` inside a line cuts it (NMEA's `$`).
    pub fn with_start(max_len: usize, start: u8) -> Self {
        Self {
            start: Some(start),
            restart_on: Some(start),
            ..Self::new(max_len)
        }
    }

    /// Lines begin anywhere, but `byte` inside a line cuts it and begins a
    /// new one (the beacon's CSV lines never hold a `$`; NMEA lines start
    /// with one).
    pub fn restarting_on(max_len: usize, byte: u8) -> Self {
        Self {
            restart_on: Some(byte),
            ..Self::new(max_len)
        }
    }

    /// Forgets a partial line (after a port was reopened).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.state = State::Between;
        self.skipped = 0;
    }

    /// Feeds bytes; complete lines and refusals are appended to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Framed>) {
        let mut discarded = 0usize;
        for &b in bytes {
            let line_end = b == b'\r' || b == b'\n';
            match self.state {
                State::Between => {
                    if line_end {
                        continue;
                    }
                    match self.start {
                        Some(s) if b != s => discarded += 1,
                        _ => {
                            if discarded > 0 {
                                out.push(Framed::Discarded(discarded));
                                discarded = 0;
                            }
                            self.buf.clear();
                            self.buf.push(b);
                            self.state = State::InLine;
                        }
                    }
                }
                State::InLine => {
                    if line_end {
                        out.push(Framed::Line(std::mem::take(&mut self.buf)));
                        self.state = State::Between;
                    } else if Some(b) == self.restart_on {
                        out.push(Framed::Refused(Refusal::Cut, self.buf.len()));
                        self.buf.clear();
                        self.buf.push(b);
                    } else if self.buf.len() >= self.max_len {
                        self.skipped = self.buf.len() + 1;
                        self.buf.clear();
                        self.state = State::Skipping;
                    } else {
                        self.buf.push(b);
                    }
                }
                State::Skipping => {
                    let restart = Some(b) == self.restart_on;
                    if line_end || restart {
                        out.push(Framed::Refused(Refusal::TooLong, self.skipped));
                        self.skipped = 0;
                        self.state = State::Between;
                        if restart {
                            self.buf.clear();
                            self.buf.push(b);
                            self.state = State::InLine;
                        }
                    } else {
                        self.skipped += 1;
                    }
                }
            }
        }
        if discarded > 0 {
            out.push(Framed::Discarded(discarded));
        }
    }
}

/// The line as text when every byte is printable ASCII; otherwise the
/// position of the first byte that is not (line noise, or the high bit a
/// 7E1 line shows when read as 8N1).
pub fn ascii_text(line: &[u8]) -> Result<&str, usize> {
    match line.iter().position(|b| !(0x20..=0x7e).contains(b)) {
        Some(i) => Err(i),
        None => std::str::from_utf8(line).map_err(|e| e.valid_up_to()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(reader: &mut LineReader, bytes: &[u8]) -> Vec<Framed> {
        let mut out = Vec::new();
        reader.push(bytes, &mut out);
        out
    }

    #[test]
    fn any_line_end_works_and_empty_lines_are_skipped() {
        let mut r = LineReader::new(10);
        let out = lines(&mut r, b"ab\r\ncd\n\n\ref\r");
        assert_eq!(
            out,
            vec![
                Framed::Line(b"ab".to_vec()),
                Framed::Line(b"cd".to_vec()),
                Framed::Line(b"ef".to_vec())
            ]
        );
    }

    #[test]
    fn lines_split_across_pushes_come_out_whole() {
        let mut r = LineReader::with_start(80, b'$');
        assert!(lines(&mut r, b"$GPG").is_empty());
        assert_eq!(
            lines(&mut r, b"GA,1*00\r\n"),
            vec![Framed::Line(b"$GPGGA,1*00".to_vec())]
        );
    }

    #[test]
    fn garbage_before_the_start_byte_is_discarded() {
        let mut r = LineReader::with_start(80, b'$');
        let out = lines(&mut r, b"\xff\x00junk$A*00\r\n");
        assert_eq!(
            out,
            vec![Framed::Discarded(6), Framed::Line(b"$A*00".to_vec())]
        );
    }

    #[test]
    fn a_start_byte_inside_a_line_cuts_it() {
        let mut r = LineReader::with_start(80, b'$');
        let out = lines(&mut r, b"$GPGGA,12$GPRMC,1*00\r\n");
        assert_eq!(
            out,
            vec![
                Framed::Refused(Refusal::Cut, 9),
                Framed::Line(b"$GPRMC,1*00".to_vec())
            ]
        );
    }

    #[test]
    fn overlong_lines_are_refused_and_the_next_one_accepted() {
        let mut r = LineReader::new(5);
        let out = lines(&mut r, b"12345\r123456789\rok\r");
        assert_eq!(
            out,
            vec![
                Framed::Line(b"12345".to_vec()),
                Framed::Refused(Refusal::TooLong, 9),
                Framed::Line(b"ok".to_vec())
            ]
        );
        // A flood without any line end stays bounded and ends at the next start.
        let mut r = LineReader::with_start(80, b'$');
        let mut flood = vec![b'$'];
        flood.extend(vec![b'A'; 100_000]);
        flood.extend_from_slice(b"$B*00\n");
        let out = lines(&mut r, &flood);
        assert_eq!(
            out,
            vec![
                Framed::Refused(Refusal::TooLong, 100_001),
                Framed::Line(b"$B*00".to_vec())
            ]
        );
        assert!(r.buf.capacity() < 1000);
    }

    #[test]
    fn only_printable_ascii_is_text() {
        assert_eq!(ascii_text(b"$GPGGA,1"), Ok("$GPGGA,1"));
        assert_eq!(ascii_text(b"$GP\xc7GA"), Err(3));
        assert_eq!(ascii_text(b"a\tb"), Err(1));
    }
}
