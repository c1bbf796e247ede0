//! Reader for the Moving AI Lab grid benchmark format (Sturtevant 2012):
//! `.map` octile grids and `.scen` scenario lists. It exists so the A* can be
//! checked against published optimal path lengths, not for mission maps.
//!
//! In these files `(x, y)` is (column, row) from the top-left corner; we keep
//! the row index as the grid's `y` unchanged (no flip), since only costs are
//! compared.

use super::grid::{Cell, Grid};
use std::path::Path;

/// A problem in a Moving AI file, naming the file and the 1-based line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct MovingAiError {
    pub file: String,
    /// 1-based line number; 0 when the problem is the file as a whole.
    pub line: usize,
    pub message: String,
}

/// One scenario: a start/goal pair and its published optimal cost.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingAiScenario {
    pub bucket: u32,
    pub map: String,
    pub map_width: u32,
    pub map_height: u32,
    pub start: Cell,
    pub goal: Cell,
    pub optimal_length: f64,
}

fn err(file: &str, line: usize, message: impl Into<String>) -> MovingAiError {
    MovingAiError {
        file: file.to_string(),
        line,
        message: message.into(),
    }
}

fn read(path: &Path) -> Result<(String, String), MovingAiError> {
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| err(&name, 0, format!("cannot read: {e}")))?;
    Ok((name, text))
}

/// Reads a `.map` file.
pub fn load_map(path: impl AsRef<Path>) -> Result<Grid, MovingAiError> {
    let (name, text) = read(path.as_ref())?;
    parse_map(&text, &name)
}

/// Parses `.map` text; `file` is only used in error messages.
pub fn parse_map(text: &str, file: &str) -> Result<Grid, MovingAiError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
    let mut next = |what: &str| {
        lines
            .next()
            .ok_or_else(|| err(file, 0, format!("file ends before {what}")))
    };
    let (n, l) = next("the `type` line")?;
    match l.split_once(' ') {
        Some(("type", "octile")) => {}
        _ => return Err(err(file, n, format!("expected `type octile`, got {l:?}"))),
    }
    let mut dim = |key: &str| -> Result<u32, MovingAiError> {
        let (n, l) = next(key)?;
        let value = l
            .strip_prefix(key)
            .map(str::trim)
            .ok_or_else(|| err(file, n, format!("expected `{key} N`, got {l:?}")))?;
        value
            .parse::<u32>()
            .map_err(|_| err(file, n, format!("{key} {value:?} is not a whole number")))
    };
    let height = dim("height")?;
    let width = dim("width")?;
    let (n, l) = next("the `map` line")?;
    if l != "map" {
        return Err(err(file, n, format!("expected `map`, got {l:?}")));
    }
    let mut grid = Grid::try_new(width, height).map_err(|e| err(file, n, e.to_string()))?;
    for y in 0..height {
        let (n, row) = next(&format!("map row {y}"))?;
        if row.chars().count() != width as usize {
            return Err(err(
                file,
                n,
                format!(
                    "map row {y} has {} characters, width is {width}",
                    row.chars().count()
                ),
            ));
        }
        for (x, ch) in row.chars().enumerate() {
            if !matches!(ch, '.' | 'G') {
                grid.set_blocked(Cell::new(x as u32, y), true);
            }
        }
    }
    Ok(grid)
}

/// Reads a `.scen` file.
pub fn load_scenarios(path: impl AsRef<Path>) -> Result<Vec<MovingAiScenario>, MovingAiError> {
    let (name, text) = read(path.as_ref())?;
    parse_scenarios(&text, &name)
}

/// Parses `.scen` text (`version 1` header, then tab-separated
/// `bucket map width height start_x start_y goal_x goal_y optimal_length`).
pub fn parse_scenarios(text: &str, file: &str) -> Result<Vec<MovingAiScenario>, MovingAiError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        if n == 1 {
            if line.starts_with("version") {
                continue;
            }
            return Err(err(file, n, format!("expected `version 1`, got {line:?}")));
        }
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() != 9 {
            return Err(err(
                file,
                n,
                format!("expected 9 tab-separated fields, got {}", f.len()),
            ));
        }
        let num = |k: usize, what: &str| -> Result<u32, MovingAiError> {
            f[k].trim()
                .parse::<u32>()
                .map_err(|_| err(file, n, format!("{what} {:?} is not a whole number", f[k])))
        };
        let optimal_length: f64 = f[8].trim().parse().map_err(|_| {
            err(
                file,
                n,
                format!("optimal_length {:?} is not a number", f[8]),
            )
        })?;
        out.push(MovingAiScenario {
            bucket: num(0, "bucket")?,
            map: f[1].to_string(),
            map_width: num(2, "width")?,
            map_height: num(3, "height")?,
            start: Cell::new(num(4, "start_x")?, num(5, "start_y")?),
            goal: Cell::new(num(6, "goal_x")?, num(7, "goal_y")?),
            optimal_length,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::astar::{path_cost, SearchWorkspace};

    const MAP: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/movingai/yard.map"
    );
    const SCEN: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/movingai/yard.map.scen"
    );

    #[test]
    fn yard_scenarios_reproduce_independent_optimal_lengths() {
        let grid = load_map(MAP).expect("yard.map");
        let scens = load_scenarios(SCEN).expect("yard.map.scen");
        assert_eq!(scens.len(), 130);
        let mut ws = SearchWorkspace::new();
        // The product's jump-point search and plain A*, in one workspace.
        for (plain, (i, s)) in scens
            .iter()
            .enumerate()
            .flat_map(|c| [(false, c), (true, c)])
        {
            assert_eq!((s.map_width, s.map_height), (grid.width(), grid.height()));
            let p = if plain {
                ws.search_astar(&grid, s.start, s.goal, usize::MAX)
            } else {
                ws.search(&grid, s.start, s.goal, usize::MAX)
            }
            .unwrap_or_else(|e| panic!("scenario {i} (plain A*: {plain}): {e}"));
            assert!(
                (p.cost - s.optimal_length).abs() < 1e-4,
                "scenario {i} {:?}->{:?}: got {}, Dijkstra (make_yard.py) {}",
                s.start,
                s.goal,
                p.cost,
                s.optimal_length
            );
            // The returned cells really are a legal path of that cost.
            let check = path_cost(&grid, &p.cells).expect("legal path");
            assert!((check - p.cost).abs() < 1e-9);
            assert_eq!((p.cells[0], p.cells[p.cells.len() - 1]), (s.start, s.goal));
        }
    }

    #[test]
    fn malformed_files_name_file_and_line() {
        let e = parse_map("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "x.map")
            .expect_err("short row");
        assert_eq!((e.file.as_str(), e.line), ("x.map", 6));
        assert!(e.to_string().starts_with("x.map:6:"), "{e}");
        let e = parse_map("type octile\nheight two\n", "x.map").expect_err("bad height");
        assert_eq!(e.line, 2);
        let e = parse_map("type octile\nheight 2\nwidth 1\nmap\n.\n", "x.map")
            .expect_err("missing row");
        assert!(e.message.contains("map row 1"), "{e}");
        let e =
            parse_scenarios("version 1\n0\ta.map\t1\t1\t0\t0\t0\n", "a.scen").expect_err("fields");
        assert_eq!(e.line, 2);
        let g = parse_map("type octile\nheight 1\nwidth 3\nmap\n.G@\n", "x.map").expect("ok");
        assert_eq!(g.blocked_count(), 1);
    }
}
