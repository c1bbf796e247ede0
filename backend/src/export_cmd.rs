//! `comeback export RUN --format gpx|kml|csv [--out FILE]`: the exports of
//! `GET /api/runs/{id}/track.gpx` etc. made from a run's record on the
//! command line (to stdout unless --out).

use crate::replay_cmd::record_path;
use crate::Exit;
use clap::{Args, ValueEnum};
use rover::record::reader::RunRecord;
use rover::record::{export, topics};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    Gpx,
    Kml,
    Csv,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The run: its folder, its run.mcap, or its id under --runs-dir.
    pub run: String,
    #[arg(long, value_enum)]
    pub format: Format,
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Write here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: ExportArgs) -> Exit {
    let path = record_path(&args.run, &args.runs_dir);
    let keep: &[&str] = &[topics::TELEMETRY, topics::INPUT, topics::OUTPUT];
    let record = match RunRecord::open(&path, Some(keep)) {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    if let Some(stopped) = &record.stopped {
        eprintln!(
            "comeback: {}: the record stops early ({stopped}); exporting what it holds",
            path.display()
        );
    }
    let text = match args.format {
        Format::Gpx => export::gpx(&record),
        Format::Kml => export::kml(&record),
        Format::Csv => export::csv(&record),
    };
    match &args.out {
        Some(out) => match std::fs::write(out, text) {
            Ok(()) => Exit::Success,
            Err(e) => Exit::BadInput(format!("--out {}: {e}", out.display())),
        },
        None => {
            print!("{text}");
            Exit::Success
        }
    }
}
