//! When the CanSat cannot be had, the rover comes home and says why
//! (thesis chapter 4: the 2007 rover circled or waited until the time
//! limit). Each check runs every tick on the controller's own data, never
//! on the simulator's truth:
//!
//! - a camera or arm lost mid-mission re-runs self-configuration (thesis
//!   3.2.3 at run time): without the camera the rover finishes as a rover
//!   without one would (stop at the beacon's estimate, then home,
//!   `camera_lost`); without the arm it goes home (`arm_lost`);
//! - the time left is what the drive home needs: home (`time_budget`);
//! - the CanSat lies in a no-go cell, or no path reaches it within the
//!   bounded re-planning, or the fence guard has held the rover back from
//!   it for a minute: home (`cansat_unreachable`);
//! - a carried CanSat whose beacon stays far from the rover fell out: the
//!   belief is dropped and the rover goes back for it.

use super::outcome::Reason;
use super::self_config::{self, Acquisition, Resources, Verification};
use super::{AbstractBehavior, Controller};
use crate::devices::{DeviceHealth, DeviceKind, DeviceStatus};

impl Controller {
    /// Gives the CanSat up: from now on the rover drives home.
    pub(super) fn give_up(&mut self, reason: Reason, now: f64) {
        if self.given_up.is_some() || self.cansat_acquired {
            return;
        }
        tracing::warn!(
            target: "controller",
            event = crate::event::Event::CansatGivenUp.name(),
            reason = reason.name(),
            t = now,
            "giving the CanSat up: going home without it"
        );
        self.given_up = Some(reason);
        self.dwell_since = None;
        self.no_path_since = None;
    }

    /// A camera or arm the remaining task needs, failed or silent for
    /// `device_lost_after_s`, is lost: self-configuration runs again
    /// without it.
    pub(super) fn check_lost_devices(&mut self, health: &[DeviceHealth], now: f64) {
        if self.cansat_acquired || self.given_up.is_some() {
            self.lost_since.clear();
            return;
        }
        let in_short_game = self.active == Some(AbstractBehavior::ShortGame);
        let mut watched = Vec::new();
        // The camera is only read in the short game: only there can it be
        // seen failing.
        if self.tasks.short_game && in_short_game {
            watched.push(DeviceKind::Blobfinder);
        }
        if self.tasks.pickup_with_arm {
            watched.push(DeviceKind::Arm);
        }
        if self.tasks.verification == Verification::Basket {
            watched.push(DeviceKind::Basket);
        }
        for kind in watched {
            // A basket switch stuck closed reads, but reads wrong
            // (check_basket_stuck): lost at once.
            let stuck = kind == DeviceKind::Basket && self.basket_stuck;
            let down = stuck
                || health.iter().find(|h| h.kind == kind).is_some_and(|h| {
                    matches!(h.status, DeviceStatus::Failed | DeviceStatus::Stale)
                });
            if !down {
                self.lost_since.remove(&kind);
                continue;
            }
            let since = *self.lost_since.entry(kind).or_insert(now);
            if stuck || now - since >= self.params.device_lost_after_s {
                self.lose_device(kind, health, now);
                self.lost_since.remove(&kind);
            }
        }
    }

    fn lose_device(&mut self, kind: DeviceKind, health: &[DeviceHealth], now: f64) {
        tracing::warn!(target: "self_config", event = crate::event::Event::DeviceLost.name(), device = kind.name(), t = now, "device lost mid-mission: configuring again without it");
        let devices = health
            .iter()
            .filter(|h| h.status != DeviceStatus::Absent && h.kind != kind)
            .map(|h| h.kind)
            .collect();
        let tasks = self_config::infer(&Resources {
            devices,
            requested: self.requested.clone(),
            map_loaded: self.mission.map.is_some(),
            flag_known: self.mission.flag.is_some(),
        });
        // Without its basket sensor the rover checks pickups as one that
        // never had one (the camera); the CanSat is not given up.
        if kind == DeviceKind::Basket {
            self.tasks = tasks;
            return;
        }
        let reason = match kind {
            DeviceKind::Arm => Reason::ArmLost,
            _ => Reason::CameraLost,
        };
        let dwell = tasks.acquisition == Acquisition::DwellAtEstimate;
        self.tasks = tasks;
        // The arm is gone: nothing can pick the CanSat up. The camera gone
        // with an arm still there: the rover stops at the beacon's
        // estimate as the gps_cmps_beacon row would, then goes home; the
        // outcome says it came back without the CanSat either way.
        if kind == DeviceKind::Arm || !dwell {
            self.give_up(reason, now);
        } else {
            self.lost_cause = Some(reason);
        }
    }

    /// Home when the time left is what the drive home needs plus a margin.
    pub(super) fn check_time_budget(&mut self, now: f64) {
        let (Some(limit), Some(pose), Some(flag)) =
            (self.mission.time_limit_s, self.pose, self.mission.flag)
        else {
            return;
        };
        if self.cansat_acquired || self.given_up.is_some() || !self.tasks.long_game_home {
            return;
        }
        // The drive out shows what the rover makes over this ground: the
        // drive home is reckoned at 80% of it, never below the configured
        // speed (a rover that has barely moved has shown nothing).
        if self.active == Some(AbstractBehavior::LongGameOut) && pose.speed_mps > 0.5 {
            let dt = 1.0 / self.params.tick_hz;
            self.cruise.0 += pose.speed_mps * dt;
            self.cruise.1 += dt;
        }
        let shown = if self.cruise.1 >= 60.0 {
            0.8 * self.cruise.0 / self.cruise.1
        } else {
            0.0
        };
        let home_speed = self.params.home_speed_mps.max(shown);
        let need = pose.position.distance(flag) / home_speed
            + self.params.flag_settle_s
            + self.params.home_margin_s;
        if limit - now <= need {
            tracing::warn!(target: "controller", time_left_s = limit - now, needed_s = need, "time budget: the time left is what the drive home needs");
            self.give_up(Reason::TimeBudget, now);
        }
    }

    /// A landed CanSat whose estimate lies in a no-go cell cannot be fetched.
    pub(super) fn check_cansat_reachable(&mut self) {
        if self.cansat_acquired || self.given_up.is_some() {
            return;
        }
        let (Some(map), Some(estimate)) = (self.mission.map.clone(), self.waypoint_tracker.goal())
        else {
            return;
        };
        if estimate.alt_agl_m > self.params.landed_agl_m {
            return;
        }
        if map
            .cell_of(estimate.position)
            .is_some_and(|c| map.grid.is_blocked(c))
        {
            tracing::warn!(target: "controller", x = estimate.position.x, y = estimate.position.y, "the CanSat landed inside a no-go zone");
            self.give_up(Reason::CansatUnreachable, self.now);
        }
    }

    /// Without a basket sensor the CanSat's own beacon tells whether it is
    /// still aboard: carried, it reports where the rover is.
    pub(super) fn check_aboard(&mut self, now: f64) {
        if !self.cansat_acquired
            || self.tasks.verification == Verification::Basket
            || !self.tasks.pickup_with_arm
            || self.tasks.acquisition == Acquisition::DwellAtEstimate
        {
            self.aboard_far_since = None;
            return;
        }
        let Some(acquired_at) = self.acquired_at else {
            return;
        };
        let (Some(pose), Some(report)) = (self.pose, self.waypoint_tracker.last_known()) else {
            return;
        };
        // Only reports heard since the pickup, and fresh ones.
        if report.stamp <= acquired_at || now - report.stamp > 5.0 {
            return;
        }
        let far = pose.position.distance(report.position) > self.params.aboard_radius_m;
        if !far {
            self.aboard_far_since = None;
            return;
        }
        let since = *self.aboard_far_since.get_or_insert(now);
        if now - since >= self.params.lost_after_s * 10.0 {
            tracing::warn!(target: "controller", event = crate::event::Event::CansatLost.name(), distance_m = pose.position.distance(report.position), "the CanSat's beacon is far from the rover: it is not aboard");
            self.cansat_acquired = false;
            self.acquired_at = None;
            self.aboard_far_since = None;
        }
    }

    /// No path to the goal: hold still while the planner tries again with
    /// a larger budget; after `no_path_hold_s` the goal is unreachable.
    pub(super) fn hold_for_a_path(&mut self, behavior: AbstractBehavior, now: f64) {
        let since = *self.no_path_since.get_or_insert_with(|| {
            tracing::warn!(
                target: "controller",
                event = crate::event::Event::NoPath.name(),
                planner = self.astar.status().name(),
                behavior = behavior.number(),
                "planner has no path: holding still while re-planning"
            );
            now
        });
        if now - since < self.params.no_path_hold_s {
            return;
        }
        match behavior {
            AbstractBehavior::LongGameHome => {
                tracing::error!(target: "controller", event = crate::event::Event::FlagUnreachable.name(), "no path to the flag: the rover cannot get home");
                self.home_unreachable = true;
            }
            _ => {
                self.give_up(Reason::CansatUnreachable, now);
            }
        }
        self.no_path_since = None;
    }

    /// The fence guard has held the rover back without a break for its
    /// `give_up_after_s`: whatever drives it (no planner, a goal behind a
    /// zone) will not get past, so the goal is unreachable, as when no path
    /// is found.
    pub(super) fn check_fence_pressure(&mut self, behavior: AbstractBehavior, now: f64) {
        if !self.fence.pressed_too_long(now) {
            return;
        }
        match behavior {
            AbstractBehavior::LongGameHome => {
                tracing::error!(target: "controller", event = crate::event::Event::FlagUnreachable.name(), "the fence guard has held the rover back from the flag for a minute: the rover cannot get home");
                self.home_unreachable = true;
            }
            _ => self.give_up(Reason::CansatUnreachable, now),
        }
    }
}
