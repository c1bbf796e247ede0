//! The status line: what the rover is doing and why, in words, taken from
//! the controller's own state (the behaviour that runs, the tracker's data
//! state, the planner's status, the short game's phase, holds). The console
//! shows `text`; `code` is stable for tests and tools.

use super::abstract_behaviors::AbstractBehavior;
use super::self_config::Acquisition;
use super::short_game::ShortGamePhase;
use super::telemetry::{LoopState, StatusTelemetry};
use super::{Controller, EndReason, RouteSource};
use crate::behaviors::astar_search_map::PlanStatus;
use crate::behaviors::start_heading::StartVerdict;
use crate::behaviors::waypoint_tracker::DataState;
use crate::devices::{DeviceHealth, DeviceKind, DeviceStatus};

impl Controller {
    /// The status of this tick. `devices` is the health the tick saw,
    /// `loop_state` the loop's own hold.
    pub(super) fn status(
        &self,
        devices: &[DeviceHealth],
        loop_state: LoopState,
    ) -> StatusTelemetry {
        let s = |code: &'static str, text: String| StatusTelemetry {
            code,
            text,
            devices: Vec::new(),
            leg: None,
        };
        if let Some(end) = self.end {
            return s(
                "ended",
                match end {
                    EndReason::Completed => "mission complete".to_string(),
                    other => format!("mission ended: {}", end_words(other)),
                },
            );
        }
        // The loop's own hold, which the controller sees only as "hold".
        if loop_state == LoopState::WaitingForStart {
            return s("ready", "ready: waiting for Start from the console".into());
        }
        if self.estop {
            return s(
                "holding_estop",
                "holding: E-STOP latched (clear it to drive on)".into(),
            );
        }
        if self.hold {
            return s("holding_paused", "holding: paused by the operator".into());
        }
        if self.needed_missing_since.is_some() {
            let missing: Vec<String> = devices
                .iter()
                .filter(|h| matches!(h.status, DeviceStatus::Failed | DeviceStatus::Stale))
                .filter(|h| h.kind != DeviceKind::Beacon || h.status == DeviceStatus::Failed)
                .map(|h| h.name.clone())
                .collect();
            let mut st = s(
                "holding_device",
                format!(
                    "holding: device failure ({}), waiting up to {:.0} s for it to come back",
                    if missing.is_empty() {
                        "a needed device".to_string()
                    } else {
                        missing.join(", ")
                    },
                    self.params.device_failure_timeout_s
                ),
            );
            st.devices = missing;
            return st;
        }
        if let Some(words) = self.start_bearing_words() {
            return s("holding_start_bearing", words);
        }
        match self.active {
            None => s("starting", "starting: waiting for the first tick".into()),
            Some(AbstractBehavior::LongGameOut) => self.long_game_status(true),
            Some(AbstractBehavior::LongGameHome) => self.long_game_status(false),
            Some(AbstractBehavior::ShortGame) => s("short_game", self.short_game_words()),
        }
    }

    /// While the rover holds at the start for its compass (start_heading).
    fn start_bearing_words(&self) -> Option<String> {
        let check = self.pose_estimator.start_check()?;
        let surveyed = crate::geo::heading_to_bearing_deg(check.surveyed());
        match check.verdict() {
            StartVerdict::Checking => Some(format!(
                "holding at the start: waiting for a compass reading to check against the surveyed start bearing {surveyed:.0} deg"
            )),
            StartVerdict::Disagrees { since, by_rad } => Some(format!(
                "holding at the start: the compass reads {:+.0} deg off the surveyed start bearing {surveyed:.0} deg; setting off on that bearing with the compass distrusted in {:.0} s unless it comes to agree",
                -by_rad.to_degrees(),
                (self.pose_estimator.start_hold_s() - (self.now - since)).max(0.0)
            )),
            _ => None,
        }
    }

    fn long_game_status(&self, out: bool) -> StatusTelemetry {
        let mut st = StatusTelemetry::default();
        let forecast = self.landing_forecast.forecast();
        if let Some(f) = forecast.filter(|_| out && self.long_game_out.following_descent()) {
            st.code = "following_descent";
            let away = self.pose.map_or(String::new(), |p| {
                format!(" {:.0} m away", p.position.distance(f.landing))
            });
            st.text = format!(
                "following the descent: the CanSat is forecast to land{away} in {:.0} s (beacon TENTATIVE until it is below {:.0} m)",
                f.seconds_ahead,
                self.waypoint_tracker.config().good_alt_agl_m
            );
            return st;
        }
        if out && self.waypoint_tracker.state() != DataState::Good {
            st.code = "waiting_for_beacon";
            st.text = self.beacon_wait_words();
            return st;
        }
        if out && self.dwell_since.is_some() {
            st.code = "dwelling";
            st.text = format!(
                "at the CanSat estimate: waiting {:.0} s before assuming it is acquired",
                self.params.acquire_dwell_s
            );
            return st;
        }
        let target = if out {
            "the CanSat estimate"
        } else {
            "the flag"
        };
        let verb = if out { "driving to" } else { "returning to" };
        match self.route_source() {
            RouteSource::Planner => {
                let route = self.waypoint_attract.route();
                let n = route.len();
                let k = self
                    .waypoint_attract
                    .current_waypoint()
                    .and_then(|w| route.iter().position(|p| *p == w))
                    .map_or(n, |i| i + 1);
                st.code = if out { "following_path" } else { "returning" };
                st.text = format!("{verb} {target}: following path leg {k} of {n}");
                st.leg = Some([k, n]);
            }
            RouteSource::Direct if self.tasks.planner => {
                st.code = "no_path";
                st.text = format!(
                    "{verb} {target} straight: the planner has no path ({})",
                    plan_words(self.astar.status())
                );
            }
            RouteSource::Direct => {
                st.code = if out { "driving_direct" } else { "returning" };
                st.text = format!("{verb} {target} in a straight line (no planner)");
            }
            RouteSource::None => {
                st.code = "planning";
                st.text = format!("planning a path to {target}");
            }
        }
        st
    }

    /// Why behaviour 1 holds still: what the beacon still has to show.
    fn beacon_wait_words(&self) -> String {
        let tracker = &self.waypoint_tracker;
        let cfg = tracker.config();
        match (tracker.state(), tracker.last_known()) {
            (DataState::None, _) => {
                "waiting for the beacon: no valid report yet (the CanSat may still be on its way up)"
                    .into()
            }
            (_, Some(last)) => {
                let timeout_left = tracker
                    .first_report_at()
                    .map(|t| (cfg.tentative_timeout_s - (self.now - t)).max(0.0));
                format!(
                    "waiting for the beacon to be GOOD (TENTATIVE, CanSat at {:.0} m above ground, GOOD below {:.0} m{})",
                    last.alt_agl_m,
                    cfg.good_alt_agl_m,
                    timeout_left.map_or(String::new(), |s| format!(" or in {s:.0} s"))
                )
            }
            (_, None) => "waiting for the beacon to be GOOD".into(),
        }
    }

    fn short_game_words(&self) -> String {
        let attempt = self.short_game.attempts();
        match self.short_game.phase() {
            ShortGamePhase::Tracking { .. }
                if self.tasks.acquisition == Acquisition::ArmInPlace =>
            {
                "short game: picking up in place".into()
            }
            ShortGamePhase::Tracking { .. } if self.camera_attract.searching() => {
                "short game: searching for the parachute's blob".into()
            }
            ShortGamePhase::Tracking { .. } => "short game: approaching the blob".into(),
            ShortGamePhase::Picking => format!(
                "short game: picking up, attempt {attempt} (arm {})",
                self.arm_pickup.state().name()
            ),
            ShortGamePhase::Verifying { .. } => {
                format!("short game: checking the CanSat is aboard after attempt {attempt}")
            }
            ShortGamePhase::BackingOff { .. } => {
                format!("short game: pickup attempt {attempt} failed, backing off to try again")
            }
            ShortGamePhase::StandingOff { .. } => {
                "short game: driving round to upwind of the canopy (the can lies upwind of it)"
                    .into()
            }
            ShortGamePhase::Facing { .. } => "short game: turning to face the canopy".into(),
            ShortGamePhase::Sweeping { next_grab_m, .. } if next_grab_m > 0.0 => format!(
                "short game: creeping toward the canopy, grabbing at {next_grab_m:.1} m from it"
            ),
            ShortGamePhase::Sweeping { .. } => {
                "short game: creeping toward the canopy, last grab at its edge".into()
            }
            ShortGamePhase::RelearningCompass { .. } => {
                "short game: the compass is distrusted, driving away straight to relearn it".into()
            }
            ShortGamePhase::Dwelling { .. } => format!(
                "short game: stopped at the blob, waiting {:.0} s before assuming it is acquired",
                self.params.acquire_dwell_s
            ),
        }
    }
}

fn plan_words(status: PlanStatus) -> &'static str {
    match status {
        PlanStatus::Idle => "not asked yet",
        PlanStatus::Ok => "ok",
        PlanStatus::NoMap => "no map",
        PlanStatus::NoPose => "no position fix",
        PlanStatus::NoPath => "no route around the zones",
        PlanStatus::BudgetExhausted => "search budget used up",
        PlanStatus::StartOffMap => "the rover is off the map",
        PlanStatus::GoalOffMap => "the goal is off the map",
    }
}

fn end_words(end: EndReason) -> String {
    serde_json::to_value(end)
        .ok()
        .and_then(|v| v.as_str().map(|s| s.replace('_', " ")))
        .unwrap_or_else(|| format!("{end:?}"))
}
