//! Abstract behaviour 2, the short game (thesis 3.2.2.2): camera_attract
//! drives up to the parachute (waypoint_attract toward the beacon's
//! estimate helps while the blob is out of sight), armPickup picks it up,
//! and the pickup is confirmed before the controller believes it
//! (thesis 4.2). Without an arm the rover stops at the blob, waits and
//! assumes it acquired; without a drive it tracks in place.
//!
//! With an arm, a drive and the wind known from the descent, the rover does
//! not grab at the canopy: the can lies upwind of it (`can_approach`). Once
//! the canopy is in sight and near, the rover drives round to a stand-off
//! point upwind of it, faces it, and sweeps toward it along the wind line,
//! grabbing at each range of the sweep, the farthest first. A sweep that
//! finds nothing counts as one failed try; the next comes along a line
//! turned to one side, then the other.

use super::abstract_behaviors::AbstractBehavior;
use super::can_approach::{self, ApproachConfig};
use super::long_game::{abstract_fuse, weights_for};
use super::outcome::Reason;
use super::self_config::{Acquisition, Verification};
use super::tick_context::TickContext;
use super::BehaviorOutput;
use crate::behaviors::arm_pickup::PickupState;
use crate::behaviors::camera_attract::TrackingState;
use crate::behaviors::pose_estimator::Pose;
use crate::devices::DriveCommand;
use crate::geo::{wrap_angle, Point, Vector2};

/// Longest drive to the stand-off point before starting over, s.
const STANDOFF_TIMEOUT_S: f64 = 90.0;
/// Longest turn at the stand-off point looking for the canopy, s.
const FACING_TIMEOUT_S: f64 = 20.0;
/// The canopy counts as ahead within this bearing.
const FACING_TOLERANCE_RAD: f64 = 0.06;
/// A bearing this large gets the full turn command.
const FACING_FULL_TURN_RAD: f64 = 0.6;
/// At the stand-off point, a canopy this far off the line's heading sends
/// the rover round to the line again (at most `MAX_REALIGNS` times).
const ALIGN_TOLERANCE_RAD: f64 = 0.14;
const MAX_REALIGNS: u32 = 3;
/// Driving round to the stand-off point: at most this share of top speed...
const STANDOFF_SPEED: f64 = 0.4;
/// ...slowing over this last distance to it, m.
const STANDOFF_SLOWDOWN_M: f64 = 4.0;
/// A blob ranged farther than this from the beacon's estimate is not the
/// canopy (the estimate is good to a few metres), m.
const CANOPY_FROM_BEACON_M: f64 = 15.0;
/// Stand-off points in a row without facing the canopy that end the
/// upwind approach for this entry.
const MAX_FACING_TIMEOUTS: u32 = 3;
/// The basket must read full this long to confirm a pickup, s.
const BASKET_CONFIRM_S: f64 = 0.5;
/// Re-entered within this distance of the canopy last measured, the short
/// game keeps it (the same CanSat: a bounce of the basket switch, or a
/// CanSat fallen out just after the pickup), m.
const CANOPY_KEPT_WITHIN_M: f64 = 20.0;
/// The sweep starts at least this far beyond its first grab range, m.
const BACK_UP_MARGIN_M: f64 = 0.5;
/// The sweep's last grab is made at this range from the canopy's centre, m
/// (the arm reaches 0.8 m: a can under the canopy's near half).
const FINAL_GRAB_M: f64 = 0.7;
/// Creeping to the next grab this long ends the sweep (no grab range came), s.
const SWEEP_STAGE_TIMEOUT_S: f64 = 60.0;
/// The canopy out of sight this long ends the sweep, s.
const SWEEP_LOST_S: f64 = 5.0;
/// Relearning the compass: turning away from the canopy this long at the
/// distrusted compass's slow turn (about 180 degrees)...
const RELEARN_TURN_S: f64 = 10.0;
/// ...then straight on at this share of top speed...
const RELEARN_SPEED: f64 = 0.5;
/// ...for at most this long in all, s (three agreeing windows of 5 s).
const RELEARN_TIMEOUT_S: f64 = 45.0;
/// Relearning the compass is tried this many times per short game entry.
const MAX_RELEARNS: u32 = 2;

/// Where the short game is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShortGamePhase {
    /// Finding and approaching the blob.
    Tracking { since: f64 },
    /// The arm's cycle is running.
    Picking,
    /// Cycle done: checking the CanSat is aboard.
    Verifying { since: f64, parachute_seen: bool },
    /// A failed pickup: backing off before approaching again.
    BackingOff { since: f64 },
    /// No arm: stopped at the blob, waiting before assuming it acquired.
    Dwelling { since: f64 },
    /// Driving round to the stand-off point upwind of the canopy, by way
    /// of `detour` when the canopy is in the way (both odometry frame).
    StandingOff {
        standoff: Point,
        detour: Option<Point>,
        since: f64,
    },
    /// At the stand-off point: turning to face the canopy.
    Facing { since: f64 },
    /// Creeping at the canopy, to grab when it is `next_grab_m` away
    /// (0: where it counts as reached).
    Sweeping { next_grab_m: f64, since: f64 },
    /// The compass is distrusted: turning away, then driving straight,
    /// until `heading_check` trusts it again. The upwind approach places
    /// the canopy by the heading, and a heading carried through minutes of
    /// creeping and turning in place drifts by tens of degrees.
    RelearningCompass { since: f64 },
}

impl ShortGamePhase {
    pub fn name(&self) -> &'static str {
        match self {
            ShortGamePhase::Tracking { .. } => "TRACKING",
            ShortGamePhase::Picking => "PICKING",
            ShortGamePhase::Verifying { .. } => "VERIFYING",
            ShortGamePhase::BackingOff { .. } => "BACKING_OFF",
            ShortGamePhase::Dwelling { .. } => "DWELLING",
            ShortGamePhase::StandingOff { .. } => "STANDING_OFF",
            ShortGamePhase::Facing { .. } => "FACING",
            ShortGamePhase::Sweeping { .. } => "SWEEPING",
            ShortGamePhase::RelearningCompass { .. } => "RELEARNING_COMPASS",
        }
    }
}

/// Abstract behaviour 2: its phase, the pickup attempts so far and, when
/// it comes at the can from upwind, where the canopy lies.
#[derive(Debug)]
pub(super) struct ShortGame {
    approach: ApproachConfig,
    phase: ShortGamePhase,
    /// Arm cycles started.
    attempts: u32,
    /// Tries that failed (an arm cycle, or a whole sweep of them).
    failures: u32,
    /// The canopy's last measured place, odometry frame (`Pose::odometry`).
    canopy: Option<Point>,
    /// The heading of the current sweep's line (toward the canopy).
    sweep_heading: f64,
    /// Times the current line was driven round to again, its canopy
    /// measured off it from the stand-off point.
    realigns: u32,
    /// When the current sweep stage (creeping to the next grab) began.
    stage_started: f64,
    /// The sweep range of the grab under way, and the blob's area then.
    sweep_grab: Option<(f64, u32)>,
    /// Distance driven while sweeping, m (for reckoning the range).
    odometer_m: f64,
    /// The canopy's last measured range, and the odometer then.
    range_fix: Option<(f64, f64)>,
    /// Since when the basket has read full while verifying.
    basket_full_since: Option<f64>,
    /// Stand-off points in a row from which the canopy was not faced.
    facing_timeouts: u32,
    /// Compass relearning drives made this entry.
    relearns: u32,
    /// The upwind approach was given up for this entry: the canopy could
    /// not be faced from its stand-off points (a blobfinder whose ranges
    /// are off), so the rover drives at the blob as the thesis did.
    upwind_given_up: bool,
}

impl ShortGame {
    pub fn new(approach: ApproachConfig) -> Self {
        Self {
            approach,
            phase: ShortGamePhase::Tracking { since: 0.0 },
            attempts: 0,
            failures: 0,
            canopy: None,
            sweep_heading: 0.0,
            sweep_grab: None,
            realigns: 0,
            stage_started: 0.0,
            odometer_m: 0.0,
            range_fix: None,
            basket_full_since: None,
            facing_timeouts: 0,
            relearns: 0,
            upwind_given_up: false,
        }
    }

    pub fn phase(&self) -> ShortGamePhase {
        self.phase
    }

    /// Whether this phase looks at the camera. A frame costs (rendering
    /// one in the simulator, a capture on the rover), and while the arm
    /// cycles, the rover backs off or drives round to the stand-off point
    /// nothing in it changes what the short game does.
    pub fn wants_camera(&self) -> bool {
        !matches!(
            self.phase,
            ShortGamePhase::Picking
                | ShortGamePhase::BackingOff { .. }
                | ShortGamePhase::StandingOff { .. }
                | ShortGamePhase::Dwelling { .. }
                | ShortGamePhase::RelearningCompass { .. }
        )
    }

    /// Arm cycles started so far (kept across entries).
    pub fn attempts(&self) -> u32 {
        self.attempts
    }

    pub fn enter(&mut self, ctx: &mut TickContext) {
        ctx.reset_route();
        // A new entry may be for a CanSat dropped somewhere else; near the
        // canopy already measured it is the same one (and the rover may be
        // too near it to range it again).
        let near = self
            .canopy
            .zip(ctx.pose)
            .is_some_and(|(k, p)| p.odometry.distance(k) <= CANOPY_KEPT_WITHIN_M);
        if !near {
            self.canopy = None;
        }
        self.facing_timeouts = 0;
        self.relearns = 0;
        self.upwind_given_up = false;
        self.restart(ctx);
    }

    /// Tracking again from the start, the camera and arm reset.
    fn restart(&mut self, ctx: &mut TickContext) {
        self.phase = ShortGamePhase::Tracking { since: ctx.now };
        // The canopy's place is kept: it does not move, and a rover on top
        // of it cannot range it again.
        self.sweep_grab = None;
        self.range_fix = None;
        ctx.camera_attract.reset();
        ctx.arm_pickup.reset();
    }

    /// Whether this rover comes at the can from upwind: it has the arm, the
    /// drive and a pose, and the descent showed a wind.
    fn upwind_possible(&self, ctx: &TickContext) -> bool {
        self.approach.upwind
            && !self.upwind_given_up
            && ctx.tasks.pickup_with_arm
            && ctx.tasks.short_game
            && ctx.tasks.acquisition != Acquisition::ArmInPlace
            && ctx.wind.is_some()
            && ctx.pose.is_some()
    }

    /// The canopy's place from this tick's fresh blob, when its range shows.
    fn measure_canopy(&mut self, ctx: &TickContext) -> Option<f64> {
        let (pose, t) = (ctx.pose?, ctx.camera_attract.current().filter(|t| t.fresh)?);
        let hfov = ctx.camera_attract.hfov_deg();
        let range = can_approach::range_m(&t, hfov, self.approach.canopy_diameter_m)?;
        let at = can_approach::canopy_position(&pose, &t, &self.approach, hfov)?;
        if self.far_from_beacon(ctx, &pose, at) {
            return None;
        }
        self.canopy = Some(at);
        Some(range)
    }

    /// Whether a blob placed at `at` (odometry frame) lies too far from the
    /// CanSat's beacon to be its canopy: orange hills ranged as a canopy
    /// come out tens of metres off (the hard world's distractor, ranged at
    /// 8 m, sent the rover to stand off from a point 100 m from the can).
    fn far_from_beacon(&self, ctx: &TickContext, pose: &Pose, at: Point) -> bool {
        ctx.tracker.goal().is_some_and(|beacon| {
            can_approach::to_mission(pose, at).distance(beacon.position) > CANOPY_FROM_BEACON_M
        })
    }

    /// A fresh blob that ranges to far from the beacon: not the canopy.
    fn sees_a_distractor(&self, ctx: &TickContext) -> bool {
        let (Some(pose), Some(t)) = (ctx.pose, ctx.camera_attract.current().filter(|t| t.fresh))
        else {
            return false;
        };
        let hfov = ctx.camera_attract.hfov_deg();
        can_approach::canopy_position(&pose, &t, &self.approach, hfov)
            .is_some_and(|at| self.far_from_beacon(ctx, &pose, at))
    }

    /// Plans the next sweep (the `failures`th line) at the known canopy:
    /// off to its stand-off point.
    fn plan_sweep(&mut self, ctx: &mut TickContext) -> bool {
        let (Some(canopy), Some(wind), Some(pose)) = (self.canopy, ctx.wind, ctx.pose) else {
            return false;
        };
        self.sweep_heading =
            can_approach::sweep_heading(wind.downwind_heading(), self.failures, &self.approach);
        self.realigns = 0;
        self.go_round(ctx, canopy, pose.odometry);
        let seen_at = can_approach::to_mission(&pose, canopy);
        tracing::info!(
            target: "controller",
            sweep = self.failures + 1,
            canopy_x = seen_at.x,
            canopy_y = seen_at.y,
            line_bearing_deg = crate::geo::heading_to_bearing_deg(self.sweep_heading),
            wind_mps = wind.speed_mps(),
            "coming at the can from upwind of its canopy"
        );
        true
    }

    /// Off to the stand-off point of the current line, round the canopy
    /// when it is in the way.
    fn go_round(&mut self, ctx: &mut TickContext, canopy: Point, rover: Point) {
        let standoff = can_approach::standoff_point(canopy, self.sweep_heading, &self.approach);
        let route = can_approach::route_to_standoff(rover, canopy, standoff, &self.approach);
        let detour = (route.len() > 1).then(|| route[0]);
        ctx.camera_attract.reset();
        self.range_fix = None;
        self.phase = ShortGamePhase::StandingOff {
            standoff,
            detour,
            since: ctx.now,
        };
    }

    /// Starts an arm cycle (`sweep`: the sweep range it is made at).
    fn begin_pickup(&mut self, ctx: &mut TickContext, sweep: Option<f64>) {
        self.attempts += 1;
        let area = ctx.camera_attract.current().map_or(0, |t| t.blob.area);
        self.sweep_grab = sweep.map(|r| (r, area));
        tracing::info!(target: "controller", attempt = self.attempts, sweep_range_m = sweep, "picking up");
        ctx.arm_pickup.reset();
        self.phase = ShortGamePhase::Picking;
    }

    /// Before the observing behaviours update: `waypoint_attract` heads
    /// for the stand-off point while the rover drives round to it, else for
    /// the beacon's estimate, so the search leans the right way.
    pub fn aim(&mut self, ctx: &mut TickContext) {
        if let (
            ShortGamePhase::StandingOff {
                standoff, detour, ..
            },
            Some(pose),
        ) = (self.phase, ctx.pose)
        {
            let goal = can_approach::to_mission(&pose, detour.unwrap_or(standoff));
            ctx.waypoint_attract.set_route(vec![goal]);
            return;
        }
        match ctx.tracker.goal() {
            Some(estimate) => ctx.waypoint_attract.set_route(vec![estimate.position]),
            None => ctx.waypoint_attract.clear_route(),
        }
    }

    pub fn update(&mut self, ctx: &mut TickContext) -> BehaviorOutput {
        let now = ctx.now;
        // A rover without a camera (arm in place) has no blob to search for.
        let has_camera = ctx.tasks.acquisition != Acquisition::ArmInPlace;
        if has_camera && ctx.camera_attract.searching() {
            // The spiral's clock is the short game's: it runs on each of
            // its ticks without a blob, whatever the phase, so a pickup
            // or a back-off does not start the spiral over.
            ctx.camera_attract.advance_search(now);
        }
        let camera = if has_camera {
            ctx.outputs.camera
        } else {
            Vector2::ZERO
        };
        let attract = ctx.outputs.attract;
        let hold = BehaviorOutput::Trajectory(Vector2::ZERO);
        let c = ctx.params;
        match self.phase {
            ShortGamePhase::Tracking { since } => {
                let reached = ctx.camera_attract.state() == TrackingState::Reached;
                let out_of_time = now - since >= c.short_game_timeout_s;
                let begin = match ctx.tasks.acquisition {
                    Acquisition::ArmInPlace => true,
                    Acquisition::TrackInPlace => reached || out_of_time,
                    _ => reached,
                };
                if self.upwind_possible(ctx)
                    && ctx.heading_distrusted
                    && self.relearns < MAX_RELEARNS
                {
                    self.relearns += 1;
                    tracing::info!(target: "controller", attempt = self.relearns, "the compass is distrusted: driving away straight to relearn it before the upwind approach");
                    self.phase = ShortGamePhase::RelearningCompass { since: now };
                    return hold;
                }
                if self.upwind_possible(ctx) {
                    let range = self.measure_canopy(ctx);
                    tracing::trace!(target: "controller", range_m = range, "canopy range while tracking");
                    // Near, or too near to range but already placed.
                    let near =
                        range.map_or(self.canopy.is_some(), |r| r <= self.approach.plan_within_m);
                    if near && self.plan_sweep(ctx) {
                        return hold;
                    }
                    // Too near to range, and nowhere known: back up until
                    // its width shows (grabbing here would be the thesis's
                    // grab at the fabric).
                    let cut_by_bottom = ctx
                        .camera_attract
                        .current()
                        .is_some_and(|t| t.fresh && can_approach::cut_by_bottom(&t));
                    if range.is_none() && self.canopy.is_none() && cut_by_bottom {
                        return self.back_up();
                    }
                }
                if !begin {
                    if !ctx.tasks.short_game {
                        return hold; // no drive: tracking only
                    }
                    ctx.outputs.fused.camera = has_camera;
                    ctx.outputs.fused.attract = true;
                    let fused = abstract_fuse(
                        &[("camera_attract", camera), ("waypoint_attract", attract)],
                        weights_for(ctx.weights, AbstractBehavior::ShortGame),
                    );
                    return BehaviorOutput::Trajectory(Vector2::new(
                        fused.magnitude.min(ctx.camera_attract.speed_limit()),
                        fused.direction,
                    ));
                }
                if ctx.tasks.pickup_with_arm {
                    self.begin_pickup(ctx, None);
                } else {
                    tracing::info!(target: "controller", reached, "at the blob without an arm: stopping to wait");
                    self.phase = ShortGamePhase::Dwelling { since: now };
                }
                hold
            }
            ShortGamePhase::Picking => {
                ctx.outputs.arm = ctx.arm_pickup.update(ctx.sensors, true);
                match ctx.arm_pickup.state() {
                    PickupState::Done => {
                        ctx.camera_attract.reset();
                        self.basket_full_since = None;
                        self.phase = ShortGamePhase::Verifying {
                            since: now,
                            parachute_seen: false,
                        };
                    }
                    PickupState::Fault => {
                        tracing::warn!(target: "controller", "arm fault during pickup: backing off to try again");
                        self.pickup_failed(ctx);
                    }
                    _ => {}
                }
                hold
            }
            ShortGamePhase::Verifying {
                since,
                parachute_seen,
            } => {
                // The camera still sees a large blob in front: still on the ground.
                // In a sweep the canopy may be metres off and small: still
                // there at half the size it had at the grab is still there.
                let grab_area = self.sweep_grab.map(|(_, a)| a);
                let seen = parachute_seen
                    || ctx.camera_attract.current().is_some_and(|t| {
                        t.fresh
                            && (ctx.camera_attract.looks_close(&t)
                                || grab_area.is_some_and(|a| 2 * t.blob.area >= a))
                    });
                self.phase = ShortGamePhase::Verifying {
                    since,
                    parachute_seen: seen,
                };
                let basket = ctx
                    .sensors
                    .basket
                    .as_ref()
                    .filter(|r| r.valid)
                    .map(|r| r.value);
                // A switch that bounces reads "full" for a moment now and
                // then (a field run confirmed a grab on nothing that way,
                // then found the basket empty a second later): full must
                // hold for a while.
                match (basket == Some(true), self.basket_full_since) {
                    (true, None) => self.basket_full_since = Some(now),
                    (false, Some(_)) => self.basket_full_since = None,
                    _ => {}
                }
                let basket_full = self
                    .basket_full_since
                    .is_some_and(|t| now - t >= BASKET_CONFIRM_S);
                let decided = match ctx.tasks.verification {
                    Verification::Basket if basket_full => Some(true),
                    Verification::Basket => {
                        (now - since >= c.verify_s + BASKET_CONFIRM_S).then_some(false)
                    }
                    Verification::Camera => (now - since >= c.verify_s).then_some(!seen),
                    Verification::TrustArm => Some(true),
                };
                match decided {
                    Some(true) => self.believe_picked_up(ctx, "pickup confirmed"),
                    Some(false) if ctx.tasks.acquisition == Acquisition::TrackInPlace => {
                        // A rover that cannot move has nothing else to try.
                        tracing::warn!(target: "controller", "pickup not confirmed; a rover without a drive cannot try again");
                        self.believe_picked_up(ctx, "tracking in place is all this rover can do");
                    }
                    Some(false) => {
                        tracing::warn!(target: "controller", verification = ctx.tasks.verification.name(), attempt = self.attempts, "pickup failed: the CanSat is not aboard");
                        match self.sweep_grab.take() {
                            // The sweep goes on, one step nearer.
                            Some((range, _)) if range > 0.0 => {
                                self.stage_started = now;
                                self.phase = ShortGamePhase::Sweeping {
                                    next_grab_m: self.approach.next_grab(range).unwrap_or(0.0),
                                    since: now,
                                };
                            }
                            _ => self.pickup_failed(ctx),
                        }
                    }
                    None => {}
                }
                hold
            }
            ShortGamePhase::BackingOff { since } => {
                if now - since >= c.backoff_s || !ctx.tasks.short_game {
                    self.restart(ctx);
                    return hold;
                }
                // Back off along an arc, alternating sides, so the next
                // approach comes from another side of the parachute.
                let side = if self.attempts.is_multiple_of(2) {
                    1.0
                } else {
                    -1.0
                };
                let turning = now - since >= c.backoff_s * 0.5;
                BehaviorOutput::Direct(DriveCommand {
                    speed: if turning { 0.0 } else { -0.15 },
                    turn: if turning { 0.5 * side } else { 0.0 },
                })
            }
            ShortGamePhase::Dwelling { since } => {
                if now - since >= c.acquire_dwell_s {
                    self.believe_picked_up(ctx, "no arm: assuming the CanSat is acquired");
                }
                hold
            }
            ShortGamePhase::StandingOff {
                standoff,
                detour,
                since,
            } => self.stand_off(ctx, standoff, detour, since),
            ShortGamePhase::Facing { since } => self.face(ctx, since),
            ShortGamePhase::Sweeping { next_grab_m, since } => self.sweep(ctx, next_grab_m, since),
            ShortGamePhase::RelearningCompass { since } => {
                if !ctx.heading_distrusted || now - since >= RELEARN_TIMEOUT_S {
                    tracing::info!(target: "controller", trusted = !ctx.heading_distrusted, driven_s = now - since, "compass relearning drive ends");
                    self.restart(ctx);
                    return hold;
                }
                let turning = now - since < RELEARN_TURN_S;
                BehaviorOutput::Direct(DriveCommand {
                    speed: if turning { 0.0 } else { RELEARN_SPEED },
                    turn: if turning { 1.0 } else { 0.0 },
                })
            }
        }
    }

    /// Round to the stand-off point (by the detour first when there is one).
    fn stand_off(
        &mut self,
        ctx: &mut TickContext,
        standoff: Point,
        detour: Option<Point>,
        since: f64,
    ) -> BehaviorOutput {
        let Some(pose) = ctx.pose else {
            self.restart(ctx);
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        };
        if ctx.now - since > STANDOFF_TIMEOUT_S {
            tracing::warn!(target: "controller", "stand-off point not reached in time: tracking the blob again");
            self.restart(ctx);
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        }
        let a = &self.approach;
        let detour = detour.filter(|d| pose.odometry.distance(*d) > a.standoff_radius_m);
        if detour.is_none() && pose.odometry.distance(standoff) <= a.standoff_radius_m {
            self.phase = ShortGamePhase::Facing { since: ctx.now };
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        }
        if let ShortGamePhase::StandingOff { detour: d, .. } = &mut self.phase {
            *d = detour;
        }
        // Steered here in the odometry frame, not by waypoint_attract: its
        // arrival circle (1.5 m) is wider than the stand-off point's, and
        // its fixes wander by more than the point's size. `aim` still
        // gives it the point, so the console shows where the rover goes.
        let target = detour.unwrap_or(standoff);
        let direction = wrap_angle(pose.odometry.heading_to(target) - pose.heading);
        let magnitude = (pose.odometry.distance(target) / STANDOFF_SLOWDOWN_M)
            .clamp(a.sweep_speed, STANDOFF_SPEED);
        BehaviorOutput::Trajectory(Vector2::new(magnitude, direction))
    }

    /// At the stand-off point: turn in place until the canopy is ahead.
    fn face(&mut self, ctx: &mut TickContext, since: f64) -> BehaviorOutput {
        if ctx.now - since > FACING_TIMEOUT_S {
            self.facing_timeouts += 1;
            if self.facing_timeouts >= MAX_FACING_TIMEOUTS {
                tracing::warn!(target: "controller", stand_offs = self.facing_timeouts, "canopy not faced from its stand-off points: driving at the blob instead");
                self.upwind_given_up = true;
                self.restart(ctx);
            } else {
                tracing::warn!(target: "controller", "canopy not faced from the stand-off point in time: trying another line");
                self.pickup_failed(ctx);
            }
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        }
        let hfov = ctx.camera_attract.hfov_deg();
        let blob = ctx
            .camera_attract
            .current()
            .filter(|t| t.fresh && !self.sees_a_distractor(ctx));
        let mut range = None;
        let off = match (blob, ctx.pose) {
            (Some(t), _) => {
                range = self.measure_canopy(ctx);
                can_approach::bearing_rad(&t, hfov)
            }
            // Not in view yet: turn toward where it was measured.
            (None, Some(pose)) => self.canopy.map_or(0.0, |k| {
                wrap_angle(pose.odometry.heading_to(k) - pose.heading)
            }),
            (None, None) => 0.0,
        };
        if blob.is_some() && off.abs() <= FACING_TOLERANCE_RAD {
            // Seen from here, at a few metres, the canopy's place is better
            // known than from where the line was planned (its range then
            // was read off a few dozen pixels, and the pose has moved on).
            if let (Some(r), Some(pose), Some(canopy)) = (range, ctx.pose, self.canopy) {
                let off_line = wrap_angle(pose.odometry.heading_to(canopy) - self.sweep_heading);
                if off_line.abs() > ALIGN_TOLERANCE_RAD && self.realigns < MAX_REALIGNS {
                    self.realigns += 1;
                    tracing::info!(target: "controller", off_line_deg = off_line.to_degrees(), range_m = r, "off the sweep's line: driving round to it again");
                    self.go_round(ctx, canopy, pose.odometry);
                    return BehaviorOutput::Trajectory(Vector2::ZERO);
                }
            }
            // Too near to start the sweep (the can may be behind the
            // gripper already): back up. A canopy the bottom of the frame
            // cuts is too near to range at all.
            let cut_by_bottom = blob.is_some_and(|t| can_approach::cut_by_bottom(&t));
            let too_near = range.map_or(cut_by_bottom, |r| {
                r < self.approach.sweep_start_m + BACK_UP_MARGIN_M
            });
            if too_near {
                return self.back_up();
            }
            self.facing_timeouts = 0;
            self.phase = ShortGamePhase::Sweeping {
                next_grab_m: self.approach.sweep_start_m,
                since: ctx.now,
            };
            self.stage_started = ctx.now;
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        }
        BehaviorOutput::Direct(DriveCommand {
            speed: 0.0,
            turn: (off / FACING_FULL_TURN_RAD).clamp(-0.5, 0.5),
        })
    }

    /// Creep at the canopy, steering by its blob, and grab at each range.
    /// The range is read off the blob's width while the whole canopy is in
    /// view; nearer, where the bottom of the frame cuts it, it is reckoned
    /// from the last reading by the distance driven since.
    fn sweep(&mut self, ctx: &mut TickContext, next_grab_m: f64, since: f64) -> BehaviorOutput {
        let hold = BehaviorOutput::Trajectory(Vector2::ZERO);
        let driven = ctx.pose.map_or(0.0, |p| p.speed_mps.max(0.0)) / ctx.params.tick_hz;
        self.odometer_m += driven;
        let fresh = ctx.camera_attract.current().filter(|t| t.fresh);
        let measured = if fresh.is_some() {
            self.measure_canopy(ctx)
        } else {
            None
        };
        if let Some(r) = measured {
            self.range_fix = Some((r, self.odometer_m));
        }
        if fresh.is_some() {
            if let ShortGamePhase::Sweeping { since: s, .. } = &mut self.phase {
                *s = ctx.now;
            }
        }
        let range = measured.or_else(|| self.range_fix.map(|(r, at)| r - (self.odometer_m - at)));
        let reckoning_close = measured.is_none()
            && range.is_some_and(|r| r <= self.approach.sweep_end_m + self.approach.sweep_step_m);
        if fresh.is_none() && !reckoning_close && ctx.now - since > SWEEP_LOST_S {
            tracing::warn!(target: "controller", "canopy lost during the sweep");
            self.pickup_failed(ctx);
            return hold;
        }
        if ctx.now - self.stage_started > SWEEP_STAGE_TIMEOUT_S {
            tracing::warn!(target: "controller", next_grab_m, "sweep stalled: giving this line up");
            self.pickup_failed(ctx);
            return hold;
        }
        let hfov = ctx.camera_attract.hfov_deg();
        let range = match (range, fresh) {
            (Some(r), _) => r,
            // Cut by the bottom of the frame before any reading: as near as
            // the camera can tell.
            (None, Some(t)) if can_approach::cut_by_bottom(&t) => 0.0,
            // Cut by a side: turn toward it until the whole canopy shows.
            (None, Some(t)) => {
                return BehaviorOutput::Trajectory(Vector2::new(
                    self.approach.sweep_speed,
                    can_approach::bearing_rad(&t, hfov),
                ));
            }
            (None, None) => return hold,
        };
        let grab_at = if next_grab_m > 0.0 {
            next_grab_m
        } else {
            FINAL_GRAB_M
        };
        if range <= grab_at {
            tracing::debug!(target: "controller", range_m = range, measured = measured.is_some(), "sweep grab");
            self.begin_pickup(ctx, Some(next_grab_m));
            return hold;
        }
        // Steer by the blob while it shows (its centroid is good even when
        // the frame cuts it); straight on when it does not.
        ctx.outputs.fused.camera = fresh.is_some();
        let steer = fresh.map_or(0.0, |t| can_approach::bearing_rad(&t, hfov));
        BehaviorOutput::Trajectory(Vector2::new(self.approach.sweep_speed, steer))
    }

    /// Straight back at the creeping speed, to see the canopy whole again.
    fn back_up(&self) -> BehaviorOutput {
        BehaviorOutput::Direct(DriveCommand {
            speed: -self.approach.sweep_speed,
            turn: 0.0,
        })
    }

    /// A pickup that did not take: back off and try again from another
    /// side, up to `max_pickup_attempts`; then give the CanSat up.
    fn pickup_failed(&mut self, ctx: &mut TickContext) {
        self.failures += 1;
        self.sweep_grab = None;
        if self.failures >= ctx.params.max_pickup_attempts {
            tracing::warn!(target: "controller", attempts = self.attempts, tries = self.failures, "pickup failed as many times as allowed");
            ctx.requests.give_up = Some(Reason::PickupFailed);
            self.restart(ctx);
            return;
        }
        // Coming from upwind: the next sweep, along another line, from the
        // canopy already found (no need to back off: the route goes round).
        if self.upwind_possible(ctx) && self.plan_sweep(ctx) {
            return;
        }
        self.phase = ShortGamePhase::BackingOff { since: ctx.now };
    }

    /// The pickup is believed done: the controller takes the belief, and
    /// the short game is ready for a CanSat that is lost again.
    fn believe_picked_up(&mut self, ctx: &mut TickContext, why: &'static str) {
        ctx.requests.acquired = Some(why);
        self.restart(ctx);
    }
}
