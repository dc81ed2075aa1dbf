//! The recorder service: every topic of the bus into one MCAP file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::write::McapWriter;
use sailbench_bus::{BackendKind, BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{dispatch_topic, Message, SCHEMA_FINGERPRINT, TOPICS, TOPIC_COUNT};

use crate::cdr::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};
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
    /// Writing the file failed.
    #[error("recording {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A message or its schema did not encode as CDR / ros2msg.
    #[error("recording {path}: topic '{topic}' does not encode as CDR: {reason}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The cause.
        reason: String,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// How the recorder writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// Finish the open chunk and flush the file at least this often, sim ns. What a killed
    /// recorder loses is at most this much of the run, and the few steps on their way to the
    /// writer thread (`BLOCK_STEPS`).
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
    /// Moves every message stamped before `now_ns` into `buf` (made by this tap's
    /// [`Tap::buffer`]) and counts them in `stats`.
    fn drain(
        &mut self,
        now_ns: u64,
        stats: &mut RecordingStats,
        buf: &mut dyn TopicBuf,
    ) -> Result<(), BusError>;

    /// An empty buffer of this tap's message type, with the tap's topic index.
    fn buffer(&self) -> (usize, Box<dyn TopicBuf>);
}

/// One topic's messages of a block, as the bus delivered them (typed, not yet encoded): the
/// writer thread encodes them, so the stepping thread only copies (the messages are small
/// `Copy` structs; encoding them was a fifth of the recorder's time on the stepping thread).
trait TopicBuf: Send {
    fn as_any_mut(&mut self) -> &mut dyn std::any::Any;
    fn len(&self) -> usize;
    /// The sort key of message `i` besides its topic: (time, source, seq).
    fn key(&self, i: usize) -> (u64, u32, u64);
    /// Appends message `i`, encoded as CDR, to `out`.
    fn encode(&self, i: usize, out: &mut Vec<u8>) -> Result<(), String>;
    /// The first index from `from` on of a message stamped at or after `t_ns` (messages
    /// from `from` on are ordered by time).
    fn first_at(&self, from: usize, t_ns: u64) -> usize;
    fn clear(&mut self);
}

impl<M: Message> TopicBuf for Vec<M> {
    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }

    fn len(&self) -> usize {
        Vec::len(self)
    }

    fn key(&self, i: usize) -> (u64, u32, u64) {
        self.get(i).map_or((u64::MAX, 0, 0), |m| {
            let h = m.header();
            (h.time_ns, h.source, h.seq)
        })
    }

    fn encode(&self, i: usize, out: &mut Vec<u8>) -> Result<(), String> {
        let m = self.get(i).ok_or("message index out of range")?;
        cdr::encode(m, out)
    }

    fn first_at(&self, from: usize, t_ns: u64) -> usize {
        let rest = self.get(from..).unwrap_or(&[]);
        from + rest.partition_point(|m| m.header().time_ns < t_ns)
    }

    fn clear(&mut self) {
        Vec::clear(self);
    }
}

/// Some steps' messages for the writer thread: the buffers go back and forth between the
/// two threads (`spare`), so a recording in its stride allocates nothing.
struct Block {
    /// Per tap (in the taps' order): its topic index and its messages.
    bufs: Vec<(usize, Box<dyn TopicBuf>)>,
    /// Per step: its time.
    steps: Vec<u64>,
    /// Per step and tap (step-major): the end of the step's messages in the tap's buffer.
    ends: Vec<usize>,
}

impl Block {
    fn new(taps: &[Box<dyn Tap>]) -> Self {
        Self {
            bufs: taps.iter().map(|tap| tap.buffer()).collect(),
            steps: Vec::new(),
            ends: Vec::new(),
        }
    }

    fn clear(&mut self) {
        for (_, b) in &mut self.bufs {
            b.clear();
        }
        self.steps.clear();
        self.ends.clear();
    }
}

struct TypedTap<M: Message> {
    sub: Subscriber<M>,
}

impl<M: Message> Tap for TypedTap<M> {
    fn drain(
        &mut self,
        now_ns: u64,
        stats: &mut RecordingStats,
        buf: &mut dyn TopicBuf,
    ) -> Result<(), BusError> {
        let index = self.sub.topic().index;
        let messages = self.sub.drain(now_ns)?;
        // Made by `buffer` of this tap (`Block::new` pairs them in order): always `Vec<M>`.
        let Some(buf) = buf.as_any_mut().downcast_mut::<Vec<M>>() else {
            return Ok(());
        };
        stats.messages[index] += messages.len() as u64;
        for m in messages {
            let t = m.header().time_ns;
            stats.span_ns = Some(match stats.span_ns {
                None => (t, t),
                Some((a, b)) => (a.min(t), b.max(t)),
            });
        }
        buf.extend_from_slice(messages);
        Ok(())
    }

    fn buffer(&self) -> (usize, Box<dyn TopicBuf>) {
        (self.sub.topic().index, Box::new(Vec::<M>::new()))
    }
}

/// What the stepping thread hands the writer thread.
enum Job {
    /// Whole steps' messages, of a run stepping every `dt_ns`.
    Steps { dt_ns: u64, block: Block },
    /// The last messages; then the summary.
    Close { dt_ns: u64, block: Block },
}

/// Steps gathered into one block before it goes to the writer thread: one hand-over (and
/// one wake-up of the writer) per this many steps instead of per step. Waking the writer
/// is a futex wake of another core, which on this VM cost more than the copying: at 8
/// steps a block the wake-ups were 5 % of the profile of `bench record` (BENCHMARKS.md).
/// What a killed recorder loses grows by at most these steps (1.28 s of sim at 20 ms
/// steps).
const BLOCK_STEPS: usize = 64;

/// Blocks the writer thread may lag behind the run before the run waits for it (bounds the
/// memory the recording holds: 256 steps, as with 32 blocks of 8 steps before).
const QUEUE_BLOCKS: usize = 4;

/// Records every topic (or the chosen ones) of the bus its node is on into one MCAP file.
///
/// Each step (in one process, once a block of steps) it takes what was published in
/// earlier steps, as the bus delivered it; every [`BLOCK_STEPS`] steps it hands that to its
/// writer thread, which sorts each step's messages by (time, topic, source, seq), so log
/// times never go back, encodes them as CDR ([`crate::cdr`] says why CDR), and builds,
/// compresses and writes the chunks. The file is valid MCAP with a summary once
/// [`Service::finish`] ran; before that, every chunk finished so far is readable.
pub struct RecorderService {
    path: PathBuf,
    taps: Vec<Box<dyn Tap>>,
    jobs: Option<std::sync::mpsc::SyncSender<Job>>,
    /// Emptied blocks coming back from the writer thread.
    spare: std::sync::mpsc::Receiver<Block>,
    block: Block,
    dt_ns: u64,
    /// Drain the taps at every step (`true`), or once a block (in one process: see
    /// [`RecorderService::step`]).
    drain_each_step: bool,
    thread: Option<std::thread::JoinHandle<Result<(), RecordError>>>,
    stats: RecordingStats,
}

/// The writer thread's side: the MCAP writer and when to finish a chunk.
struct Sink {
    path: PathBuf,
    channels: [u16; TOPIC_COUNT],
    writer: Option<McapWriter<BufWriter<File>>>,
    opts: RecorderOptions,
    spare: std::sync::mpsc::SyncSender<Block>,
    last_flush_ns: u64,
    wrote_metadata: bool,
    /// One step's messages in the order they are written: (time, topic, source, seq, tap,
    /// index in the tap's buffer).
    order: Vec<(u64, usize, u32, u64, usize, usize)>,
    /// One message's encoding.
    data: Vec<u8>,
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
        let write_err = |source| RecordError::Write {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        // Chunks end only where this service says (`flush` after a whole step), so every
        // chunk on disk holds whole steps.
        let mut writer = McapWriter::new(
            BufWriter::new(file),
            "",
            concat!("sailbench-recorder ", env!("CARGO_PKG_VERSION")),
        )
        .map_err(write_err)?;
        let mut channels = [0u16; TOPIC_COUNT];
        let mut taps: Vec<Box<dyn Tap>> = Vec::new();
        for t in TOPICS {
            if let Some(list) = &opts.topics {
                if !list.contains(&t.index) {
                    continue;
                }
            }
            let schema = cdr::ros2msg_schema(t).map_err(|reason| RecordError::Encode {
                path: path.to_path_buf(),
                topic: t.name,
                reason,
            })?;
            let schema_id = writer
                .add_schema(&cdr::schema_name(t), SCHEMA_ENCODING, schema.as_bytes())
                .map_err(write_err)?;
            channels[t.index] = writer
                .add_channel(schema_id, t.name, MESSAGE_ENCODING)
                .map_err(write_err)?;
            let tap: Option<Box<dyn Tap>> = dispatch_topic!(t.index, |topic| Box::new(TypedTap {
                sub: node.subscriber(topic)?
            })
                as Box<dyn Tap>);
            taps.extend(tap);
        }
        let (give_back, spare) = std::sync::mpsc::sync_channel(QUEUE_BLOCKS + 2);
        let mut sink = Sink {
            path: path.to_path_buf(),
            channels,
            writer: Some(writer),
            opts,
            spare: give_back,
            last_flush_ns: 0,
            wrote_metadata: false,
            order: Vec::new(),
            data: Vec::new(),
        };
        let (jobs, rx) = std::sync::mpsc::sync_channel(QUEUE_BLOCKS);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || sink.run(&rx))
            .map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            block: Block::new(&taps),
            taps,
            jobs: Some(jobs),
            spare,
            dt_ns: 0,
            drain_each_step: node.bus().kind() != BackendKind::InProcess,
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

    /// Adds the messages stamped before `now_ns` to the open block as one step (the writer
    /// thread sorts and encodes them).
    fn drain(&mut self, now_ns: u64) -> Result<(), RecordError> {
        for (tap, (_, buf)) in self.taps.iter_mut().zip(self.block.bufs.iter_mut()) {
            tap.drain(now_ns, &mut self.stats, buf.as_mut())?;
            self.block.ends.push(buf.len());
        }
        self.block.steps.push(now_ns);
        Ok(())
    }

    /// Drains the taps once for every step of the open block that was not drained yet (their
    /// times are in `block.steps`, past `block.ends`), up to `now_ns`, and splits each
    /// tap's messages among those steps by their time: a step gets what is stamped before
    /// it and not before the step ahead of it. A drain returns its messages ordered by
    /// time, so that is what draining at each of those steps would have given when every
    /// message stamped before a step's time was published before the recorder stepped at
    /// that step. In one process it is: the recorder steps after every service, and a
    /// service stamps what it publishes with its step's time or a time within the step
    /// that just ended (the power module's samples).
    fn drain_block(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let taps = self.taps.len();
        let done = self.block.ends.len() / taps.max(1);
        for (tap, (_, buf)) in self.taps.iter_mut().zip(self.block.bufs.iter_mut()) {
            tap.drain(now_ns, &mut self.stats, buf.as_mut())?;
        }
        for s in done..self.block.steps.len() {
            let t = self.block.steps[s];
            for (i, (_, buf)) in self.block.bufs.iter().enumerate() {
                // Where the step ahead ended (the block's start for its first step).
                let first = match s.checked_sub(1) {
                    Some(p) => self.block.ends.get(p * taps + i).copied().unwrap_or(0),
                    None => 0,
                };
                self.block.ends.push(buf.first_at(first, t));
            }
        }
        Ok(())
    }

    /// The open block, handed over; an emptied one (or a new one) takes its place.
    fn take_block(&mut self) -> Block {
        let next = match self.spare.try_recv() {
            Ok(b) => b,
            Err(_) => Block::new(&self.taps),
        };
        std::mem::replace(&mut self.block, next)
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
            if !self.drain_each_step {
                // The steps since the last block, and everything after them as one more.
                self.block.steps.push(u64::MAX);
                self.drain_block(u64::MAX)?;
            } else {
                self.drain(u64::MAX)?;
            }
            let block = self.take_block();
            self.send(Job::Close {
                dt_ns: self.dt_ns,
                block,
            })?;
            self.jobs = None;
        }
        self.join()?;
        Ok(self.stats.clone())
    }
}

impl Sink {
    fn write_err(&self, source: std::io::Error) -> RecordError {
        RecordError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// Writes every job until the last; returns the first error (the run sees it at its next
    /// step or at [`RecorderService::close`]).
    fn run(&mut self, jobs: &std::sync::mpsc::Receiver<Job>) -> Result<(), RecordError> {
        while let Ok(job) = jobs.recv() {
            match job {
                Job::Steps { dt_ns, block } => {
                    if !self.wrote_metadata {
                        self.write_metadata(dt_ns)?;
                        self.wrote_metadata = true;
                    }
                    self.write_block(block)?;
                }
                Job::Close { dt_ns, block } => {
                    // A run shorter than a block: its metadata too.
                    if !self.wrote_metadata && dt_ns > 0 {
                        self.write_metadata(dt_ns)?;
                        self.wrote_metadata = true;
                    }
                    self.write_block(block)?;
                    if let Some(w) = self.writer.take() {
                        let r = w.finish().map(|_| ());
                        r.map_err(|e| self.write_err(e))?;
                    }
                    return Ok(());
                }
            }
        }
        // The service went away without closing: what is flushed stays readable.
        Ok(())
    }

    /// Writes a block's steps, each sorted by (time, topic, source, seq) so that log times
    /// never go back and followed by the chunk check, and gives its buffers back.
    fn write_block(&mut self, mut block: Block) -> Result<(), RecordError> {
        let taps = block.bufs.len();
        let mut from = vec![0usize; taps];
        for (s, &now_ns) in block.steps.iter().enumerate() {
            let ends = block.ends.get(s * taps..(s + 1) * taps).unwrap_or(&[]);
            self.order.clear();
            for (t, ((topic, buf), &end)) in block.bufs.iter().zip(ends).enumerate() {
                for i in from[t]..end {
                    let (time, source, seq) = buf.key(i);
                    self.order.push((time, *topic, source, seq, t, i));
                }
                from[t] = end;
            }
            self.order.sort_unstable();
            if let Some(writer) = self.writer.as_mut() {
                for &(time, topic, _, seq, t, i) in &self.order {
                    self.data.clear();
                    block.bufs[t]
                        .1
                        .encode(i, &mut self.data)
                        .map_err(|reason| RecordError::Encode {
                            path: self.path.clone(),
                            topic: TOPICS.get(topic).map_or("?", |i| i.name),
                            reason,
                        })?;
                    // MCAP sequence numbers are 32-bit; the exact seq is in the message's
                    // header.
                    writer.message(self.channels[topic], seq as u32, time, &self.data);
                }
            }
            if now_ns != u64::MAX {
                self.end_step(now_ns)?;
            }
        }
        block.clear();
        // The run may have stopped taking them: then the block is simply dropped.
        let _ = self.spare.try_send(block);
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
        let r = writer.metadata(RUN_METADATA, &m);
        r.map_err(|e| self.write_err(e))
    }

    /// Finishes the open chunk when it is due (by sim time or size).
    fn end_step(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let due = now_ns.saturating_sub(self.last_flush_ns) >= self.opts.flush_every_ns;
        let fill = self.writer.as_ref().map_or(0, McapWriter::chunk_bytes);
        if due || fill >= self.opts.chunk_bytes {
            self.last_flush_ns = now_ns;
            if let Some(w) = self.writer.as_mut() {
                let r = w.flush();
                r.map_err(|e| self.write_err(e))?;
            }
        }
        Ok(())
    }
}

impl Service for RecorderService {
    /// In one process the taps are drained once a block, not at every step: a drain walks
    /// every topic's rings, and with most topics empty at most steps that walk was most of
    /// what recording cost the stepping thread (BENCHMARKS.md, "Recording a block at a
    /// time"). The file is the same byte for byte ([`RecorderService::drain_block`] says
    /// why). Over iceoryx2 or zenoh the taps are drained at every step, since there the
    /// transport's queues, not the rings, hold what is not read, and a message may come in
    /// a later step than the one it is stamped in.
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.dt_ns = ctx.dt_ns;
        if self.drain_each_step {
            self.drain(ctx.now_ns)?;
        } else {
            self.block.steps.push(ctx.now_ns);
            if self.block.steps.len() >= BLOCK_STEPS {
                self.drain_block(ctx.now_ns)?;
            }
        }
        if self.block.steps.len() >= BLOCK_STEPS {
            let block = self.take_block();
            self.send(Job::Steps {
                dt_ns: self.dt_ns,
                block,
            })?;
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus::Bus;
    use sailbench_bus_schema::{CompassHeading, MotorCommand, RudderCommand, COMPASS, MOTOR_CMD};
    use sailbench_bus_schema::{RUDDER_CMD, WIND};

    const DT_NS: u64 = 20_000_000;

    /// `steps` steps of scripted traffic (several publishers on one topic, topics silent at
    /// most steps, several messages a step on another), recorded with the taps drained at
    /// every step or once a block: the file's bytes.
    fn record(steps: u64, each_step: bool) -> Vec<u8> {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!(
            "sailbench-record-{}-{n}-{steps}-{each_step}.mcap",
            std::process::id()
        ));
        let bus = Bus::in_process();
        let a = Node::new(&bus, "a").unwrap_or_else(|e| panic!("{e}"));
        let b = Node::new(&bus, "b").unwrap_or_else(|e| panic!("{e}"));
        let mut compass_a = a.publisher(COMPASS).unwrap_or_else(|e| panic!("{e}"));
        let mut compass_b = b.publisher(COMPASS).unwrap_or_else(|e| panic!("{e}"));
        let mut rudder = a.publisher(RUDDER_CMD).unwrap_or_else(|e| panic!("{e}"));
        let mut motor = b.publisher(MOTOR_CMD).unwrap_or_else(|e| panic!("{e}"));
        let rnode = Node::new(&bus, "recorder").unwrap_or_else(|e| panic!("{e}"));
        let opts = RecorderOptions {
            flush_every_ns: 300_000_000,
            chunk_bytes: 2_000,
            ..RecorderOptions::default()
        };
        let mut rec =
            RecorderService::create(&rnode, &path, opts).unwrap_or_else(|e| panic!("{e}"));
        rec.drain_each_step = each_step;
        // Wind is subscribed to but never published.
        assert!(rec.taps.len() > 4 && WIND.index < TOPIC_COUNT);
        for step in 0..steps {
            let now_ns = step * DT_NS;
            let ctx = StepCtx {
                step,
                now_ns,
                dt_ns: DT_NS,
            };
            let x = step as f32;
            // The recorder steps among the services: what the later ones publish this step
            // is drained at the next.
            if step % 3 != 0 {
                let m = CompassHeading {
                    heading_deg: x,
                    ..Default::default()
                };
                compass_b
                    .publish(now_ns, m)
                    .unwrap_or_else(|e| panic!("{e}"));
            }
            // Stamped within the step that just ended, as the power module's samples are.
            if step % 50 == 7 {
                let m = MotorCommand {
                    left_duty: 0.5,
                    ..Default::default()
                };
                let t = now_ns - DT_NS / 4;
                motor.publish(t, m).unwrap_or_else(|e| panic!("{e}"));
            }
            rec.step(&ctx).unwrap_or_else(|e| panic!("{e}"));
            if step % 2 == 0 {
                let m = CompassHeading {
                    heading_deg: -x,
                    ..Default::default()
                };
                compass_a
                    .publish(now_ns, m)
                    .unwrap_or_else(|e| panic!("{e}"));
            }
            for k in 0..(step % 4) {
                let m = RudderCommand {
                    left_deg: x + k as f32,
                    ..Default::default()
                };
                rudder.publish(now_ns, m).unwrap_or_else(|e| panic!("{e}"));
            }
        }
        let stats = rec.close().unwrap_or_else(|e| panic!("{e}"));
        assert!(stats.total() >= steps, "{stats:?}");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let _ = std::fs::remove_file(&path);
        bytes
    }

    #[test]
    fn a_block_drained_at_once_writes_the_file_of_a_drain_at_every_step() {
        // Less than a block, whole blocks, and whole blocks and a part.
        for steps in [0, 5, BLOCK_STEPS as u64, 3 * BLOCK_STEPS as u64, 201] {
            let each = record(steps, true);
            let block = record(steps, false);
            assert!(each.len() > 100, "{steps} steps: {} bytes", each.len());
            assert!(each == block, "{steps} steps: the files differ");
        }
        // The check can fail: a different run gives a different file.
        assert!(record(201, true) != record(200, true));
    }
}
