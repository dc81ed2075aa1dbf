//! Reading recordings, also damaged ones: a linear walk, chunk by chunk, that checks every
//! byte the format lets it check and keeps every chunk that reads whole.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};

use crate::frame::{self, op, RawChannel, SchemaRec, FRAME_LEN, MAGIC};

/// Why a file could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not an MCAP file (or so damaged that nothing is left).
    #[error("{path}: not an MCAP recording: {reason}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Writing a recovered file failed.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Channel id in the file.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Message encoding (`cdr` for sailbench recordings, `json` for older ones).
    pub message_encoding: String,
    /// Schema name (the message type).
    pub schema_name: String,
    /// Schema encoding (`ros2msg`; `jsonschema` in older recordings).
    pub schema_encoding: String,
    /// Schema text.
    pub schema: Vec<u8>,
}

/// One message of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// Channel id.
    pub channel_id: u16,
    /// MCAP sequence number (the header's seq, truncated to 32 bits).
    pub sequence: u32,
    /// Log time: the sim time of the step that published it, ns.
    pub log_time: u64,
    /// Publish time, ns (equal to the log time).
    pub publish_time: u64,
    /// The payload (CDR; see [`crate::payload_json`] for its fields).
    pub data: Vec<u8>,
}

/// Where and why reading stopped early or skipped data.
#[derive(Debug, Clone, PartialEq)]
pub struct Damage {
    /// Chunks read whole before the damage.
    pub after_chunks: usize,
    /// What is wrong.
    pub reason: String,
}

/// What could be read from a file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Channels by id.
    pub channels: BTreeMap<u16, Channel>,
    /// Messages in file order.
    pub messages: Vec<RecordedMessage>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Chunks read whole.
    pub chunks: usize,
    /// Chunks skipped because their content was damaged (framing intact).
    pub bad_chunks: usize,
    /// True when the file ends with its data-end record, summary, footer and closing magic
    /// and no check found damage.
    pub complete: bool,
    /// The first damage met, if any (a truncated tail or a bad chunk).
    pub damage: Option<Damage>,
}

impl Recording {
    /// The channel with this topic name.
    pub fn channel(&self, topic: &str) -> Option<&Channel> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// Messages per topic name.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        let mut out: BTreeMap<String, u64> = self
            .channels
            .values()
            .map(|c| (c.topic.clone(), 0))
            .collect();
        for m in &self.messages {
            if let Some(c) = self.channels.get(&m.channel_id) {
                *out.entry(c.topic.clone()).or_default() += 1;
            }
        }
        out
    }

    /// First and last log time, ns.
    pub fn span_ns(&self) -> Option<(u64, u64)> {
        let first = self.messages.iter().map(|m| m.log_time).min()?;
        let last = self.messages.iter().map(|m| m.log_time).max()?;
        Some((first, last))
    }

    /// The messages of one topic, in file order.
    pub fn topic_messages<'a>(
        &'a self,
        topic: &'a str,
    ) -> impl Iterator<Item = &'a RecordedMessage> + 'a {
        let id = self.channel(topic).map(|c| c.id);
        self.messages
            .iter()
            .filter(move |m| Some(m.channel_id) == id)
    }

    /// When the recorded run started by the wall clock, ns since the Unix epoch (from the run
    /// metadata; None for recordings made without it). The wall time of a message is this
    /// plus its log time (sim time).
    pub fn wall_clock_start_unix_ns(&self) -> Option<u64> {
        self.metadata
            .get(crate::RUN_METADATA)?
            .get(crate::WALL_CLOCK_START_UNIX_NS)?
            .parse()
            .ok()
    }

    /// Step length of the recorded run, ns (from the run metadata).
    pub fn dt_ns(&self) -> Option<u64> {
        self.metadata
            .get(crate::RUN_METADATA)?
            .get("dt_ns")?
            .parse()
            .ok()
    }
}

/// What a chunk read whole holds, before it is taken into the recording.
struct ChunkRead {
    schemas: Vec<(u16, SchemaRec)>,
    channels: Vec<(u16, RawChannel)>,
    messages: Vec<RecordedMessage>,
    /// (channel, log time) of each message by its offset in the chunk's records: what the
    /// message indexes after the chunk must say.
    index: BTreeMap<u64, (u16, u64)>,
    /// Where the chunk's compressed data ends in the file.
    data_end: usize,
    /// False when the chunk's records carry no CRC (nothing vouches for them).
    checked: bool,
    /// Damage to the chunk's header that its records do not share.
    note: Option<String>,
}

/// Reads the chunk record at `at`: its body up to `end`, or, when the record's length is
/// not to be trusted, up to the end of the file (the header says where its data ends).
fn read_chunk(b: &[u8], at: usize, end: Option<usize>) -> Result<ChunkRead, String> {
    let start = at + FRAME_LEN;
    let end = end.unwrap_or(b.len());
    if start > end {
        return Err("the chunk record is cut short".into());
    }
    let chunk = frame::chunk(&b[start..end])?;
    let records = chunk.records()?;
    let mut out = ChunkRead {
        schemas: Vec::new(),
        channels: Vec::new(),
        messages: Vec::new(),
        index: BTreeMap::new(),
        data_end: start + chunk.data_end,
        checked: chunk.header.uncompressed_crc != 0,
        note: None,
    };
    let mut i = 0;
    while i < records.len() {
        let f = frame::frame(&records, i).map_err(|e| format!("at {i} in its records: {e}"))?;
        match f.op {
            op::SCHEMA => out.schemas.push(frame::schema(f.body)?),
            op::CHANNEL => out.channels.push(frame::channel(f.body)?),
            op::MESSAGE => {
                let m = frame::message(f.body)?;
                out.index.insert(i as u64, (m.channel_id, m.log_time));
                out.messages.push(m);
            }
            op if frame::reserved(op) => {
                return Err(format!("reserved opcode 0x{op:02x} at {i} in its records"))
            }
            _ => {}
        }
        i = f.end;
    }
    let times = out.messages.iter().map(|m| m.log_time);
    let span = (times.clone().min().unwrap_or(0), times.max().unwrap_or(0));
    let h = &chunk.header;
    if (h.message_start_time, h.message_end_time) != span {
        out.note = Some(format!(
            "its header's time span {}..{} ns is not its messages' {}..{} ns (its messages \
             are kept)",
            h.message_start_time, h.message_end_time, span.0, span.1
        ));
    }
    Ok(out)
}

/// Records outside chunks: nothing vouches for them but the data section's CRC, checked
/// only at its end, so they are kept apart (with their offsets) until then, and dropped
/// when that check cannot be made or fails (see `Walk::drop_unvouched`). A file cut short
/// never reaches the check: a message index after a chunk whose opcode was damaged into
/// that of a message (0x07 to 0x05) used to be kept as a message the file does not hold.
#[derive(Default)]
struct Loose {
    schemas: Vec<(usize, u16, SchemaRec)>,
    channels: Vec<(usize, u16, RawChannel)>,
    metadata: Vec<(usize, String, BTreeMap<String, String>)>,
}

/// The schemas and channels of the summary section, and what it says the data holds.
#[derive(Default)]
struct Summary {
    schemas: BTreeMap<u16, SchemaRec>,
    channels: BTreeMap<u16, RawChannel>,
    chunks: BTreeMap<u64, u64>,
    stats: Option<frame::Statistics>,
}

/// What the data-end record says of the data section's CRC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataCrc {
    /// No data-end record was read (a file cut short, say): nothing was checked.
    Unread,
    /// The data-end record holds no CRC (0).
    Absent,
    /// The CRC matches the bytes before the data-end record.
    Matches,
    /// The CRC does not match.
    Differs,
}

/// One pass over a file, start to end.
struct Walk<'a> {
    b: &'a [u8],
    out: Recording,
    /// For each message of `out`, the offset of its record when it came from outside a chunk
    /// (or from a chunk without a CRC): a message that only the data section's CRC vouches for.
    loose_msgs: Vec<Option<usize>>,
    schemas: BTreeMap<u16, SchemaRec>,
    channels: BTreeMap<u16, RawChannel>,
    loose: Loose,
    /// The last chunk's messages by offset, while the message indexes after it are read.
    last_index: Option<BTreeMap<u64, (u16, u64)>>,
    /// Chunk records met, read whole or not: offset and record length.
    chunk_at: BTreeMap<u64, u64>,
    /// Metadata records met.
    metadata_records: u32,
    /// Just past the last chunk read whole: where the search for the next chunk starts after
    /// damage to the framing.
    scan_from: usize,
    /// The summary, once its CRC (or, without one, its reading) vouches for it.
    summary: Option<Summary>,
    /// The footer and the closing magic were read.
    footer: bool,
    /// The data section's CRC, once the data-end record is read.
    data_crc: DataCrc,
}

impl<'a> Walk<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self {
            b,
            out: Recording::default(),
            loose_msgs: Vec::new(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            loose: Loose::default(),
            last_index: None,
            chunk_at: BTreeMap::new(),
            metadata_records: 0,
            scan_from: MAGIC.len(),
            summary: None,
            footer: false,
            data_crc: DataCrc::Unread,
        }
    }

    /// Notes damage; the first is what the recording reports.
    fn hurt(&mut self, reason: String) {
        if self.out.damage.is_none() {
            self.out.damage = Some(Damage {
                after_chunks: self.out.chunks,
                reason,
            });
        }
    }

    /// The number, counted from 1, of the chunk met last.
    fn chunk_no(&self) -> usize {
        self.out.chunks + self.out.bad_chunks
    }

    /// Drops the records outside chunks read from offset `from` on.
    fn drop_loose(&mut self, from: usize) {
        let keep = |o: &Option<usize>| o.is_none_or(|o| o < from);
        let mut flags = self
            .loose_msgs
            .iter()
            .map(keep)
            .collect::<Vec<_>>()
            .into_iter();
        self.out.messages.retain(|_| flags.next().unwrap_or(true));
        self.loose_msgs.retain(keep);
        self.loose.schemas.retain(|s| s.0 < from);
        self.loose.channels.retain(|c| c.0 < from);
        self.loose.metadata.retain(|m| m.0 < from);
    }

    /// Drops what only the data section's CRC vouches for (records outside chunks, and the
    /// records of chunks without a CRC) unless that CRC matched, or the file has none and no
    /// check found damage. Metadata is kept: it has no CRC of its own and is all a recorder
    /// killed mid-run leaves of the run's step length; see `drop_loose` for when it goes.
    fn drop_unvouched(&mut self) {
        let vouched = match self.data_crc {
            DataCrc::Matches => true,
            DataCrc::Absent => self.out.damage.is_none(),
            DataCrc::Unread | DataCrc::Differs => false,
        };
        if vouched {
            return;
        }
        let mut flags = self.loose_msgs.iter().map(Option::is_none);
        self.out.messages.retain(|_| flags.next().unwrap_or(true));
        self.loose_msgs.retain(Option::is_none);
        self.loose.schemas.clear();
        self.loose.channels.clear();
    }

    /// Takes a chunk read whole into the recording; returns where its data ends.
    fn take_chunk(&mut self, at: usize, c: ChunkRead) -> usize {
        self.out.chunks += 1;
        if c.checked {
            self.schemas.extend(c.schemas);
            self.channels.extend(c.channels);
            self.loose_msgs.extend(c.messages.iter().map(|_| None));
        } else {
            // No CRC vouches for its records: they are kept as if they stood outside chunks.
            let loose = &mut self.loose;
            loose
                .schemas
                .extend(c.schemas.into_iter().map(|(id, s)| (at, id, s)));
            loose
                .channels
                .extend(c.channels.into_iter().map(|(id, ch)| (at, id, ch)));
            self.loose_msgs.extend(c.messages.iter().map(|_| Some(at)));
        }
        self.out.messages.extend(c.messages);
        self.last_index = Some(c.index);
        self.scan_from = c.data_end;
        if let Some(note) = c.note {
            self.hurt(format!("chunk {}: {note}", self.chunk_no()));
        }
        c.data_end
    }

    /// A chunk whose record length cannot be trusted, read by its header alone; only one
    /// whose records carry a CRC that matches counts.
    fn chunk_by_header(&self, at: usize) -> Option<ChunkRead> {
        read_chunk(self.b, at, None).ok().filter(|c| c.checked)
    }

    /// The chunk record at `at`, framed as `f`; returns where the next record starts.
    fn chunk(&mut self, at: usize, end: usize) -> usize {
        self.chunk_at.insert(at as u64, (end - at) as u64);
        match read_chunk(self.b, at, Some(end)) {
            Ok(c) => {
                self.take_chunk(at, c);
                end
            }
            Err(e) => match self.chunk_by_header(at) {
                Some(c) => {
                    self.hurt(format!(
                        "chunk {} at offset {at}: its record length is damaged (its data ends at \
                         {}, not {end}); its messages are kept",
                        self.chunk_no() + 1,
                        c.data_end
                    ));
                    self.take_chunk(at, c)
                }
                None => {
                    self.out.bad_chunks += 1;
                    self.last_index = None;
                    self.hurt(format!("chunk {} skipped: {e}", self.chunk_no()));
                    end
                }
            },
        }
    }

    /// After damage to the framing: the offset of the next chunk that reads whole and whose
    /// CRC matches, searched from just past the last chunk read whole (a damaged length may
    /// have jumped over some). What was read outside chunks since then is dropped: it cannot
    /// be told from bytes misread as records.
    fn resync(&mut self) -> Option<usize> {
        let from = self.scan_from;
        self.drop_loose(from);
        self.last_index = None;
        let b = self.b;
        (from..b.len()).find(|&q| {
            b[q] == op::CHUNK
                && !self.chunk_at.contains_key(&(q as u64))
                && self.chunk_by_header(q).is_some()
        })
    }

    /// Checks a message index against the chunk before it.
    fn message_index(&mut self, at: usize, body: &[u8]) {
        let (channel, entries) = match frame::message_index(body) {
            Ok(r) => r,
            Err(e) => return self.hurt(format!("message index at offset {at}: {e}")),
        };
        let Some(index) = &self.last_index else {
            return;
        };
        if let Some((t, o)) = entries
            .iter()
            .find(|&&(t, o)| index.get(&o) != Some(&(channel, t)))
        {
            self.hurt(format!(
                "message index at offset {at} (channel {channel}): no message at {o} logged at \
                 {t} ns in chunk {}",
                self.chunk_no()
            ));
        }
    }

    /// A record outside chunks that a recording keeps.
    fn loose_record(&mut self, at: usize, op: u8, body: &[u8]) {
        let r = match op {
            op::SCHEMA => frame::schema(body).map(|(id, s)| self.loose.schemas.push((at, id, s))),
            op::CHANNEL => {
                frame::channel(body).map(|(id, c)| self.loose.channels.push((at, id, c)))
            }
            op::METADATA => frame::metadata(body).map(|(name, map)| {
                self.metadata_records += 1;
                self.loose.metadata.push((at, name, map));
            }),
            _ => frame::message(body).map(|m| {
                self.out.messages.push(m);
                self.loose_msgs.push(Some(at));
            }),
        };
        if let Err(e) = r {
            self.hurt(format!("record at offset {at}: {e}"));
        }
    }

    /// Walks the data section; returns the offset and body of its data-end record, or None
    /// when the walk ends before one.
    fn data(&mut self) -> Option<(usize, &'a [u8])> {
        let b = self.b;
        let mut at = MAGIC.len();
        match frame::frame(b, at) {
            Ok(f) if f.op == op::HEADER => {
                if let Err(e) = frame::header(f.body) {
                    self.hurt(format!("the header record is damaged: {e}"));
                }
                at = f.end;
                self.scan_from = at;
            }
            _ => {
                // Not even the first record can be trusted to be what it seems.
                self.hurt("no header record after the magic".into());
                at = self.resync()?;
            }
        }
        loop {
            if at == b.len() {
                self.hurt(format!(
                    "the file ends after {at} bytes, before its data-end record (the recorder \
                     did not finish)"
                ));
                return None;
            }
            let damaged = match frame::frame(b, at) {
                Err(e) => {
                    // A chunk whose length alone is damaged still reads by its header.
                    if b[at] == op::CHUNK {
                        if let Some(c) = self.chunk_by_header(at) {
                            self.hurt(format!(
                                "chunk {} at offset {at}: its record length is damaged ({e}); \
                                 its messages are kept",
                                self.chunk_no() + 1
                            ));
                            self.chunk_at.insert(at as u64, (c.data_end - at) as u64);
                            at = self.take_chunk(at, c);
                            continue;
                        }
                    }
                    format!("offset {at}: {e}: the file is cut short or the length is damaged")
                }
                Ok(f) => match f.op {
                    op::CHUNK => {
                        at = self.chunk(at, f.end);
                        continue;
                    }
                    op::DATA_END => return Some((at, f.body)),
                    op::MESSAGE_INDEX => {
                        self.message_index(at, f.body);
                        at = f.end;
                        continue;
                    }
                    op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA => {
                        self.loose_record(at, f.op, f.body);
                        at = f.end;
                        continue;
                    }
                    op::ATTACHMENT => {
                        at = f.end;
                        continue;
                    }
                    op if op >= 0x80 => {
                        at = f.end;
                        continue;
                    }
                    op => format!(
                        "offset {at}: a record with opcode 0x{op:02x}, which has no place in the \
                         data section"
                    ),
                },
            };
            self.hurt(damaged);
            at = self.resync()?;
        }
    }

    /// Checks the data-end record's CRC of everything before it.
    fn data_end(&mut self, at: usize, body: &[u8]) {
        let saved = match frame::Bytes::new(body).u32("data end CRC") {
            Ok(c) => c,
            Err(e) => return self.hurt(format!("the data-end record is damaged: {e}")),
        };
        let crc = crc32fast::hash(&self.b[..at]);
        self.data_crc = match saved {
            0 => DataCrc::Absent,
            s if s == crc => DataCrc::Matches,
            _ => DataCrc::Differs,
        };
        if saved != 0 && crc != saved && self.out.damage.is_none() {
            // Every chunk and message index in it read whole and matched, so the damage is
            // in what only this CRC covers.
            self.hurt(format!(
                "the data section's CRC is {crc:08x}, {saved:08x} recorded, though its chunks \
                 read whole: the header, the metadata or a record outside the chunks is \
                 damaged, so what was read outside the chunks is left out"
            ));
            self.drop_loose(0);
        }
    }

    /// Reads the summary section from `start` (just past the data-end record), the footer
    /// and the closing magic.
    fn summary(&mut self, start: usize) {
        let b = self.b;
        let mut sum = Summary::default();
        let mut at = start;
        let mut offsets_at = None;
        let footer = loop {
            let f = match frame::frame(b, at) {
                Ok(f) => f,
                Err(e) => return self.hurt(format!("summary section, offset {at}: {e}")),
            };
            if offsets_at.is_some() && f.op != op::SUMMARY_OFFSET && f.op != op::FOOTER {
                return self.hurt(format!(
                    "summary section, offset {at}: a record (opcode 0x{:02x}) after the summary \
                     offsets",
                    f.op
                ));
            }
            let r = match f.op {
                op::FOOTER => break f,
                op::SCHEMA => frame::schema(f.body).map(|(id, s)| {
                    sum.schemas.insert(id, s);
                }),
                op::CHANNEL => frame::channel(f.body).map(|(id, c)| {
                    sum.channels.insert(id, c);
                }),
                op::CHUNK_INDEX => frame::chunk_index(f.body).map(|(o, l)| {
                    sum.chunks.insert(o, l);
                }),
                op::STATISTICS => frame::statistics(f.body).map(|s| sum.stats = Some(s)),
                op::SUMMARY_OFFSET => {
                    offsets_at.get_or_insert(at);
                    Ok(())
                }
                op::METADATA_INDEX | op::ATTACHMENT_INDEX => Ok(()),
                op if op >= 0x80 => Ok(()),
                op => Err(format!(
                    "a record with opcode 0x{op:02x}, which has no place in the summary"
                )),
            };
            if let Err(e) = r {
                return self.hurt(format!("summary section, offset {at}: {e}"));
            }
            at = f.end;
        };
        let footer_at = at;
        let (summary_start, offset_start, crc) = match frame::footer(footer.body) {
            Ok(f) => f,
            Err(e) => return self.hurt(format!("the footer at offset {footer_at}: {e}")),
        };
        let tail = &b[footer.end..];
        if tail != MAGIC {
            return self.hurt(if tail.len() < MAGIC.len() {
                format!("the file ends {} bytes into its closing magic", tail.len())
            } else if &tail[..MAGIC.len()] != MAGIC {
                format!("the closing magic at offset {} is damaged", footer.end)
            } else {
                format!("{} bytes after the closing magic", tail.len() - MAGIC.len())
            });
        }
        self.footer = true;
        let records_end = offsets_at.unwrap_or(footer_at);
        let want_start = if records_end > start { start } else { 0 };
        let pointers_ok = summary_start == want_start as u64
            && (offset_start == 0 || offset_start == records_end as u64);
        if !pointers_ok {
            return self.hurt(format!(
                "the footer at offset {footer_at} is damaged: summary at {summary_start} and \
                 offsets at {offset_start}, the file has them at {want_start} and {records_end}"
            ));
        }
        // The summary CRC covers the summary and the footer up to the CRC itself.
        let calc = crc32fast::hash(&b[start..footer_at + FRAME_LEN + 16]);
        if crc != 0 && crc != calc {
            return self.hurt(format!(
                "the summary's CRC is {calc:08x}, {crc:08x} recorded: the summary or the \
                 footer is damaged"
            ));
        }
        if self.out.damage.is_none() {
            if let Err(e) = self.agrees(&sum) {
                return self.hurt(format!("the summary does not match the data: {e}"));
            }
        }
        self.summary = Some(sum);
    }

    /// Whether an undamaged data section holds what the summary says.
    fn agrees(&self, sum: &Summary) -> Result<(), String> {
        if !sum.chunks.is_empty() && sum.chunks != self.chunk_at {
            return Err(format!(
                "{} chunks indexed, {} in the file",
                sum.chunks.len(),
                self.chunk_at.len()
            ));
        }
        if let Some(s) = &sum.stats {
            let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
            for m in &self.out.messages {
                *counts.entry(m.channel_id).or_default() += 1;
            }
            counts.retain(|_, n| *n > 0);
            let mut said = s.channel_message_counts.clone();
            said.retain(|_, n| *n > 0);
            let have = (self.out.messages.len() as u64, self.chunk_at.len(), counts);
            let want = (s.message_count, s.chunk_count as usize, said);
            if have != want || s.metadata_count != self.metadata_records {
                return Err(format!(
                    "its statistics count {} messages in {} chunks, the file has {} in {}",
                    want.0, want.1, have.0, have.1
                ));
            }
        }
        for (id, c) in &sum.channels {
            if self.channels.get(id).is_some_and(|d| d != c) {
                return Err(format!("channel {id} differs"));
            }
        }
        Ok(())
    }

    fn finish(mut self) -> Recording {
        self.drop_unvouched();
        // Later sources win: what the summary repeats, what stood outside chunks, what the
        // chunks hold (where the summary vouches for schemas and channels the data lost,
        // with its first chunk, say, they are taken from it).
        let (mut schemas, mut channels) = match self.summary.take() {
            Some(s) => (s.schemas, s.channels),
            None => Default::default(),
        };
        schemas.extend(self.loose.schemas.into_iter().map(|(_, id, s)| (id, s)));
        schemas.extend(self.schemas);
        channels.extend(self.loose.channels.into_iter().map(|(_, id, c)| (id, c)));
        channels.extend(self.channels);
        for (id, c) in channels {
            let (schema_name, schema_encoding, schema) =
                schemas.get(&c.schema_id).cloned().unwrap_or_default();
            self.out.channels.insert(
                id,
                Channel {
                    id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema_name,
                    schema_encoding,
                    schema,
                },
            );
        }
        for (_, name, map) in self.loose.metadata {
            self.out.metadata.insert(name, map);
        }
        self.out.complete = self.footer && self.out.damage.is_none();
        self.out
    }
}

/// Reads a recording from its bytes, recovering what can be recovered.
///
/// The walk is linear and checks everything the format lets it check: each chunk is
/// decompressed and its size and CRC checked before any of its messages is kept (a chunk
/// with damaged content is skipped whole, the chunks after it are read on); the message
/// indexes against their chunk; the data section's CRC; the summary's CRC and what it says
/// against what was read; the footer and the closing magic. Where the framing itself is
/// damaged, the walk goes on at the next chunk whose CRC matches, so every whole chunk is
/// kept. A file cut short reads up to its last whole chunk. Nothing is allocated from a
/// length the file declares (see `frame.rs`).
pub fn read_recording(bytes: &[u8], path: &Path) -> Result<Recording, ReadError> {
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != *MAGIC {
        return Err(ReadError::NotMcap {
            path: path.to_path_buf(),
            reason: format!("{} bytes, does not start with the MCAP magic", bytes.len()),
        });
    }
    let mut walk = Walk::new(bytes);
    if let Some((at, body)) = walk.data() {
        walk.data_end(at, body);
        walk.summary(at + FRAME_LEN + body.len());
    }
    Ok(walk.finish())
}

/// Reads a recording file (see [`read_recording`]).
pub fn read_file(path: &Path) -> Result<Recording, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_recording(&bytes, path)
}

/// Writes `rec` to a clean, complete MCAP file at `path` (the recovery of a damaged one).
pub fn write_recording(rec: &Recording, path: &Path) -> Result<(), ReadError> {
    let werr = |source| ReadError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(file))
        .map_err(werr)?;
    let mut ids = BTreeMap::new();
    for c in rec.channels.values() {
        let schema = w
            .add_schema(&c.schema_name, &c.schema_encoding, &c.schema)
            .map_err(werr)?;
        // The same channel ids: what is recovered reads as what was read.
        let id = w
            .add_channel_with_id(
                c.id,
                schema,
                &c.topic,
                &c.message_encoding,
                &BTreeMap::new(),
            )
            .map_err(werr)?;
        ids.insert(c.id, id);
    }
    for (name, metadata) in &rec.metadata {
        w.write_metadata(&Metadata {
            name: name.clone(),
            metadata: metadata.clone(),
        })
        .map_err(werr)?;
    }
    for m in &rec.messages {
        let Some(&channel_id) = ids.get(&m.channel_id) else {
            continue;
        };
        let h = MessageHeader {
            channel_id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&h, &m.data).map_err(werr)?;
    }
    w.finish().map_err(werr)?;
    Ok(())
}
