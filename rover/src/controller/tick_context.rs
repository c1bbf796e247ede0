//! What an abstract behaviour sees and may change during one tick
//! (`TickContext`): the sensors, the estimates, the primitive behaviours it
//! drives, the tick's outputs (the observing behaviours' trajectories,
//! filled between its `aim` and its `update`), and the requests it makes of the
//! controller's beliefs, which the controller applies once the behaviour
//! has run (an abstract behaviour never writes a belief itself).

use super::config::{ControllerParams, Weights};
use super::outcome::Reason;
use super::self_config::Tasks;
use super::tick_report::PrimitiveOutputs;
use crate::behaviors::arm_pickup::ArmPickup;
use crate::behaviors::astar_search_map::AStarSearchMap;
use crate::behaviors::camera_attract::CameraAttract;
use crate::behaviors::descent_wind::WindEstimate;
use crate::behaviors::landing_forecast::Forecast;
use crate::behaviors::pose_estimator::Pose;
use crate::behaviors::waypoint_attract::WaypointAttract;
use crate::behaviors::waypoint_tracker::WaypointTracker;
use crate::devices::Sensors;
use crate::geo::Point;

/// One tick, as the active abstract behaviour sees it.
pub(super) struct TickContext<'a> {
    pub now: f64,
    pub sensors: &'a Sensors,
    pub pose: Option<Pose>,
    /// The compass is distrusted: the heading is the GPS course, carried
    /// by the commanded turns between fixes (it drifts while the rover
    /// creeps and turns in place).
    pub heading_distrusted: bool,
    pub tasks: &'a Tasks,
    pub params: &'a ControllerParams,
    pub weights: &'a Weights,
    /// The flag the rover returns to.
    pub flag: Option<Point>,
    pub tracker: &'a WaypointTracker,
    /// The wind the CanSat's descent showed (where its canopy lies).
    pub wind: Option<WindEstimate>,
    /// Where the falling CanSat is forecast to land.
    pub landing: Option<Forecast>,
    pub astar: &'a mut AStarSearchMap,
    pub waypoint_attract: &'a mut WaypointAttract,
    pub camera_attract: &'a mut CameraAttract,
    pub arm_pickup: &'a mut ArmPickup,
    /// The rover waits at the CanSat estimate (the dwell belief).
    pub dwelling: bool,
    /// Since when the planner has found no path (cleared on a path).
    pub no_path_since: &'a mut Option<f64>,
    /// The observing behaviours' outputs (set before `update`, not yet
    /// during `aim`); the behaviour marks what it fused and sets the arm's
    /// command.
    pub outputs: &'a mut PrimitiveOutputs,
    pub requests: Requests,
}

impl TickContext<'_> {
    /// A new abstract behaviour starts from no route and no plan.
    pub fn reset_route(&mut self) {
        self.astar.reset();
        self.waypoint_attract.clear_route();
    }
}

/// What an abstract behaviour asks of the controller this tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct Requests {
    /// The planner has no path: hold while it re-plans (and give the goal
    /// up when that lasts).
    pub no_path: bool,
    /// The CanSat is believed aboard, and why.
    pub acquired: Option<&'static str>,
    /// The CanSat is given up, and why.
    pub give_up: Option<Reason>,
}
