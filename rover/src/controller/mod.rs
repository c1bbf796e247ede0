//! The controller (thesis 3.2.1): each tick the estimators (pose, beacon
//! tracker) update, beliefs and preconditions are computed from them, the
//! first abstract behaviour whose preconditions hold is chosen and aims
//! (plans, sets the route), every observing primitive behaviour updates,
//! the chosen abstract behaviour fuses their trajectories, the fence guard
//! vets the command, and the command is adjusted for the actuator. It
//! never knows whether the robot is simulated or real; time comes in as a
//! value.
//!
//! As in the thesis, the primitive behaviours that observe (the
//! estimators, `camera_attract` reading the blobs, `sonar_wander` reading
//! the sonar, `waypoint_attract` along its route) update on every tick, in
//! one place (`observe`), whichever abstract behaviour is active and while
//! held; the tick's report marks the outputs the active abstract behaviour
//! did not fuse inactive. What acts on the world (`arm_pickup`) or costs
//! much (a new A* search) runs only inside its abstract behaviour. The
//! camera's frames are still read only while the short game wants them
//! (rendering or capturing one costs), so outside it `camera_attract`
//! keeps its tracking state.
//!
//! `tick` is here; the rest of one tick lives beside it: `beliefs` (the
//! CanSat acquired or lost) and `preconditions` (computed from them by a
//! pure function), `giving_up` (the 2007 failures: lost devices, no path,
//! the time budget), `degradation` (a needed device gone too long), one
//! file per abstract behaviour, each a struct owning its state with
//! `enter`, `aim` and `update` (`long_game_out`, `short_game`,
//! `long_game_home`, run by `abstract_steps`;
//! `long_game` is what 1 and 3 share; `tick_context` is what they see and
//! ask of the beliefs), `fence` (never into a no-go cell), `tick_report`
//! and `report` (what a tick reports, and telemetry built from it),
//! `status` (the status line: what the rover is doing and why, in words)
//! and `outcome` (how a mission ended).

pub mod abstract_behaviors;
mod abstract_steps;
pub mod actuator;
mod beliefs;
mod brief;
pub mod can_approach;
pub mod config;
mod degradation;
pub mod fence;
pub mod fusion;
mod giving_up;
mod long_game;
mod long_game_home;
mod long_game_out;
pub mod outcome;
pub mod preconditions;
mod report;
pub mod self_config;
pub mod short_game;
mod status;
pub mod telemetry;
mod tick_context;
mod tick_output;
mod tick_report;

pub use brief::MissionBrief;
pub use outcome::{verdict_of, EndReason};
pub use tick_output::{Phase, TickOutput};
pub use tick_report::TickReport;

use crate::behaviors::arm_pickup::ArmPickup;
use crate::behaviors::astar_search_map::AStarSearchMap;
use crate::behaviors::camera_attract::CameraAttract;
use crate::behaviors::descent_wind::DescentWind;
use crate::behaviors::heading_check::HeadingSource;
use crate::behaviors::landing_forecast::LandingForecast;
use crate::behaviors::pose_estimator::{Pose, PoseEstimator};
use crate::behaviors::sonar_wander::SonarWander;
use crate::behaviors::waypoint_attract::WaypointAttract;
use crate::behaviors::waypoint_tracker::{DataState, WaypointTracker};
use crate::devices::{ArmCommand, DeviceHealth, DeviceKind, DeviceStatus, DriveCommand, Sensors};
use crate::event::Event;
use crate::geo::{heading_to_bearing_deg, Point, UtmZone, Vector2};
use crate::planner::Map;
use crate::tick_budget::{self, Stage};
use abstract_behaviors::{AbstractBehavior, Selection};
use abstract_steps::Step;
use actuator::{adjust_actuator_cmd, trajectory_to_drive, ActuatorConfig};
use config::{ControllerParams, RoverConfig, TaskRequest, Weights};
use fence::FenceGuard;
use long_game::RouteSource;
use long_game_home::LongGameHome;
use long_game_out::LongGameOut;
use outcome::{Reason, Verdict};
use preconditions::Preconditions;
use self_config::{Acquisition, Tasks, Verification};
use serde::Serialize;
use short_game::ShortGame;
use std::collections::BTreeMap;
use std::sync::Arc;
use telemetry::*;
use tick_context::{Requests, TickContext};
use tick_report::{Fused, PrimitiveOutputs};

/// What the active abstract behaviour asks of the drive this tick.
enum BehaviorOutput {
    /// A fused trajectory, turned into speed and turn.
    Trajectory(Vector2),
    /// A command fusion cannot express (backing straight up).
    Direct(DriveCommand),
}

/// How far `Controller::choose` got: a stop (held, ended, or the mission
/// ends now), or an abstract behaviour to run once the observing
/// behaviours updated.
enum Chosen {
    Stop(TickOutput),
    Run { behavior: AbstractBehavior, dt: f64 },
}

/// What telemetry shows of an abstract behaviour that ran to a command.
struct Ran {
    behaviors: Vec<BehaviorTelemetry>,
    fused: Vector2,
}

pub struct Controller {
    params: ControllerParams,
    actuator: ActuatorConfig,
    weights: Weights,
    tasks: Tasks,
    mission: MissionBrief,
    pose_estimator: PoseEstimator,
    waypoint_attract: WaypointAttract,
    waypoint_tracker: WaypointTracker,
    descent_wind: DescentWind,
    landing_forecast: LandingForecast,
    /// Metres and seconds driven on the way out (the time budget's speed).
    cruise: (f64, f64),
    astar: AStarSearchMap,
    sonar_wander: SonarWander,
    camera_attract: CameraAttract,
    arm_pickup: ArmPickup,
    long_game_out: LongGameOut,
    short_game: ShortGame,
    long_game_home: LongGameHome,
    basket_empty_since: Option<f64>,
    /// Since when the basket has read full with nothing grabbed.
    basket_full_unasked_since: Option<f64>,
    /// The basket switch reads full with nothing grabbed: stuck closed.
    basket_stuck: bool,
    /// Where the beacon was when the basket last read the CanSat lost.
    basket_lost_beacon: Option<Point>,
    /// The beacon was carried on with the rover after the basket read
    /// empty: the switch is stuck open, and its "empty" means nothing.
    basket_stuck_open: bool,
    pose: Option<Pose>,
    pre: Preconditions,
    cansat_acquired: bool,
    dwell_since: Option<f64>,
    /// Since when the estimate has been within `at_flag_m` of the flag.
    at_flag_since: Option<f64>,
    active: Option<AbstractBehavior>,
    last_cmd: DriveCommand,
    last_tick: Option<f64>,
    phases: Vec<Phase>,
    needed_missing_since: Option<f64>,
    estop: bool,
    /// The team asked for A* (self-configuration may have found no map yet).
    requested_astar: bool,
    hold: bool,
    aborted: bool,
    end: Option<EndReason>,
    now: f64,
    /// What the team asked for (self-configuration runs again on it when
    /// a device is lost mid-mission).
    requested: TaskRequest,
    fence: FenceGuard,
    /// Why the CanSat was given up, once it was: the rover goes home.
    given_up: Option<Reason>,
    /// A device lost before the pickup: whatever the rover then believes
    /// it acquired, it came back without a confirmed CanSat.
    lost_cause: Option<Reason>,
    /// Since when the planner has found no path to the current goal.
    no_path_since: Option<f64>,
    /// When the camera or arm (needed) was first seen failed or silent.
    lost_since: BTreeMap<DeviceKind, f64>,
    /// Since when the carried CanSat's beacon has been far from the rover.
    aboard_far_since: Option<f64>,
    /// Mission time the CanSat was believed acquired.
    acquired_at: Option<f64>,
    /// The flag turned out unreachable: the mission ends stranded.
    home_unreachable: bool,
    /// The last position estimated (kept when the pose goes stale).
    last_position: Option<Point>,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("active", &self.active)
            .field("pre", &self.pre)
            .finish_non_exhaustive()
    }
}

impl Controller {
    pub fn new(cfg: &RoverConfig, tasks: Tasks, mission: MissionBrief) -> Self {
        let planner_map = if tasks.planner {
            mission.map.clone()
        } else {
            None
        };
        let cansat_acquired = abstract_behaviors::acquisition_assumed_at_start(&tasks);
        if cansat_acquired {
            tracing::info!(target: "controller", "the CanSat is not part of this mission: cansat_acquired is set from the start");
        }
        Self {
            params: cfg.controller.clone(),
            actuator: cfg.actuator.clone(),
            weights: cfg.weights.clone(),
            pose_estimator: {
                let mut p = PoseEstimator::new(cfg.pose_estimator.clone(), mission.zone);
                // Without a compass there is nothing to check (and no
                // reading would ever end the hold).
                if let Some(bearing) = mission.start_bearing_deg.filter(|_| tasks.localization) {
                    p.set_start_bearing(bearing);
                }
                p
            },
            waypoint_attract: WaypointAttract::new(cfg.waypoint_attract.clone()),
            waypoint_tracker: WaypointTracker::new(
                cfg.waypoint_tracker.clone(),
                mission.zone,
                mission.ground_alt_m,
            ),
            descent_wind: DescentWind::new(cfg.descent_wind.clone()),
            landing_forecast: LandingForecast::new(),
            cruise: (0.0, 0.0),
            astar: AStarSearchMap::new(cfg.astar_search_map.clone(), planner_map),
            camera_attract: CameraAttract::new(cfg.camera_attract.clone()),
            arm_pickup: ArmPickup::new(cfg.arm_pickup.clone()),
            long_game_out: LongGameOut::new(),
            short_game: ShortGame::new(cfg.approach.clone()),
            long_game_home: LongGameHome::new(),
            basket_empty_since: None,
            basket_full_unasked_since: None,
            basket_stuck: false,
            basket_lost_beacon: None,
            basket_stuck_open: false,
            sonar_wander: SonarWander::new(
                cfg.sonar_wander.clone(),
                rng_for(mission.seed, "sonar_wander"),
            ),
            tasks,
            mission,
            pose: None,
            pre: Preconditions::default(),
            cansat_acquired,
            dwell_since: None,
            at_flag_since: None,
            active: None,
            last_cmd: DriveCommand::STOP,
            last_tick: None,
            phases: Vec::new(),
            needed_missing_since: None,
            estop: false,
            requested_astar: cfg.tasks.astar,
            hold: false,
            aborted: false,
            end: None,
            now: 0.0,
            requested: cfg.tasks.clone(),
            fence: FenceGuard::new(cfg.fence.clone()),
            given_up: None,
            lost_cause: None,
            no_path_since: None,
            lost_since: BTreeMap::new(),
            aboard_far_since: None,
            acquired_at: None,
            home_unreachable: false,
            last_position: None,
        }
    }

    pub fn tasks(&self) -> &Tasks {
        &self.tasks
    }

    pub fn phases(&self) -> &[Phase] {
        &self.phases
    }

    /// The abstract behaviour now active (1, 2, 3), none before the first
    /// running tick and after the end.
    pub fn active_behavior(&self) -> Option<u8> {
        self.active.map(|b| b.number())
    }

    pub fn preconditions(&self) -> Preconditions {
        self.pre
    }

    pub fn cansat_acquired(&self) -> bool {
        self.cansat_acquired
    }

    /// Why the CanSat was given up, if it was.
    pub fn given_up(&self) -> Option<Reason> {
        self.given_up.or(self.lost_cause)
    }

    /// The outcome by the controller's own belief, once the mission ended.
    pub fn verdict(&self) -> Option<Verdict> {
        self.end.map(|e| verdict_of(e, self.given_up()))
    }

    /// Ticks on which the fence guard overrode the command.
    pub fn fence_interventions(&self) -> u64 {
        self.fence.interventions
    }

    /// Arm cycles started so far.
    pub fn pickup_attempts(&self) -> u32 {
        self.short_game.attempts()
    }

    pub fn pose(&self) -> Option<Pose> {
        self.pose
    }

    /// The last position the rover estimated, even once its pose is stale.
    pub fn last_position(&self) -> Option<Point> {
        self.last_position
    }

    /// The flag the rover returns to, in the mission's UTM frame.
    pub fn flag(&self) -> Option<Point> {
        self.mission.flag
    }

    pub fn tracker(&self) -> &WaypointTracker {
        &self.waypoint_tracker
    }

    pub fn planner(&self) -> &AStarSearchMap {
        &self.astar
    }

    /// Latches (or clears) the emergency stop: while latched every tick
    /// commands a stop and no behaviour advances; estimators keep tracking.
    pub fn set_estop(&mut self, latched: bool) {
        if latched != self.estop {
            if latched {
                tracing::warn!(target: "controller", event = Event::EstopLatched.name(), "E-STOP latched");
            } else {
                tracing::info!(target: "controller", event = Event::EstopCleared.name(), "E-STOP cleared");
            }
        }
        self.estop = latched;
    }

    /// Swaps the no-go map while the mission runs (the Map Tool's
    /// "activate"): the planner re-plans on it at the next tick.
    pub fn set_map(&mut self, map: Arc<Map>, name: String) {
        tracing::info!(target: "controller", map = %name, version = map.version, blocked_cells = map.grid.blocked_count(), "map activated: re-planning");
        if self.mission.map.as_ref().is_none_or(|m| m.zone != map.zone) {
            tracing::warn!(target: "controller", "the new map's UTM zone differs from the mission's: positions keep the mission's zone");
        }
        self.mission.map = Some(map.clone());
        self.mission.map_name = Some(name);
        if self.requested_astar && self.tasks.localization {
            if !self.tasks.planner {
                tracing::info!(target: "self_config", "a map arrived: A* now plans around its no-go zones");
            }
            self.tasks.planner = true;
        }
        self.astar.set_map(self.tasks.planner.then_some(map));
    }

    /// Holds the rover still (a paused or not yet started mission).
    pub fn set_hold(&mut self, hold: bool) {
        if hold != self.hold {
            tracing::info!(target: "controller", hold, "hold");
        }
        self.hold = hold;
    }

    /// Ends the mission at the next tick.
    pub fn abort(&mut self) {
        self.aborted = true;
    }

    fn holding(&self) -> bool {
        self.estop || self.hold
    }

    /// One control tick: the decision and what telemetry shows of it.
    pub fn tick(&mut self, sensors: &Sensors, health: &[DeviceHealth]) -> TickReport {
        let mut outputs = PrimitiveOutputs::default();
        let chosen = self.choose(sensors, health, &mut outputs);
        self.observe(sensors, &mut outputs);
        let (output, ran) = match chosen {
            Chosen::Stop(output) => (output, None),
            Chosen::Run { behavior, dt } => self.act(behavior, dt, sensors, &mut outputs),
        };
        let (behaviors, fused) = match ran {
            Some(ran) => (ran.behaviors, ran.fused),
            // No abstract behaviour ran (held, ended): every output inactive.
            None => (self.behavior_reports(None, &outputs), Vector2::ZERO),
        };
        TickReport {
            output,
            preconditions: self.pre,
            behaviors,
            fused,
        }
    }

    /// Thesis 3.2.1, in this one place: every primitive behaviour that
    /// observes updates on every tick, whichever abstract behaviour is
    /// active, held or not, so its output (and telemetry) is never stale.
    /// The estimators (pose, beacon tracker) ran in `choose`; here the
    /// blob reader (`camera_attract`), the sonar reader (`sonar_wander`)
    /// and `waypoint_attract` along the route it was given. What acts on
    /// the world (the arm) or costs much (a new A* search) is not here: the
    /// active abstract behaviour runs it.
    ///
    /// Two of them keep state that is more than an observation.
    /// `camera_attract`'s spiral search is a plan of motion: observing
    /// never moves its clock, only the short game's ticks do
    /// (`CameraAttract::advance_search`). `sonar_wander` breaks a tie
    /// between equal open regions with its seeded generator; the draw is
    /// part of its output, so it draws on every tick it sees a tie: the
    /// stream then follows what the sonar saw, not which abstract
    /// behaviour happened to be active.
    fn observe(&mut self, sensors: &Sensors, outputs: &mut PrimitiveOutputs) {
        outputs.camera = self.camera_attract.update(sensors);
        outputs.wander = self.sonar_wander.update(sensors);
        outputs.attract = self.waypoint_attract.update(self.pose);
    }

    /// The tick up to the observing behaviours: the estimators, the giving
    /// up checks, the beliefs and preconditions, the choice of an abstract
    /// behaviour, its `enter` when it just became active and its `aim`.
    fn choose(
        &mut self,
        sensors: &Sensors,
        health: &[DeviceHealth],
        outputs: &mut PrimitiveOutputs,
    ) -> Chosen {
        let now = sensors.now;
        self.now = now;
        let dt = self.last_tick.map_or(0.0, |t| (now - t).max(0.0));
        self.last_tick = Some(now);

        // Primitive behaviours that filter data. The pose is followed after
        // the end too, so the console shows where the rover stands and that
        // it has stopped (its speed comes from the command in force).
        self.pose_estimator.update(sensors, self.last_cmd);
        self.pose = self.pose_estimator.pose(now);
        if let Some(end) = self.end {
            return Chosen::Stop(TickOutput::stop(Some(end)));
        }
        if let Some(p) = self.pose {
            self.last_position = Some(p.position);
        }
        self.waypoint_tracker.update(sensors);
        self.descent_wind
            .observe(self.waypoint_tracker.last_known());
        self.landing_forecast
            .observe(self.waypoint_tracker.last_known());
        if !self.holding() && self.end.is_none() {
            self.check_lost_devices(health, now);
            self.check_time_budget(now);
            self.check_cansat_reachable();
            self.check_aboard(now);
        }
        self.update_preconditions(sensors, now);

        // Degradation (thesis 3.2.3): if what the mission needs stays gone.
        if let Some(reason) = self.check_devices(health, now) {
            return Chosen::Stop(self.finish(reason, now));
        }
        if self.aborted {
            let reason = if self.estop {
                EndReason::Estop
            } else {
                EndReason::Aborted
            };
            return Chosen::Stop(self.finish(reason, now));
        }
        // Held by the operator, or not off the start while the compass
        // disagrees with the bearing the team surveyed (start_heading).
        if self.holding() || self.pose_estimator.holding_at_start() {
            self.last_cmd = DriveCommand::STOP;
            return Chosen::Stop(TickOutput::stop(None));
        }

        let selection = abstract_behaviors::select(&self.pre, &self.tasks);
        let behavior = match selection {
            Selection::Finished => return Chosen::Stop(self.finish(EndReason::Completed, now)),
            Selection::NoBehavior => {
                tracing::error!(target: "controller", holding = %self.pre.holding(), "no abstract behaviour's preconditions hold");
                return Chosen::Stop(self.finish(EndReason::NoBehavior, now));
            }
            Selection::Active(b) => b,
        };
        let entering = self.active != Some(behavior);
        if entering {
            tracing::info!(target: "controller", event = Event::BehaviorChanged.name(), from = self.active.map(|b| b.number()), to = behavior.number(), holding = %self.pre.holding(), "abstract behaviour change");
            self.phases.push(Phase {
                behavior: behavior.number(),
                start_s: now,
            });
            self.active = Some(behavior);
        }
        self.run_abstract(behavior, Step::Aim { entering }, sensors, outputs);
        Chosen::Run { behavior, dt }
    }

    /// The active abstract behaviour's `update` with the observed outputs,
    /// then fusion, the fence guard and the actuator; `Some(Ran)` when it
    /// ran through to a command.
    fn act(
        &mut self,
        behavior: AbstractBehavior,
        dt: f64,
        sensors: &Sensors,
        outputs: &mut PrimitiveOutputs,
    ) -> (TickOutput, Option<Ran>) {
        let now = self.now;
        let output = self
            .run_abstract(behavior, Step::Update, sensors, outputs)
            .expect("update gives an output");
        if self.home_unreachable {
            return (self.finish(EndReason::FlagUnreachable, now), None);
        }
        // Reported before the fence guard's verdict can change a state.
        let behaviors = self.behavior_reports(Some(behavior), outputs);
        let (trajectory, cmd) = tick_budget::time(Stage::Fusion, || {
            let (trajectory, mut wanted) = match output {
                BehaviorOutput::Trajectory(t) => (t, trajectory_to_drive(t, &self.actuator)),
                BehaviorOutput::Direct(cmd) => (Vector2::ZERO, cmd),
            };
            // Slow turns while the heading comes from the GPS course: the
            // course is only seen while the rover moves.
            if let (Some(limit), true) = (
                self.pose_estimator.turn_limit(),
                behavior != AbstractBehavior::ShortGame,
            ) {
                if wanted != DriveCommand::STOP {
                    wanted.turn = wanted.turn.clamp(-limit, limit);
                    wanted.speed = wanted.speed.max(0.35);
                }
            }
            // Whatever was asked, never into a no-go cell.
            let map = self.mission.map.clone();
            let wanted = self.fence.guard(map.as_deref(), self.pose, wanted, now);
            let cmd = adjust_actuator_cmd(wanted, self.last_cmd, dt, &self.actuator);
            (trajectory, cmd)
        });
        self.check_fence_pressure(behavior, now);
        tracing::debug!(
            target: "controller",
            behavior = behavior.number(),
            fused_mag = trajectory.magnitude,
            fused_dir_deg = trajectory.direction.to_degrees(),
            speed = cmd.speed,
            turn = cmd.turn,
            "actuator command"
        );
        self.last_cmd = cmd;
        let output = TickOutput {
            drive: cmd,
            arm: outputs.arm,
            wants_camera: self.active == Some(AbstractBehavior::ShortGame)
                && self.short_game.wants_camera(),
            end: None,
        };
        let ran = Ran {
            behaviors,
            fused: trajectory,
        };
        (output, Some(ran))
    }

    /// How the active long game gets its route (none outside one).
    fn route_source(&self) -> RouteSource {
        match self.active {
            Some(AbstractBehavior::LongGameOut) => self.long_game_out.route_source(),
            Some(AbstractBehavior::LongGameHome) => self.long_game_home.route_source(),
            _ => RouteSource::None,
        }
    }

    fn weights_for(&self, behavior: AbstractBehavior) -> &BTreeMap<String, f64> {
        long_game::weights_for(&self.weights, behavior)
    }

    fn finish(&mut self, reason: EndReason, now: f64) -> TickOutput {
        if self.end.is_none() {
            let verdict = verdict_of(reason, self.given_up());
            tracing::info!(target: "controller", event = Event::MissionEnded.name(), outcome = verdict.outcome.name(), reason = verdict.reason.name(), t = now, "mission ends");
        }
        self.end = Some(reason);
        self.active = None;
        self.last_cmd = DriveCommand::STOP;
        TickOutput::stop(Some(reason))
    }
}

/// A random stream for one component, derived from the run's seed so that
/// adding a component never changes another's draws.
fn rng_for(seed: u64, component: &str) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    let salt = component.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ salt)
}
#[cfg(test)]
mod tests {
    use super::config::RoverConfig;
    use super::outcome::Outcome;
    use super::self_config::{infer, Resources};
    use super::*;
    use crate::devices::{BeaconReport, CompassReading, GpsFix, Reading};
    use crate::geo::LatLon;

    const ZONE: UtmZone = UtmZone {
        number: 11,
        letter: 'S',
    };
    const GROUND: f64 = 1230.0;

    fn config() -> RoverConfig {
        let text = include_str!("../../../configs/gps_cmps_beacon.toml");
        RoverConfig::from_toml(text, "gps_cmps_beacon.toml").expect("shipped config")
    }

    /// A long-game rover (drive, GPS, compass, beacon) with the shipped config.
    fn controller_with(flag: Point, map: Option<Arc<Map>>) -> Controller {
        controller_from(config(), flag, map)
    }

    fn controller_from(cfg: RoverConfig, flag: Point, map: Option<Arc<Map>>) -> Controller {
        let tasks = infer(&Resources {
            devices: [
                DeviceKind::Drive,
                DeviceKind::Gps,
                DeviceKind::Compass,
                DeviceKind::Beacon,
            ]
            .into_iter()
            .collect(),
            requested: cfg.tasks.clone(),
            map_loaded: map.is_some(),
            flag_known: true,
        });
        Controller::new(&cfg, tasks, brief(flag, map, None))
    }

    /// The mission of the tests: seed 1, in the map's zone (else `ZONE`).
    fn brief(flag: Point, map: Option<Arc<Map>>, time_limit_s: Option<f64>) -> MissionBrief {
        MissionBrief {
            zone: map.as_ref().map_or(ZONE, |m| m.zone),
            flag: Some(flag),
            ground_alt_m: GROUND,
            map,
            map_name: None,
            seed: 1,
            time_limit_s,
            start_bearing_deg: None,
        }
    }

    fn c_tasks(cfg: &RoverConfig) -> Tasks {
        infer(&Resources {
            devices: [
                DeviceKind::Drive,
                DeviceKind::Gps,
                DeviceKind::Compass,
                DeviceKind::Beacon,
            ]
            .into_iter()
            .collect(),
            requested: cfg.tasks.clone(),
            map_loaded: false,
            flag_known: true,
        })
    }

    fn controller(flag: Point) -> Controller {
        controller_with(flag, None)
    }

    fn sensors(now: f64, at: Point, bearing_deg: f64, beacon: Option<(Point, f64)>) -> Sensors {
        let ll = ZONE.to_lat_lon(at).expect("in zone");
        Sensors {
            now,
            gps: Some(Reading::valid(
                GpsFix {
                    position: ll,
                    alt_m: GROUND,
                    quality: 1,
                    sats: 9,
                    hdop: 0.9,
                },
                now,
            )),
            compass: Some(Reading::valid(CompassReading { bearing_deg }, now)),
            beacon: beacon.map(|(p, agl)| {
                Reading::valid(
                    BeaconReport {
                        position: ZONE.to_lat_lon(p).expect("in zone"),
                        alt_m: GROUND + agl,
                        packet: None,
                    },
                    now,
                )
            }),
            ..Sensors::default()
        }
    }

    fn origin() -> Point {
        ZONE.to_point(LatLon::new(39.79, -119.97))
            .expect("converts")
    }

    #[test]
    fn behaviour_1_follows_the_descent_toward_its_forecast_and_holds_near_it() {
        let o = origin();
        // Released 2 km east, drifting east at 8 m/s, sinking at 5 m/s
        // from 2500 m: forecast to land about 6 km east. The rover, facing
        // north, sets off turning right (negative) toward it.
        let mut c = controller(o);
        let mut last = None;
        for i in 0..100 {
            let t = i as f64 * 0.1;
            let at = Point::new(o.x + 2000.0 + 8.0 * t, o.y);
            last = Some(c.tick(&sensors(t, o, 0.0, Some((at, 2500.0 - 5.0 * t))), &[]));
        }
        let last = last.expect("ticked");
        let drive = last.output.drive;
        assert_eq!(c.tracker().state(), DataState::Tentative);
        assert!(!c.preconditions().beacon_good);
        assert!(drive.speed > 0.0 && drive.turn < 0.0, "{drive:?}");
        let status = c.telemetry(&last, Vec::new(), LoopFacts::default()).status;
        assert_eq!(status.code, "following_descent", "{}", status.text);
        assert!(status.text.contains("forecast to land"), "{}", status.text);
        // Sinking straight down 50 m away: the forecast is within the hold
        // distance, and the rover holds still.
        let mut c = controller(o);
        for i in 0..100 {
            let t = i as f64 * 0.1;
            let at = Point::new(o.x + 50.0, o.y);
            let out = c
                .tick(&sensors(t, o, 0.0, Some((at, 1000.0 - 5.0 * t))), &[])
                .output;
            assert_eq!(out.drive, DriveCommand::STOP, "tick {i}");
        }
    }

    #[test]
    fn behaviour_1_holds_still_until_the_beacon_is_good() {
        let o = origin();
        // The thesis's rover: no following of the descent.
        let mut cfg = config();
        cfg.controller.follow_descent = false;
        let mut c = controller_from(cfg, o, None);
        let cansat = Point::new(o.x + 500.0, o.y + 500.0);
        for i in 0..100 {
            let out = c
                .tick(
                    &sensors(i as f64 * 0.1, o, 0.0, Some((cansat, 2500.0))),
                    &[],
                )
                .output;
            assert_eq!(out.drive, DriveCommand::STOP, "tick {i}");
            assert_eq!(out.end, None);
        }
        assert_eq!(c.tracker().state(), DataState::Tentative);
        assert_eq!(
            c.phases(),
            &[Phase {
                behavior: 1,
                start_s: 0.0
            }]
        );
        // The CanSat comes down below the threshold: the rover sets off,
        // turning right (negative) toward the north-east from facing north.
        let mut last = None;
        for i in 100..130 {
            last = Some(c.tick(&sensors(i as f64 * 0.1, o, 0.0, Some((cansat, 100.0))), &[]));
        }
        let last = last.expect("ticked");
        let drive = last.output.drive;
        assert!(c.preconditions().beacon_good);
        assert!(drive.speed > 0.0 && drive.turn < 0.0, "{drive:?}");
        let t = c.telemetry(&last, Vec::new(), LoopFacts::default());
        assert_eq!(t.active_behavior, Some(1));
        assert_eq!(t.beacon.state, "GOOD");
        assert_eq!(t.planner.status, "idle", "no map: the planner never ran");
        assert_eq!(
            t.planner.path.len(),
            1,
            "the goal goes straight to waypoint_attract"
        );
    }

    #[test]
    fn dwell_at_the_estimate_then_home_then_finished() {
        let o = origin();
        let mut c = controller(o);
        let cansat = Point::new(o.x + 3.0, o.y);
        let mut t = 0.0;
        let mut tick = |c: &mut Controller, at: Point, beacon: Option<(Point, f64)>| {
            t += 0.1;
            c.tick(&sensors(t, at, 90.0, beacon), &[]).output
        };
        tick(&mut c, o, Some((cansat, 0.0)));
        assert!(c.preconditions().beacon_good && c.preconditions().at_cansat);
        for _ in 0..49 {
            let out = tick(&mut c, o, None);
            assert_eq!(
                out.drive,
                DriveCommand::STOP,
                "waiting at the CanSat holds still"
            );
        }
        assert!(!c.cansat_acquired());
        tick(&mut c, o, None);
        tick(&mut c, o, None);
        assert!(c.cansat_acquired(), "assumed after the dwell");
        // The rover is at the flag already, and has been since the first
        // tick: it finishes once its estimate has stayed there for the
        // settle time (the re-check), holding still until then.
        let settle_ticks = (config().controller.flag_settle_s * 10.0).round() as usize;
        let mut ended_at = None;
        for i in 52..settle_ticks + 10 {
            let out = tick(&mut c, o, None);
            if let Some(end) = out.end {
                assert_eq!(end, EndReason::Completed);
                ended_at = Some(i);
                break;
            }
            assert_eq!(
                out.drive,
                DriveCommand::STOP,
                "settling at the flag holds still"
            );
        }
        let ended_at = ended_at.expect("finishes after settling");
        assert!(
            (settle_ticks - 1..=settle_ticks + 1).contains(&ended_at),
            "finished at tick {ended_at}, settle {settle_ticks} ticks"
        );
        // Behaviour 3 (home) holds the rover at the flag while it settles.
        assert_eq!(
            c.phases().iter().map(|p| p.behavior).collect::<Vec<_>>(),
            vec![1, 3]
        );
    }

    #[test]
    fn a_needed_device_gone_too_long_ends_with_device_failure() {
        let o = origin();
        let mut c = controller(o);
        let failed = vec![DeviceHealth {
            name: "compass".into(),
            kind: DeviceKind::Compass,
            status: DeviceStatus::Failed,
            age_s: None,
            error: Some("port gone".into()),
            link: None,
        }];
        let mut end = None;
        for i in 0..1300 {
            let out = c
                .tick(&sensors(i as f64 * 0.1, o, 0.0, None), &failed)
                .output;
            assert_eq!(out.drive, DriveCommand::STOP);
            if out.end.is_some() {
                end = Some((i, out.end));
                break;
            }
        }
        let (i, reason) = end.expect("ends");
        assert_eq!(reason, Some(EndReason::DeviceFailure));
        assert!(
            (1200..=1202).contains(&i),
            "after the 120 s timeout: tick {i}"
        );
    }

    #[test]
    fn without_a_path_the_rover_holds_while_replanning_then_gives_the_cansat_up() {
        use crate::planner::{Bounds, Cell};
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.80,
            east: -119.95,
        };
        let mut map = Map::build("walled", vec![], bounds, 70.0).expect("map");
        let wall_x = map.grid.width() / 2;
        for y in 0..map.grid.height() {
            map.grid.set_blocked(Cell::new(wall_x, y), true);
        }
        let start = map.from_cell_coords((2.5, 2.5));
        let cansat = map.from_cell_coords((f64::from(wall_x) + 5.5, 2.5));
        let mut c = controller_with(start, Some(Arc::new(map)));
        assert!(c.tasks().planner);
        c.tick(&sensors(0.0, start, 90.0, Some((cansat, 10.0))), &[]);
        let mut t = 0.0;
        let mut plans_while_holding = 0;
        let mut last = None;
        while t < 29.0 {
            t += 0.1;
            let report = c.tick(&sensors(t, start, 90.0, None), &[]);
            assert_eq!(
                report.output.drive,
                DriveCommand::STOP,
                "holds still at {t:.1} s"
            );
            plans_while_holding = c.planner().plans();
            last = Some(report);
        }
        let tl = c.telemetry(&last.expect("ticked"), Vec::new(), LoopFacts::default());
        assert_eq!(tl.planner.status, "no_path");
        assert!(
            tl.planner.path.is_empty(),
            "never a straight line: {:?}",
            tl.planner.path
        );
        assert!(
            plans_while_holding >= 10,
            "re-plans while holding: {plans_while_holding}"
        );
        assert_eq!(c.given_up(), None);
        for _ in 0..20 {
            t += 0.1;
            c.tick(&sensors(t, start, 90.0, None), &[]);
        }
        assert_eq!(c.given_up(), Some(Reason::CansatUnreachable));
        // At the flag already: home at once, without the CanSat, once the
        // estimate has stayed there the settle time (counted from the start).
        let settle = config().controller.flag_settle_s;
        let mut end = None;
        while end.is_none() && t < settle + 1.0 {
            t += 0.1;
            end = c.tick(&sensors(t, start, 90.0, None), &[]).output.end;
        }
        assert_eq!(end, Some(EndReason::Completed), "ended by {t} s");
        assert!(t >= settle, "not before the flag's re-check: {t} s");
        let v = c.verdict().expect("ended");
        assert_eq!(
            (v.outcome, v.reason),
            (Outcome::ReturnedWithoutCansat, Reason::CansatUnreachable)
        );
    }

    #[test]
    fn a_cansat_landed_in_a_zone_is_given_up_at_once() {
        use crate::planner::{Bounds, Cell};
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.80,
            east: -119.95,
        };
        let mut map = Map::build("zone", vec![], bounds, 70.0).expect("map");
        map.grid.set_blocked(Cell::new(10, 10), true);
        let start = map.from_cell_coords((2.5, 2.5));
        let cansat = map.from_cell_coords((10.5, 10.5));
        let mut c = controller_with(start, Some(Arc::new(map)));
        c.tick(&sensors(0.0, start, 90.0, Some((cansat, 100.0))), &[]);
        assert_eq!(c.given_up(), None, "still coming down");
        c.tick(&sensors(0.1, start, 90.0, Some((cansat, 0.0))), &[]);
        c.tick(&sensors(0.2, start, 90.0, None), &[]);
        assert_eq!(c.given_up(), Some(Reason::CansatUnreachable));
    }

    #[test]
    fn the_time_budget_sends_the_rover_home_in_time() {
        let o = origin();
        let flag = Point::new(o.x - 500.0, o.y);
        let cfg = config();
        let tasks = c_tasks(&cfg);
        let mut c = Controller::new(&cfg, tasks, brief(flag, None, Some(1000.0)));
        // 500 m from the flag at 2.5 m/s is 200 s, plus 40 s settling at
        // the flag and 30 s of margin.
        let need = 500.0 / cfg.controller.home_speed_mps
            + cfg.controller.flag_settle_s
            + cfg.controller.home_margin_s;
        let mut t = 0.0;
        while t < 1000.0 - need - 1.0 {
            c.tick(&sensors(t, o, 90.0, None), &[]);
            t += 1.0;
        }
        assert_eq!(c.given_up(), None);
        c.tick(&sensors(1000.0 - need + 0.5, o, 90.0, None), &[]);
        assert_eq!(c.given_up(), Some(Reason::TimeBudget));
        assert!(c.preconditions().abandoned);
        let last = c.tick(&sensors(1000.0 - need + 0.6, o, 90.0, None), &[]);
        assert_eq!(
            c.telemetry(&last, Vec::new(), LoopFacts::default())
                .active_behavior,
            Some(3),
            "heading home: {:?}",
            last.output
        );
    }

    #[test]
    fn the_reported_speed_is_zero_once_stopped() {
        let o = origin();
        let mut c = controller(o);
        let cansat = Point::new(o.x + 300.0, o.y);
        c.tick(&sensors(0.0, o, 90.0, Some((cansat, 10.0))), &[]);
        let mut t = 0.0;
        let mut tick = |c: &mut Controller| {
            t += 0.1;
            let last = c.tick(&sensors(t, o, 90.0, None), &[]);
            c.telemetry(&last, Vec::new(), LoopFacts::default())
                .rover
                .expect("a pose")
                .speed_mps
        };
        for _ in 0..50 {
            tick(&mut c);
        }
        assert!(tick(&mut c) > 0.5, "driving toward the CanSat");
        c.set_estop(true);
        // The first tick still accounts for the motion before the stop.
        tick(&mut c);
        assert_eq!(tick(&mut c), 0.0, "latched");
        c.set_estop(false);
        for _ in 0..30 {
            tick(&mut c);
        }
        assert!(tick(&mut c) > 0.0, "driving again");
        c.abort();
        tick(&mut c);
        assert!(c.end.is_some(), "aborted");
        assert_eq!(tick(&mut c), 0.0, "ended");
        assert_eq!(tick(&mut c), 0.0, "and stays so");
    }

    #[test]
    fn observing_behaviours_report_every_tick_and_are_inactive_while_held() {
        let o = origin();
        let mut c = controller(o);
        let cansat = Point::new(o.x + 300.0, o.y);
        c.tick(&sensors(0.0, o, 90.0, Some((cansat, 10.0))), &[]);
        let attract_of = |report: &TickReport| {
            report
                .behaviors
                .iter()
                .find(|b| b.name == "waypoint_attract")
                .cloned()
                .expect("reported")
        };
        let mut t = 0.1;
        let driving = c.tick(&sensors(t, o, 90.0, None), &[]);
        let attract = attract_of(&driving);
        assert!(attract.active && attract.weight > 0.0, "{attract:?}");
        assert_eq!(attract.magnitude, 1.0);
        c.set_estop(true);
        // Held: waypoint_attract still updates and reports its output
        // while nothing is fused: observed every tick, used or not.
        t += 0.1;
        let held = c.tick(&sensors(t, o, 90.0, None), &[]);
        assert_eq!(held.output, TickOutput::stop(None));
        let attract = attract_of(&held);
        assert!(!attract.active, "held: nothing is fused");
        assert_eq!(attract.weight, 0.0);
        assert_eq!(attract.magnitude, 1.0, "observed while held");
        assert_eq!(attract.state, "TRACKING");
        assert!(
            held.behaviors
                .iter()
                .all(|b| !b.active || b.name == "waypoint_tracker"),
            "only the tracker counts as active: {:?}",
            held.behaviors
        );
    }

    #[test]
    fn estop_latches_a_stop_until_cleared() {
        let o = origin();
        let mut c = controller(o);
        let cansat = Point::new(o.x + 300.0, o.y);
        c.tick(&sensors(0.0, o, 90.0, Some((cansat, 10.0))), &[]);
        let mut t = 0.0;
        for _ in 0..50 {
            t += 0.1;
            c.tick(&sensors(t, o, 90.0, None), &[]);
        }
        assert!(c.last_cmd.speed > 0.0, "driving toward the CanSat");
        c.set_estop(true);
        t += 0.1;
        let last = c.tick(&sensors(t, o, 90.0, None), &[]);
        assert_eq!(
            last.output,
            TickOutput::stop(None),
            "stops at once, mission goes on"
        );
        assert!(c.telemetry(&last, Vec::new(), LoopFacts::default()).estop);
        for _ in 0..20 {
            t += 0.1;
            assert_eq!(
                c.tick(&sensors(t, o, 90.0, None), &[]).output.drive,
                DriveCommand::STOP
            );
        }
        c.set_estop(false);
        t += 0.1;
        let out = c.tick(&sensors(t, o, 90.0, None), &[]).output;
        assert!(
            out.drive.speed > 0.0 && out.drive.speed < 0.1,
            "resumes, slew-limited: {:?}",
            out.drive
        );
        c.abort();
        t += 0.1;
        assert_eq!(
            c.tick(&sensors(t, o, 90.0, None), &[]).output.end,
            Some(EndReason::Aborted)
        );
    }

    /// The complete rover (`configs/all.toml`, every device), carrying the
    /// CanSat from the start.
    fn carrying_rover(flag: Point) -> Controller {
        let text = include_str!("../../../configs/all.toml");
        let cfg = RoverConfig::from_toml(text, "all.toml").expect("shipped config");
        let tasks = infer(&Resources {
            devices: [
                DeviceKind::Drive,
                DeviceKind::Gps,
                DeviceKind::Compass,
                DeviceKind::Beacon,
                DeviceKind::Blobfinder,
                DeviceKind::Arm,
                DeviceKind::Basket,
            ]
            .into_iter()
            .collect(),
            requested: cfg.tasks.clone(),
            map_loaded: false,
            flag_known: true,
        });
        assert_eq!(tasks.verification, Verification::Basket);
        let mut c = Controller::new(&cfg, tasks, brief(flag, None, None));
        c.believe_acquired(0.0, "carried from the start");
        c
    }

    /// The basket reads empty from 1 s on while the rover drives 30 m east
    /// at 2 m/s; the beacon reports `beacon(t, rover)` each second.
    fn basket_reads_empty_on_the_way(beacon: impl Fn(f64, Point) -> Point) -> Controller {
        let o = origin();
        let mut c = carrying_rover(Point::new(o.x + 500.0, o.y));
        let mut lost_seen = false;
        for i in 0..=160 {
            let t = f64::from(i) * 0.1;
            let at = Point::new(o.x + 2.0 * t, o.y);
            let report = (i % 10 == 0).then(|| (beacon(t, at), 0.0));
            let mut s = sensors(t, at, 90.0, report);
            s.basket = Some(Reading::valid(t < 1.0, t));
            c.tick(&s, &[]);
            lost_seen |= !c.cansat_acquired();
        }
        assert!(lost_seen, "the empty basket was believed at first");
        c
    }

    #[test]
    fn a_basket_switch_stuck_open_is_found_out_by_the_beacon_moving_with_the_rover() {
        // The CanSat is aboard: its beacon follows the rover.
        let c = basket_reads_empty_on_the_way(|_, rover| Point::new(rover.x, rover.y + 1.0));
        assert!(c.cansat_acquired(), "believed aboard again");
        assert!(c.basket_stuck_open);
        // It fell out where the basket first read empty: its beacon stays.
        let o = origin();
        let fell_at = Point::new(o.x + 2.0, o.y);
        let c = basket_reads_empty_on_the_way(|_, _| fell_at);
        assert!(!c.cansat_acquired(), "a CanSat lying still is still lost");
        assert!(!c.basket_stuck_open);
    }
}
