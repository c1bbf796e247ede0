//! `comeback map build` (zones GeoJSON + bounds + cell size -> a map file,
//! through the same rasteriser and checks as the Map Tool) and
//! `comeback map check` (validates a map file and prints its summary).

use crate::Exit;
use clap::{Args, Subcommand};
use rover::planner::{check_zones, interchange, Bounds, Map};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct MapArgs {
    #[command(subcommand)]
    pub command: MapCommand,
}

#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Build a map file from zones (the Map Tool's rasteriser and checks);
    /// prints its summary as one JSON line.
    Build {
        /// GeoJSON (or a QGroundControl .plan) with the no-go zones.
        #[arg(long, value_name = "FILE")]
        zones: PathBuf,
        /// The mission area, S,W,N,E in degrees [default: the file's bounds,
        /// if it has them].
        #[arg(long, allow_hyphen_values = true, value_name = "S,W,N,E")]
        bounds: Option<String>,
        /// Cell size, metres.
        #[arg(long, default_value_t = 70.0, value_name = "M")]
        cell: f64,
        /// The map file to write (JSON), written atomically; refused if it
        /// exists, unless --overwrite.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Replace an existing --out file.
        #[arg(long)]
        overwrite: bool,
    },
    /// Validate a map file and print its summary as one JSON line.
    Check {
        /// The map file (JSON, format v1) to validate.
        #[arg(value_name = "FILE")]
        file: PathBuf,
    },
}

fn parse_bounds(text: &str) -> Result<Bounds, String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--bounds {text:?}: expected S,W,N,E in degrees"))?;
    match v.as_slice() {
        [south, west, north, east] => Ok(Bounds {
            south: *south,
            west: *west,
            north: *north,
            east: *east,
        }),
        _ => Err(format!("--bounds {text:?}: expected four numbers S,W,N,E")),
    }
}

pub fn run(args: MapArgs) -> Exit {
    match args.command {
        MapCommand::Build {
            zones,
            bounds,
            cell,
            out,
            overwrite,
        } => build(zones, bounds, cell, out, overwrite),
        MapCommand::Check { file } => check(file),
    }
}

fn build(zones: PathBuf, bounds: Option<String>, cell: f64, out: PathBuf, overwrite: bool) -> Exit {
    let text = match std::fs::read_to_string(&zones) {
        Ok(t) => t,
        Err(e) => return Exit::BadInput(format!("{}: {e}", zones.display())),
    };
    let plan = zones.extension().is_some_and(|e| e == "plan");
    let imported = match if plan {
        interchange::import_plan(&text)
    } else {
        interchange::import_geojson(&text)
    } {
        Ok(i) => i,
        Err(e) => return Exit::BadInput(format!("{}: {e}", zones.display())),
    };
    let bounds = match bounds.map(|b| parse_bounds(&b)).transpose() {
        Ok(Some(b)) => b,
        Ok(None) => match imported.bounds {
            Some(b) => b,
            None => {
                return Exit::BadInput(format!(
                    "{}: no bounds in the file; give --bounds S,W,N,E",
                    zones.display()
                ))
            }
        },
        Err(e) => return Exit::BadInput(e),
    };
    let (problems, warnings) = check_zones(&imported.zones, &bounds);
    if !problems.is_empty() {
        let all: Vec<String> = problems
            .iter()
            .map(|p| format!("zone {} {:?}: {}", p.index, p.name, p.message))
            .collect();
        return Exit::BadInput(format!("{}: {}", zones.display(), all.join("; ")));
    }
    for w in imported.warnings.iter().chain(&warnings) {
        eprintln!("comeback: warning: {w}");
    }
    let name = out
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("map")
        .to_string();
    let map = match Map::build(&name, imported.zones, bounds, cell) {
        Ok(m) => m,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    if out.exists() && !overwrite {
        return Exit::BadInput(format!(
            "{}: exists; add --overwrite to replace it",
            out.display()
        ));
    }
    if let Err(e) = rover::atomic_write::write_atomic(&out, map.to_json().as_bytes()) {
        return Exit::BadInput(format!("{}: {e}", out.display()));
    }
    println!("{}", summary(&map, &out));
    Exit::Success
}

fn summary(map: &Map, path: &std::path::Path) -> serde_json::Value {
    json!({
        "file": path.display().to_string(),
        "name": map.name,
        "version": map.version,
        "utm_zone": format!("{}{}", map.zone.number, map.zone.letter),
        "cell_m": map.cell_m,
        "width": map.grid.width(),
        "height": map.grid.height(),
        "blocked_cells": map.grid.blocked_count(),
        "zones": map.zones.iter().map(|z| json!({"name": z.name, "kind": z.kind(), "margin_m": z.margin_m})).collect::<Vec<_>>(),
    })
}

fn check(file: PathBuf) -> Exit {
    match Map::load(&file) {
        Ok(map) => {
            let (problems, warnings) = check_zones(&map.zones, &map.bounds);
            for w in &warnings {
                eprintln!("comeback: warning: {w}");
            }
            if !problems.is_empty() {
                let all: Vec<String> = problems
                    .iter()
                    .map(|p| format!("zone {} {:?}: {}", p.index, p.name, p.message))
                    .collect();
                return Exit::BadInput(format!("{}: {}", file.display(), all.join("; ")));
            }
            println!("{}", summary(&map, &file));
            Exit::Success
        }
        Err(e) => Exit::BadInput(e.to_string()),
    }
}
