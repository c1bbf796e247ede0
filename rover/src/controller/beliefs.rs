//! The mission's beliefs, updated each tick from the behaviours' outputs:
//! the CanSat acquired (by dwelling at the estimate without camera or arm),
//! lost again (the basket sensor empty); then the preconditions (thesis
//! 3.2.4) that choose the abstract behaviour are computed from them by the
//! pure `preconditions::compute`.

use super::*;

/// A basket reading full this long with nothing grabbed is stuck, s (a
/// bouncing switch reads full for a tick now and then).
const BASKET_STUCK_S: f64 = 3.0;
/// After the basket read the CanSat lost: a beacon seen this far from where
/// it was then...
const CARRIED_MOVED_M: f64 = 15.0;
/// ...and this near the rover, in a report this fresh, is aboard: it was
/// carried there. A CanSat that fell out lies still (a canopy drags it a
/// few metres at most), so its beacon does not follow the rover.
const CARRIED_BESIDE_M: f64 = 8.0;
const CARRIED_REPORT_AGE_S: f64 = 5.0;

impl Controller {
    /// The beliefs of this tick, then the preconditions from them.
    pub(super) fn update_preconditions(&mut self, sensors: &Sensors, now: f64) {
        self.check_basket(sensors, now);
        let estimate = self.waypoint_tracker.goal();
        let to_cansat = self
            .pose
            .zip(estimate)
            .map(|(p, e)| p.position.distance(e.position));
        let to_flag = self
            .pose
            .zip(self.mission.flag)
            .map(|(p, f)| p.position.distance(f));
        let at_cansat = preconditions::at_cansat(to_cansat, &self.params);
        // The flag's re-check: arrived within `at_flag_m`, the estimate must
        // then stay near for `flag_settle_s`.
        let near_flag = |radius: f64| to_flag.is_some_and(|d| d <= radius);
        match self.at_flag_since {
            None if near_flag(self.params.at_flag_m) => self.at_flag_since = Some(now),
            Some(since)
                if !near_flag(self.params.flag_settle_radius_m.max(self.params.at_flag_m)) =>
            {
                if self.cansat_acquired || self.given_up.is_some() {
                    tracing::info!(target: "controller", held_s = now - since, to_flag_m = to_flag, "the estimate left the flag's circle: driving back to it");
                }
                self.at_flag_since = None;
            }
            _ => {}
        }

        // Acquisition without camera or arm (thesis 3.2.3): stop within range
        // of the estimate, wait a few seconds, assume it is acquired.
        if !self.cansat_acquired
            && !self.holding()
            && self.tasks.acquisition == Acquisition::DwellAtEstimate
        {
            match (at_cansat, self.dwell_since) {
                (true, None) => {
                    tracing::info!(target: "controller", distance_m = to_cansat, "at the CanSat estimate: stopping to wait");
                    self.dwell_since = Some(now);
                }
                (true, Some(since)) if now - since >= self.params.acquire_dwell_s => {
                    tracing::info!(target: "controller", waited_s = now - since, "no camera or arm: assuming the CanSat is acquired");
                    self.believe_acquired(now, "dwelled at the estimate");
                    self.dwell_since = None;
                }
                (false, Some(_)) => self.dwell_since = None,
                _ => {}
            }
        }

        let observed = preconditions::Observed {
            cansat_acquired: self.cansat_acquired,
            beacon_good: self.waypoint_tracker.state() == DataState::Good,
            to_cansat_m: to_cansat,
            to_flag_m: to_flag,
            at_flag_since: self.at_flag_since,
            now,
            abandoned: self.given_up.is_some(),
        };
        let pre = preconditions::compute(&observed, &self.pre, &self.params, &self.tasks);
        if pre != self.pre {
            tracing::info!(target: "controller", holding = %pre.holding(), "preconditions changed");
        }
        self.pre = pre;
    }

    /// The belief follows the basket sensor where there is one: empty for
    /// longer than `lost_after_s` means the CanSat is lost (dropped).
    pub(super) fn check_basket(&mut self, sensors: &Sensors, now: f64) {
        self.check_basket_stuck(sensors, now);
        self.check_carried_after_loss(now);
        if !self.cansat_acquired
            || self.basket_stuck_open
            || self.tasks.verification != Verification::Basket
            || !self.tasks.pickup_with_arm
            || self.tasks.acquisition == Acquisition::DwellAtEstimate
        {
            self.basket_empty_since = None;
            return;
        }
        match sensors.basket.as_ref().filter(|r| r.valid).map(|r| r.value) {
            Some(false) => {
                let since = *self.basket_empty_since.get_or_insert(now);
                if now - since >= self.params.lost_after_s {
                    tracing::warn!(target: "controller", "the basket is empty: the CanSat is lost");
                    self.cansat_acquired = false;
                    self.basket_empty_since = None;
                    self.basket_lost_beacon = self.waypoint_tracker.goal().map(|e| e.position);
                }
            }
            Some(true) => self.basket_empty_since = None,
            None => {}
        }
    }

    /// A basket switch stuck open reads empty with the CanSat aboard (field
    /// seed 304: lost on the way home, it was searched for, in the rover's
    /// own basket, for 1900 s until the time budget sent the rover home).
    /// The CanSat's beacon tells: after the loss it moves on with the rover.
    /// Seen so, the CanSat is believed aboard again and the switch is not
    /// listened to for the rest of the mission.
    fn check_carried_after_loss(&mut self, now: f64) {
        let Some(lost_at) = self.basket_lost_beacon else {
            return;
        };
        if self.cansat_acquired || self.given_up.is_some() {
            self.basket_lost_beacon = None;
            return;
        }
        let (Some(beacon), Some(pose)) = (self.waypoint_tracker.goal(), self.pose) else {
            return;
        };
        let moved = beacon.position.distance(lost_at);
        let beside = beacon.position.distance(pose.position);
        if now - beacon.stamp <= CARRIED_REPORT_AGE_S
            && moved >= CARRIED_MOVED_M
            && beside <= CARRIED_BESIDE_M
        {
            tracing::warn!(target: "controller", beacon_moved_m = moved, beacon_from_rover_m = beside, "the CanSat's beacon moves with the rover: it is aboard, and the basket switch is stuck open");
            self.basket_lost_beacon = None;
            self.basket_stuck_open = true;
            self.believe_acquired(now, "the beacon moves with the rover");
        }
    }

    /// A basket switch that reads full with nothing grabbed is stuck
    /// closed (field seed 257: it confirmed a grab 2.9 m short of the can,
    /// and the rover brought an empty basket home). Full for
    /// `BASKET_STUCK_S` outside an arm cycle, before any pickup, and the
    /// basket is stuck: `check_lost_devices` loses it as a device, and
    /// pickups are checked by the camera.
    fn check_basket_stuck(&mut self, sensors: &Sensors, now: f64) {
        let watching = self.tasks.verification == Verification::Basket
            && !self.cansat_acquired
            && self.given_up.is_none()
            && !self.short_game.grabbing();
        let full = sensors.basket.as_ref().is_some_and(|r| r.valid && r.value);
        if !(watching && full) {
            self.basket_full_unasked_since = None;
            return;
        }
        let since = *self.basket_full_unasked_since.get_or_insert(now);
        if now - since >= BASKET_STUCK_S {
            tracing::warn!(target: "controller", full_s = now - since, "the basket reads full with nothing grabbed: its switch is stuck");
            self.basket_full_unasked_since = None;
            self.basket_stuck = true;
        }
    }

    /// The one way the belief "the CanSat is aboard" becomes true; every
    /// acquisition announces itself as the `cansat_acquired` event.
    pub(super) fn believe_acquired(&mut self, now: f64, why: &str) {
        tracing::info!(target: "controller", event = Event::CansatAcquired.name(), reason = why, t = now, "CanSat acquired");
        self.cansat_acquired = true;
        self.acquired_at = Some(now);
        self.basket_empty_since = None;
    }
}
