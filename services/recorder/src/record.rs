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
    /// Copies every message stamped before `now_ns`, still typed, into a batch for the writer
    /// thread; counts them in `stats`.
    fn drain(
        &mut self,
        now_ns: u64,
        stats: &mut RecordingStats,
    ) -> Result<Option<Box<dyn Batch>>, BusError>;
}

/// One step's messages of one topic, still typed: the writer thread encodes them.
trait Batch: Send {
    /// Appends each message's JSON to `bytes` and its place to `out`.
    fn encode(&self, out: &mut Vec<Pending>, bytes: &mut Vec<u8>) -> Result<(), TapError>;
}

enum TapError {
    Encode(&'static str, serde_json::Error),
}

/// One encoded message: its sort key and where its JSON is in the step's byte buffer (one
/// buffer per step instead of one allocation per message).
struct Pending {
    time_ns: u64,
    topic: usize,
    source: u32,
    seq: u64,
    start: usize,
    end: usize,
}

struct TypedTap<M: Message> {
    sub: Subscriber<M>,
}

struct TypedBatch<M: Message> {
    topic: sailbench_bus_schema::Topic<M>,
    messages: Vec<M>,
}

impl<M: Message> Tap for TypedTap<M> {
    fn drain(
        &mut self,
        now_ns: u64,
        stats: &mut RecordingStats,
    ) -> Result<Option<Box<dyn Batch>>, BusError> {
        let topic = self.sub.topic();
        let messages = self.sub.drain(now_ns)?;
        if messages.is_empty() {
            return Ok(None);
        }
        for m in messages {
            let t = m.header().time_ns;
            stats.messages[topic.index] += 1;
            stats.span_ns = Some(match stats.span_ns {
                None => (t, t),
                Some((a, b)) => (a.min(t), b.max(t)),
            });
        }
        Ok(Some(Box::new(TypedBatch {
            topic,
            messages: messages.to_vec(),
        })))
    }
}

impl<M: Message> Batch for TypedBatch<M> {
    fn encode(&self, out: &mut Vec<Pending>, bytes: &mut Vec<u8>) -> Result<(), TapError> {
        for m in &self.messages {
            let h = m.header();
            let start = bytes.len();
            serde_json::to_writer(&mut *bytes, m)
                .map_err(|e| TapError::Encode(self.topic.name(), e))?;
            out.push(Pending {
                time_ns: h.time_ns,
                topic: self.topic.index,
                source: h.source,
                seq: h.seq,
                start,
                end: bytes.len(),
            });
        }
        Ok(())
    }
}

/// What the stepping thread hands the writer thread.
///
/// The messages stay JSON with a JSON schema per channel: Foxglove and the official MCAP
/// readers decode it without plugins, and this crate's reader, replayer and CSV export (and
/// their bit-flip tests) read it. A binary encoding Foxglove decodes natively (ros2msg/CDR
/// from the bus-schema field tables) would cost less to write, but needs a decoder here with
/// the same distrust of lengths; the writer thread takes the JSON cost off the stepping thread
/// meanwhile.
enum Job {
    /// The messages drained in one step (at `now_ns`, of a run stepping every `dt_ns`).
    Step {
        now_ns: u64,
        dt_ns: u64,
        batches: Vec<Box<dyn Batch>>,
    },
    /// The last messages; then the summary.
    Close(Vec<Box<dyn Batch>>),
}

/// Steps the writer thread may lag behind the run before the run waits for it (bounds the
/// memory the recording holds).
const QUEUE_STEPS: usize = 256;

/// Records every topic (or the chosen ones) of the bus its node is on into one MCAP file.
///
/// Each step it drains what was published in earlier steps and hands it, still typed, to
/// its writer thread, which encodes it as JSON and writes it in (time, topic, source, seq)
/// order, so log times never go back. Encoding, sorting, compressing and writing are off the
/// stepping thread: the run only copies its messages. The file is valid MCAP with a summary
/// once [`Service::finish`] ran; before that, every chunk finished so far is readable.
pub struct RecorderService {
    path: PathBuf,
    taps: Vec<Box<dyn Tap>>,
    jobs: Option<std::sync::mpsc::SyncSender<Job>>,
    thread: Option<std::thread::JoinHandle<Result<(), RecordError>>>,
    stats: RecordingStats,
}

/// The writer thread's side: the MCAP writer and when to finish a chunk.
struct Sink {
    path: PathBuf,
    channels: [u16; TOPIC_COUNT],
    writer: Option<Writer<BufWriter<File>>>,
    opts: RecorderOptions,
    pending: Vec<Pending>,
    bytes: Vec<u8>,
    last_flush_ns: u64,
    chunk_fill: u64,
    wrote_metadata: bool,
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
        let mut sink = Sink {
            path: path.to_path_buf(),
            channels,
            writer: Some(writer),
            opts,
            pending: Vec::new(),
            bytes: Vec::new(),
            last_flush_ns: 0,
            chunk_fill: 0,
            wrote_metadata: false,
        };
        let (jobs, rx) = std::sync::mpsc::sync_channel(QUEUE_STEPS);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || sink.run(&rx))
            .map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            taps,
            jobs: Some(jobs),
            thread: Some(thread),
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

    /// What was handed to the writer so far (written once [`RecorderService::close`] ran).
    pub fn stats(&self) -> &RecordingStats {
        &self.stats
    }

    fn drain(&mut self, now_ns: u64) -> Result<Vec<Box<dyn Batch>>, RecordError> {
        let mut batches = Vec::new();
        for tap in &mut self.taps {
            batches.extend(tap.drain(now_ns, &mut self.stats)?);
        }
        Ok(batches)
    }

    /// Hands `job` to the writer thread; when the thread has stopped, its error.
    fn send(&mut self, job: Job) -> Result<(), RecordError> {
        let sent = self.jobs.as_ref().map(|tx| tx.send(job).is_ok());
        if sent == Some(false) {
            self.jobs = None;
            self.join()?;
        }
        Ok(())
    }

    /// Waits for the writer thread and returns what it ended with.
    fn join(&mut self) -> Result<(), RecordError> {
        match self.thread.take().map(std::thread::JoinHandle::join) {
            None | Some(Ok(Ok(()))) => Ok(()),
            Some(Ok(Err(e))) => Err(e),
            Some(Err(_)) => Err(RecordError::Create {
                path: self.path.clone(),
                source: std::io::Error::other("the recorder's writer thread panicked"),
            }),
        }
    }

    /// Drains the last messages and writes the summary; the file is complete afterwards.
    /// Called by [`Service::finish`]; later calls do nothing.
    pub fn close(&mut self) -> Result<RecordingStats, RecordError> {
        if self.jobs.is_some() {
            let last = self.drain(u64::MAX)?;
            self.send(Job::Close(last))?;
            self.jobs = None;
        }
        self.join()?;
        Ok(self.stats.clone())
    }
}

impl Sink {
    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Writes every job until the last; returns the first error (the run sees it at its next
    /// step or at [`RecorderService::close`]).
    fn run(&mut self, jobs: &std::sync::mpsc::Receiver<Job>) -> Result<(), RecordError> {
        while let Ok(job) = jobs.recv() {
            match job {
                Job::Step {
                    now_ns,
                    dt_ns,
                    batches,
                } => {
                    if !self.wrote_metadata {
                        self.write_metadata(dt_ns)?;
                        self.wrote_metadata = true;
                    }
                    self.write_pending(&batches)?;
                    self.end_step(now_ns)?;
                }
                Job::Close(batches) => {
                    self.write_pending(&batches)?;
                    if let Some(mut w) = self.writer.take() {
                        let r = w.finish().map(|_| ());
                        r.map_err(|e| self.mcap_err(e))?;
                    }
                    return Ok(());
                }
            }
        }
        // The service went away without closing: what is flushed stays readable.
        Ok(())
    }

    fn write_pending(&mut self, batches: &[Box<dyn Batch>]) -> Result<(), RecordError> {
        let mut pending = std::mem::take(&mut self.pending);
        let mut bytes = std::mem::take(&mut self.bytes);
        pending.clear();
        bytes.clear();
        for b in batches {
            b.encode(&mut pending, &mut bytes).map_err(|e| match e {
                TapError::Encode(topic, source) => RecordError::Encode {
                    path: self.path.clone(),
                    topic,
                    source,
                },
            })?;
        }
        pending.sort_unstable_by_key(|p| (p.time_ns, p.topic, p.source, p.seq));
        let result = self.write_messages(&pending, &bytes);
        self.pending = pending;
        self.bytes = bytes;
        result
    }

    fn write_messages(&mut self, pending: &[Pending], bytes: &[u8]) -> Result<(), RecordError> {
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
            let json = &bytes[p.start..p.end];
            if let Err(e) = writer.write_to_known_channel(&header, json) {
                return Err(self.mcap_err(e));
            }
            // A message record: opcode, length, channel, sequence, two times, then the data.
            self.chunk_fill += json.len() as u64 + 31;
        }
        Ok(())
    }

    fn write_metadata(&mut self, dt_ns: u64) -> Result<(), RecordError> {
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let mut m = BTreeMap::new();
        m.insert("dt_ns".to_string(), dt_ns.to_string());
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

    /// Finishes the open chunk when it is due (by sim time or size).
    fn end_step(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let due = now_ns.saturating_sub(self.last_flush_ns) >= self.opts.flush_every_ns;
        if due || self.chunk_fill >= self.opts.chunk_bytes {
            self.last_flush_ns = now_ns;
            self.chunk_fill = 0;
            if let Some(w) = self.writer.as_mut() {
                let r = w.flush();
                r.map_err(|e| self.mcap_err(e))?;
            }
        }
        Ok(())
    }
}

impl Service for RecorderService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let batches = self.drain(ctx.now_ns)?;
        self.send(Job::Step {
            now_ns: ctx.now_ns,
            dt_ns: ctx.dt_ns,
            batches,
        })?;
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        self.close()?;
        Ok(())
    }
}

impl Drop for RecorderService {
    fn drop(&mut self) {
        // A run that failed before `finish`: let the writer end what it has.
        self.jobs = None;
        let _ = self.join();
    }
}
