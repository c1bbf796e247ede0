//! The record's camera frames by time: `FrameIndex` lists each frame's log
//! time and the chunk that holds it, read from the MCAP index without
//! decompressing a chunk. A finished file has a summary section: its chunk
//! indexes point at each chunk's message index for the camera channel. A
//! file cut short (the run goes on, or power was lost) has none; then the
//! data section's record headers are walked instead, reading the message
//! index records that follow each chunk, up to the last complete one.
//! `FrameIndex::jpeg` then reads and decompresses only the chunk that
//! holds the frame asked for.
//!
//! Everything is read at offsets (`read_exact_at`), a record at a time,
//! each bounded by `RECORD_LIMIT`: a 200 MB record is never read whole.

use super::{log_time_ns, topics};
use base64::Engine;
use mcap::read::{parse_record, ChunkReader};
use mcap::records::{op, Record};
use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use std::fs::File;
use std::io::SeekFrom;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

/// The largest record (and decompressed chunk) read: our chunks close at
/// 512 KiB, so anything near this is not a record of ours.
pub const RECORD_LIMIT: u64 = 64 << 20;

/// Why frames cannot be read from a record.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {what}")]
    Content { path: String, what: String },
}

impl FrameError {
    /// The file is not there.
    pub fn is_not_found(&self) -> bool {
        matches!(self, FrameError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

/// A chunk record's place in the file (opcode and length included).
#[derive(Debug, Clone, Copy)]
struct Span {
    offset: u64,
    length: u64,
}

/// Where each camera frame of one record is.
#[derive(Debug)]
pub struct FrameIndex {
    path: PathBuf,
    /// The run's mission time 0 on the wall clock (the record's metadata).
    pub start_unix_ns: u64,
    camera: Option<u16>,
    /// (log time, index into `chunks`), sorted by log time.
    frames: Vec<(u64, usize)>,
    chunks: Vec<Span>,
    /// Read from a summary section: the file was finished, nothing will be
    /// added to it.
    pub finished: bool,
    /// Why the walk of a file without a summary stopped before its end.
    pub stopped: Option<String>,
}

/// One frame of the index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameAt {
    /// Its position in the index.
    pub index: usize,
    pub log_time: u64,
    /// Its mission time (s).
    pub t: f64,
}

struct Reader<'a> {
    file: &'a File,
    path: &'a Path,
    len: u64,
}

impl Reader<'_> {
    fn io(&self, source: std::io::Error) -> FrameError {
        FrameError::Io {
            path: self.path.display().to_string(),
            source,
        }
    }

    fn content(&self, what: impl Into<String>) -> FrameError {
        FrameError::Content {
            path: self.path.display().to_string(),
            what: what.into(),
        }
    }

    fn bytes(&self, offset: u64, len: u64) -> Result<Vec<u8>, FrameError> {
        let mut buf =
            vec![0; usize::try_from(len).map_err(|_| self.content("a record too large"))?];
        self.file
            .read_exact_at(&mut buf, offset)
            .map_err(|e| self.io(e))?;
        Ok(buf)
    }

    /// The opcode and body length of the record at `offset`, if the file
    /// holds all of it.
    fn head(&self, offset: u64) -> Result<Option<(u8, u64)>, FrameError> {
        if offset.saturating_add(9) > self.len {
            return Ok(None);
        }
        let h = self.bytes(offset, 9)?;
        let len = u64::from_le_bytes(h[1..9].try_into().unwrap_or_default());
        if offset.saturating_add(9).saturating_add(len) > self.len {
            return Ok(None);
        }
        Ok(Some((h[0], len)))
    }

    /// The record at `offset`, which must be an `opcode` of at most
    /// `RECORD_LIMIT` bytes.
    fn record(&self, offset: u64, opcode: u8) -> Result<Vec<u8>, FrameError> {
        let (op_found, len) = self
            .head(offset)?
            .ok_or_else(|| self.content(format!("a record at byte {offset} runs past the end")))?;
        if op_found != opcode {
            return Err(self.content(format!(
                "byte {offset}: record 0x{op_found:02x} where the index says 0x{opcode:02x}"
            )));
        }
        if len > RECORD_LIMIT {
            return Err(self.content(format!(
                "byte {offset}: a record of {len} bytes (at most {RECORD_LIMIT} are read)"
            )));
        }
        self.bytes(offset + 9, len)
    }

    /// The summary section, if the file has a complete one.
    fn summary(&self) -> Result<Option<mcap::Summary>, String> {
        let mut reader = SummaryReader::new_with_options(
            SummaryReaderOptions::default()
                .with_file_size(self.len)
                .with_record_length_limit(RECORD_LIMIT as usize),
        );
        let mut pos = 0u64;
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| e.to_string())? {
                SummaryReadEvent::ReadRequest(n) => {
                    let buf = reader.insert(n);
                    let read = self.file.read_at(buf, pos).map_err(|e| e.to_string())?;
                    pos += read as u64;
                    reader.notify_read(read);
                }
                SummaryReadEvent::SeekRequest(to) => {
                    pos = match to {
                        SeekFrom::Start(p) => p,
                        SeekFrom::End(d) => self.len.saturating_add_signed(d),
                        SeekFrom::Current(d) => pos.saturating_add_signed(d),
                    };
                    reader.notify_seeked(pos);
                }
            }
        }
        Ok(reader.finish())
    }

    /// Reads the chunk at `span` (checked against its index, at most
    /// `RECORD_LIMIT` bytes unpacked) and hands its records to `visit` in
    /// order until one gives an answer.
    fn find_in_chunk<T>(
        &self,
        span: Span,
        mut visit: impl FnMut(Record<'_>) -> Option<Result<T, FrameError>>,
    ) -> Result<Option<T>, FrameError> {
        let body = self.record(span.offset, op::CHUNK)?;
        if 9 + body.len() as u64 != span.length {
            return Err(self.content(format!(
                "the chunk at byte {} is not the length its index says",
                span.offset
            )));
        }
        let (header, data) = match parse_record(op::CHUNK, &body) {
            Ok(Record::Chunk { header, data }) => (header, data),
            Ok(_) => return Err(self.content("a chunk that is not one")),
            Err(e) => return Err(self.content(format!("chunk at byte {}: {e}", span.offset))),
        };
        if header.uncompressed_size > RECORD_LIMIT {
            return Err(self.content(format!("a chunk of {} bytes", header.uncompressed_size)));
        }
        let chunk = ChunkReader::new(header, &data)
            .map_err(|e| self.content(format!("chunk at byte {}: {e}", span.offset)))?;
        for record in chunk {
            let record =
                record.map_err(|e| self.content(format!("chunk at byte {}: {e}", span.offset)))?;
            if let Some(found) = visit(record) {
                return found.map(Some);
            }
        }
        Ok(None)
    }

    /// The camera channel's id among the records of the chunk at `span`.
    fn camera_in_chunk(&self, span: Span) -> Result<Option<u16>, FrameError> {
        self.find_in_chunk(span, |record| match record {
            Record::Channel(c) if c.topic == topics::CAMERA => Some(Ok(c.id)),
            _ => None,
        })
    }

    fn message_index(&self, offset: u64) -> Result<mcap::records::MessageIndex, FrameError> {
        let body = self.record(offset, op::MESSAGE_INDEX)?;
        match parse_record(op::MESSAGE_INDEX, &body) {
            Ok(Record::MessageIndex(i)) => Ok(i),
            Ok(_) => Err(self.content("a message index that is not one")),
            Err(e) => Err(self.content(format!("message index at byte {offset}: {e}"))),
        }
    }

    fn start_of(&self, metadata_body: &[u8]) -> Option<u64> {
        match parse_record(op::METADATA, metadata_body) {
            Ok(Record::Metadata(m)) if m.name == "comeback.run" => m
                .metadata
                .get("mission")
                .and_then(|s| serde_json::from_str::<super::MissionRecord>(s).ok())
                .map(|m| m.start_unix_ns),
            _ => None,
        }
    }
}

impl FrameIndex {
    /// Indexes the frames of the record at `path`.
    pub fn open(path: &Path) -> Result<Self, FrameError> {
        let file = File::open(path).map_err(|source| FrameError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let len = file
            .metadata()
            .map_err(|source| FrameError::Io {
                path: path.display().to_string(),
                source,
            })?
            .len();
        let r = Reader {
            file: &file,
            path,
            len,
        };
        if len < 8 || r.bytes(0, 8)? != mcap::MAGIC {
            return Err(r.content("not an MCAP file (no MCAP magic at its start)"));
        }
        let mut index = FrameIndex {
            path: path.to_path_buf(),
            start_unix_ns: 0,
            camera: None,
            frames: Vec::new(),
            chunks: Vec::new(),
            finished: false,
            stopped: None,
        };
        let mut start = None;
        match r.summary() {
            Ok(Some(summary)) => {
                index.finished = true;
                index.camera = summary
                    .channels
                    .values()
                    .find(|c| c.topic == topics::CAMERA)
                    .map(|c| c.id);
                for m in summary
                    .metadata_indexes
                    .iter()
                    .filter(|m| m.name == "comeback.run")
                {
                    start = start.or_else(|| {
                        r.record(m.offset, op::METADATA)
                            .ok()
                            .and_then(|b| r.start_of(&b))
                    });
                }
                if let Some(camera) = index.camera {
                    for chunk in &summary.chunk_indexes {
                        let Some(&at) = chunk.message_index_offsets.get(&camera) else {
                            continue;
                        };
                        let k = index.chunks.len();
                        index.chunks.push(Span {
                            offset: chunk.chunk_start_offset,
                            length: chunk.chunk_length,
                        });
                        let mi = r.message_index(at)?;
                        index
                            .frames
                            .extend(mi.records.iter().map(|e| (e.log_time, k)));
                    }
                }
            }
            // No summary (cut short, or still being written): the walk.
            Ok(None) | Err(_) => start = index.walk(&r)?,
        }
        index.start_unix_ns = start.ok_or_else(|| {
            r.content("the record has no comeback.run metadata (the run's start time)")
        })?;
        index.frames.sort_by_key(|f| f.0);
        Ok(index)
    }

    /// Walks the data section's records (headers only, but for the first
    /// chunks, until the camera channel is declared, the metadata and the
    /// camera's message indexes), up to its end or the first record cut
    /// short. Returns the run's start time when its metadata was seen.
    fn walk(&mut self, r: &Reader<'_>) -> Result<Option<u64>, FrameError> {
        let mut start = None;
        let mut pos = 8u64;
        // The chunk the message indexes that follow belong to.
        let mut last_chunk: Option<usize> = None;
        let mut camera_searched = false;
        loop {
            let Some((opcode, len)) = r.head(pos)? else {
                if pos < r.len {
                    self.stopped = Some(format!("the record is cut short at byte {pos}"));
                }
                break;
            };
            match opcode {
                op::CHUNK => {
                    let span = Span {
                        offset: pos,
                        length: 9 + len,
                    };
                    if self.camera.is_none() && !camera_searched {
                        match r.camera_in_chunk(span) {
                            Ok(c) => {
                                self.camera = c;
                                // Our writer declares every channel in its first chunk.
                                camera_searched = true;
                            }
                            Err(e) => {
                                self.stopped = Some(e.to_string());
                                break;
                            }
                        }
                    }
                    self.chunks.push(span);
                    last_chunk = Some(self.chunks.len() - 1);
                }
                op::MESSAGE_INDEX => {
                    if let (Some(camera), Some(k)) = (self.camera, last_chunk) {
                        let mi = match r.message_index(pos) {
                            Ok(mi) => mi,
                            Err(e) => {
                                self.stopped = Some(e.to_string());
                                break;
                            }
                        };
                        if mi.channel_id == camera {
                            self.frames
                                .extend(mi.records.iter().map(|e| (e.log_time, k)));
                        }
                    }
                }
                op::METADATA if start.is_none() && len <= RECORD_LIMIT => {
                    start = r.bytes(pos + 9, len).ok().and_then(|b| r.start_of(&b));
                }
                op::DATA_END | op::FOOTER => break,
                _ => {}
            }
            pos = pos.saturating_add(9).saturating_add(len);
        }
        Ok(start)
    }

    /// How many frames the record holds.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    fn at(&self, index: usize) -> FrameAt {
        let log_time = self.frames[index].0;
        FrameAt {
            index,
            log_time,
            t: log_time.saturating_sub(self.start_unix_ns) as f64 / 1e9,
        }
    }

    /// The first frame, if any.
    pub fn first(&self) -> Option<FrameAt> {
        (!self.frames.is_empty()).then(|| self.at(0))
    }

    /// The last frame, if any.
    pub fn last(&self) -> Option<FrameAt> {
        self.frames.len().checked_sub(1).map(|i| self.at(i))
    }

    /// The frame at mission time `t` or the last one before it.
    pub fn at_or_before(&self, t: f64) -> Option<FrameAt> {
        let target = log_time_ns(self.start_unix_ns, t);
        let after = self.frames.partition_point(|f| f.0 <= target);
        after.checked_sub(1).map(|i| self.at(i))
    }

    /// The JPEG bytes of `frame`: its chunk is read and decompressed, and
    /// the camera message with its log time taken from it.
    pub fn jpeg(&self, frame: FrameAt) -> Result<Vec<u8>, FrameError> {
        let file = File::open(&self.path).map_err(|source| FrameError::Io {
            path: self.path.display().to_string(),
            source,
        })?;
        let len = file
            .metadata()
            .map_err(|source| FrameError::Io {
                path: self.path.display().to_string(),
                source,
            })?
            .len();
        let r = Reader {
            file: &file,
            path: &self.path,
            len,
        };
        let (log_time, k) = *self
            .frames
            .get(frame.index)
            .ok_or_else(|| r.content("no such frame"))?;
        let span = self.chunks[k];
        let camera = self.camera.ok_or_else(|| r.content("no camera channel"))?;
        let found = r.find_in_chunk(span, |record| {
            let Record::Message { header, data } = record else {
                return None;
            };
            if header.channel_id != camera || header.log_time != log_time {
                return None;
            }
            Some(jpeg_of(&r, &data, frame.t))
        })?;
        if let Some(jpeg) = found {
            return Ok(jpeg);
        }
        Err(r.content(format!(
            "the frame at {} s is not in the chunk its index names",
            frame.t
        )))
    }
}

/// The JPEG bytes of one recorded `foxglove.CompressedImage` message.
fn jpeg_of(r: &Reader<'_>, message: &[u8], t: f64) -> Result<Vec<u8>, FrameError> {
    let msg: serde_json::Value = serde_json::from_slice(message)
        .map_err(|e| r.content(format!("the frame at {t} s: {e}")))?;
    if msg["format"] != "jpeg" {
        return Err(r.content(format!(
            "the frame at {t} s is not a JPEG (format {})",
            msg["format"]
        )));
    }
    let b64 = msg["data"].as_str().unwrap_or_default();
    base64::engine::general_purpose::STANDARD
        .decode(b64)
        .map_err(|e| r.content(format!("the frame at {t} s: its data: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Frame;
    use crate::record::sink::McapSink;
    use crate::record::{MissionRecord, RecordMsg, RecordOptions};
    use std::sync::Arc;

    const START: u64 = 1_700_000_000_000_000_000;

    /// The mission metadata of a record made in a test.
    fn mission(start_unix_ns: u64) -> MissionRecord {
        MissionRecord {
            run_id: "test".into(),
            label: "test".into(),
            seed: 1,
            config_name: "all".into(),
            kind: "sim".into(),
            zone: crate::geo::UtmZone {
                number: 11,
                letter: 'S',
            },
            flag: None,
            ground_alt_m: 0.0,
            map_name: None,
            devices: Vec::new(),
            tick_hz: 10.0,
            time_limit_s: None,
            start_bearing_deg: None,
            start_unix_ns,
        }
    }

    /// A finished record with frames of widths 16, 24, 32 at mission times
    /// 1, 2 and 3, one chunk each.
    fn record(path: &Path) {
        let config = crate::controller::config::RoverConfig::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/all.toml"),
        )
        .expect("config");
        let mut sink = McapSink::create(
            path,
            START,
            RecordOptions {
                frame_rate_hz: 10.0,
                ..RecordOptions::default()
            },
        )
        .expect("sink");
        sink.handle(RecordMsg::Start {
            mission: Box::new(mission(START)),
            config: Box::new(config),
            map_json: None,
        });
        sink.flush();
        for (i, w) in [16u32, 24, 32].into_iter().enumerate() {
            let frame =
                Frame::from_rgb(w, 8, vec![100; (w * 8 * 3) as usize], i as u64).expect("frame");
            sink.handle(RecordMsg::Frame {
                t: (i + 1) as f64,
                frame: Arc::new(frame),
            });
            sink.flush();
        }
        assert!(sink.finish().is_none());
    }

    #[test]
    fn frames_are_found_by_time_in_finished_and_cut_records() {
        let dir = std::env::temp_dir().join(format!("comeback-frames-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("run.mcap");
        record(&path);
        let index = FrameIndex::open(&path).expect("index");
        assert!(index.finished);
        assert_eq!(index.len(), 3);
        assert_eq!(index.start_unix_ns, START);
        assert!(index.at_or_before(0.5).is_none());
        let f = index.at_or_before(2.5).expect("frame");
        assert_eq!(f.t, 2.0);
        let jpeg = index.jpeg(f).expect("jpeg");
        assert!(jpeg.starts_with(&[0xFF, 0xD8]));
        assert_eq!(index.at_or_before(3.0).expect("frame").t, 3.0);
        assert_eq!(index.at_or_before(99.0).expect("frame").t, 3.0);
        assert_eq!(index.first().expect("first").t, 1.0);
        assert_eq!(index.last().expect("last").t, 3.0);

        // Without its summary section: the walk finds the same frames.
        let full = std::fs::read(&path).expect("read");
        let footer = mcap::read::footer(&full).expect("footer");
        std::fs::write(&path, &full[..footer.summary_start as usize]).expect("cut");
        let walked = FrameIndex::open(&path).expect("index");
        assert!(!walked.finished);
        assert_eq!(walked.len(), 3);
        assert_eq!(
            walked
                .jpeg(walked.at_or_before(2.5).expect("f"))
                .expect("jpeg"),
            jpeg
        );

        // Cut inside the last chunk: the frames before it remain.
        let data_end = footer.summary_start as usize;
        std::fs::write(&path, &full[..data_end - 300]).expect("cut");
        let cut = FrameIndex::open(&path).expect("index");
        assert!(cut.len() < 3 && !cut.is_empty(), "{}", cut.len());
        assert!(cut.stopped.is_some());
        let first = cut.jpeg(cut.at_or_before(1.5).expect("f")).expect("jpeg");
        assert!(first.starts_with(&[0xFF, 0xD8]));

        // Not a record at all.
        std::fs::write(&path, b"hello").expect("write");
        assert!(FrameIndex::open(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
