//! The fence guard: the controller's last line against driving into a
//! no-go zone, whatever the planner, the route or a wrong heading say
//! (ArduPilot's fence breach action is the model). One implementation for
//! every abstract behaviour.
//!
//! Each tick, the rover's estimated position and where it will be within
//! `lookahead_s` at its current speed (or the speed the command asks, if
//! higher) are checked against the map's blocked cells (margins are part of
//! the raster). A blocked cell ahead: stop and turn in place toward the
//! freer side. Already inside a blocked cell: only move along the shortest
//! way out (toward the nearest free cell), turning in place first.

use crate::behaviors::pose_estimator::Pose;
use crate::devices::DriveCommand;
use crate::geo::Point;
use crate::planner::{Cell, Map};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FenceConfig {
    /// How far ahead in time the path is checked, seconds.
    pub lookahead_s: f64,
    /// The shortest look-ahead distance, metres (a slow rover still looks
    /// a little ahead, since its speed estimate lags the command).
    pub min_lookahead_m: f64,
    /// Speed at command 1.0, m/s (to turn a command into a distance).
    pub top_speed_mps: f64,
    /// Turn command used to turn away or toward the way out.
    pub turn: f64,
    /// Speed command used to leave a blocked cell.
    pub exit_speed: f64,
}

impl Default for FenceConfig {
    fn default() -> Self {
        Self {
            lookahead_s: 2.0,
            min_lookahead_m: 2.0,
            top_speed_mps: 4.5,
            turn: 0.6,
            exit_speed: 0.3,
        }
    }
}

/// What the guard did this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FenceState {
    /// Nothing blocked ahead: the command passes unchanged.
    Clear,
    /// A blocked cell within the look-ahead: stopped, turning away.
    TurningAway,
    /// Inside a blocked cell: leaving by the shortest way out.
    Leaving,
}

impl FenceState {
    pub fn name(self) -> &'static str {
        match self {
            FenceState::Clear => "clear",
            FenceState::TurningAway => "turning_away",
            FenceState::Leaving => "leaving",
        }
    }
}

#[derive(Debug, Clone)]
pub struct FenceGuard {
    cfg: FenceConfig,
    state: FenceState,
    /// Ticks on which the guard overrode the command.
    pub interventions: u64,
}

fn blocked(map: &Map, p: Point) -> bool {
    map.cell_of(p).is_some_and(|c| map.grid.is_blocked(c))
}

/// The shortest angle from `a` to `b`, radians in (-pi, pi].
fn angle_diff(b: f64, a: f64) -> f64 {
    let d = (b - a).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

impl FenceGuard {
    pub fn new(cfg: FenceConfig) -> Self {
        Self {
            cfg,
            state: FenceState::Clear,
            interventions: 0,
        }
    }

    pub fn state(&self) -> FenceState {
        self.state
    }

    /// Whether any point of the straight path from `p` along `heading` for
    /// `distance` metres lies in a blocked cell.
    fn path_blocked(map: &Map, p: Point, heading: f64, distance: f64) -> bool {
        let step = (map.cell_m * 0.5).max(0.25);
        let n = (distance / step).ceil().max(1.0) as usize;
        (1..=n).any(|k| {
            let d = distance * k as f64 / n as f64;
            blocked(
                map,
                Point::new(p.x + d * heading.cos(), p.y + d * heading.sin()),
            )
        })
    }

    /// The guarded command: `wanted` itself when nothing is blocked ahead.
    pub fn guard(
        &mut self,
        map: Option<&Map>,
        pose: Option<Pose>,
        wanted: DriveCommand,
    ) -> DriveCommand {
        let (Some(map), Some(pose)) = (map, pose) else {
            self.set_state(FenceState::Clear, None);
            return wanted;
        };
        let p = pose.position;
        if let Some(cell) = map.cell_of(p).filter(|c| map.grid.is_blocked(*c)) {
            let out = map
                .grid
                .nearest_free(cell)
                .map(|free: Cell| map.cell_center(free));
            self.set_state(FenceState::Leaving, Some(p));
            self.interventions += 1;
            let Some(out) = out else {
                return DriveCommand::STOP;
            };
            let bearing = (out.y - p.y).atan2(out.x - p.x);
            let err = angle_diff(bearing, pose.heading);
            return if err.abs() > 20f64.to_radians() {
                DriveCommand {
                    speed: 0.0,
                    turn: self.cfg.turn * err.signum(),
                }
            } else {
                DriveCommand {
                    speed: self.cfg.exit_speed,
                    turn: (err / 20f64.to_radians()) * self.cfg.turn,
                }
            };
        }
        // Forward motion only: a command backing up or turning in place
        // does not carry the rover forward into the zone.
        let speed = pose
            .speed_mps
            .max(wanted.speed.max(0.0) * self.cfg.top_speed_mps);
        let distance = (speed * self.cfg.lookahead_s).max(self.cfg.min_lookahead_m);
        let wants_forward = wanted.speed > 0.0;
        if !wants_forward && pose.speed_mps < 0.2 {
            self.set_state(FenceState::Clear, None);
            return wanted;
        }
        if !Self::path_blocked(map, p, pose.heading, distance) {
            self.set_state(FenceState::Clear, None);
            return wanted;
        }
        self.interventions += 1;
        self.set_state(FenceState::TurningAway, Some(p));
        // Turn toward the side whose look-ahead is clearer; the wanted turn
        // breaks a tie, so the rover keeps the way it was already turning.
        let side_clear = |sign: f64| {
            (1..=4)
                .filter(|k| {
                    let h = pose.heading + sign * (*k as f64) * 30f64.to_radians();
                    !Self::path_blocked(map, p, h, distance)
                })
                .count()
        };
        let (left, right) = (side_clear(1.0), side_clear(-1.0));
        let sign = match left.cmp(&right) {
            std::cmp::Ordering::Greater => 1.0,
            std::cmp::Ordering::Less => -1.0,
            std::cmp::Ordering::Equal if wanted.turn < 0.0 => -1.0,
            std::cmp::Ordering::Equal => 1.0,
        };
        DriveCommand {
            speed: 0.0,
            turn: sign * self.cfg.turn,
        }
    }

    fn set_state(&mut self, state: FenceState, at: Option<Point>) {
        if state != self.state {
            match (state, at) {
                (FenceState::Clear, _) => {
                    tracing::info!(target: "fence", "fence guard: path ahead clear again")
                }
                (FenceState::TurningAway, Some(p)) => tracing::warn!(
                    target: "fence",
                    event = crate::event::Event::FenceBreachAhead.name(),
                    x = p.x,
                    y = p.y,
                    "fence guard: a no-go cell lies ahead: stopping and turning away"
                ),
                (FenceState::Leaving, Some(p)) => tracing::warn!(
                    target: "fence",
                    event = crate::event::Event::FenceInside.name(),
                    x = p.x,
                    y = p.y,
                    "fence guard: inside a no-go cell: leaving by the shortest way out"
                ),
                _ => {}
            }
        }
        self.state = state;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Bounds;

    /// A map with a wall of blocked cells at x in [20, 30) cells.
    fn walled() -> Map {
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.80,
            east: -119.95,
        };
        let mut map = Map::build("walled", vec![], bounds, 5.0).expect("map");
        for x in 20..30 {
            for y in 0..map.grid.height() {
                map.grid.set_blocked(Cell::new(x, y), true);
            }
        }
        map
    }

    fn pose(map: &Map, cell: (f64, f64), heading_deg: f64, speed: f64) -> Pose {
        Pose {
            position: map.from_cell_coords(cell),
            heading: heading_deg.to_radians(),
            speed_mps: speed,
        }
    }

    const AHEAD: DriveCommand = DriveCommand {
        speed: 0.8,
        turn: 0.0,
    };

    #[test]
    fn a_clear_path_passes_the_command_unchanged() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        // Heading west, away from the wall.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (18.0, 10.0), 180.0, 3.0)),
            AHEAD,
        );
        assert_eq!(out, AHEAD);
        assert_eq!(g.state(), FenceState::Clear);
        // Heading east but far from the wall.
        let out = g.guard(Some(&map), Some(pose(&map, (5.0, 10.0), 0.0, 3.0)), AHEAD);
        assert_eq!(out, AHEAD);
    }

    #[test]
    fn a_zone_within_two_seconds_stops_the_rover_and_turns_it() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        // 1 cell (5 m) from the wall at 3 m/s: 6 m in 2 s reaches it.
        let out = g.guard(Some(&map), Some(pose(&map, (19.0, 10.0), 0.0, 3.0)), AHEAD);
        assert_eq!(out.speed, 0.0);
        assert!(out.turn.abs() > 0.0);
        assert_eq!(g.state(), FenceState::TurningAway);
        // Backing away is allowed.
        let back = DriveCommand {
            speed: -0.2,
            turn: 0.0,
        };
        let out = g.guard(Some(&map), Some(pose(&map, (19.0, 10.0), 0.0, 0.0)), back);
        assert_eq!(out, back);
    }

    #[test]
    fn inside_a_zone_the_rover_only_heads_for_the_nearest_way_out() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        // Just inside the west edge, facing east (deeper in): turn first.
        let out = g.guard(Some(&map), Some(pose(&map, (20.5, 10.5), 0.0, 0.0)), AHEAD);
        assert_eq!(out.speed, 0.0);
        assert_eq!(g.state(), FenceState::Leaving);
        // Facing west (the way out): drive out.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (20.5, 10.5), 180.0, 0.0)),
            AHEAD,
        );
        assert!(out.speed > 0.0, "{out:?}");
    }

    #[test]
    fn without_a_map_or_pose_nothing_is_guarded() {
        let mut g = FenceGuard::new(FenceConfig::default());
        assert_eq!(g.guard(None, None, AHEAD), AHEAD);
    }
}
