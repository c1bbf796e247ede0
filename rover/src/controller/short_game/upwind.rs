//! The short game's upwind approach (`can_approach`): the canopy measured
//! and told from distractors, the sweep planned along the wind line, the
//! drive round to the stand-off point, the turn to face the canopy and the
//! creep toward it with its grabs; and the drive that relearns a distrusted
//! compass before a line is planned by it.

use super::{ShortGame, ShortGamePhase};
use crate::behaviors::pose_estimator::Pose;
use crate::controller::can_approach;
use crate::controller::self_config::Acquisition;
use crate::controller::tick_context::TickContext;
use crate::controller::BehaviorOutput;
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
pub(super) const MAX_RELEARNS: u32 = 2;

impl ShortGame {
    /// Whether this rover comes at the can from upwind: it has the arm, the
    /// drive and a pose, and the descent showed a wind.
    pub(super) fn upwind_possible(&self, ctx: &TickContext) -> bool {
        self.approach.upwind
            && !self.upwind_given_up
            && ctx.tasks.pickup_with_arm
            && ctx.tasks.short_game
            && ctx.tasks.acquisition != Acquisition::ArmInPlace
            && ctx.wind.is_some()
            && ctx.pose.is_some()
    }

    /// The canopy's place from this tick's fresh blob, when its range shows.
    pub(super) fn measure_canopy(&mut self, ctx: &TickContext) -> Option<f64> {
        let (pose, t) = (ctx.pose?, ctx.camera_attract.current().filter(|t| t.fresh)?);
        let hfov = ctx.camera_attract.hfov_deg();
        let range = can_approach::range_m(&t, hfov, self.approach.canopy_diameter_m)?;
        let at = can_approach::canopy_position(&pose, &t, &self.approach, hfov)?;
        if self.far_from_beacon(ctx, &pose, at) {
            return None;
        }
        self.canopy = Some(at);
        self.canopy_range_m = range;
        Some(range)
    }

    /// Whether a blob placed at `at` (odometry frame) lies too far from the
    /// CanSat's beacon to be its canopy: orange hills ranged as a canopy
    /// come out tens of metres off (the hard world's distractor, ranged at
    /// 8 m, sent the rover to stand off from a point 100 m from the can).
    pub(super) fn far_from_beacon(&self, ctx: &TickContext, pose: &Pose, at: Point) -> bool {
        ctx.tracker.goal().is_some_and(|beacon| {
            can_approach::to_mission(pose, at).distance(beacon.position) > CANOPY_FROM_BEACON_M
        })
    }

    /// A fresh blob that ranges to far from the beacon: not the canopy.
    pub(super) fn sees_a_distractor(&self, ctx: &TickContext) -> bool {
        let (Some(pose), Some(t)) = (ctx.pose, ctx.camera_attract.current().filter(|t| t.fresh))
        else {
            return false;
        };
        let hfov = ctx.camera_attract.hfov_deg();
        can_approach::canopy_position(&pose, &t, &self.approach, hfov)
            .is_some_and(|at| self.far_from_beacon(ctx, &pose, at))
    }

    /// Plans the next sweep (the `failures`th line of the fan round the
    /// line that found the can last, at first the downwind one) at the
    /// known canopy:
    /// off to its stand-off point.
    pub(super) fn plan_sweep(&mut self, ctx: &mut TickContext) -> bool {
        let (Some(canopy), Some(wind), Some(pose)) = (self.canopy, ctx.wind, ctx.pose) else {
            return false;
        };
        self.sweep_heading = can_approach::sweep_heading(
            wrap_angle(wind.downwind_heading() + self.line_turn),
            self.failures,
            &self.approach,
        );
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
    pub(super) fn go_round(&mut self, ctx: &mut TickContext, canopy: Point, rover: Point) {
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

    /// Round to the stand-off point (by the detour first when there is one).
    pub(super) fn stand_off(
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
    pub(super) fn face(&mut self, ctx: &mut TickContext, since: f64) -> BehaviorOutput {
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
    pub(super) fn sweep(
        &mut self,
        ctx: &mut TickContext,
        next_grab_m: f64,
        since: f64,
    ) -> BehaviorOutput {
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
    pub(super) fn back_up(&self) -> BehaviorOutput {
        BehaviorOutput::Direct(DriveCommand {
            speed: -self.approach.sweep_speed,
            turn: 0.0,
        })
    }

    /// Relearning the compass: turn away, then drive straight until
    /// heading_check trusts it again or the time is up; then tracking again.
    pub(super) fn relearn_compass(&mut self, ctx: &mut TickContext, since: f64) -> BehaviorOutput {
        let now = ctx.now;
        if !ctx.heading_distrusted || now - since >= RELEARN_TIMEOUT_S {
            tracing::info!(target: "controller", trusted = !ctx.heading_distrusted, driven_s = now - since, "compass relearning drive ends");
            self.restart(ctx);
            return BehaviorOutput::Trajectory(Vector2::ZERO);
        }
        let turning = now - since < RELEARN_TURN_S;
        BehaviorOutput::Direct(DriveCommand {
            speed: if turning { 0.0 } else { RELEARN_SPEED },
            turn: if turning { 1.0 } else { 0.0 },
        })
    }
}
