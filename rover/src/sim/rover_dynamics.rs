//! Skid-steer rover dynamics: the motor controller slews towards the
//! commanded forward speed and turn rate within acceleration limits, then each
//! track's speed (v -/+ omega * track / 2) is clamped to the top speed, so a
//! hard turn costs forward speed, as it does on the real chassis. A watchdog
//! stops the motors when commands stop arriving, like the RoboteQ's.

use super::scenario::RoverParams;
use crate::devices::DriveCommand;
use crate::geo::{wrap_angle, Point};

/// How far the rover must back off a rock before touching it again counts
/// as a new collision.
const CONTACT_MARGIN_M: f64 = 0.1;

/// A round obstacle in the mission frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub centre: Point,
    pub radius: f64,
}

#[derive(Debug, Clone)]
pub struct RoverDynamics {
    params: RoverParams,
    pub position: Point,
    /// Radians, 0 = East, counter-clockwise.
    pub heading: f64,
    /// Forward speed, m/s.
    pub speed: f64,
    /// Turn rate, rad/s, left positive.
    pub turn_rate: f64,
    command: DriveCommand,
    last_command_t: Option<f64>,
    pub distance_m: f64,
    pub collisions: u32,
    blocked: bool,
}

impl RoverDynamics {
    pub fn new(params: RoverParams, position: Point, heading: f64) -> Self {
        Self {
            params,
            position,
            heading,
            speed: 0.0,
            turn_rate: 0.0,
            command: DriveCommand::STOP,
            last_command_t: None,
            distance_m: 0.0,
            collisions: 0,
            blocked: false,
        }
    }

    /// Accepts a normalised command; out-of-range values are clamped and a
    /// non-finite one is taken as stop, since that is the safe reading.
    pub fn command(&mut self, cmd: DriveCommand, t: f64) {
        let clean = |x: f64| {
            if x.is_finite() {
                x.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        self.command = DriveCommand {
            speed: clean(cmd.speed),
            turn: clean(cmd.turn),
        };
        self.last_command_t = Some(t);
    }

    /// The command in force at `t`, after the watchdog.
    fn effective_command(&self, t: f64) -> DriveCommand {
        match self.last_command_t {
            Some(at) if t - at <= self.params.watchdog_s => self.command,
            _ => DriveCommand::STOP,
        }
    }

    /// Whether the watchdog has stopped the motors at `t`.
    pub fn watchdog_tripped(&self, t: f64) -> bool {
        self.last_command_t
            .is_none_or(|at| t - at > self.params.watchdog_s)
    }

    /// Advances by `dt`, ending at mission time `t`.
    pub fn step(&mut self, dt: f64, t: f64, obstacles: &[Circle]) {
        let p = &self.params;
        let cmd = self.effective_command(t);
        let max_turn = p.max_turn_rate_dps.to_radians();
        let target_v = cmd.speed * p.top_speed_mps;
        let target_w = cmd.turn * max_turn;
        let v = slew(self.speed, target_v, p.max_accel_mps2 * dt);
        let w = slew(
            self.turn_rate,
            target_w,
            p.max_turn_accel_dps2.to_radians() * dt,
        );
        // Tracks run at v -/+ w * track / 2 and each is limited to the top
        // speed. Steering keeps priority (the motor controller's mixing does
        // the same): the forward part gives way, so turning hard costs speed.
        let half = p.track_width_m / 2.0;
        let w = w.clamp(-p.top_speed_mps / half, p.top_speed_mps / half);
        let v_room = (p.top_speed_mps - w.abs() * half).max(0.0);
        let v = v.clamp(-v_room, v_room);
        let left = v - w * half;
        let right = v + w * half;
        self.speed = (left + right) / 2.0;
        self.turn_rate = (right - left) / p.track_width_m;

        // Midpoint heading keeps arcs accurate at the 0.02 s step.
        let mid = self.heading + self.turn_rate * dt / 2.0;
        let next = self.position.offset(mid, self.speed * dt);
        self.heading = wrap_angle(self.heading + self.turn_rate * dt);
        let hit = obstacles.iter().any(|o| {
            let reach = o.radius + p.body_radius_m;
            next.distance(o.centre) < reach
                && next.distance(o.centre) < self.position.distance(o.centre)
        });
        if hit {
            // A rock stops a rover dead; count each new impact once.
            if !self.blocked {
                self.collisions += 1;
                tracing::debug!(target: "sim", x = next.x, y = next.y, "rover hit an obstacle");
            }
            self.blocked = true;
            self.speed = 0.0;
        } else {
            self.distance_m += self.position.distance(next);
            self.position = next;
            // Creeping along a rock is one impact: contact ends only once
            // the rover has backed off a little.
            let body = p.body_radius_m;
            self.blocked = self.blocked
                && obstacles
                    .iter()
                    .any(|o| next.distance(o.centre) < o.radius + body + CONTACT_MARGIN_M);
        }
    }
}

/// Moves `from` towards `to` by at most `max_step`.
fn slew(from: f64, to: f64, max_step: f64) -> f64 {
    from + (to - from).clamp(-max_step, max_step)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.02;

    fn run(r: &mut RoverDynamics, cmd: DriveCommand, from: f64, secs: f64) -> f64 {
        let steps = (secs / DT).round() as usize;
        let mut t = from;
        for _ in 0..steps {
            r.command(cmd, t);
            t += DT;
            r.step(DT, t, &[]);
        }
        t
    }

    fn rover() -> RoverDynamics {
        RoverDynamics::new(RoverParams::default(), Point::new(0.0, 0.0), 0.0)
    }

    #[test]
    fn reaches_top_speed_no_faster_than_the_acceleration_limit() {
        let mut r = rover();
        let full = DriveCommand {
            speed: 1.0,
            turn: 0.0,
        };
        run(&mut r, full, 0.0, 1.0);
        assert!(
            (r.speed - 1.5).abs() < 1e-9,
            "after 1 s at 1.5 m/s^2: {}",
            r.speed
        );
        run(&mut r, full, 1.0, 10.0);
        assert!((r.speed - 4.5).abs() < 1e-9, "top speed {}", r.speed);
        run(
            &mut r,
            DriveCommand {
                speed: 3.0,
                turn: 0.0,
            },
            11.0,
            2.0,
        );
        assert!(r.speed <= 4.5 + 1e-12, "clamped command {}", r.speed);
    }

    #[test]
    fn turn_rate_is_limited_and_costs_forward_speed() {
        let mut r = rover();
        run(
            &mut r,
            DriveCommand {
                speed: 0.0,
                turn: 1.0,
            },
            0.0,
            3.0,
        );
        assert!(
            (r.turn_rate - 90f64.to_radians()).abs() < 1e-9,
            "{}",
            r.turn_rate
        );
        let mut r = rover();
        run(
            &mut r,
            DriveCommand {
                speed: 1.0,
                turn: 1.0,
            },
            0.0,
            10.0,
        );
        let track_share = 90f64.to_radians() * 0.3;
        assert!(
            (r.speed - (4.5 - track_share)).abs() < 1e-9,
            "speed {}",
            r.speed
        );
        assert!(r.speed < 4.5);
    }

    #[test]
    fn watchdog_stops_the_rover_without_commands() {
        let mut r = rover();
        let t = run(
            &mut r,
            DriveCommand {
                speed: 1.0,
                turn: 0.0,
            },
            0.0,
            5.0,
        );
        assert!(r.speed > 4.0);
        // No further commands: keeps going for the watchdog's second, then stops.
        let mut now = t;
        while now < t + 0.9 {
            now += DT;
            r.step(DT, now, &[]);
        }
        assert!(!r.watchdog_tripped(now) && r.speed > 4.0);
        while now < t + 6.0 {
            now += DT;
            r.step(DT, now, &[]);
        }
        assert!(r.watchdog_tripped(now));
        assert_eq!(r.speed, 0.0);
    }

    #[test]
    fn an_obstacle_stops_the_rover_and_counts_once() {
        let mut r = rover();
        let rock = Circle {
            centre: Point::new(5.0, 0.0),
            radius: 0.5,
        };
        let mut t = 0.0;
        for _ in 0..500 {
            r.command(
                DriveCommand {
                    speed: 0.5,
                    turn: 0.0,
                },
                t,
            );
            t += DT;
            r.step(DT, t, &[rock]);
        }
        assert!(r.position.x < 5.0 - 0.5 - 0.4 + 1e-9, "{:?}", r.position);
        assert!(r.position.x > 3.5);
        assert_eq!(r.collisions, 1);
    }
}
