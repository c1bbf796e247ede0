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
//! turned to one side, then the other. Those phases are in `upwind`; this
//! file holds the phases, the tracking and the pickup with its check.

use super::abstract_behaviors::AbstractBehavior;
use super::can_approach::{self, ApproachConfig};
use super::long_game::{abstract_fuse, weights_for};
use super::outcome::Reason;
use super::self_config::{Acquisition, Verification};
use super::tick_context::TickContext;
use super::BehaviorOutput;
use crate::behaviors::arm_pickup::PickupState;
use crate::behaviors::camera_attract::TrackingState;
use crate::devices::DriveCommand;
use crate::geo::{wrap_angle, Point, Vector2};
use upwind::MAX_RELEARNS;

mod upwind;

/// The basket must read full this long to confirm a pickup, s.
const BASKET_CONFIRM_S: f64 = 0.5;
/// Re-entered within this distance of the canopy last measured, the short
/// game keeps it (the same CanSat: a bounce of the basket switch, or a
/// CanSat fallen out just after the pickup), m.
const CANOPY_KEPT_WITHIN_M: f64 = 20.0;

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
    /// The turn off the downwind line of the line that found the can last,
    /// radians: the fan of lines is centred on it.
    line_turn: f64,
    /// The canopy's last measured place, odometry frame (`Pose::odometry`).
    canopy: Option<Point>,
    /// The range `canopy` was measured at, m: a place read off a few
    /// pixels tens of metres away is metres out.
    canopy_range_m: f64,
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
            line_turn: 0.0,
            canopy: None,
            canopy_range_m: f64::INFINITY,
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

    /// Whether an arm cycle or its check is under way: only then may the
    /// basket read full before the CanSat is believed aboard.
    pub fn grabbing(&self) -> bool {
        matches!(
            self.phase,
            ShortGamePhase::Picking | ShortGamePhase::Verifying { .. }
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
                    // Near, or not ranged this frame but already placed
                    // from near. A blob at a side of the frame has no
                    // range: the place measured just before it, from
                    // 37 m, was 8 m out (field seed 189 stood off from
                    // it three times, facing nothing).
                    let plan_within = self.approach.plan_within_m;
                    let placed_near = self.canopy.is_some() && self.canopy_range_m <= plan_within;
                    let near = range.map_or(placed_near, |r| r <= plan_within);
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
            ShortGamePhase::RelearningCompass { since } => self.relearn_compass(ctx, since),
        }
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
        // A compass distrusted since the line was planned turns the next
        // line with it (field seed 56: eight lines 26 deg off the wind
        // while the heading came from a GPS course that creeping cannot
        // give): tracking again, the short game first drives to relearn it.
        if self.upwind_possible(ctx) && ctx.heading_distrusted && self.relearns < MAX_RELEARNS {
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
        // A CanSat that falls out later is a new pickup with every try
        // (field seed 16 picked it up on its 12th line and had two tries
        // left for the next); its canopy lies off it as before, in the
        // same wind, so the first line is the one that worked, and the
        // next ones its neighbours (field seed 186 picked it up on the
        // line 16 deg left of the wind, the can 8.5 deg left; after it
        // fell out the fan went on to +16, -24, +24 ... and never came
        // back to -8 in 14 lines).
        if let (Some(_), Some(wind)) = (self.sweep_grab, ctx.wind) {
            self.line_turn = wrap_angle(self.sweep_heading - wind.downwind_heading());
        }
        self.failures = 0;
        self.restart(ctx);
    }
}
