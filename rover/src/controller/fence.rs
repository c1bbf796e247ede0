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
//!
//! The path checked is a band `clearance_m` either side of the heading, not
//! a line: the estimate is a few metres off the truth (GPS noise) and the
//! rover has a width. Once turning away, the guard lets go only when the
//! band is clear for the distance covered at top speed, so a behaviour that
//! keeps pulling toward the zone (no planner, or a wrong goal) cannot win
//! it back one tick at a time. Its events mark an episode (the first
//! intervention after `episode_gap_s` without one), not every tick.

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
    /// Half-width of the band ahead that must be free, metres: position
    /// error plus half the rover's width (at most 0.45 of a cell, as the
    /// planner's corridor).
    pub clearance_m: f64,
    /// Seconds without an intervention that end an episode (one event each).
    pub episode_gap_s: f64,
    /// An episode this long means whatever drives the rover will not get
    /// past the zone: its goal is unreachable (the controller gives the
    /// CanSat up, or says the flag cannot be reached), seconds.
    pub give_up_after_s: f64,
}

impl Default for FenceConfig {
    fn default() -> Self {
        Self {
            lookahead_s: 2.0,
            min_lookahead_m: 2.0,
            top_speed_mps: 4.5,
            turn: 0.6,
            exit_speed: 0.3,
            clearance_m: 5.0,
            episode_gap_s: 10.0,
            give_up_after_s: 60.0,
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
    /// Episodes of interventions (see the module's header).
    pub episodes: u64,
    last_intervention: Option<f64>,
    episode_start: Option<f64>,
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
            episodes: 0,
            last_intervention: None,
            episode_start: None,
        }
    }

    /// Whether the current episode has lasted `give_up_after_s`; the
    /// episode then starts over, so the next verdict takes as long again.
    pub fn pressed_too_long(&mut self, now: f64) -> bool {
        let ongoing = self
            .last_intervention
            .is_some_and(|t| now - t <= self.cfg.episode_gap_s);
        match self.episode_start {
            Some(start) if ongoing && now - start >= self.cfg.give_up_after_s => {
                self.episode_start = Some(now);
                true
            }
            _ => false,
        }
    }

    pub fn state(&self) -> FenceState {
        self.state
    }

    /// Whether any point of the band `clearance` either side of the straight
    /// path from `p` along `heading` for `distance` metres lies in a
    /// blocked cell.
    fn path_blocked(map: &Map, p: Point, heading: f64, distance: f64, clearance: f64) -> bool {
        let step = (map.cell_m * 0.5).max(0.25);
        let n = (distance / step).ceil().max(1.0) as usize;
        let lanes = (clearance / step).ceil().max(0.0) as i64;
        let (ux, uy) = (heading.cos(), heading.sin());
        (-lanes..=lanes).any(|lane| {
            let side = if lanes == 0 {
                0.0
            } else {
                clearance * lane as f64 / lanes as f64
            };
            let start = Point::new(p.x - side * uy, p.y + side * ux);
            (1..=n).any(|k| {
                let d = distance * k as f64 / n as f64;
                blocked(map, Point::new(start.x + d * ux, start.y + d * uy))
            })
        })
    }

    /// The guarded command: `wanted` itself when nothing is blocked ahead.
    pub fn guard(
        &mut self,
        map: Option<&Map>,
        pose: Option<Pose>,
        wanted: DriveCommand,
        now: f64,
    ) -> DriveCommand {
        let (Some(map), Some(pose)) = (map, pose) else {
            self.set_state(FenceState::Clear, None, now);
            return wanted;
        };
        let p = pose.position;
        if let Some(cell) = map.cell_of(p).filter(|c| map.grid.is_blocked(*c)) {
            let out = map
                .grid
                .nearest_free(cell)
                .map(|free: Cell| map.cell_center(free));
            self.set_state(FenceState::Leaving, Some(p), now);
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
        let mut distance = (speed * self.cfg.lookahead_s).max(self.cfg.min_lookahead_m);
        if self.state == FenceState::TurningAway {
            // Let go only with room to reach top speed.
            distance = distance.max(self.cfg.top_speed_mps * self.cfg.lookahead_s);
        }
        // Capped like the planner's corridor (planner::route): a route
        // between cell centres always passes.
        let clearance = self.cfg.clearance_m.min(0.45 * map.cell_m);
        let wants_forward = wanted.speed > 0.0;
        if !wants_forward && pose.speed_mps < 0.2 {
            self.set_state(FenceState::Clear, None, now);
            return wanted;
        }
        if !Self::path_blocked(map, p, pose.heading, distance, clearance) {
            self.set_state(FenceState::Clear, None, now);
            return wanted;
        }
        self.set_state(FenceState::TurningAway, Some(p), now);
        // Turn toward the side whose look-ahead is clearer; the wanted turn
        // breaks a tie, so the rover keeps the way it was already turning.
        let side_clear = |sign: f64| {
            (1..=4)
                .filter(|k| {
                    let h = pose.heading + sign * (*k as f64) * 30f64.to_radians();
                    !Self::path_blocked(map, p, h, distance, clearance)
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

    fn set_state(&mut self, state: FenceState, at: Option<Point>, now: f64) {
        let intervening = state != FenceState::Clear;
        if intervening {
            self.interventions += 1;
            let new_episode = self
                .last_intervention
                .is_none_or(|t| now - t > self.cfg.episode_gap_s);
            self.last_intervention = Some(now);
            // Every first intervention of an episode, and getting inside
            // however it came, is an event; a tick-by-tick tussle with a
            // behaviour is not a stream of them.
            let inside_now = state == FenceState::Leaving && self.state != FenceState::Leaving;
            if new_episode || inside_now {
                if new_episode {
                    self.episodes += 1;
                    self.episode_start = Some(now);
                }
                self.announce(state, at);
            }
        } else if self.state != FenceState::Clear {
            tracing::debug!(target: "fence", "fence guard: path ahead clear");
        }
        self.state = state;
    }

    fn announce(&self, state: FenceState, at: Option<Point>) {
        let (x, y) = at.map_or((f64::NAN, f64::NAN), |p| (p.x, p.y));
        match state {
            FenceState::TurningAway => tracing::warn!(
                target: "fence",
                event = crate::event::Event::FenceBreachAhead.name(),
                x,
                y,
                "fence guard: a no-go cell lies ahead: stopping and turning away"
            ),
            FenceState::Leaving => tracing::warn!(
                target: "fence",
                event = crate::event::Event::FenceInside.name(),
                x,
                y,
                "fence guard: inside a no-go cell: leaving by the shortest way out"
            ),
            FenceState::Clear => {}
        }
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
            odometry: Point::new(0.0, 0.0),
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
            0.0,
        );
        assert_eq!(out, AHEAD);
        assert_eq!(g.state(), FenceState::Clear);
        // Heading east but far from the wall.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (5.0, 10.0), 0.0, 3.0)),
            AHEAD,
            0.1,
        );
        assert_eq!(out, AHEAD);
    }

    #[test]
    fn a_zone_within_two_seconds_stops_the_rover_and_turns_it() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        // 1 cell (5 m) from the wall at 3 m/s: 6 m in 2 s reaches it.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (19.0, 10.0), 0.0, 3.0)),
            AHEAD,
            0.0,
        );
        assert_eq!(out.speed, 0.0);
        assert!(out.turn.abs() > 0.0);
        assert_eq!(g.state(), FenceState::TurningAway);
        // Backing away is allowed.
        let back = DriveCommand {
            speed: -0.2,
            turn: 0.0,
        };
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (19.0, 10.0), 0.0, 0.0)),
            back,
            0.1,
        );
        assert_eq!(out, back);
    }

    #[test]
    fn inside_a_zone_the_rover_only_heads_for_the_nearest_way_out() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        // Just inside the west edge, facing east (deeper in): turn first.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (20.5, 10.5), 0.0, 0.0)),
            AHEAD,
            0.0,
        );
        assert_eq!(out.speed, 0.0);
        assert_eq!(g.state(), FenceState::Leaving);
        // Facing west (the way out): drive out.
        let out = g.guard(
            Some(&map),
            Some(pose(&map, (20.5, 10.5), 180.0, 0.0)),
            AHEAD,
            0.1,
        );
        assert!(out.speed > 0.0, "{out:?}");
    }

    #[test]
    fn a_minute_pressed_against_the_fence_is_a_verdict_and_one_event() {
        let map = walled();
        let mut g = FenceGuard::new(FenceConfig::default());
        let mut t = 0.0;
        let mut verdicts = Vec::new();
        // A behaviour that keeps asking to drive at the wall, tick after tick.
        while t < 130.0 {
            g.guard(
                Some(&map),
                Some(pose(&map, (19.0, 10.0), 0.0, 0.5)),
                AHEAD,
                t,
            );
            if g.pressed_too_long(t) {
                verdicts.push(t);
            }
            t += 0.1;
        }
        assert_eq!(g.episodes, 1, "one episode");
        assert_eq!(verdicts.len(), 2, "at 60 s and 120 s: {verdicts:?}");
        assert!((verdicts[0] - 60.0).abs() < 0.15, "{verdicts:?}");
        // A break longer than the gap starts a new episode, timed afresh.
        t += 20.0;
        g.guard(
            Some(&map),
            Some(pose(&map, (19.0, 10.0), 0.0, 0.5)),
            AHEAD,
            t,
        );
        assert_eq!(g.episodes, 2);
        assert!(!g.pressed_too_long(t + 1.0));
    }

    #[test]
    fn without_a_map_or_pose_nothing_is_guarded() {
        let mut g = FenceGuard::new(FenceConfig::default());
        assert_eq!(g.guard(None, None, AHEAD, 0.0), AHEAD);
    }
}
