//! The run log: `runs/<run_id>/log.jsonl`, one JSON object per tracing
//! record with `t` (mission clock, s), `wall` (RFC 3339), `level`,
//! `component` (the record's target: controller, waypoint_attract, ...),
//! `msg` and the record's fields. A writer thread of its own does the
//! file I/O, so a slow disk never stalls a control tick; it flushes at
//! least twice a second and when the log closes, so a download while the
//! run goes on sees recent records and a crash loses under a second.
//! The same thread writes a second file when asked (the run record,
//! `run.mcap`, a `SideFile` from `crate::record`): the control loop hands it
//! values through a `Recorder`. The log knows nothing of that file's
//! contents, so every module may log without depending on the record.

use serde_json::{Map, Value};
use std::any::Any;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, SystemTime};
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

/// The mission clock as the log sees it, set by the control loop each tick.
#[derive(Debug, Clone, Default)]
pub struct MissionClock(Arc<AtomicU64>);

impl MissionClock {
    pub fn set(&self, t: f64) {
        self.0.store(t.to_bits(), Ordering::Relaxed);
    }

    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// A file the run-log thread writes beside log.jsonl, so that one thread
/// does all of a run's disk I/O and the control loop never waits for it.
pub trait SideFile: Send {
    /// Each log record, as written to log.jsonl.
    fn log(&mut self, record: &Value);
    /// A message the control loop sent through a `Recorder`.
    fn handle(&mut self, msg: SideMsg);
    /// Makes what was written so far durable.
    fn flush(&mut self);
    /// Finishes the file; returns the first error it met, if any.
    fn finish(self: Box<Self>) -> Option<String>;
}

/// What a `Recorder` carries to the `SideFile`, which knows its type.
pub type SideMsg = Box<dyn Any + Send>;

enum LogMsg {
    Line(Value),
    Record(SideMsg),
    Flush(mpsc::Sender<()>),
    /// Finish the record (its summary section) and acknowledge.
    Close(mpsc::Sender<Option<String>>),
}

/// The writer thread's inbox; dropping the last handle ends the thread
/// after it has written and flushed everything sent.
struct Writer {
    tx: Mutex<mpsc::Sender<LogMsg>>,
}

const FLUSH_EVERY: Duration = Duration::from_millis(500);
/// A record chunk closes at least this often, so a power loss costs at
/// most about this much of the record.
const CHUNK_EVERY: Duration = Duration::from_secs(1);

/// The thread's two files: log.jsonl and, when recording, run.mcap.
struct Files {
    log: BufWriter<File>,
    record: Option<Box<dyn SideFile>>,
    chunked: std::time::Instant,
}

impl Files {
    fn line(&mut self, record: &Value) {
        let mut line = Vec::with_capacity(256);
        if serde_json::to_writer(&mut line, record).is_ok() {
            line.push(b'\n');
            let _ = self.log.write_all(&line);
        }
        if let Some(sink) = &mut self.record {
            sink.log(record);
        }
    }

    fn flush(&mut self, force_chunk: bool) {
        let _ = self.log.flush();
        if let Some(sink) = &mut self.record {
            if force_chunk || self.chunked.elapsed() >= CHUNK_EVERY {
                sink.flush();
                self.chunked = std::time::Instant::now();
            }
        }
    }

    fn close_record(&mut self) -> Option<String> {
        self.record.take().and_then(SideFile::finish)
    }
}

fn spawn_writer(
    file: File,
    record: Option<Box<dyn SideFile>>,
) -> std::io::Result<mpsc::Sender<LogMsg>> {
    let (tx, rx) = mpsc::channel::<LogMsg>();
    std::thread::Builder::new()
        .name("run-log".into())
        .spawn(move || {
            let mut files = Files {
                log: BufWriter::with_capacity(1 << 16, file),
                record,
                chunked: std::time::Instant::now(),
            };
            let mut dirty = false;
            // A steady stream of records never lets `recv_timeout` time
            // out: flush by the clock as well.
            let mut flushed = std::time::Instant::now();
            loop {
                match rx.recv_timeout(FLUSH_EVERY) {
                    Ok(msg @ (LogMsg::Line(_) | LogMsg::Record(_))) => {
                        match msg {
                            LogMsg::Line(v) => files.line(&v),
                            LogMsg::Record(r) => {
                                if let Some(sink) = &mut files.record {
                                    sink.handle(r);
                                }
                            }
                            _ => {}
                        }
                        dirty = true;
                        if flushed.elapsed() >= FLUSH_EVERY {
                            files.flush(false);
                            dirty = false;
                            flushed = std::time::Instant::now();
                        }
                    }
                    Ok(LogMsg::Flush(ack)) => {
                        files.flush(true);
                        dirty = false;
                        let _ = ack.send(());
                    }
                    Ok(LogMsg::Close(ack)) => {
                        let _ = files.log.flush();
                        let _ = ack.send(files.close_record());
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if dirty {
                            files.flush(false);
                            dirty = false;
                            flushed = std::time::Instant::now();
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        let _ = files.log.flush();
                        files.close_record();
                        return;
                    }
                }
            }
        })?;
    Ok(tx)
}

/// The control loop's handle for the record: hands values to the run-log
/// thread and never waits for the disk.
#[derive(Clone)]
pub struct Recorder {
    writer: Arc<Writer>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Recorder")
    }
}

impl Recorder {
    pub fn send(&self, msg: SideMsg) {
        let _ = self.writer.tx.lock().map(|tx| tx.send(LogMsg::Record(msg)));
    }
}

/// Receives each run-log record as it is written (the ground station's
/// live log). It must not block: the control loop is calling.
pub type LogTap = Arc<dyn Fn(&Value) + Send + Sync>;

/// A tracing layer that writes the run log.
#[derive(Clone)]
pub struct RunLogLayer {
    writer: Arc<Writer>,
    clock: MissionClock,
    max_level: Level,
    tap: Option<LogTap>,
}

impl std::fmt::Debug for RunLogLayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunLogLayer")
            .field("max_level", &self.max_level)
            .finish()
    }
}

impl RunLogLayer {
    /// Creates (truncating) the log file at `path`.
    pub fn create(path: &Path, clock: MissionClock, max_level: Level) -> std::io::Result<Self> {
        Self::create_with_record(path, None, clock, max_level)
    }

    /// Creates the log file at `path` and, with `record`, writes that file
    /// (the run record) on the same thread.
    pub fn create_with_record(
        path: &Path,
        record: Option<Box<dyn SideFile>>,
        clock: MissionClock,
        max_level: Level,
    ) -> std::io::Result<Self> {
        let file = File::create(path)?;
        Ok(Self {
            writer: Arc::new(Writer {
                tx: Mutex::new(spawn_writer(file, record)?),
            }),
            clock,
            max_level,
            tap: None,
        })
    }

    /// Also hands every record to `tap`.
    pub fn with_tap(mut self, tap: LogTap) -> Self {
        self.tap = Some(tap);
        self
    }

    /// Waits (a few seconds at most) until everything sent is on disk.
    pub fn flush(&self) {
        let (ack_tx, ack_rx) = mpsc::channel();
        if self.send(LogMsg::Flush(ack_tx)) {
            let _ = ack_rx.recv_timeout(Duration::from_secs(5));
        }
    }

    /// The handle the control loop records through.
    pub fn recorder(&self) -> Recorder {
        Recorder {
            writer: Arc::clone(&self.writer),
        }
    }

    /// Finishes the record (after everything sent so far); returns the
    /// first error the record met, if any. Log records still go to
    /// log.jsonl afterwards.
    pub fn close_record(&self) -> Option<String> {
        let (ack_tx, ack_rx) = mpsc::channel();
        if self.send(LogMsg::Close(ack_tx)) {
            ack_rx.recv_timeout(Duration::from_secs(30)).ok().flatten()
        } else {
            None
        }
    }

    fn send(&self, msg: LogMsg) -> bool {
        self.writer.tx.lock().is_ok_and(|tx| tx.send(msg).is_ok())
    }
}

struct JsonFields<'a> {
    map: &'a mut Map<String, Value>,
    msg: Option<String>,
}

impl Visit for JsonFields<'_> {
    fn record_f64(&mut self, field: &Field, value: f64) {
        let v = serde_json::Number::from_f64(value).map_or(Value::Null, Value::Number);
        self.map.insert(field.name().to_string(), v);
    }
    fn record_i64(&mut self, field: &Field, value: i64) {
        self.map.insert(field.name().to_string(), value.into());
    }
    fn record_u64(&mut self, field: &Field, value: u64) {
        self.map.insert(field.name().to_string(), value.into());
    }
    fn record_bool(&mut self, field: &Field, value: bool) {
        self.map.insert(field.name().to_string(), value.into());
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.msg = Some(value.to_string());
        } else {
            self.map.insert(field.name().to_string(), value.into());
        }
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        let text = format!("{value:?}");
        if field.name() == "message" {
            self.msg = Some(text);
        } else {
            self.map.insert(field.name().to_string(), text.into());
        }
    }
}

impl<S: Subscriber> Layer<S> for RunLogLayer {
    fn enabled(&self, metadata: &tracing::Metadata<'_>, _: Context<'_, S>) -> bool {
        *metadata.level() <= self.max_level
    }

    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        crate::tick_budget::time(crate::tick_budget::Stage::Log, || self.record(event));
    }
}

impl RunLogLayer {
    /// Writes one event as a JSON line (and hands it to the tap).
    fn record(&self, event: &Event<'_>) {
        let meta = event.metadata();
        if *meta.level() > self.max_level {
            return;
        }
        let mut map = Map::new();
        let t = self.clock.get();
        map.insert(
            "t".into(),
            serde_json::Number::from_f64((t * 1000.0).round() / 1000.0)
                .map_or(Value::Null, Value::Number),
        );
        map.insert(
            "wall".into(),
            humantime::format_rfc3339_millis(SystemTime::now())
                .to_string()
                .into(),
        );
        map.insert(
            "level".into(),
            meta.level().as_str().to_ascii_lowercase().into(),
        );
        map.insert("component".into(), meta.target().into());
        map.insert("msg".into(), Value::Null);
        let mut fields = JsonFields {
            map: &mut map,
            msg: None,
        };
        event.record(&mut fields);
        let msg = fields.msg.take().unwrap_or_default();
        map.insert("msg".into(), msg.into());
        let record = Value::Object(map);
        if let Some(tap) = &self.tap {
            tap(&record);
        }
        // Serialised on the writer thread, not the caller's.
        self.send(LogMsg::Line(record));
    }
}

/// Makes a run id: `<label>-<seed>-<unix seconds>`, suffixed to be unique
/// under `runs_dir`, matching `[A-Za-z0-9_-]{1,64}`.
pub fn new_run_dir(
    runs_dir: &Path,
    label: &str,
    seed: u64,
) -> std::io::Result<(String, std::path::PathBuf)> {
    let clean: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(24)
        .collect();
    let secs = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    std::fs::create_dir_all(runs_dir)?;
    for n in 0..10_000u32 {
        let id = if n == 0 {
            format!("{clean}-s{seed}-{secs}")
        } else {
            format!("{clean}-s{seed}-{secs}-{n}")
        };
        let dir = runs_dir.join(&id);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok((id, dir)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other("no free run id"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn records_carry_mission_time_component_and_fields() {
        let dir = std::env::temp_dir().join(format!("comeback-runlog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("log.jsonl");
        let clock = MissionClock::default();
        let layer = RunLogLayer::create(&path, clock.clone(), Level::DEBUG).expect("create");
        let subscriber = tracing_subscriber::registry().with(layer.clone());
        tracing::subscriber::with_default(subscriber, || {
            clock.set(12.5);
            tracing::info!(target: "controller", speed = 0.5, behavior = 1u64, "hello");
            tracing::trace!(target: "controller", "not recorded");
        });
        layer.flush();
        let text = std::fs::read_to_string(&path).expect("read");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1, "{text}");
        let v: Value = serde_json::from_str(lines[0]).expect("json");
        assert_eq!(v["t"], 12.5);
        assert_eq!(v["component"], "controller");
        assert_eq!(v["msg"], "hello");
        assert_eq!(v["level"], "info");
        assert_eq!(v["speed"], 0.5);
        assert!(humantime::parse_rfc3339(v["wall"].as_str().expect("wall")).is_ok());
        let (id, run_dir) = new_run_dir(&dir, "white lake", 3).expect("run dir");
        assert!(
            id.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
                && id.len() <= 64
        );
        let (id2, _) = new_run_dir(&dir, "white lake", 3).expect("second");
        assert_ne!(id, id2);
        assert!(run_dir.is_dir());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
