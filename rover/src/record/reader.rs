//! Reads a run record back: its metadata, attachments and the messages of
//! the topics asked for, in file order. A file cut short (power loss, a
//! full disk) reads up to its last complete chunk; where and why reading
//! stopped is kept in `stopped`, never a panic.

use super::{topics, MissionRecord, TickDecision, TickInput};
use crate::controller::config::RoverConfig;
use mcap::read::{ChunkReader, LinearReader, Options};
use mcap::records::Record;
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// One message: its topic, log time (ns since the Unix epoch) and JSON.
#[derive(Debug, Clone)]
pub struct RecordedMessage {
    pub topic: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone, Default)]
pub struct RunRecord {
    pub mission: Option<MissionRecord>,
    pub attachments: BTreeMap<String, Vec<u8>>,
    pub messages: Vec<RecordedMessage>,
    /// Counts by topic, including topics not kept.
    pub counts: BTreeMap<String, u64>,
    /// Why reading stopped before the file's end (a file cut short).
    pub stopped: Option<String>,
}

/// A record that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not an MCAP file: {reason}")]
    NotMcap { path: String, reason: String },
    #[error("{path}: {what}")]
    Content { path: String, what: String },
}

impl RunRecord {
    /// Reads `path`, keeping the messages of `keep` (every topic when None).
    pub fn open(path: &Path, keep: Option<&[&str]>) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_bytes(&bytes, keep).map_err(|reason| ReadError::NotMcap {
            path: path.display().to_string(),
            reason,
        })
    }

    pub fn from_bytes(bytes: &[u8], keep: Option<&[&str]>) -> Result<Self, String> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err("it does not start with the MCAP magic".into());
        }
        let mut out = RunRecord::default();
        let mut channels: HashMap<u16, String> = HashMap::new();
        let reader = LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into())
            .map_err(|e| e.to_string())?;
        let wanted = |topic: &str| keep.is_none_or(|k| k.contains(&topic));
        for record in reader {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    out.stopped = Some(e.to_string());
                    break;
                }
            };
            match record {
                Record::Chunk { header, data } => {
                    let chunk = match ChunkReader::new(header, &data) {
                        Ok(c) => c,
                        Err(e) => {
                            out.stopped = Some(e.to_string());
                            break;
                        }
                    };
                    for inner in chunk {
                        match inner {
                            Ok(r) => out.take(r, &mut channels, &wanted),
                            Err(e) => {
                                out.stopped = Some(e.to_string());
                                break;
                            }
                        }
                    }
                    if out.stopped.is_some() {
                        break;
                    }
                }
                Record::DataEnd(_) => break,
                other => out.take(other, &mut channels, &wanted),
            }
        }
        Ok(out)
    }

    fn take(
        &mut self,
        record: Record<'_>,
        channels: &mut HashMap<u16, String>,
        wanted: &dyn Fn(&str) -> bool,
    ) {
        match record {
            Record::Channel(c) => {
                channels.insert(c.id, c.topic);
            }
            Record::Message { header, data } => {
                let Some(topic) = channels.get(&header.channel_id) else {
                    return;
                };
                *self.counts.entry(topic.clone()).or_default() += 1;
                if wanted(topic) {
                    self.messages.push(RecordedMessage {
                        topic: topic.clone(),
                        log_time: header.log_time,
                        data: data.into_owned(),
                    });
                }
            }
            Record::Attachment { header, data, .. } => {
                self.attachments.insert(header.name, data.into_owned());
            }
            Record::Metadata(m) if m.name == "comeback.run" => {
                self.mission = m
                    .metadata
                    .get("mission")
                    .and_then(|s| serde_json::from_str(s).ok());
            }
            _ => {}
        }
    }

    /// The messages of one topic, as JSON.
    pub fn json(&self, topic: &str) -> impl Iterator<Item = (u64, Value)> + '_ {
        let topic = topic.to_string();
        self.messages
            .iter()
            .filter(move |m| m.topic == topic)
            .filter_map(|m| Some((m.log_time, serde_json::from_slice(&m.data).ok()?)))
    }

    /// The controller's inputs, tick by tick.
    pub fn inputs(&self) -> Result<Vec<TickInput>, String> {
        self.typed(topics::INPUT)
    }

    /// The controller's decisions, tick by tick.
    pub fn decisions(&self) -> Result<Vec<TickDecision>, String> {
        self.typed(topics::OUTPUT)
    }

    fn typed<T: serde::de::DeserializeOwned>(&self, topic: &str) -> Result<Vec<T>, String> {
        self.messages
            .iter()
            .filter(|m| m.topic == topic)
            .enumerate()
            .map(|(i, m)| {
                serde_json::from_slice(&m.data).map_err(|e| format!("{topic} message {i}: {e}"))
            })
            .collect()
    }

    /// The config the run was recorded with (attachment `config.json`).
    pub fn config(&self) -> Result<RoverConfig, String> {
        let data = self
            .attachments
            .get("config.json")
            .ok_or("the record has no config.json attachment")?;
        serde_json::from_slice(data).map_err(|e| format!("config.json attachment: {e}"))
    }
}
