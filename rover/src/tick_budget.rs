//! What each stage of a control tick costs: sense, behaviours, planner,
//! vision, fusion, telemetry, log. Off unless [`enable`]d (by
//! `bench_mission`); off, a stage costs one thread-local flag read.
//!
//! Stages nest and are charged exclusively: while the planner runs inside
//! the behaviours, the clock runs for the planner only, and a log line
//! written by the planner is charged to `log`. So the stages of a tick add
//! up to the tick. Everything is per thread: the control loop runs on one
//! thread, and a benchmark reads the figures on that thread after the run.

use std::cell::{Cell, RefCell};
use std::time::Instant;

/// The stages of a tick, in the order they are reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Stepping the world and reading every device (less the vision).
    Sense,
    /// The controller's primitive and abstract behaviours (less what is
    /// charged to the planner and fusion).
    Behaviours,
    /// A* re-planning.
    Planner,
    /// The camera blobfinder's detection (rendering the frame is `sense`).
    Vision,
    /// Fusing the behaviours' vectors into one drive command.
    Fusion,
    /// Building the telemetry snapshot for the ground station.
    Telemetry,
    /// Writing run-log lines.
    Log,
}

impl Stage {
    pub const ALL: [Stage; 7] = [
        Stage::Sense,
        Stage::Behaviours,
        Stage::Planner,
        Stage::Vision,
        Stage::Fusion,
        Stage::Telemetry,
        Stage::Log,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Sense => "sense",
            Stage::Behaviours => "behaviours",
            Stage::Planner => "planner",
            Stage::Vision => "vision",
            Stage::Fusion => "fusion",
            Stage::Telemetry => "telemetry",
            Stage::Log => "log",
        }
    }
}

const N: usize = Stage::ALL.len();

struct Clock {
    /// The stage being charged and since when; `None` between stages.
    current: Option<(Stage, Instant)>,
    /// Nanoseconds charged to each stage in the current tick.
    tick: [u64; N],
}

thread_local! {
    static ENABLED: Cell<bool> = const { Cell::new(false) };
    static CLOCK: RefCell<Clock> = const { RefCell::new(Clock { current: None, tick: [0; N] }) };
    static SAMPLES: RefCell<Vec<[u32; N]>> = const { RefCell::new(Vec::new()) };
}

/// Starts recording on this thread (and forgets earlier ticks).
pub fn enable() {
    ENABLED.with(|e| e.set(true));
    SAMPLES.with(|s| s.borrow_mut().clear());
}

/// Whether this thread records stages.
pub fn enabled() -> bool {
    ENABLED.with(Cell::get)
}

/// Charges the running stage up to now, then switches to `next`.
fn switch(next: Option<Stage>) -> Option<Stage> {
    CLOCK.with(|c| {
        let mut c = c.borrow_mut();
        let now = Instant::now();
        let prev = c.current.map(|(s, _)| s);
        if let Some((s, since)) = c.current {
            c.tick[s as usize] += now.duration_since(since).as_nanos() as u64;
        }
        c.current = next.map(|s| (s, now));
        prev
    })
}

/// Charges the time until it is dropped to a stage (see [`enter`]).
#[derive(Debug)]
#[must_use = "the stage ends when the guard is dropped"]
pub struct StageGuard {
    /// The stage to go back to; `None` inside = between stages.
    outer: Option<Option<Stage>>,
}

impl Drop for StageGuard {
    fn drop(&mut self) {
        if let Some(outer) = self.outer {
            switch(outer);
        }
    }
}

/// Charges the time from now until the guard drops to `stage` (exclusive
/// of stages entered meanwhile).
#[inline]
pub fn enter(stage: Stage) -> StageGuard {
    StageGuard {
        outer: enabled().then(|| switch(Some(stage))),
    }
}

/// Runs `f` as `stage` (exclusive of stages nested inside it).
#[inline]
pub fn time<T>(stage: Stage, f: impl FnOnce() -> T) -> T {
    let _stage = enter(stage);
    f()
}

/// Ends a tick: its stage costs become one sample.
pub fn end_tick() {
    if !enabled() {
        return;
    }
    let tick = CLOCK.with(|c| std::mem::take(&mut c.borrow_mut().tick));
    let ns = tick.map(|ns| ns.min(u64::from(u32::MAX)) as u32);
    SAMPLES.with(|s| s.borrow_mut().push(ns));
}

/// Mean and 99th percentile of one stage over the recorded ticks, µs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageCost {
    pub stage: Stage,
    pub mean_us: f64,
    pub p99_us: f64,
}

/// The recorded ticks' cost per stage, and forgets them. Empty when
/// nothing was recorded.
pub fn take_report() -> (usize, Vec<StageCost>) {
    let samples = SAMPLES.with(|s| std::mem::take(&mut *s.borrow_mut()));
    if samples.is_empty() {
        return (0, Vec::new());
    }
    let costs = Stage::ALL
        .iter()
        .map(|&stage| {
            let mut ns: Vec<u32> = samples.iter().map(|t| t[stage as usize]).collect();
            ns.sort_unstable();
            let mean = ns.iter().map(|&v| f64::from(v)).sum::<f64>() / ns.len() as f64;
            let p99 = ns[((ns.len() - 1) as f64 * 0.99).round() as usize];
            StageCost {
                stage,
                mean_us: mean / 1e3,
                p99_us: f64::from(p99) / 1e3,
            }
        })
        .collect();
    (samples.len(), costs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_stages_are_charged_exclusively_and_off_records_nothing() {
        // Off: nothing is recorded.
        time(Stage::Sense, || ());
        end_tick();
        assert_eq!(take_report().0, 0);

        enable();
        for _ in 0..3 {
            time(Stage::Behaviours, || {
                time(Stage::Planner, || std::hint::black_box(()));
            });
            end_tick();
        }
        let (ticks, costs) = take_report();
        assert_eq!(ticks, 3);
        assert_eq!(costs.len(), 7);
        assert_eq!(costs[0].stage, Stage::Sense);
        // Sense never ran: nothing charged to it.
        assert_eq!(costs[0].mean_us, 0.0);
        assert!(costs
            .iter()
            .all(|c| c.p99_us >= 0.0 && c.mean_us.is_finite()));
        ENABLED.with(|e| e.set(false));
    }
}
