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
    loop {
        line.clear();
        match reader.read_until(b'\n', &mut line) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) => return Exit::BadInput(format!("{name}: read error: {e}")),
        }
        if line.last() == Some(&b'\n') {
            line.pop();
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
    eprintln!("gps-decode: {name}: {}", summary(decoder.counts()));
    Exit::Success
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
