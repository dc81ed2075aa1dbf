//! The recorder service: every topic of the bus into one MCAP file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use sailbench_bus::{BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{dispatch_topic, Message, SCHEMA_FINGERPRINT, TOPICS, TOPIC_COUNT};

use crate::schema::{json_schema, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::RUN_METADATA;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created.
    #[error("cannot create the recording {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("recording {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// A message did not encode as JSON (a NaN or infinity in a field).
    #[error("recording {path}: topic '{topic}' message does not encode as JSON: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The cause.
        source: serde_json::Error,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// How the recorder writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// Finish the open chunk and flush the file at least this often, sim ns. What a killed
    /// recorder loses is at most this much of the run.
    pub flush_every_ns: u64,
    /// Finish the open chunk, at the end of a step, once it holds this many uncompressed
    /// bytes.
    pub chunk_bytes: u64,
    /// Topic indices to record; `None` records every topic of the schema.
    pub topics: Option<Vec<usize>>,
    /// When the run started by the wall clock, ns since the Unix epoch, read by the command
    /// that started it (the recorder reads no clock). Written to the run metadata; messages
    /// keep sim time.
    pub wall_clock_start_unix_ns: Option<u64>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            flush_every_ns: 1_000_000_000,
            chunk_bytes: 256 * 1024,
            topics: None,
            wall_clock_start_unix_ns: None,
        }
    }
}

/// What a recorder wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingStats {
    /// Messages written per topic index.
    pub messages: Vec<u64>,
    /// Log time of the first and last message, ns.
    pub span_ns: Option<(u64, u64)>,
}

impl RecordingStats {
    /// Messages written over all topics.
    pub fn total(&self) -> u64 {
        self.messages.iter().sum()
    }
}

/// One topic's subscriber, its message type erased.
trait Tap: Send {
    /// Appends (log time, topic index, source, seq, JSON) of every message stamped before
    /// `now_ns`.
    fn drain(&mut self, now_ns: u64, out: &mut Vec<Pending>) -> Result<(), TapError>;
}

enum TapError {
    Bus(BusError),
    Encode(&'static str, serde_json::Error),
}

struct Pending {
    time_ns: u64,
    topic: usize,
    source: u32,
    seq: u64,
    json: Vec<u8>,
}

struct TypedTap<M: Message> {
    sub: Subscriber<M>,
}

impl<M: Message> Tap for TypedTap<M> {
    fn drain(&mut self, now_ns: u64, out: &mut Vec<Pending>) -> Result<(), TapError> {
        let topic = self.sub.topic();
        for m in self.sub.drain(now_ns).map_err(TapError::Bus)? {
            let h = m.header();
            let json = serde_json::to_vec(m).map_err(|e| TapError::Encode(topic.name(), e))?;
            out.push(Pending {
                time_ns: h.time_ns,
                topic: topic.index,
                source: h.source,
                seq: h.seq,
                json,
            });
        }
        Ok(())
    }
}

/// Records every topic (or the chosen ones) of the bus its node is on into one MCAP file.
///
/// Each step it drains what was published in earlier steps and writes it in (time, topic,
/// source, seq) order, so log times never go back. The file is valid MCAP with a summary
/// once [`Service::finish`] ran; before that, every chunk finished so far is readable.
pub struct RecorderService {
    path: PathBuf,
    taps: Vec<Box<dyn Tap>>,
    channels: [u16; TOPIC_COUNT],
    writer: Option<Writer<BufWriter<File>>>,
    opts: RecorderOptions,
    pending: Vec<Pending>,
    last_flush_ns: u64,
    chunk_fill: u64,
    wrote_metadata: bool,
    stats: RecordingStats,
}

impl std::fmt::Debug for RecorderService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecorderService")
            .field("path", &self.path)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl RecorderService {
    /// A recorder on `node` writing to `path` (created or truncated).
    pub fn create(node: &Node, path: &Path, opts: RecorderOptions) -> Result<Self, RecordError> {
        let mcap_err = |source| RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            // zstd level 1: as fast as the default level here and the files came out ~6%
            // smaller (`sailbench bench record`); JSON encoding dominates the cost.
            .compression_level(1)
            // Chunks end only where this service says (`flush` after a whole step), so every
            // chunk on disk holds whole steps.
            .chunk_size(None)
            .profile("")
            .library(concat!("sailbench-recorder ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut channels = [0u16; TOPIC_COUNT];
        let mut taps: Vec<Box<dyn Tap>> = Vec::new();
        for t in TOPICS {
            if let Some(list) = &opts.topics {
                if !list.contains(&t.index) {
                    continue;
                }
            }
            let schema = serde_json::to_vec(&json_schema(t)).unwrap_or_default();
            let schema_id = writer
                .add_schema(t.type_name, SCHEMA_ENCODING, &schema)
                .map_err(mcap_err)?;
            channels[t.index] = writer
                .add_channel(schema_id, t.name, MESSAGE_ENCODING, &BTreeMap::new())
                .map_err(mcap_err)?;
            let tap: Option<Box<dyn Tap>> = dispatch_topic!(t.index, |topic| Box::new(TypedTap {
                sub: node.subscriber(topic)?
            })
                as Box<dyn Tap>);
            taps.extend(tap);
        }
        Ok(Self {
            path: path.to_path_buf(),
            taps,
            channels,
            writer: Some(writer),
            opts,
            pending: Vec::new(),
            last_flush_ns: 0,
            chunk_fill: 0,
            wrote_metadata: false,
            stats: RecordingStats {
                messages: vec![0; TOPIC_COUNT],
                span_ns: None,
            },
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What was written so far.
    pub fn stats(&self) -> &RecordingStats {
        &self.stats
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn write_pending(&mut self, now_ns: u64) -> Result<(), RecordError> {
        self.pending.clear();
        let mut pending = std::mem::take(&mut self.pending);
        for tap in &mut self.taps {
            tap.drain(now_ns, &mut pending).map_err(|e| match e {
                TapError::Bus(b) => RecordError::Bus(b),
                TapError::Encode(topic, source) => RecordError::Encode {
                    path: self.path.clone(),
                    topic,
                    source,
                },
            })?;
        }
        pending.sort_by_key(|p| (p.time_ns, p.topic, p.source, p.seq));
        let result = self.write_messages(&pending);
        self.pending = pending;
        result
    }

    fn write_messages(&mut self, pending: &[Pending]) -> Result<(), RecordError> {
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        for p in pending {
            let header = MessageHeader {
                channel_id: self.channels[p.topic],
                // MCAP sequence numbers are 32-bit; the exact seq is in the JSON header.
                sequence: p.seq as u32,
                log_time: p.time_ns,
                publish_time: p.time_ns,
            };
            if let Err(e) = writer.write_to_known_channel(&header, &p.json) {
                return Err(self.mcap_err(e));
            }
            self.stats.messages[p.topic] += 1;
            // A message record: opcode, length, channel, sequence, two times, then the data.
            self.chunk_fill += p.json.len() as u64 + 31;
            self.stats.span_ns = Some(match self.stats.span_ns {
                None => (p.time_ns, p.time_ns),
                Some((a, b)) => (a.min(p.time_ns), b.max(p.time_ns)),
            });
        }
        Ok(())
    }

    fn write_metadata(&mut self, ctx: &StepCtx) -> Result<(), RecordError> {
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let mut m = BTreeMap::new();
        m.insert("dt_ns".to_string(), ctx.dt_ns.to_string());
        m.insert(
            "schema_fingerprint".to_string(),
            format!("{SCHEMA_FINGERPRINT:016x}"),
        );
        if let Some(ns) = self.opts.wall_clock_start_unix_ns {
            m.extend(crate::wall_clock_entries(ns));
        }
        let meta = Metadata {
            name: RUN_METADATA.to_string(),
            metadata: m,
        };
        let r = writer.write_metadata(&meta);
        r.map_err(|e| self.mcap_err(e))
    }

    /// Drains the last messages and writes the summary; the file is complete afterwards.
    /// Called by [`Service::finish`]; later calls do nothing.
    pub fn close(&mut self) -> Result<RecordingStats, RecordError> {
        if self.writer.is_some() {
            self.write_pending(u64::MAX)?;
        }
        if let Some(mut w) = self.writer.take() {
            let r = w.finish().map(|_| ());
            r.map_err(|e| self.mcap_err(e))?;
        }
        Ok(self.stats.clone())
    }
}

impl Service for RecorderService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if !self.wrote_metadata {
            self.write_metadata(ctx)?;
            self.wrote_metadata = true;
        }
        self.write_pending(ctx.now_ns)?;
        let due = ctx.now_ns.saturating_sub(self.last_flush_ns) >= self.opts.flush_every_ns;
        if due || self.chunk_fill >= self.opts.chunk_bytes {
            self.last_flush_ns = ctx.now_ns;
            self.chunk_fill = 0;
            if let Some(w) = self.writer.as_mut() {
                let r = w.flush();
                r.map_err(|e| self.mcap_err(e))?;
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        self.close()?;
        Ok(())
    }
}
