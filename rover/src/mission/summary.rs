//! The summary of a finished run and how it is scored: from the world's
//! truth in simulation, from the rover's own estimate on a real rover.

use super::*;
use crate::controller::outcome::{Outcome, Reason};
use crate::controller::self_config::Verification;
use crate::controller::Phase;
use crate::geo::Point;
use crate::planner::Map;
use crate::sim::SimWorld;
use serde::Serialize;

/// The one-line result of a run (`comeback sim --headless --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub run_id: String,
    pub seed: u64,
    /// `success`, `returned_without_cansat`, `stranded`, `aborted` or `estop`.
    pub outcome: Outcome,
    /// Why (`completed`, `camera_lost`, `pickup_failed`, `time_limit`, ...).
    pub reason: Reason,
    /// Where a stranded rover stopped, [lat, lon] (its own estimate).
    pub stranded_at: Option<[f64; 2]>,
    pub mission_time_s: f64,
    pub wall_time_s: f64,
    /// True distance from the rover's final position to the flag.
    pub stop_distance_to_flag_m: Option<f64>,
    pub distance_travelled_m: f64,
    /// The rover's true path, segment by segment, touched a blocked cell.
    pub entered_no_go: bool,
    /// The controller's belief.
    pub cansat_acquired: bool,
    /// The CanSat is in the basket at the end: the world's truth in
    /// simulation; on a real rover, a pickup a sensor confirmed.
    pub cansat_in_basket: bool,
    /// Arm cycles the controller started.
    pub pickup_attempts: u32,
    pub phases: Vec<Phase>,
    pub ticks: u64,
    /// Ticks that took longer than their period (paced runs only).
    pub tick_overruns: u64,
    /// Ticks on which the fence guard overrode the command.
    pub fence_interventions: u64,
}

/// How the mission ended, as far as it can be known.
pub(super) struct EndState {
    pub(super) stop_distance_to_flag_m: Option<f64>,
    pub(super) distance_travelled_m: f64,
    pub(super) entered_no_go: bool,
    pub(super) cansat_in_basket: bool,
}

/// In simulation: the world's truth, once the rover has come to rest.
pub(super) fn sim_end(s: &mut MissionSetup, world: SimWorld, mission_time_s: f64) -> EndState {
    for k in 1..=30 {
        let t = mission_time_s + f64::from(k) * 0.1;
        world.step_to(t);
        s.robot.command_drive(crate::devices::DriveCommand::STOP, t);
    }
    let truth = world.truth();
    if let Some(pose) = s.controller.pose() {
        tracing::info!(
            target: "mission",
            localization_error_m = pose.position.distance(truth.rover),
            estimated_to_flag_m = pose.position.distance(truth.flag),
            "final position: estimate vs truth"
        );
    }
    EndState {
        stop_distance_to_flag_m: Some(truth.rover.distance(truth.flag)),
        distance_travelled_m: truth.distance_m,
        entered_no_go: s
            .map
            .as_ref()
            .is_some_and(|m| path_enters_no_go(m, &world.rover_path())),
        cansat_in_basket: truth.cansat_carried,
    }
}

/// On a real rover: what its own estimates say. The CanSat counts as in
/// the basket when the controller believes it acquired and a sensor
/// confirmed the pickup: the basket sensor, or without one the camera no
/// longer seeing the parachute where it lay (thesis 4.2); a blind arm
/// cycle alone is not enough.
pub(super) fn estimated_end(s: &MissionSetup) -> EndState {
    let path = &s.estimated_path;
    let flag = s
        .controller
        .pose()
        .zip(s.controller.flag())
        .map(|(p, f)| p.position.distance(f));
    EndState {
        stop_distance_to_flag_m: flag,
        distance_travelled_m: path.windows(2).fold(0.0, |d, w| d + w[0].distance(w[1])),
        entered_no_go: s.map.as_ref().is_some_and(|m| path_enters_no_go(m, path)),
        cansat_in_basket: s.controller.cansat_acquired()
            && matches!(
                s.controller.tasks().verification,
                Verification::Basket | Verification::Camera
            ),
    }
}

/// Whether a path, checked segment by segment, touches a blocked cell.
pub fn path_enters_no_go(map: &Map, path: &[Point]) -> bool {
    path.windows(2)
        .any(|w| map.segment_crosses_blocked(w[0], w[1]))
}
