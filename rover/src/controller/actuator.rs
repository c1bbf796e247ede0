//! From a fused trajectory to a drive command, and `adjust_actuator_cmd`
//! (thesis 3.2.1): keep the command inside the actuator's valid range and
//! smooth it so the motors never see abrupt, damaging steps.

use crate::devices::DriveCommand;
use crate::geo::Vector2;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// Largest speed command ever sent (0..1].
    pub max_speed: f64,
    /// Heading error at which the turn command saturates, degrees.
    pub turn_full_scale_deg: f64,
    /// Largest change of the speed command per second.
    pub speed_slew_per_s: f64,
    /// Largest change of the turn command per second.
    pub turn_slew_per_s: f64,
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        Self {
            max_speed: 1.0,
            turn_full_scale_deg: 45.0,
            speed_slew_per_s: 0.6,
            turn_slew_per_s: 4.0,
        }
    }
}

/// Turns a trajectory (magnitude, direction relative to heading) into speed
/// and turn. The rover slows as the error grows and turns in place when the
/// target is behind it.
pub fn trajectory_to_drive(t: Vector2, cfg: &ActuatorConfig) -> DriveCommand {
    if t.is_zero() {
        return DriveCommand::STOP;
    }
    let turn = t.direction / cfg.turn_full_scale_deg.to_radians();
    let speed = t.magnitude * t.direction.cos().max(0.0);
    DriveCommand { speed, turn }
}

/// Clamps to the actuator's range and slew-limits against the previous
/// command over `dt` seconds. NaN becomes a stop.
pub fn adjust_actuator_cmd(
    cmd: DriveCommand,
    previous: DriveCommand,
    dt: f64,
    cfg: &ActuatorConfig,
) -> DriveCommand {
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let speed = finite(cmd.speed).clamp(-cfg.max_speed, cfg.max_speed);
    let turn = finite(cmd.turn).clamp(-1.0, 1.0);
    let dt = finite(dt).max(0.0);
    let step = |target: f64, from: f64, rate: f64| {
        let max = rate * dt;
        from + (target - from).clamp(-max, max)
    };
    DriveCommand {
        speed: step(speed, previous.speed, cfg.speed_slew_per_s),
        turn: step(turn, previous.turn, cfg.turn_slew_per_s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_clamped_and_slew_limited() {
        let cfg = ActuatorConfig::default();
        let out = adjust_actuator_cmd(
            DriveCommand {
                speed: 5.0,
                turn: -9.0,
            },
            DriveCommand::STOP,
            0.1,
            &cfg,
        );
        assert!(
            (out.speed - 0.06).abs() < 1e-12,
            "speed rises at its slew rate: {}",
            out.speed
        );
        assert!((out.turn + 0.4).abs() < 1e-12);
        let mut cmd = DriveCommand::STOP;
        for _ in 0..100 {
            cmd = adjust_actuator_cmd(
                DriveCommand {
                    speed: 5.0,
                    turn: -9.0,
                },
                cmd,
                0.1,
                &cfg,
            );
        }
        assert_eq!(
            cmd,
            DriveCommand {
                speed: 1.0,
                turn: -1.0
            }
        );
    }

    #[test]
    fn nan_is_a_stop() {
        let cfg = ActuatorConfig::default();
        let prev = DriveCommand {
            speed: 0.03,
            turn: 0.0,
        };
        let out = adjust_actuator_cmd(
            DriveCommand {
                speed: f64::NAN,
                turn: f64::NAN,
            },
            prev,
            0.1,
            &cfg,
        );
        assert_eq!(out, DriveCommand::STOP);
    }

    #[test]
    fn target_behind_turns_in_place_toward_it() {
        let cfg = ActuatorConfig::default();
        let cmd = trajectory_to_drive(Vector2::new(1.0, 2.5), &cfg);
        assert_eq!(cmd.speed, 0.0);
        assert!(cmd.turn > 1.0, "saturates before clamping");
        let ahead = trajectory_to_drive(Vector2::new(0.5, 0.0), &cfg);
        assert_eq!(
            ahead,
            DriveCommand {
                speed: 0.5,
                turn: 0.0
            }
        );
    }
}
