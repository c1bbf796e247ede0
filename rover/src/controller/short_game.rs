//! Abstract behaviour 2, the short game (thesis 3.2.2.2): camera_attract
//! drives up to the parachute (waypoint_attract toward the beacon's
//! estimate helps while the blob is out of sight), armPickup picks it up,
//! and the pickup is confirmed before the controller believes it
//! (thesis 4.2). Without an arm the rover stops at the blob, waits and
//! assumes it acquired; without a drive it tracks in place.

use super::long_game::abstract_fuse;
use super::self_config::{Acquisition, Verification};
use super::tick_report::PrimitiveOutputs;
use super::{BehaviorOutput, Controller};
use crate::behaviors::arm_pickup::PickupState;
use crate::behaviors::camera_attract::TrackingState;
use crate::controller::abstract_behaviors::AbstractBehavior;
use crate::devices::{DriveCommand, Sensors};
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

impl Controller {
    pub(super) fn start_short_game(&mut self, now: f64) {
        self.short_phase = ShortGamePhase::Tracking { since: now };
        self.camera_attract.reset();
        self.arm_pickup.reset();
    }

    pub(super) fn short_game(
        &mut self,
        sensors: &Sensors,
        now: f64,
        outputs: &mut PrimitiveOutputs,
    ) -> BehaviorOutput {
        let camera = if self.tasks.acquisition == Acquisition::ArmInPlace {
            Vector2::ZERO
        } else {
            self.camera_attract.update(sensors)
        };
        // Toward the beacon's estimate, so the search leans the right way.
        let estimate = self.waypoint_tracker.goal().map(|e| e.position);
        let attract = match (estimate, self.pose) {
            (Some(goal), Some(_)) => {
                self.waypoint_attract.set_route(vec![goal]);
                self.waypoint_attract.update(self.pose)
            }
            _ => Vector2::ZERO,
        };
        outputs.camera = camera;
        outputs.attract = attract;
        let hold = BehaviorOutput::Trajectory(Vector2::ZERO);
        let c = self.params.clone();
        match self.short_phase {
            ShortGamePhase::Tracking { since } => {
                let reached = self.camera_attract.state() == TrackingState::Reached;
                let out_of_time = now - since >= c.short_game_timeout_s;
                let begin = match self.tasks.acquisition {
                    Acquisition::ArmInPlace => true,
                    Acquisition::TrackInPlace => reached || out_of_time,
                    _ => reached,
                };
                if !begin {
                    if !self.tasks.short_game {
                        return hold; // no drive: tracking only
                    }
                    let fused = abstract_fuse(
                        &[("camera_attract", camera), ("waypoint_attract", attract)],
                        self.weights_for(AbstractBehavior::ShortGame),
                    );
                    return BehaviorOutput::Trajectory(Vector2::new(
                        fused.magnitude.min(self.camera_attract.speed_limit()),
                        fused.direction,
                    ));
                }
                if self.tasks.pickup_with_arm {
                    self.pickup_attempts += 1;
                    tracing::info!(target: "controller", attempt = self.pickup_attempts, reached, "at the blob: picking up");
                    self.arm_pickup.reset();
                    self.short_phase = ShortGamePhase::Picking;
                } else {
                    tracing::info!(target: "controller", reached, "at the blob without an arm: stopping to wait");
                    self.short_phase = ShortGamePhase::Dwelling { since: now };
                }
                hold
            }
            ShortGamePhase::Picking => {
                outputs.arm = self.arm_pickup.update(sensors, true);
                match self.arm_pickup.state() {
                    PickupState::Done => {
                        self.camera_attract.reset();
                        self.short_phase = ShortGamePhase::Verifying {
                            since: now,
                            parachute_seen: false,
                        };
                    }
                    PickupState::Fault => {
                        tracing::warn!(target: "controller", "arm fault during pickup: backing off to try again");
                        self.pickup_failed(now);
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
                    || self
                        .camera_attract
                        .current()
                        .is_some_and(|t| t.fresh && self.camera_attract.looks_close(&t));
                self.short_phase = ShortGamePhase::Verifying {
                    since,
                    parachute_seen: seen,
                };
                let basket = sensors.basket.as_ref().filter(|r| r.valid).map(|r| r.value);
                let decided = match self.tasks.verification {
                    Verification::Basket if basket == Some(true) => Some(true),
                    Verification::Basket => (now - since >= c.verify_s).then_some(false),
                    Verification::Camera => (now - since >= c.verify_s).then_some(!seen),
                    Verification::TrustArm => Some(true),
                };
                match decided {
                    Some(true) => self.believe_picked_up(now, "pickup confirmed"),
                    Some(false) if self.tasks.acquisition == Acquisition::TrackInPlace => {
                        // A rover that cannot move has nothing else to try.
                        tracing::warn!(target: "controller", "pickup not confirmed; a rover without a drive cannot try again");
                        self.believe_picked_up(now, "tracking in place is all this rover can do");
                    }
                    Some(false) => {
                        tracing::warn!(target: "controller", verification = self.tasks.verification.name(), attempt = self.pickup_attempts, "pickup failed: the CanSat is not aboard");
                        self.pickup_failed(now);
                    }
                    None => {}
                }
                hold
            }
            ShortGamePhase::BackingOff { since } => {
                if now - since >= c.backoff_s || !self.tasks.short_game {
                    self.start_short_game(now);
                    return hold;
                }
                // Back off along an arc, alternating sides, so the next
                // approach comes from another side of the parachute.
                let side = if self.pickup_attempts.is_multiple_of(2) {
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
                    self.believe_picked_up(now, "no arm: assuming the CanSat is acquired");
                }
                hold
            }
        }
    }

    /// A pickup that did not take: back off and try again from another
    /// side, up to `max_pickup_attempts`; then give the CanSat up.
    fn pickup_failed(&mut self, now: f64) {
        if self.pickup_attempts >= self.params.max_pickup_attempts {
            tracing::warn!(target: "controller", attempts = self.pickup_attempts, "pickup failed as many times as allowed");
            self.give_up(super::outcome::Reason::PickupFailed, now);
            self.start_short_game(now);
            return;
        }
        self.short_phase = ShortGamePhase::BackingOff { since: now };
    }

    /// The pickup is believed done: the belief, and the short game ready
    /// for a CanSat that is lost again.
    fn believe_picked_up(&mut self, now: f64, why: &str) {
        self.believe_acquired(now, why);
        self.start_short_game(now);
    }
}
