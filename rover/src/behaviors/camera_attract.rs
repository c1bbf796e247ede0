//! camera_attract: a trajectory toward the colour blob of the parachute,
//! with the thesis's tracking history and spiral search (3.2.2.1).
//!
//! Tracking state:
//! - NONE: no blob to report (the search runs instead);
//! - ACTIVE: a blob to report, fresh or the last one kept in history;
//! - REACHED: the blob has met the "reached" criteria (large, low in the
//!   image) more than `blob_reached_thld` consecutive times.
//!
//! History: each fresh blob is kept as `last_blob`; when the blobfinder sees
//! nothing, the last blob is reported again until the count of consecutive
//! misses exceeds `blob_zero_exceeded`, which also delays the search.
//! Search: a spiral, from turning on the spot to ever wider circles, timed
//! from `spiral_starttime`, which resets when the search has not run for
//! `spiral_reset_s`.
//!
//! Observing and searching are apart (thesis 3.2.1: every primitive
//! behaviour updates each tick). `update` observes: the tracking state,
//! the history and the trajectory (the approach, or the search direction
//! the spiral's clock gives now), and it may run on every tick, whatever
//! abstract behaviour is active. It never moves the spiral's clock: the
//! spiral is a plan of motion, so only the time the short game spends
//! searching may open it up (`advance_search`). Otherwise the clock would
//! run through the whole long game and the short game would begin its
//! search at the spiral's widest. The approach speed falls as the blob grows, so the
//! rover does not overrun the parachute (a 2007 field failure).

use crate::devices::{Blob, Sensors};
use crate::geo::Vector2;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraAttractConfig {
    /// The camera's horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Consecutive frames without a blob before the history is dropped (BLOB_ZERO_EXCEEDED).
    pub blob_zero_exceeded: u32,
    /// Consecutive "reached" frames needed before REACHED (BLOB_REACHED_THLD).
    pub blob_reached_thld: u32,
    /// "Reached": the blob covers at least this share of the frame...
    pub reached_area_fraction: f64,
    /// ...and its centroid is below this share of the frame's height.
    pub reached_centroid_y_fraction: f64,
    /// Blobs smaller than this share of the frame are ignored as noise.
    pub min_area_fraction: f64,
    /// The least approach speed, as a magnitude.
    pub min_approach: f64,
    /// Magnitude of the search trajectory.
    pub search_magnitude: f64,
    /// Search direction starts here (degrees left) and opens up...
    pub spiral_start_deg: f64,
    /// ...at this many degrees per second...
    pub spiral_rate_dps: f64,
    /// ...down to this (wider circles).
    pub spiral_min_deg: f64,
    /// The spiral starts over when the search has not run for this long.
    pub spiral_reset_s: f64,
}

impl Default for CameraAttractConfig {
    fn default() -> Self {
        Self {
            hfov_deg: 60.0,
            blob_zero_exceeded: 10,
            blob_reached_thld: 3,
            reached_area_fraction: 0.05,
            reached_centroid_y_fraction: 0.9,
            min_area_fraction: 0.00002,
            min_approach: 0.08,
            search_magnitude: 0.4,
            spiral_start_deg: 80.0,
            spiral_rate_dps: 0.4,
            spiral_min_deg: 25.0,
            spiral_reset_s: 10.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TrackingState {
    #[serde(rename = "NONE")]
    None,
    #[serde(rename = "ACTIVE")]
    Active,
    #[serde(rename = "REACHED")]
    Reached,
}

impl TrackingState {
    pub fn name(self) -> &'static str {
        match self {
            TrackingState::None => "NONE",
            TrackingState::Active => "ACTIVE",
            TrackingState::Reached => "REACHED",
        }
    }
}

/// The blob being tracked, in frame-relative terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackedBlob {
    pub blob: Blob,
    pub width: u32,
    pub height: u32,
    /// Whether it came from this frame or from history.
    pub fresh: bool,
}

impl TrackedBlob {
    fn area_fraction(&self) -> f64 {
        f64::from(self.blob.area) / (f64::from(self.width) * f64::from(self.height))
    }
}

#[derive(Debug, Clone)]
pub struct CameraAttract {
    cfg: CameraAttractConfig,
    state: TrackingState,
    last_blob: Option<TrackedBlob>,
    consecutive_misses: u32,
    blob_num_times_reached: u32,
    spiral_starttime: Option<f64>,
    last_search_at: Option<f64>,
    searching: bool,
    speed_limit: f64,
}

impl CameraAttract {
    pub fn new(cfg: CameraAttractConfig) -> Self {
        Self {
            cfg,
            state: TrackingState::None,
            last_blob: None,
            consecutive_misses: 0,
            blob_num_times_reached: 0,
            spiral_starttime: None,
            last_search_at: None,
            searching: false,
            speed_limit: 1.0,
        }
    }

    pub fn state(&self) -> TrackingState {
        self.state
    }

    /// The blob reported this tick (fresh or from history).
    pub fn current(&self) -> Option<TrackedBlob> {
        (self.state != TrackingState::None)
            .then_some(self.last_blob)
            .flatten()
    }

    /// The camera's horizontal field of view, degrees.
    pub fn hfov_deg(&self) -> f64 {
        self.cfg.hfov_deg
    }

    pub fn searching(&self) -> bool {
        self.searching
    }

    /// Largest magnitude the fused trajectory should have while approaching.
    pub fn speed_limit(&self) -> f64 {
        self.speed_limit
    }

    /// Forgets the history (after a pickup, the old blob means nothing).
    pub fn reset(&mut self) {
        self.state = TrackingState::None;
        self.last_blob = None;
        self.consecutive_misses = 0;
        self.blob_num_times_reached = 0;
    }

    /// Updates from this tick's blobfinder data. `None` data (no frame this
    /// tick) keeps the state; a frame without a usable blob counts a miss.
    /// Without a blob the output is the search direction, from the spiral's
    /// clock as it stands (see `advance_search`).
    pub fn update(&mut self, sensors: &Sensors) -> Vector2 {
        let now = sensors.now;
        if let Some(frame) = sensors.blobs.as_ref().filter(|r| r.valid) {
            let frame = &frame.value;
            let min_area =
                self.cfg.min_area_fraction * f64::from(frame.width) * f64::from(frame.height);
            // Only one blob is tracked: the largest usable one (frames list largest first).
            match frame.blobs.iter().find(|b| f64::from(b.area) >= min_area) {
                Some(b) => {
                    let tracked = TrackedBlob {
                        blob: *b,
                        width: frame.width,
                        height: frame.height,
                        fresh: true,
                    };
                    self.last_blob = Some(tracked);
                    self.consecutive_misses = 0;
                    if self.meets_reached(&tracked) {
                        self.blob_num_times_reached += 1;
                    } else {
                        self.blob_num_times_reached = 0;
                    }
                    let next = if self.blob_num_times_reached > self.cfg.blob_reached_thld {
                        TrackingState::Reached
                    } else {
                        TrackingState::Active
                    };
                    self.set_state(next, now);
                }
                None => {
                    self.consecutive_misses += 1;
                    if let Some(last) = self.last_blob.as_mut() {
                        last.fresh = false;
                    }
                    if self.consecutive_misses > self.cfg.blob_zero_exceeded {
                        self.last_blob = None;
                        self.blob_num_times_reached = 0;
                        self.set_state(TrackingState::None, now);
                    }
                }
            }
        } else if sensors.blobs.is_none() && self.last_blob.is_none() {
            self.set_state(TrackingState::None, now);
        }

        match (self.state, self.last_blob) {
            (TrackingState::None, _) | (_, None) => self.search(now),
            (TrackingState::Reached, Some(_)) => {
                self.searching = false;
                self.speed_limit = 0.0;
                Vector2::ZERO
            }
            (TrackingState::Active, Some(t)) => {
                self.searching = false;
                self.approach(&t)
            }
        }
    }

    /// Whether a blob is big enough to be the parachute right in front of
    /// the rover (used to check it is gone after a pickup).
    pub fn looks_close(&self, t: &TrackedBlob) -> bool {
        t.area_fraction() >= 0.5 * self.cfg.reached_area_fraction
    }

    fn meets_reached(&self, t: &TrackedBlob) -> bool {
        t.area_fraction() >= self.cfg.reached_area_fraction
            && t.blob.centroid_y >= self.cfg.reached_centroid_y_fraction * f64::from(t.height)
    }

    fn approach(&mut self, t: &TrackedBlob) -> Vector2 {
        let half_width = f64::from(t.width) / 2.0;
        // Right of centre is a turn to the right: negative, left positive.
        let offset = (t.blob.centroid_x - half_width) / half_width;
        let direction = -offset * (self.cfg.hfov_deg / 2.0).to_radians();
        let grown = (t.area_fraction() / self.cfg.reached_area_fraction).min(1.0);
        let low = (t.blob.centroid_y / f64::from(t.height)).clamp(0.0, 1.0);
        // Slow down as the blob grows and sinks toward the bottom of the view.
        let closeness =
            grown.max(((low - 0.5) / (self.cfg.reached_centroid_y_fraction - 0.5)).clamp(0.0, 1.0));
        self.speed_limit = (1.0 - closeness).max(self.cfg.min_approach);
        Vector2::new(1.0, direction)
    }

    /// The search trajectory: the spiral's direction at `now`. A search
    /// that would start over (`spiral_start`) points where a new spiral
    /// begins.
    fn search(&mut self, now: f64) -> Vector2 {
        self.searching = true;
        self.speed_limit = 1.0;
        let elapsed = now - self.spiral_start(now);
        let deg = (self.cfg.spiral_start_deg - self.cfg.spiral_rate_dps * elapsed)
            .max(self.cfg.spiral_min_deg);
        Vector2::new(self.cfg.search_magnitude, deg.to_radians())
    }

    /// When the spiral searched at `now` started: `now` itself when there
    /// was none, or the search has not run for `spiral_reset_s`.
    fn spiral_start(&self, now: f64) -> f64 {
        let idle = self
            .last_search_at
            .is_none_or(|t| now - t > self.cfg.spiral_reset_s);
        match self.spiral_starttime {
            Some(start) if !idle => start,
            _ => now,
        }
    }

    /// The short game searches with this tick's output: the spiral's clock
    /// runs (starting now if the search was idle). Called after `update`,
    /// on each tick the short game is active while no blob is tracked.
    pub fn advance_search(&mut self, now: f64) {
        let start = self.spiral_start(now);
        if self.spiral_starttime != Some(start) {
            tracing::info!(target: "camera_attract", "no blob: starting the spiral search");
            self.spiral_starttime = Some(start);
        }
        self.last_search_at = Some(now);
    }

    fn set_state(&mut self, state: TrackingState, now: f64) {
        if state != self.state {
            tracing::info!(target: "camera_attract", from = self.state.name(), to = state.name(), t = now, "tracking state");
            self.state = state;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{BlobFrame, Reading};

    fn blob(cx: f64, cy: f64, area: u32) -> Blob {
        Blob {
            centroid_x: cx,
            centroid_y: cy,
            area,
            left: 0,
            top: 0,
            right: 1,
            bottom: 1,
            color: 0xff6600,
        }
    }

    fn frame(now: f64, blobs: Vec<Blob>) -> Sensors {
        Sensors {
            now,
            blobs: Some(Reading::valid(
                BlobFrame {
                    width: 640,
                    height: 480,
                    blobs,
                },
                now,
            )),
            ..Sensors::default()
        }
    }

    #[test]
    fn history_reports_the_last_blob_until_the_misses_exceed_the_threshold() {
        let cfg = CameraAttractConfig::default();
        let mut c = CameraAttract::new(cfg.clone());
        c.update(&frame(0.0, vec![blob(400.0, 240.0, 500)]));
        assert_eq!(c.state(), TrackingState::Active);
        for i in 1..=cfg.blob_zero_exceeded {
            let v = c.update(&frame(f64::from(i) * 0.1, vec![]));
            assert_eq!(
                c.state(),
                TrackingState::Active,
                "miss {i}: history still reported"
            );
            assert!(!c.current().expect("blob").fresh);
            assert!(v.direction < 0.0, "still steering right toward it");
        }
        let v = c.update(&frame(2.0, vec![]));
        assert_eq!(c.state(), TrackingState::None);
        assert!(c.searching() && v.direction > 0.0, "search turns left");
        c.update(&frame(2.1, vec![blob(320.0, 240.0, 500)]));
        assert_eq!(c.state(), TrackingState::Active);
    }

    #[test]
    fn reached_only_after_the_threshold_is_exceeded() {
        let cfg = CameraAttractConfig::default();
        let mut c = CameraAttract::new(cfg.clone());
        let big = blob(320.0, 445.0, 20_000);
        for i in 0..cfg.blob_reached_thld {
            c.update(&frame(f64::from(i) * 0.1, vec![big]));
            assert_eq!(c.state(), TrackingState::Active, "frame {i}");
        }
        let v = c.update(&frame(1.0, vec![big]));
        assert_eq!(c.state(), TrackingState::Reached);
        assert_eq!(v, Vector2::ZERO);
        // A frame that does not meet the criteria resets the count.
        c.update(&frame(1.1, vec![blob(320.0, 200.0, 20_000)]));
        assert_eq!(c.state(), TrackingState::Active);
        c.update(&frame(1.2, vec![big]));
        assert_eq!(c.state(), TrackingState::Active);
    }

    #[test]
    fn approach_slows_as_the_blob_grows() {
        let mut c = CameraAttract::new(CameraAttractConfig::default());
        c.update(&frame(0.0, vec![blob(320.0, 250.0, 300)]));
        let far = c.speed_limit();
        c.update(&frame(0.1, vec![blob(320.0, 330.0, 8_000)]));
        let near = c.speed_limit();
        assert!(far > 0.9 && near < far && near >= 0.1, "{far} {near}");
        let v = c.update(&frame(0.2, vec![blob(100.0, 330.0, 8_000)]));
        assert!(v.direction > 0.0, "a blob on the left is a left turn");
        assert!((v.direction - (220.0 / 320.0) * 30f64.to_radians()).abs() < 1e-9);
    }

    #[test]
    fn spiral_opens_up_and_restarts_after_a_pause() {
        let cfg = CameraAttractConfig::default();
        let mut c = CameraAttract::new(cfg.clone());
        let direction_at = |c: &mut CameraAttract, from: f64, to: f64| {
            let mut last = 0.0;
            let mut t = from;
            while t <= to + 1e-9 {
                last = c.update(&frame(t, vec![])).direction;
                if c.searching() {
                    c.advance_search(t);
                }
                t += 0.1;
            }
            last
        };
        let first = direction_at(&mut c, 0.0, 0.0);
        let later = direction_at(&mut c, 0.1, 60.0);
        let much_later = direction_at(&mut c, 60.1, 300.0);
        assert!((first - cfg.spiral_start_deg.to_radians()).abs() < 1e-9);
        assert!(
            first > later && later > much_later,
            "{first} {later} {much_later}"
        );
        assert!((much_later - cfg.spiral_min_deg.to_radians()).abs() < 1e-9);
        // A blob is tracked for a while, then lost: the search resumes where
        // it was if it paused briefly, and starts over after a long pause.
        c.update(&frame(300.1, vec![blob(320.0, 240.0, 500)]));
        let resumed = direction_at(&mut c, 300.2, 301.4);
        assert!(
            (resumed - cfg.spiral_min_deg.to_radians()).abs() < 1e-9,
            "{resumed}"
        );
        for i in 0..200 {
            c.update(&frame(
                301.5 + f64::from(i) * 0.1,
                vec![blob(320.0, 240.0, 500)],
            ));
        }
        let restarted = direction_at(&mut c, 321.5, 322.7);
        assert!(
            restarted > much_later + 0.5,
            "starts over near the start angle: {restarted}"
        );
    }

    #[test]
    fn observing_without_searching_leaves_the_spiral_where_it_was() {
        let cfg = CameraAttractConfig::default();
        let mut c = CameraAttract::new(cfg.clone());
        // Observed for a long time (the long game), never searched with.
        for i in 0..3000 {
            let v = c.update(&frame(f64::from(i) * 0.1, vec![]));
            assert!(c.searching());
            assert!((v.direction - cfg.spiral_start_deg.to_radians()).abs() < 1e-9);
        }
        // The short game searches from t = 300 s: a new spiral, opening up
        // from then on.
        let mut t = 300.0;
        let first = c.update(&frame(t, vec![])).direction;
        c.advance_search(t);
        while t < 330.0 {
            t += 0.1;
            c.update(&frame(t, vec![]));
            c.advance_search(t);
        }
        let later = c.update(&frame(t, vec![])).direction;
        assert!((first - cfg.spiral_start_deg.to_radians()).abs() < 1e-9);
        let opened = (cfg.spiral_rate_dps * 30.0).to_radians();
        assert!((first - later - opened).abs() < 1e-3, "{first} {later}");
    }

    #[test]
    fn specks_below_the_minimum_area_are_ignored() {
        let mut c = CameraAttract::new(CameraAttractConfig::default());
        c.update(&frame(0.0, vec![blob(100.0, 300.0, 2)]));
        assert_eq!(c.state(), TrackingState::None);
    }
}
