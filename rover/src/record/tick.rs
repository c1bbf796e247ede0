//! `TickRecorder`: the control loop's side of the record. It collects what
//! the loop applies to the controller during a tick (E-STOP, map swaps),
//! then hands the tick's inputs, decision, telemetry and camera frame to the
//! run-log thread. Building these costs clones, never I/O.

use super::{
    Control, HealthRecord, MissionRecord, RecordMsg, RecordedTick, TickDecision, TickInput,
};
use crate::controller::config::RoverConfig;
use crate::controller::telemetry::Telemetry;
use crate::controller::TickOutput;
use crate::devices::{DeviceHealth, Sensors};
use crate::planner::Map;
use crate::runlog::Recorder;

#[derive(Debug)]
pub struct TickRecorder {
    /// None: this run is not recorded.
    recorder: Option<Recorder>,
    controls: Vec<Control>,
    frame_rate_hz: f64,
    last_frame_t: Option<f64>,
}

impl TickRecorder {
    pub fn new(recorder: Option<Recorder>, frame_rate_hz: f64) -> Self {
        Self {
            recorder,
            controls: Vec::new(),
            frame_rate_hz,
            last_frame_t: None,
        }
    }

    /// Whether this run is recorded.
    pub fn active(&self) -> bool {
        self.recorder.is_some()
    }

    fn send(&self, msg: RecordMsg) {
        if let Some(r) = &self.recorder {
            r.send(Box::new(msg));
        }
    }

    /// The run's metadata, config and starting map, before the first tick.
    pub fn start(&self, mission: MissionRecord, config: &RoverConfig, map: Option<&Map>) {
        self.send(RecordMsg::Start {
            mission: Box::new(mission),
            config: Box::new(config.clone()),
            map_json: map.map(Map::to_json),
        });
    }

    /// Kept whether or not the run is recorded: a live relay of the ticks
    /// shows it too (`tick` drops it when nobody takes the tick).
    pub fn estop(&mut self, latched: bool) {
        self.controls.push(Control::Estop(latched));
    }

    /// A map swap at `tick`: the map is stored as an attachment for replay.
    pub fn map(&mut self, tick: u64, t: f64, map: &Map, name: &str) {
        if !self.active() {
            return;
        }
        let attachment = format!("map-{tick}.json");
        self.send(RecordMsg::Attachment {
            name: attachment.clone(),
            t,
            data: map.to_json().into_bytes(),
        });
        self.controls.push(Control::Map {
            name: name.to_string(),
            attachment,
        });
    }

    /// Whether a frame read at `t` is due under the configured rate.
    pub fn frame_due(&self, t: f64) -> bool {
        self.active()
            && self.frame_rate_hz > 0.0
            && self
                .last_frame_t
                .is_none_or(|last| t - last >= 1.0 / self.frame_rate_hz - 1e-9)
    }

    pub fn frame(&mut self, t: f64, frame: std::sync::Arc<crate::devices::Frame>) {
        self.last_frame_t = Some(t);
        self.send(RecordMsg::Frame { t, frame });
    }

    /// One tick: what the controller was given and what it decided, sent
    /// to the record when the run is recorded, and returned as well when
    /// `relay` asks for it (a live relay, `MissionHooks::publish_tick`).
    #[allow(clippy::too_many_arguments)]
    pub fn tick(
        &mut self,
        tick: u64,
        sensors: &Sensors,
        health: &[DeviceHealth],
        hold: bool,
        abort: bool,
        out: &TickOutput,
        telemetry: Telemetry,
        relay: bool,
    ) -> Option<RecordedTick> {
        if !self.active() && !relay {
            self.controls.clear();
            return None;
        }
        let t = sensors.now;
        let input = TickInput {
            tick,
            t,
            sensors: sensors.clone(),
            health: health.iter().map(HealthRecord::of).collect(),
            controls: std::mem::take(&mut self.controls),
            hold,
            abort,
        };
        let decision = TickDecision {
            tick,
            t,
            drive: out.drive,
            arm: out.arm,
            wants_camera: out.wants_camera,
            end: out.end.map(end_name),
            active_behavior: telemetry.active_behavior,
        };
        let relayed = relay.then(|| RecordedTick {
            input: input.clone(),
            decision: decision.clone(),
        });
        if self.active() {
            self.send(RecordMsg::Tick {
                input: Box::new(input),
                decision,
                telemetry: Box::new(telemetry),
            });
        }
        relayed
    }

    pub fn summary(&self, summary: serde_json::Value) {
        self.send(RecordMsg::Summary(summary));
    }
}

/// An end reason's snake_case name.
pub fn end_name(r: crate::controller::EndReason) -> String {
    serde_json::to_value(r)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}
