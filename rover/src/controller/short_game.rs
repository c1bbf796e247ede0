//! Abstract behaviour 2, the short game (thesis 3.2.2.2): camera_attract
//! drives up to the parachute (waypoint_attract toward the beacon's
//! estimate helps while the blob is out of sight), armPickup picks it up,
//! and the pickup is confirmed before the controller believes it
//! (thesis 4.2). Without an arm the rover stops at the blob, waits and
//! assumes it acquired; without a drive it tracks in place.

use super::abstract_behaviors::AbstractBehavior;
use super::long_game::{abstract_fuse, weights_for};
use super::outcome::Reason;
use super::self_config::{Acquisition, Verification};
use super::tick_context::TickContext;
use super::BehaviorOutput;
use crate::behaviors::arm_pickup::PickupState;
use crate::behaviors::camera_attract::TrackingState;
use crate::devices::DriveCommand;
use crate::geo::Vector2;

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
}

impl ShortGamePhase {
    pub fn name(&self) -> &'static str {
        match self {
            ShortGamePhase::Tracking { .. } => "TRACKING",
            ShortGamePhase::Picking => "PICKING",
            ShortGamePhase::Verifying { .. } => "VERIFYING",
            ShortGamePhase::BackingOff { .. } => "BACKING_OFF",
            ShortGamePhase::Dwelling { .. } => "DWELLING",
        }
    }
}

/// Abstract behaviour 2: its phase and the pickup attempts so far.
#[derive(Debug)]
pub(super) struct ShortGame {
    phase: ShortGamePhase,
    attempts: u32,
}

impl ShortGame {
    pub fn new() -> Self {
        Self {
            phase: ShortGamePhase::Tracking { since: 0.0 },
            attempts: 0,
        }
    }

    pub fn phase(&self) -> ShortGamePhase {
        self.phase
    }

    /// Arm cycles started so far (kept across entries).
    pub fn attempts(&self) -> u32 {
        self.attempts
    }

    pub fn enter(&mut self, ctx: &mut TickContext) {
        ctx.reset_route();
        self.restart(ctx);
    }

    /// Tracking again from the start, the camera and arm reset.
    fn restart(&mut self, ctx: &mut TickContext) {
        self.phase = ShortGamePhase::Tracking { since: ctx.now };
        ctx.camera_attract.reset();
        ctx.arm_pickup.reset();
    }

    /// Before the observing behaviours update: `waypoint_attract` heads
    /// for the beacon's estimate, so the search leans the right way.
    pub fn aim(&mut self, ctx: &mut TickContext) {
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
                    self.attempts += 1;
                    tracing::info!(target: "controller", attempt = self.attempts, reached, "at the blob: picking up");
                    ctx.arm_pickup.reset();
                    self.phase = ShortGamePhase::Picking;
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
                let seen = parachute_seen
                    || ctx
                        .camera_attract
                        .current()
                        .is_some_and(|t| t.fresh && ctx.camera_attract.looks_close(&t));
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
                let decided = match ctx.tasks.verification {
                    Verification::Basket if basket == Some(true) => Some(true),
                    Verification::Basket => (now - since >= c.verify_s).then_some(false),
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
                        self.pickup_failed(ctx);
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
        }
    }

    /// A pickup that did not take: back off and try again from another
    /// side, up to `max_pickup_attempts`; then give the CanSat up.
    fn pickup_failed(&mut self, ctx: &mut TickContext) {
        if self.attempts >= ctx.params.max_pickup_attempts {
            tracing::warn!(target: "controller", attempts = self.attempts, "pickup failed as many times as allowed");
            ctx.requests.give_up = Some(Reason::PickupFailed);
            self.restart(ctx);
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
