//! start_heading: before the rover leaves the start, its compass checked
//! against the bearing the team surveyed it facing (a sighting compass, a
//! line to a landmark on the map).
//!
//! `heading_check` compares the compass with the GPS course, which exists
//! only while the rover drives; at rest it can only see the compass jump.
//! A compass that reads wrong from power-on (thesis 4.1: the CMPS03 reset
//! before the start) would otherwise be found a few hundred metres out.
//! With a surveyed start bearing the rover refuses to leave while the two
//! disagree: it holds, and sets off as soon as they agree (a reading that
//! settles, a truck that drives away). When they still disagree after
//! `start_hold_s`, it sets off with the compass distrusted: the heading is
//! the surveyed bearing, carried by the GPS course as the rover drives,
//! until `heading_check` has learned the compass's offset.
//!
//! Logged `by_deg` is a bearing difference: how far clockwise of the
//! surveyed bearing the compass reads.

use super::heading_check::wrap;
use std::collections::VecDeque;

/// Readings of the last this many seconds are averaged.
const MEAN_WINDOW_S: f64 = 1.0;

/// Where the check stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartVerdict {
    /// No compass reading yet: the rover waits for one.
    Checking,
    /// The compass agrees with the surveyed bearing.
    Agrees,
    /// It does not, since `since`, by `by_rad` (compass minus surveyed, a
    /// math angle: positive is counter-clockwise of the surveyed bearing).
    Disagrees { since: f64, by_rad: f64 },
    /// It disagreed for the whole hold: the rover sets off on the surveyed
    /// bearing with the compass distrusted.
    GaveUp,
    /// The rover has left the start: nothing more to check.
    Left,
}

/// What the pose estimator is to do after a reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartAction {
    None,
    /// Distrust the compass; the heading is this (math angle, radians).
    DistrustWith(f64),
}

#[derive(Debug, Clone)]
pub struct StartHeading {
    /// The surveyed heading, math angle (0 = East, counter-clockwise).
    surveyed: f64,
    tolerance_rad: f64,
    hold_s: f64,
    verdict: StartVerdict,
    /// (time, corrected compass heading) of the last second.
    recent: VecDeque<(f64, f64)>,
    /// The first tick the check saw.
    started: Option<f64>,
}

impl StartHeading {
    /// `surveyed` as a math angle; `tolerance_deg` and `hold_s` from
    /// `HeadingCheckConfig`.
    pub fn new(surveyed: f64, tolerance_deg: f64, hold_s: f64) -> Self {
        Self {
            surveyed: wrap(surveyed),
            tolerance_rad: tolerance_deg.to_radians(),
            hold_s,
            verdict: StartVerdict::Checking,
            recent: VecDeque::new(),
            started: None,
        }
    }

    pub fn verdict(&self) -> StartVerdict {
        self.verdict
    }

    /// The surveyed heading, math angle.
    pub fn surveyed(&self) -> f64 {
        self.surveyed
    }

    /// Whether the rover must stay where it is.
    pub fn holds(&self) -> bool {
        matches!(
            self.verdict,
            StartVerdict::Checking | StartVerdict::Disagrees { .. }
        )
    }

    /// One tick: the compass heading with the offset in use (math angle),
    /// if a reading came, and whether a drive command was in force (the
    /// rover has left the start).
    pub fn update(&mut self, now: f64, compass: Option<f64>, moving: bool) -> StartAction {
        if matches!(self.verdict, StartVerdict::GaveUp | StartVerdict::Left) {
            return StartAction::None;
        }
        if moving {
            self.verdict = StartVerdict::Left;
            return StartAction::None;
        }
        let started = *self.started.get_or_insert(now);
        let Some(h) = compass else {
            // A compass that never reads holds the rover no longer than
            // one that disagrees; the pose has no heading without it.
            if self.verdict == StartVerdict::Checking && now - started >= self.hold_s {
                tracing::warn!(target: "heading", waited_s = now - started, "no compass reading to check against the surveyed start bearing: setting off");
                self.verdict = StartVerdict::Left;
            }
            return StartAction::None;
        };
        self.recent.push_back((now, h));
        while self
            .recent
            .front()
            .is_some_and(|(t, _)| now - *t > MEAN_WINDOW_S)
        {
            self.recent.pop_front();
        }
        let (s, c) = self
            .recent
            .iter()
            .fold((0.0, 0.0), |(s, c), (_, h)| (s + h.sin(), c + h.cos()));
        let by = wrap(s.atan2(c) - self.surveyed);
        let agrees = by.abs() <= self.tolerance_rad;
        match (self.verdict, agrees) {
            (StartVerdict::Disagrees { .. }, true) => {
                tracing::info!(target: "heading", by_deg = -by.to_degrees(), "compass agrees with the surveyed start bearing again: setting off");
                self.verdict = StartVerdict::Agrees;
            }
            (_, true) => self.verdict = StartVerdict::Agrees,
            (StartVerdict::Disagrees { since, .. }, false) => {
                if now - since >= self.hold_s {
                    tracing::warn!(target: "heading", by_deg = -by.to_degrees(), held_s = now - since, "compass still disagrees with the surveyed start bearing: setting off on that bearing, the compass distrusted");
                    self.verdict = StartVerdict::GaveUp;
                    return StartAction::DistrustWith(self.surveyed);
                }
                self.verdict = StartVerdict::Disagrees { since, by_rad: by };
            }
            (_, false) => {
                tracing::warn!(
                    target: "heading",
                    event = crate::event::Event::StartBearingDisagrees.name(),
                    by_deg = -by.to_degrees(),
                    hold_s = self.hold_s,
                    t = now,
                    "compass disagrees with the surveyed start bearing: holding at the start"
                );
                self.verdict = StartVerdict::Disagrees {
                    since: now,
                    by_rad: by,
                };
            }
        }
        StartAction::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `compass` (degrees off the surveyed bearing) at 10 Hz from
    /// `from` for `secs`, at rest; returns the first action that is not None.
    fn feed(check: &mut StartHeading, from: f64, secs: f64, off_deg: f64) -> StartAction {
        let mut k = 0;
        while (k as f64) * 0.1 < secs {
            let t = from + k as f64 * 0.1;
            let a = check.update(t, Some(check.surveyed() + off_deg.to_radians()), false);
            if a != StartAction::None {
                return a;
            }
            k += 1;
        }
        StartAction::None
    }

    #[test]
    fn an_agreeing_compass_lets_the_rover_go_at_its_first_reading() {
        let mut c = StartHeading::new(1.0, 20.0, 20.0);
        assert!(c.holds(), "no reading yet: wait for one");
        c.update(0.0, Some(1.0 + 8f64.to_radians()), false);
        assert_eq!(c.verdict(), StartVerdict::Agrees);
        assert!(!c.holds());
    }

    #[test]
    fn a_disagreeing_compass_holds_the_rover_then_sets_it_off_on_the_surveyed_bearing() {
        let mut c = StartHeading::new(-3.0, 20.0, 20.0);
        assert_eq!(feed(&mut c, 0.0, 19.0, 90.0), StartAction::None);
        assert!(c.holds(), "still holding after 19 s: {:?}", c.verdict());
        match c.verdict() {
            StartVerdict::Disagrees { since, by_rad } => {
                assert_eq!(since, 0.0);
                assert!((by_rad.to_degrees() - 90.0).abs() < 1e-6);
            }
            v => panic!("verdict {v:?}"),
        }
        let a = feed(&mut c, 19.0, 2.0, 90.0);
        assert_eq!(a, StartAction::DistrustWith(wrap(-3.0)));
        assert_eq!(c.verdict(), StartVerdict::GaveUp);
        assert!(!c.holds());
        assert_eq!(
            feed(&mut c, 21.0, 5.0, 90.0),
            StartAction::None,
            "once only"
        );
    }

    #[test]
    fn a_compass_that_settles_within_the_hold_lets_the_rover_go() {
        let mut c = StartHeading::new(0.5, 20.0, 20.0);
        feed(&mut c, 0.0, 5.0, -60.0);
        assert!(c.holds());
        // The one-second mean needs a second of good readings.
        feed(&mut c, 5.0, 0.3, 2.0);
        assert!(c.holds(), "one bad second is still in the mean");
        feed(&mut c, 5.3, 1.2, 2.0);
        assert_eq!(c.verdict(), StartVerdict::Agrees);
    }

    #[test]
    fn a_compass_that_never_reads_holds_the_rover_no_longer_than_the_hold() {
        let mut c = StartHeading::new(0.0, 20.0, 20.0);
        for k in 0..200 {
            c.update(k as f64 * 0.1, None, false);
        }
        assert!(c.holds(), "19.9 s without a reading");
        c.update(20.0, None, false);
        assert_eq!(c.verdict(), StartVerdict::Left);
        assert!(!c.holds());
    }

    #[test]
    fn the_check_ends_once_the_rover_moves() {
        let mut c = StartHeading::new(0.0, 20.0, 20.0);
        c.update(0.0, Some(0.0), false);
        c.update(0.1, Some(0.0), true);
        assert_eq!(c.verdict(), StartVerdict::Left);
        // A later reset is heading_check's business, not a hold.
        c.update(0.2, Some(2.0), false);
        assert_eq!(c.verdict(), StartVerdict::Left);
        assert!(!c.holds());
    }

    #[test]
    fn the_angle_wraps_round_north() {
        // Surveyed just west of the math angle's seam, compass just east.
        let mut c = StartHeading::new(std::f64::consts::PI - 0.05, 20.0, 20.0);
        c.update(0.0, Some(-std::f64::consts::PI + 0.05), false);
        assert_eq!(c.verdict(), StartVerdict::Agrees);
    }
}
