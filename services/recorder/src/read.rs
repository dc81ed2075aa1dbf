//! Reading recordings, also damaged ones: a linear walk, chunk by chunk, that keeps every
//! chunk read whole and stops at the first record it cannot frame.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::read::{ChunkReader, LinearReader, Options};
use mcap::records::{MessageHeader, Metadata, Record};
use mcap::{Compression, WriteOptions};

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
    /// Message encoding (`json` for sailbench recordings).
    pub message_encoding: String,
    /// Schema name (the message type).
    pub schema_name: String,
    /// Schema encoding (`jsonschema`).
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
    /// The payload (JSON).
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
    /// True when the file ends with its data-end record, summary and footer.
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

    /// Step length of the recorded run, ns (from the run metadata).
    pub fn dt_ns(&self) -> Option<u64> {
        self.metadata
            .get(crate::RUN_METADATA)?
            .get("dt_ns")?
            .parse()
            .ok()
    }
}

#[derive(Default)]
struct Schemas {
    by_id: BTreeMap<u16, (String, String, Vec<u8>)>,
}

/// Takes in the schema, channel and message records of a stream; false for other records.
fn take(
    rec: &Record<'_>,
    schemas: &mut Schemas,
    out: &mut Recording,
    msgs: &mut Vec<RecordedMessage>,
) {
    match rec {
        Record::Schema { header, data } => {
            schemas.by_id.insert(
                header.id,
                (header.name.clone(), header.encoding.clone(), data.to_vec()),
            );
        }
        Record::Channel(c) => {
            let (schema_name, schema_encoding, schema) =
                schemas.by_id.get(&c.schema_id).cloned().unwrap_or_default();
            out.channels.insert(
                c.id,
                Channel {
                    id: c.id,
                    topic: c.topic.clone(),
                    message_encoding: c.message_encoding.clone(),
                    schema_name,
                    schema_encoding,
                    schema,
                },
            );
        }
        Record::Message { header, data } => msgs.push(RecordedMessage {
            channel_id: header.channel_id,
            sequence: header.sequence,
            log_time: header.log_time,
            publish_time: header.publish_time,
            data: data.to_vec(),
        }),
        _ => {}
    }
}

/// Reads a recording from its bytes, recovering what can be recovered.
///
/// The walk is linear (`mcap::read::LinearReader`, end magic not required), so a file cut
/// short by a killed recorder reads up to its last whole record; each chunk is decompressed
/// and its CRC checked before any of its messages is kept, so a chunk with damaged content
/// is skipped whole. Messages of a chunk whose framing is damaged, and everything after
/// it, are lost: without a valid length the next record cannot be found.
pub fn read_recording(bytes: &[u8], path: &Path) -> Result<Recording, ReadError> {
    let not_mcap = |reason: String| ReadError::NotMcap {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.len() < mcap::MAGIC.len() || bytes[..mcap::MAGIC.len()] != *mcap::MAGIC {
        return Err(not_mcap(format!(
            "{} bytes, does not start with the MCAP magic",
            bytes.len()
        )));
    }
    let reader = LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|e| not_mcap(e.to_string()))?;
    let mut out = Recording::default();
    let mut schemas = Schemas::default();
    let mut saw_header = false;
    let mut saw_footer = false;
    for rec in reader {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.damage = Some(Damage {
                    after_chunks: out.chunks,
                    reason: e.to_string(),
                });
                break;
            }
        };
        match rec {
            Record::Header { .. } => saw_header = true,
            Record::Footer(_) => saw_footer = true,
            Record::Metadata(Metadata { name, metadata }) => {
                out.metadata.insert(name, metadata);
            }
            Record::Chunk { header, data } => {
                let mut msgs = Vec::new();
                let mut chunk_schemas = Schemas {
                    by_id: schemas.by_id.clone(),
                };
                let mut chunk_out = Recording {
                    channels: out.channels.clone(),
                    ..Recording::default()
                };
                let result = ChunkReader::new(header, &data).and_then(|r| {
                    for rec in r {
                        take(&rec?, &mut chunk_schemas, &mut chunk_out, &mut msgs);
                    }
                    Ok(())
                });
                match result {
                    Ok(()) => {
                        out.chunks += 1;
                        schemas = chunk_schemas;
                        out.channels = chunk_out.channels;
                        out.messages.append(&mut msgs);
                    }
                    Err(e) => {
                        out.bad_chunks += 1;
                        if out.damage.is_none() {
                            out.damage = Some(Damage {
                                after_chunks: out.chunks,
                                reason: format!(
                                    "chunk {} skipped: {e}",
                                    out.chunks + out.bad_chunks
                                ),
                            });
                        }
                    }
                }
            }
            other => take(&other, &mut schemas, &mut out, &mut Vec::new()),
        }
        // Messages outside chunks (unchunked files) are taken as they come.
    }
    if !saw_header {
        return Err(not_mcap("no header record after the magic".into()));
    }
    out.complete = saw_footer && out.damage.is_none();
    if !saw_footer && out.damage.is_none() {
        out.damage = Some(Damage {
            after_chunks: out.chunks,
            reason: "the file ends before its footer (the recorder did not finish)".into(),
        });
    }
    Ok(out)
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
        let id = w
            .add_channel(schema, &c.topic, &c.message_encoding, &BTreeMap::new())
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
