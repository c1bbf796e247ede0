//! heading_check: is the compass telling the truth? (thesis 4.1: the CMPS03
//! reset itself mid-run and the rover circled.)
//!
//! While the rover drives above a minimum speed, its GPS fixes give a
//! course over ground. Over each window of a few seconds the course (a
//! least-squares fit of the fixes) is compared with the circular mean of
//! the compass over the same window; for a steady turn both stand for the
//! mid-window heading, so the comparison needs no straight line. The
//! difference is the compass's offset (declination, grid convergence, a
//! bad calibration, a reset).
//!
//! - Trusted: the heading is the compass plus the learned offset, which
//!   follows each agreeing window slowly (online declination learning). Two
//!   windows in a row off by more than `distrust_deg`, or a jump between
//!   two readings no rover can turn that fast, make the compass distrusted.
//! - Distrusted: the heading comes from the GPS course, carried between
//!   fixes by the commanded turn rate; the controller keeps turns slow so
//!   the course stays observable. Three windows in a row whose offsets agree
//!   within `agree_deg` give the new offset, and the compass is trusted again.

use crate::geo::Point;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HeadingCheckConfig {
    /// Length of one comparison window, seconds.
    pub window_s: f64,
    /// The least ground travelled in a window for its course to count, m.
    pub min_travel_m: f64,
    /// The least commanded speed (0..1) for a window to be collected.
    pub min_speed_cmd: f64,
    /// Turn commands above this (0..1) break the window (no steady turn).
    pub max_turn_cmd: f64,
    /// While the compass is trusted, only windows whose turn commands all
    /// stay below this (nearly straight) are compared.
    pub straight_turn_cmd: f64,
    /// A window off the learned offset by more than this is a disagreement.
    pub distrust_deg: f64,
    /// Windows whose offsets agree within this re-establish trust.
    pub agree_deg: f64,
    /// Share of each agreeing window's offset learned while trusted.
    pub learn_rate: f64,
    /// Two readings this far apart within `jump_window_s` cannot be a turn
    /// (beyond what the turn commanded could do)...
    pub jump_deg: f64,
    pub jump_window_s: f64,
    /// ...and with no turn commanded for the last half second (the rover
    /// at rest or driving straight), this far apart already: the compass
    /// and the rover disagree at rest, a reset (thesis 4.1: the CMPS03
    /// reset itself while the rover waited).
    pub rest_jump_deg: f64,
    /// Turn rate at turn command 1.0, degrees/s (carries the GPS course
    /// between fixes).
    pub turn_rate_dps: f64,
    /// The turn command limit while the compass is distrusted.
    pub slow_turn: f64,
    /// With a surveyed start bearing (`comeback run --start-bearing`, the
    /// scenario's `start.bearing_surveyed`): the compass may read this far
    /// off it at rest, degrees (`start_heading`)...
    pub start_tolerance_deg: f64,
    /// ...and the rover holds at the start at most this long while it is
    /// further off, s, then sets off with the compass distrusted.
    pub start_hold_s: f64,
}

impl Default for HeadingCheckConfig {
    fn default() -> Self {
        Self {
            window_s: 5.0,
            min_travel_m: 8.0,
            min_speed_cmd: 0.3,
            max_turn_cmd: 0.35,
            straight_turn_cmd: 0.12,
            distrust_deg: 25.0,
            agree_deg: 10.0,
            learn_rate: 0.15,
            jump_deg: 35.0,
            jump_window_s: 0.25,
            rest_jump_deg: 15.0,
            turn_rate_dps: 90.0,
            slow_turn: 0.2,
            start_tolerance_deg: 30.0,
            start_hold_s: 20.0,
        }
    }
}

/// Where the heading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadingSource {
    /// The compass, plus the learned offset.
    Compass,
    /// The GPS course over ground: the compass is distrusted.
    GpsCourse,
}

impl HeadingSource {
    pub fn name(self) -> &'static str {
        match self {
            HeadingSource::Compass => "compass",
            HeadingSource::GpsCourse => "gps_course",
        }
    }
}

/// Wraps an angle into (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let d = a.rem_euclid(TAU);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

#[derive(Debug, Clone, Default)]
struct Window {
    start: Option<f64>,
    fixes: Vec<(f64, Point)>,
    /// Sum of the compass's unit vectors (math angles).
    compass_sum: (f64, f64),
    compass_n: u32,
    max_turn: f64,
}

#[derive(Debug, Clone)]
pub struct HeadingCheck {
    cfg: HeadingCheckConfig,
    source: HeadingSource,
    /// Radians added to the compass's math-angle heading.
    offset: f64,
    /// Disagreeing windows in a row while trusted.
    strikes: u32,
    /// Recent window offsets while distrusted.
    recent: VecDeque<f64>,
    window: Window,
    last_raw: Option<(f64, f64)>,
    /// The heading carried while distrusted (math angle, radians).
    course: Option<f64>,
    /// Fixes of the last few seconds, for the course while distrusted.
    trail: VecDeque<(f64, Point)>,
    last_update: Option<f64>,
    windows: u64,
    /// Since when (and from which compass heading) the rover has been
    /// told to turn hard: a compass that does not follow is frozen.
    turning_since: Option<(f64, f64)>,
    /// The largest turn command of about the last half second (0..1).
    turn_peak: f64,
}

/// The time constant the recent turn command peak decays with, s.
const TURN_PEAK_TAU_S: f64 = 0.5;
/// Below this recent turn command peak, no turn was commanded.
const NO_TURN_CMD: f64 = 0.05;

impl HeadingCheck {
    pub fn new(cfg: HeadingCheckConfig, configured_offset_deg: f64) -> Self {
        Self {
            cfg,
            source: HeadingSource::Compass,
            offset: configured_offset_deg.to_radians(),
            strikes: 0,
            recent: VecDeque::new(),
            window: Window::default(),
            last_raw: None,
            course: None,
            trail: VecDeque::new(),
            last_update: None,
            windows: 0,
            turning_since: None,
            turn_peak: 0.0,
        }
    }

    pub fn source(&self) -> HeadingSource {
        self.source
    }

    /// The compass offset in use, degrees (heading = compass + offset).
    pub fn offset_deg(&self) -> f64 {
        wrap(self.offset).to_degrees()
    }

    /// Windows compared so far.
    pub fn windows(&self) -> u64 {
        self.windows
    }

    /// The turn command limit the controller applies while distrusted.
    pub fn turn_limit(&self) -> Option<f64> {
        (self.source == HeadingSource::GpsCourse).then_some(self.cfg.slow_turn)
    }

    fn distrust(&mut self, now: f64, why: &str, current: Option<f64>) {
        if self.source == HeadingSource::GpsCourse {
            return;
        }
        tracing::warn!(
            target: "heading",
            event = crate::event::Event::HeadingSource.name(),
            source = "gps_course",
            why,
            offset_deg = self.offset_deg(),
            t = now,
            "compass distrusted: heading from the GPS course (slow turns)"
        );
        self.source = HeadingSource::GpsCourse;
        self.course = current;
        self.recent.clear();
        self.strikes = 0;
    }

    /// Distrusts the compass with the heading known otherwise (the surveyed
    /// start bearing), math angle.
    pub fn distrust_with(&mut self, now: f64, why: &str, heading: f64) {
        self.distrust(now, why, Some(heading));
        self.course = Some(wrap(heading));
    }

    fn trust(&mut self, now: f64, offset: f64) {
        self.offset = offset;
        self.source = HeadingSource::Compass;
        self.strikes = 0;
        self.recent.clear();
        tracing::info!(
            target: "heading",
            event = crate::event::Event::HeadingSource.name(),
            source = "compass",
            offset_deg = self.offset_deg(),
            t = now,
            "compass agrees with the GPS course again: heading from the compass plus the learned offset"
        );
    }

    /// One tick: the compass's math-angle heading (if a reading came), the
    /// GPS fix in the mission frame (if one came) and the drive command in
    /// force. Returns the heading to use (math angle), if any.
    pub fn update(
        &mut self,
        now: f64,
        compass: Option<f64>,
        fix: Option<(f64, Point)>,
        speed_cmd: f64,
        turn_cmd: f64,
    ) -> Option<f64> {
        let dt = self.last_update.map_or(0.0, |t| (now - t).max(0.0));
        self.last_update = Some(now);
        let corrected = |h: f64, off: f64| wrap(h + off);
        self.turn_peak = turn_cmd
            .abs()
            .max(self.turn_peak * (-dt / TURN_PEAK_TAU_S).exp());
        // Jumps no commanded turn can explain.
        if let (Some(h), Some((t0, h0))) = (compass, self.last_raw) {
            let commanded = self.turn_peak.min(1.0);
            let max_turn =
                self.cfg.turn_rate_dps.to_radians() * commanded * (now - t0).max(0.0) * 1.5;
            let base = if commanded < NO_TURN_CMD {
                self.cfg.rest_jump_deg
            } else {
                self.cfg.jump_deg
            };
            let jump = wrap(h - h0).abs();
            if now - t0 <= self.cfg.jump_window_s && jump > base.to_radians() + max_turn {
                let before = Some(corrected(h0, self.offset));
                self.distrust(now, "compass jumped", before.or(self.course));
            }
        }
        if let Some(h) = compass {
            self.last_raw = Some((now, h));
        }
        // A hard turn for seconds that the compass does not show.
        match (compass, turn_cmd.abs() >= 0.3) {
            (Some(h), true) => {
                let (t0, h0) = *self.turning_since.get_or_insert((now, h));
                if now - t0 >= 3.0 {
                    if wrap(h - h0).abs() < 5f64.to_radians() {
                        let carried = self.course.or(Some(wrap(h + self.offset)));
                        self.distrust(now, "compass frozen while turning", carried);
                    }
                    self.turning_since = None;
                }
            }
            _ => self.turning_since = None,
        }
        // Carry the distrusted heading by the commanded turn.
        if let Some(c) = self.course.as_mut() {
            *c = wrap(*c + turn_cmd * self.cfg.turn_rate_dps.to_radians() * dt);
        }
        if let Some(f) = fix {
            self.trail.push_back(f);
            while self
                .trail
                .front()
                .is_some_and(|(t, _)| now - *t > self.cfg.window_s * 0.6)
            {
                self.trail.pop_front();
            }
        }
        let collecting =
            speed_cmd >= self.cfg.min_speed_cmd && turn_cmd.abs() <= self.cfg.max_turn_cmd;
        if !collecting {
            self.window = Window::default();
            self.trail.clear();
        } else {
            let w = &mut self.window;
            w.start.get_or_insert(now);
            w.max_turn = w.max_turn.max(turn_cmd.abs());
            if let Some(f) = fix {
                w.fixes.push(f);
            }
            if let Some(h) = compass {
                w.compass_sum.0 += h.cos();
                w.compass_sum.1 += h.sin();
                w.compass_n += 1;
            }
            if w.start.is_some_and(|s| now - s >= self.cfg.window_s) {
                let w = std::mem::take(&mut self.window);
                self.close_window(now, &w);
            }
            // While distrusted, the course of the recent trail steers.
            if self.source == HeadingSource::GpsCourse && fix.is_some() {
                if let Some(c) =
                    course_of(self.trail.make_contiguous(), self.cfg.min_travel_m * 0.5)
                {
                    let carried = self.course.unwrap_or(c);
                    self.course = Some(wrap(carried + 0.5 * wrap(c - carried)));
                }
            }
        }
        match self.source {
            HeadingSource::Compass => compass.map(|h| corrected(h, self.offset)),
            HeadingSource::GpsCourse => self.course,
        }
    }

    fn close_window(&mut self, now: f64, w: &Window) {
        if w.compass_n < 5 {
            return;
        }
        if self.source == HeadingSource::Compass && w.max_turn > self.cfg.straight_turn_cmd {
            return;
        }
        let Some(course) = course_of(&w.fixes, self.cfg.min_travel_m) else {
            return;
        };
        let compass_mean = w.compass_sum.1.atan2(w.compass_sum.0);
        let diff = wrap(course - compass_mean);
        self.windows += 1;
        tracing::debug!(target: "heading", course_deg = course.to_degrees(), compass_deg = compass_mean.to_degrees(), offset_deg = diff.to_degrees(), source = self.source.name(), "course over ground vs compass");
        match self.source {
            HeadingSource::Compass => {
                let off = wrap(diff - self.offset);
                if off.abs() > self.cfg.distrust_deg.to_radians() {
                    self.strikes += 1;
                    tracing::info!(target: "heading", strikes = self.strikes, disagreement_deg = off.to_degrees(), "compass disagrees with the GPS course");
                    if self.strikes >= 2 {
                        self.distrust(now, "compass disagrees with the GPS course", Some(course));
                        self.recent.push_back(diff);
                    }
                } else {
                    self.strikes = 0;
                    self.offset = wrap(self.offset + self.cfg.learn_rate * off);
                }
            }
            HeadingSource::GpsCourse => {
                self.course = Some(course);
                self.recent.push_back(diff);
                while self.recent.len() > 3 {
                    self.recent.pop_front();
                }
                if self.recent.len() == 3 {
                    let (s, c) = self
                        .recent
                        .iter()
                        .fold((0.0, 0.0), |(s, c), d| (s + d.sin(), c + d.cos()));
                    let mean = s.atan2(c);
                    if self
                        .recent
                        .iter()
                        .all(|d| wrap(d - mean).abs() <= self.cfg.agree_deg.to_radians())
                    {
                        self.trust(now, mean);
                    }
                }
            }
        }
    }
}

/// Direction of travel (math angle) from a least-squares line through the
/// fixes against time; none if they span less than `min_travel_m`.
fn course_of(fixes: &[(f64, Point)], min_travel_m: f64) -> Option<f64> {
    if fixes.len() < 3 {
        return None;
    }
    let n = fixes.len() as f64;
    let tm = fixes.iter().map(|f| f.0).sum::<f64>() / n;
    let xm = fixes.iter().map(|f| f.1.x).sum::<f64>() / n;
    let ym = fixes.iter().map(|f| f.1.y).sum::<f64>() / n;
    let (mut stt, mut stx, mut sty) = (0.0, 0.0, 0.0);
    for (t, p) in fixes {
        stt += (t - tm) * (t - tm);
        stx += (t - tm) * (p.x - xm);
        sty += (t - tm) * (p.y - ym);
    }
    if stt <= 0.0 {
        return None;
    }
    let (vx, vy) = (stx / stt, sty / stt);
    let span = fixes[fixes.len() - 1].0 - fixes[0].0;
    if vx.hypot(vy) * span < min_travel_m {
        return None;
    }
    Some(vy.atan2(vx))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drives straight along `true_heading` at 3 m/s with a compass off by
    /// `bias`: 10 Hz compass, 2 Hz GPS, no noise.
    fn drive(
        check: &mut HeadingCheck,
        from: f64,
        secs: f64,
        true_heading: f64,
        bias: f64,
        start: Point,
    ) -> (Point, Option<f64>) {
        let mut p = start;
        let mut out = None;
        let steps = (secs * 10.0) as i64;
        for k in 0..steps {
            let t = from + k as f64 * 0.1;
            p = Point::new(
                p.x + 0.3 * true_heading.cos(),
                p.y + 0.3 * true_heading.sin(),
            );
            let fix = (k % 5 == 0).then_some((t, p));
            out = check.update(t, Some(wrap(true_heading - bias)), fix, 0.7, 0.0);
        }
        (p, out)
    }

    #[test]
    fn a_truthful_compass_stays_trusted() {
        let mut c = HeadingCheck::new(HeadingCheckConfig::default(), 0.0);
        let (_, h) = drive(&mut c, 0.0, 60.0, 1.0, 0.0, Point::new(0.0, 0.0));
        assert_eq!(c.source(), HeadingSource::Compass);
        assert!((h.unwrap() - 1.0).abs() < 1e-6);
        assert!(c.windows() >= 10);
    }

    #[test]
    fn a_small_offset_is_learned_while_trusted() {
        // 13 degrees: White Lake's declination.
        let mut c = HeadingCheck::new(HeadingCheckConfig::default(), 0.0);
        let (_, h) = drive(
            &mut c,
            0.0,
            200.0,
            0.5,
            13f64.to_radians(),
            Point::new(0.0, 0.0),
        );
        assert_eq!(c.source(), HeadingSource::Compass);
        assert!((c.offset_deg() - 13.0).abs() < 1.0, "{}", c.offset_deg());
        assert!((h.unwrap() - 0.5).abs() < 1f64.to_radians());
    }

    #[test]
    fn a_90_degree_reset_is_distrusted_then_learned() {
        let mut c = HeadingCheck::new(HeadingCheckConfig::default(), 0.0);
        let (p, _) = drive(&mut c, 0.0, 30.0, 0.0, 0.0, Point::new(0.0, 0.0));
        // The reset: a jump between two readings.
        let (_, h) = drive(&mut c, 30.0, 0.5, 0.0, 90f64.to_radians(), p);
        assert_eq!(c.source(), HeadingSource::GpsCourse, "jump detected");
        assert!(h.unwrap().abs() < 0.1, "carried heading {h:?}");
        assert_eq!(c.turn_limit(), Some(0.2));
        let (_, h) = drive(&mut c, 30.5, 40.0, 0.0, 90f64.to_radians(), p);
        assert_eq!(c.source(), HeadingSource::Compass, "relearned");
        assert!((c.offset_deg() - 90.0).abs() < 2.0, "{}", c.offset_deg());
        assert!(h.unwrap().abs() < 2f64.to_radians());
    }

    #[test]
    fn a_bias_from_the_start_is_found_while_driving() {
        let mut c = HeadingCheck::new(HeadingCheckConfig::default(), 0.0);
        let (_, _) = drive(
            &mut c,
            0.0,
            12.0,
            2.0,
            90f64.to_radians(),
            Point::new(0.0, 0.0),
        );
        assert_eq!(c.source(), HeadingSource::GpsCourse);
        let (_, h) = drive(
            &mut c,
            12.0,
            30.0,
            2.0,
            90f64.to_radians(),
            Point::new(0.0, 0.0),
        );
        assert_eq!(c.source(), HeadingSource::Compass);
        assert!((h.unwrap() - 2.0).abs() < 2f64.to_radians());
    }

    #[test]
    fn at_rest_nothing_is_compared() {
        let mut c = HeadingCheck::new(HeadingCheckConfig::default(), 5.0);
        for k in 0..600 {
            let t = k as f64 * 0.1;
            let fix = (k % 5 == 0).then_some((t, Point::new(0.0, 0.0)));
            c.update(t, Some(1.0), fix, 0.0, 0.0);
        }
        assert_eq!(c.windows(), 0);
        assert_eq!(c.source(), HeadingSource::Compass);
        assert!((c.offset_deg() - 5.0).abs() < 1e-9);
    }

    #[test]
    fn a_reset_at_rest_is_caught_and_the_heading_carried_but_a_turn_is_not_a_reset() {
        // 20 degrees between two readings 0.1 s apart: within what a rover
        // turning at full command does, beyond what one at rest can.
        let cfg = HeadingCheckConfig::default();
        let mut at_rest = HeadingCheck::new(cfg.clone(), 0.0);
        for k in 0..50 {
            at_rest.update(k as f64 * 0.1, Some(1.0), None, 0.0, 0.0);
        }
        let h = at_rest.update(5.0, Some(1.0 + 20f64.to_radians()), None, 0.0, 0.0);
        assert_eq!(at_rest.source(), HeadingSource::GpsCourse, "reset at rest");
        assert!((h.expect("carried") - 1.0).abs() < 1e-6, "{h:?}");
        let mut turning = HeadingCheck::new(cfg, 0.0);
        for k in 0..50 {
            let t = k as f64 * 0.1;
            turning.update(t, Some(1.0 + t * 1.5), None, 0.0, 1.0);
        }
        turning.update(
            5.0,
            Some(1.0 + 4.9 * 1.5 + 20f64.to_radians()),
            None,
            0.0,
            1.0,
        );
        assert_eq!(turning.source(), HeadingSource::Compass, "a turn");
    }
}
