//! `McapSink`: the MCAP writer the run-log thread owns. Chunked (LZ4) and
//! indexed; every flush closes the current chunk, so a file cut short by a
//! power loss still reads up to its last closed chunk. JSON encoding of
//! telemetry and JPEG encoding of frames happen here, not on the tick.

use super::{log_time_ns, schemas, topics, MissionRecord, RecordMsg, RecordOptions};
use crate::controller::telemetry::Telemetry;
use crate::devices::Frame;
use crate::runlog::{SideFile, SideMsg};
use base64::Engine;
use mcap::records::MessageHeader;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Chunks close at this size (uncompressed) or at each timed flush.
const CHUNK_SIZE: u64 = 512 * 1024;

struct Channels {
    input: u16,
    output: u16,
    telemetry: u16,
    log: u16,
    camera: u16,
    estimate: u16,
    gps: u16,
    beacon: u16,
    truth: u16,
    summary: u16,
}

pub struct McapSink {
    writer: mcap::Writer<BufWriter<File>>,
    ch: Channels,
    seq: u32,
    start_unix_ns: u64,
    options: RecordOptions,
    last_frame_t: Option<f64>,
    /// The first write error, reported once in the log and the summary.
    error: Option<String>,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("seq", &self.seq)
            .finish_non_exhaustive()
    }
}

fn mcap_err(e: mcap::McapError) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

impl McapSink {
    /// Creates (truncating) `path` with every channel declared.
    pub fn create(
        path: &Path,
        start_unix_ns: u64,
        options: RecordOptions,
    ) -> std::io::Result<Self> {
        let file = File::create(path)?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .chunk_size(Some(CHUNK_SIZE))
            .profile("")
            .library("comeback")
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mcap_err)?;
        let mut channel = |name: &str, schema: Value, topic: &str| -> std::io::Result<u16> {
            let data = serde_json::to_vec(&schema).map_err(std::io::Error::other)?;
            let id = writer
                .add_schema(name, "jsonschema", &data)
                .map_err(mcap_err)?;
            writer
                .add_channel(id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err)
        };
        let log = channel("foxglove.Log", schemas::foxglove_log(), topics::LOG)?;
        let camera = channel(
            "foxglove.CompressedImage",
            schemas::foxglove_compressed_image(),
            topics::CAMERA,
        )?;
        let fix = schemas::foxglove_location_fix;
        let estimate = channel("foxglove.LocationFix", fix(), topics::ESTIMATE)?;
        let gps = channel("foxglove.LocationFix", fix(), topics::GPS)?;
        let beacon = channel("foxglove.LocationFix", fix(), topics::BEACON)?;
        let truth = channel("foxglove.LocationFix", fix(), topics::TRUTH)?;
        let input = channel(
            "comeback.ControllerInput",
            schemas::controller_input(),
            topics::INPUT,
        )?;
        let output = channel(
            "comeback.ControllerOutput",
            schemas::controller_output(),
            topics::OUTPUT,
        )?;
        let telemetry = channel(
            "comeback.Telemetry",
            schemas::telemetry(),
            topics::TELEMETRY,
        )?;
        let summary = channel("comeback.Summary", schemas::summary(), topics::SUMMARY)?;
        Ok(Self {
            writer,
            ch: Channels {
                input,
                output,
                telemetry,
                log,
                camera,
                estimate,
                gps,
                beacon,
                truth,
                summary,
            },
            seq: 0,
            start_unix_ns,
            options,
            last_frame_t: None,
            error: None,
        })
    }

    /// The first write error, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    fn note(&mut self, r: Result<(), impl std::fmt::Display>) {
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e.to_string());
            }
        }
    }

    fn put(&mut self, channel: u16, t: f64, data: &[u8]) {
        let time = log_time_ns(self.start_unix_ns, t);
        self.seq = self.seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: time,
            publish_time: time,
        };
        let r = self.writer.write_to_known_channel(&header, data);
        self.note(r);
    }

    fn put_json(&mut self, channel: u16, t: f64, value: &impl serde::Serialize) {
        match serde_json::to_vec(value) {
            Ok(data) => self.put(channel, t, &data),
            Err(e) => self.note(Err(e)),
        }
    }

    fn fix(&mut self, channel: u16, t: f64, frame: &str, lat: f64, lon: f64, alt: f64) {
        let msg = location_fix(log_time_ns(self.start_unix_ns, t), frame, lat, lon, alt);
        self.put_json(channel, t, &msg);
    }

    /// One run-log record (as written to log.jsonl) as a `foxglove.Log`.
    pub fn log(&mut self, record: &Value) {
        let t = record["t"].as_f64().unwrap_or(0.0);
        let msg = log_message(record, log_time_ns(self.start_unix_ns, t));
        self.put_json(self.ch.log, t, &msg);
    }

    pub fn handle(&mut self, msg: RecordMsg) {
        match msg {
            RecordMsg::Start {
                mission,
                config,
                map_json,
            } => self.start(&mission, &config, map_json),
            RecordMsg::Tick {
                input,
                decision,
                telemetry,
            } => {
                let t = input.t;
                self.put_json(self.ch.input, t, &input);
                self.put_json(self.ch.output, t, &decision);
                self.positions(t, &input.sensors, &telemetry);
                self.put_json(self.ch.telemetry, t, &telemetry);
            }
            RecordMsg::Frame { t, frame } => self.frame(t, &frame),
            RecordMsg::Attachment { name, t, data } => self.attach(&name, t, data),
            RecordMsg::Summary(summary) => {
                let t = summary["mission_time_s"].as_f64().unwrap_or(0.0);
                self.put_json(self.ch.summary, t, &summary);
            }
        }
    }

    fn start(
        &mut self,
        mission: &MissionRecord,
        config: &crate::controller::config::RoverConfig,
        map_json: Option<String>,
    ) {
        let mut meta = BTreeMap::new();
        meta.insert(
            "mission".to_string(),
            serde_json::to_string(mission).unwrap_or_default(),
        );
        let r = self.writer.write_metadata(&mcap::records::Metadata {
            name: "comeback.run".into(),
            metadata: meta,
        });
        self.note(r);
        let config_json = serde_json::to_vec_pretty(config).unwrap_or_default();
        self.attach("config.json", 0.0, config_json);
        if let Some(map) = map_json {
            self.attach("map.json", 0.0, map.into_bytes());
        }
    }

    fn attach(&mut self, name: &str, t: f64, data: Vec<u8>) {
        let time = log_time_ns(self.start_unix_ns, t);
        let r = self.writer.attach(&mcap::Attachment {
            log_time: time,
            create_time: time,
            name: name.to_string(),
            media_type: "application/json".into(),
            data: std::borrow::Cow::Owned(data),
        });
        self.note(r);
    }

    fn positions(&mut self, t: f64, sensors: &crate::devices::Sensors, tel: &Telemetry) {
        if let Some(r) = &tel.rover {
            let alt = sensors.gps.as_ref().map_or(0.0, |g| g.value.alt_m);
            self.fix(self.ch.estimate, t, "estimate", r.lat, r.lon, alt);
        }
        if let Some(g) = &sensors.gps {
            let p = g.value.position;
            self.fix(self.ch.gps, t, "gps", p.lat, p.lon, g.value.alt_m);
        }
        if let Some(b) = &sensors.beacon {
            let p = b.value.position;
            self.fix(self.ch.beacon, t, "beacon", p.lat, p.lon, b.value.alt_m);
        }
        if let Some([lat, lon]) = tel.sim.as_ref().and_then(|s| s.rover) {
            self.fix(self.ch.truth, t, "sim_truth", lat, lon, 0.0);
        }
    }

    fn frame(&mut self, t: f64, frame: &Frame) {
        let rate = self.options.frame_rate_hz;
        if rate <= 0.0
            || self
                .last_frame_t
                .is_some_and(|last| t - last < 1.0 / rate - 1e-9)
        {
            return;
        }
        let (Ok(w), Ok(h)) = (u16::try_from(frame.width()), u16::try_from(frame.height())) else {
            return;
        };
        let mut jpeg = Vec::with_capacity(frame.pixels().len() / 10);
        let encoded = jpeg_encoder::Encoder::new(&mut jpeg, self.options.jpeg_quality).encode(
            frame.pixels(),
            w,
            h,
            jpeg_encoder::ColorType::Rgb,
        );
        if let Err(e) = encoded {
            self.note(Err(e));
            return;
        }
        self.last_frame_t = Some(t);
        let msg = compressed_image(log_time_ns(self.start_unix_ns, t), &jpeg);
        self.put_json(self.ch.camera, t, &msg);
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn flush(&mut self) {
        let r = self.writer.flush();
        self.note(r);
    }

    /// Writes the summary section (indexes, statistics) and closes the file.
    pub fn finish(mut self) -> Option<String> {
        let r = self.writer.finish().map(|_| ());
        self.note(r);
        self.error
    }
}

/// A Foxglove `time` (`{sec, nsec}`) from ns since the Unix epoch.
pub fn stamp(unix_ns: u64) -> Value {
    json!({"sec": unix_ns / 1_000_000_000, "nsec": unix_ns % 1_000_000_000})
}

/// A `foxglove.LocationFix` message (covariance unknown), stamped `unix_ns`.
pub fn location_fix(unix_ns: u64, frame: &str, lat: f64, lon: f64, alt: f64) -> Value {
    json!({
        "timestamp": stamp(unix_ns),
        "frame_id": frame,
        "latitude": lat,
        "longitude": lon,
        "altitude": alt,
        "position_covariance": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "position_covariance_type": 0
    })
}

/// A `foxglove.CompressedImage` message of one JPEG frame (its bytes in
/// base64, as JSON carries them), stamped `unix_ns`.
pub fn compressed_image(unix_ns: u64, jpeg: &[u8]) -> Value {
    json!({
        "timestamp": stamp(unix_ns),
        "frame_id": "camera",
        "data": base64::engine::general_purpose::STANDARD.encode(jpeg),
        "format": "jpeg"
    })
}

/// One run-log record (as written to log.jsonl) as a `foxglove.Log`
/// message, stamped `unix_ns`: the record's own fields follow its message.
pub fn log_message(record: &Value, unix_ns: u64) -> Value {
    let level = match record["level"].as_str() {
        Some("trace" | "debug") => 1,
        Some("info") => 2,
        Some("warn") => 3,
        Some("error") => 4,
        _ => 0,
    };
    let mut text = record["msg"].as_str().unwrap_or_default().to_string();
    if let Some(map) = record.as_object() {
        for (k, v) in map {
            if !matches!(k.as_str(), "t" | "wall" | "level" | "component" | "msg") {
                text.push_str(&format!(" {k}={v}"));
            }
        }
    }
    json!({
        "timestamp": stamp(unix_ns),
        "level": level,
        "message": text,
        "name": record["component"].as_str().unwrap_or_default(),
        "file": "",
        "line": 0
    })
}

/// The record is the run log's side file: written on the run-log thread.
impl SideFile for McapSink {
    fn log(&mut self, record: &Value) {
        McapSink::log(self, record);
    }

    fn handle(&mut self, msg: SideMsg) {
        match msg.downcast::<RecordMsg>() {
            Ok(msg) => McapSink::handle(self, *msg),
            Err(_) => {
                self.error.get_or_insert_with(|| {
                    "the run record was sent something other than a record message".into()
                });
            }
        }
    }

    fn flush(&mut self) {
        McapSink::flush(self);
    }

    fn finish(self: Box<Self>) -> Option<String> {
        McapSink::finish(*self)
    }
}
