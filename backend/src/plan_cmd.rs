//! `comeback plan`: A* on a map file (lat/lon in, smoothed waypoints out) or
//! on a Moving AI benchmark grid (cell coordinates, unsmoothed grid cost).

use crate::Exit;
use clap::Args;
use rover::geo::LatLon;
use rover::planner::{self, movingai, Cell, Map, PlanError, RouteError};
use serde_json::json;
use std::path::PathBuf;

/// Search budget for command-line planning, in the search's work units
/// (jump points expanded plus 64-cell words scanned, `planner::jps`).
const CLI_BUDGET_NODES: usize = 50_000_000;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["map", "grid"])))]
pub struct PlanArgs {
    /// A map file (JSON, format v1, maps/README.md); --from/--to are
    /// LAT,LON in degrees. Prints smoothed waypoints and costs in metres.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// A Moving AI .map grid; --from/--to are X,Y cells (column, row from
    /// the top). Prints the grid path and its cost in cells.
    #[arg(long, value_name = "FILE")]
    pub grid: Option<PathBuf>,
    /// Where the path starts: LAT,LON (degrees) with --map, X,Y (cells) with --grid.
    #[arg(long, allow_hyphen_values = true, value_name = "POINT")]
    pub from: String,
    /// Where the path ends: LAT,LON (degrees) with --map, X,Y (cells) with --grid.
    #[arg(long, allow_hyphen_values = true, value_name = "POINT")]
    pub to: String,
    /// Print one JSON line (the only output form; kept for scripts' clarity).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: PlanArgs) -> Exit {
    match (&args.map, &args.grid) {
        (Some(map), _) => plan_on_map(&backend::shipped::resolve(map), &args.from, &args.to),
        (None, Some(grid)) => plan_on_grid(grid, &args.from, &args.to),
        (None, None) => Exit::BadInput("one of --map or --grid is required".into()),
    }
}

fn plan_on_map(path: &std::path::Path, from: &str, to: &str) -> Exit {
    let map = match Map::load(path) {
        Ok(m) => m,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let parse = |flag: &str, text: &str| {
        LatLon::parse(text)
            .and_then(|ll| map.zone.to_point(ll))
            .map_err(|e| format!("--{flag}: {e}"))
    };
    let (a, b) = match (parse("from", from), parse("to", to)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return Exit::BadInput(e),
    };
    match planner::plan(&map, a, b, CLI_BUDGET_NODES) {
        Ok(route) => {
            let waypoints: Vec<[f64; 2]> = route
                .waypoints
                .iter()
                .filter_map(|p| map.zone.to_lat_lon(*p).ok().map(|ll| [ll.lat, ll.lon]))
                .collect();
            let out = json!({
                "waypoints": waypoints,
                "cost_m": route.cost_m,
                "grid_cost_m": route.grid_cost_m,
                "expanded": route.expanded,
                "start_moved": route.start_moved.map(|c| [c.x, c.y]),
                "goal_moved": route.goal_moved.map(|c| [c.x, c.y]),
            });
            println!("{out}");
            Exit::Success
        }
        Err(e) => {
            let kind = match &e {
                RouteError::NoPath { .. } | RouteError::NoFreeCell => "no_path",
                RouteError::BudgetExhausted { .. } => "budget_exhausted",
                RouteError::StartOffMap(_) => "start_off_map",
                RouteError::GoalOffMap(_) => "goal_off_map",
            };
            println!("{}", json!({ "error": kind, "message": e.to_string() }));
            Exit::Failure
        }
    }
}

fn parse_cell(flag: &str, text: &str) -> Result<Cell, String> {
    let bad = || format!("--{flag} {text:?}: expected X,Y cell coordinates");
    let (x, y) = text.split_once(',').ok_or_else(bad)?;
    Ok(Cell::new(
        x.trim().parse().map_err(|_| bad())?,
        y.trim().parse().map_err(|_| bad())?,
    ))
}

fn plan_on_grid(path: &std::path::Path, from: &str, to: &str) -> Exit {
    let grid = match movingai::load_map(path) {
        Ok(g) => g,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let (a, b) = match (parse_cell("from", from), parse_cell("to", to)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return Exit::BadInput(e),
    };
    match planner::jps(&grid, a, b, CLI_BUDGET_NODES) {
        Ok(path) => {
            let cells: Vec<[u32; 2]> = path.cells.iter().map(|c| [c.x, c.y]).collect();
            println!(
                "{}",
                json!({ "cost": path.cost, "path": cells, "expanded": path.expanded })
            );
            Exit::Success
        }
        Err(e @ (PlanError::StartOffMap { .. } | PlanError::GoalOffMap { .. })) => {
            Exit::BadInput(e.to_string())
        }
        Err(e) => {
            let kind = match &e {
                PlanError::StartBlocked(_) => "start_blocked",
                PlanError::GoalBlocked(_) => "goal_blocked",
                PlanError::BudgetExhausted { .. } => "budget_exhausted",
                _ => "no_path",
            };
            println!(
                "{}",
                json!({ "error": kind, "message": e.to_string(), "cost": null, "path": [] })
            );
            Exit::Failure
        }
    }
}
