//! `comeback gps-decode [FILE]`: decodes a recorded NMEA capture (stdin
//! without FILE) with the GPS driver's own checks. One JSON line per fix
//! on stdout (`time`, `lat`, `lon`, `alt_m`, `quality`, `sats`, `hdop`,
//! `source`, `line`); what was refused, by reason, on stderr.

use crate::Exit;
use clap::Args;
use rover::drivers::nmea_decode::{CaptureDecoder, DecodeCounts};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct GpsDecodeArgs {
    /// The capture (raw NMEA, `#` comment lines allowed) [default: stdin].
    #[arg(value_name = "FILE")]
    pub file: Option<PathBuf>,
}

pub fn run(args: GpsDecodeArgs) -> Exit {
    let (input, name): (Box<dyn Read>, String) = match &args.file {
        Some(path) => match std::fs::File::open(path) {
            Ok(f) => (Box::new(f), path.display().to_string()),
            Err(e) => return Exit::BadInput(format!("{}: cannot read: {e}", path.display())),
        },
        None => (Box::new(std::io::stdin()), "stdin".to_string()),
    };
    let mut reader = BufReader::new(input);
    let mut decoder = CaptureDecoder::new();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut line = Vec::new();
    let mut too_long: u64 = 0;
    loop {
        let fits = match read_bounded_line(&mut reader, &mut line, MAX_LINE) {
            Ok(None) => break,
            Ok(Some(fits)) => fits,
            Err(e) => return Exit::BadInput(format!("{name}: read error: {e}")),
        };
        if line.last() == Some(&b'\r') {
            line.pop();
        }
        // A comment may be long; a sentence longer than NMEA allows is
        // refused and counted, and never held in memory whole.
        if (!fits || line.len() > MAX_LINE) && line.first() != Some(&b'#') {
            too_long += 1;
            continue;
        }
        for fix in decoder.feed_line(&line) {
            let text = match serde_json::to_string(&fix) {
                Ok(t) => t,
                Err(e) => return Exit::BadInput(format!("{name}: {e}")),
            };
            if writeln!(out, "{text}").is_err() {
                // The reader went away (`| head`): nothing left to do.
                return Exit::Success;
            }
        }
    }
    let _ = out.flush();
    eprintln!(
        "gps-decode: {name}: {}; {too_long} lines over {MAX_LINE} characters refused",
        summary(decoder.counts())
    );
    Exit::Success
}

/// NMEA 0183 sentences are at most 82 characters, `$` to `\r\n`.
const MAX_LINE: usize = 82;

/// Reads one line into `line` (without its `\n`), keeping at most `max`
/// bytes of it and skipping the rest: memory stays flat on input without
/// newlines (`/dev/zero`). `Some(true)` when the whole line fitted,
/// `Some(false)` when it was cut, `None` at the end of the input.
fn read_bounded_line(
    reader: &mut impl BufRead,
    line: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<Option<bool>> {
    line.clear();
    let (mut fits, mut read_any) = (true, false);
    loop {
        let buf = match reader.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if buf.is_empty() {
            return Ok(read_any.then_some(fits));
        }
        read_any = true;
        let (chunk, done) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (&buf[..i], Some(i + 1)),
            None => (buf, None),
        };
        // `max + 1`: room for the `\r` of a line of exactly `max`.
        let room = (max + 1).saturating_sub(line.len());
        if chunk.len() > room {
            fits = false;
        }
        line.extend_from_slice(&chunk[..chunk.len().min(room)]);
        let used = done.unwrap_or(buf.len());
        reader.consume(used);
        if done.is_some() {
            return Ok(Some(fits));
        }
    }
}

/// One line for humans: how much was read, decoded and refused.
fn summary(c: &DecodeCounts) -> String {
    let refused = if c.refused.is_empty() {
        "refused 0".to_string()
    } else {
        let by_reason: Vec<String> = c.refused.iter().map(|(r, n)| format!("{r} {n}")).collect();
        format!("refused {} ({})", c.refused_total(), by_reason.join(", "))
    };
    format!(
        "{} lines, {} sentences, {} fixes, {} without a fix; {refused}; {} bytes discarded",
        c.lines, c.sentences, c.fixes, c.no_fix, c.bytes_discarded
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_lines_are_cut_and_flagged_and_short_ones_pass() {
        let long = "$".to_string() + &"A".repeat(5000);
        let text = format!("$GPGGA,1*00\r\n{long}\n#{}\nlast", "c".repeat(200));
        let mut r = std::io::BufReader::with_capacity(16, text.as_bytes());
        let mut line = Vec::new();
        let mut got = Vec::new();
        while let Some(fits) = read_bounded_line(&mut r, &mut line, MAX_LINE).expect("read") {
            assert!(
                line.len() <= MAX_LINE + 1,
                "never holds more than a sentence"
            );
            got.push((fits, line.first().copied()));
        }
        assert_eq!(
            got,
            vec![
                (true, Some(b'$')),
                (false, Some(b'$')),
                (false, Some(b'#')),
                (true, Some(b'l'))
            ]
        );
    }
}
