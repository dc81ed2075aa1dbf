//! The MCAP writer of the recorder: the one shape of file it writes (schemas and channels in
//! the first chunk, lz4 chunks of message records with their message indexes, metadata between chunks,
//! a summary with schemas, channels, statistics, chunk and metadata indexes and their
//! offsets, every CRC the format has).
//!
//! Why not the `mcap` crate's `Writer` (still what writes a recovered file,
//! [`crate::write_recording`]): it hands the chunk compressor each field of each message
//! record as a write of its own, seven per message, and the compressor's cost per call
//! (lz4's or zstd's) was more than the recorder's encoding and compressing together
//! (`perf` of `sailbench bench record`, BENCHMARKS.md). Here a chunk's records are built in
//! one buffer and compressed in one call. The layout follows the MCAP specification; the
//! tests read the files with this crate's strict reader, with the tests' own reader of the
//! specification, and with the official TypeScript reader (`tests/recording.rs`).

use std::collections::BTreeMap;
use std::io::{self, Write};

use mcap::records::op;
use mcap::MAGIC;

/// The chunk compression this writer uses.
const COMPRESSION: &str = "lz4";

/// A record's opcode and length prefix.
const FRAME_LEN: u64 = 9;

/// Bytes of a message record before its data: channel, sequence, log and publish time.
const MESSAGE_HEAD: u64 = 2 + 4 + 8 + 8;

fn put_str(b: &mut Vec<u8>, s: &str) {
    b.extend_from_slice(&(s.len() as u32).to_le_bytes());
    b.extend_from_slice(s.as_bytes());
}

fn put_map(b: &mut Vec<u8>, m: &BTreeMap<String, String>) {
    let mut body = Vec::new();
    for (k, v) in m {
        put_str(&mut body, k);
        put_str(&mut body, v);
    }
    b.extend_from_slice(&(body.len() as u32).to_le_bytes());
    b.extend_from_slice(&body);
}

fn put_id_map(b: &mut Vec<u8>, m: &BTreeMap<u16, u64>) {
    b.extend_from_slice(&((m.len() * 10) as u32).to_le_bytes());
    for (k, v) in m {
        b.extend_from_slice(&k.to_le_bytes());
        b.extend_from_slice(&v.to_le_bytes());
    }
}

/// One record: opcode, body length, body.
fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(body.len() + FRAME_LEN as usize);
    r.push(op);
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

/// The output, its position and the CRC of everything written since the CRC was last taken.
struct Out<W: Write> {
    w: W,
    pos: u64,
    crc: crc32fast::Hasher,
}

impl<W: Write> Out<W> {
    fn put(&mut self, b: &[u8]) -> io::Result<()> {
        self.w.write_all(b)?;
        self.crc.update(b);
        self.pos += b.len() as u64;
        Ok(())
    }

    /// One record: opcode, body length, body.
    fn record(&mut self, op: u8, body: &[u8]) -> io::Result<()> {
        let mut head = [0u8; FRAME_LEN as usize];
        head[0] = op;
        head[1..].copy_from_slice(&(body.len() as u64).to_le_bytes());
        self.put(&head)?;
        self.put(body)
    }

    fn take_crc(&mut self) -> u32 {
        std::mem::take(&mut self.crc).finalize()
    }
}

/// The open chunk.
#[derive(Default)]
struct Chunk {
    /// Its message records, uncompressed.
    records: Vec<u8>,
    /// Per channel: (log time, offset of the record in `records`).
    index: BTreeMap<u16, Vec<(u64, u64)>>,
    /// Log time of its first and last message.
    span: Option<(u64, u64)>,
}

/// Writes one recording.
pub(crate) struct McapWriter<W: Write> {
    out: Out<W>,
    chunk: Chunk,
    compressed: Vec<u8>,
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    chunk_indexes: Vec<Vec<u8>>,
    metadata_indexes: Vec<Vec<u8>>,
    counts: BTreeMap<u16, u64>,
    messages: u64,
    span: Option<(u64, u64)>,
}

impl<W: Write> McapWriter<W> {
    /// Starts a file: magic and header record.
    pub(crate) fn new(w: W, profile: &str, library: &str) -> io::Result<Self> {
        let mut me = Self {
            out: Out {
                w,
                pos: 0,
                crc: crc32fast::Hasher::new(),
            },
            chunk: Chunk::default(),
            compressed: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            counts: BTreeMap::new(),
            messages: 0,
            span: None,
        };
        me.out.put(MAGIC)?;
        let mut body = Vec::new();
        put_str(&mut body, profile);
        put_str(&mut body, library);
        me.out.record(op::HEADER, &body)?;
        Ok(me)
    }

    /// Adds a schema (ids from 1; 0 means none); its record goes into the open chunk, where
    /// the chunk's CRC vouches for it (a reader keeps records outside chunks only once the
    /// data section's CRC at the file's end checks out).
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> io::Result<u16> {
        let id = u16::try_from(self.schemas.len() + 1).map_err(io::Error::other)?;
        let mut body = id.to_le_bytes().to_vec();
        put_str(&mut body, name);
        put_str(&mut body, encoding);
        body.extend_from_slice(&(data.len() as u32).to_le_bytes());
        body.extend_from_slice(data);
        let r = record(op::SCHEMA, &body);
        self.chunk.records.extend_from_slice(&r);
        self.schemas.push(r);
        Ok(id)
    }

    /// Adds a channel (ids from 0); its record goes into the open chunk, as a schema's.
    pub(crate) fn add_channel(
        &mut self,
        schema: u16,
        topic: &str,
        encoding: &str,
    ) -> io::Result<u16> {
        let id = u16::try_from(self.channels.len()).map_err(io::Error::other)?;
        let mut body = id.to_le_bytes().to_vec();
        body.extend_from_slice(&schema.to_le_bytes());
        put_str(&mut body, topic);
        put_str(&mut body, encoding);
        put_map(&mut body, &BTreeMap::new());
        let r = record(op::CHANNEL, &body);
        self.chunk.records.extend_from_slice(&r);
        self.channels.push(r);
        self.counts.insert(id, 0);
        Ok(id)
    }

    /// Adds a message to the open chunk.
    pub(crate) fn message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]) {
        let c = &mut self.chunk;
        let offset = c.records.len() as u64;
        c.index.entry(channel).or_default().push((log_time, offset));
        c.records.push(op::MESSAGE);
        c.records
            .extend_from_slice(&(MESSAGE_HEAD + data.len() as u64).to_le_bytes());
        c.records.extend_from_slice(&channel.to_le_bytes());
        c.records.extend_from_slice(&sequence.to_le_bytes());
        c.records.extend_from_slice(&log_time.to_le_bytes());
        // Publish time: the same sim time.
        c.records.extend_from_slice(&log_time.to_le_bytes());
        c.records.extend_from_slice(data);
        let widen = |s: Option<(u64, u64)>| {
            Some(s.map_or((log_time, log_time), |(a, b)| {
                (a.min(log_time), b.max(log_time))
            }))
        };
        c.span = widen(c.span);
        self.span = widen(self.span);
        *self.counts.entry(channel).or_default() += 1;
        self.messages += 1;
    }

    /// Uncompressed bytes in the open chunk.
    pub(crate) fn chunk_bytes(&self) -> u64 {
        self.chunk.records.len() as u64
    }

    /// Writes the open chunk (if it holds a record) and its message indexes.
    pub(crate) fn finish_chunk(&mut self) -> io::Result<()> {
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        // A chunk of schemas and channels only has no messages: time span 0..0.
        let (start, end) = self.chunk.span.unwrap_or((0, 0));
        let records = std::mem::take(&mut self.chunk.records);
        self.compressed.clear();
        let mut enc = lz4_flex::frame::FrameEncoder::new(std::mem::take(&mut self.compressed));
        enc.write_all(&records)?;
        self.compressed = enc.finish().map_err(io::Error::other)?;
        let mut body = Vec::with_capacity(self.compressed.len() + 64);
        body.extend_from_slice(&start.to_le_bytes());
        body.extend_from_slice(&end.to_le_bytes());
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(&crc32fast::hash(&records).to_le_bytes());
        put_str(&mut body, COMPRESSION);
        body.extend_from_slice(&(self.compressed.len() as u64).to_le_bytes());
        body.extend_from_slice(&self.compressed);
        let chunk_at = self.out.pos;
        self.out.record(op::CHUNK, &body)?;
        let chunk_len = self.out.pos - chunk_at;

        let index_at = self.out.pos;
        let mut offsets = BTreeMap::new();
        for (channel, entries) in &self.chunk.index {
            // Channels of earlier chunks keep their (emptied) lists: no index for them here.
            if entries.is_empty() {
                continue;
            }
            offsets.insert(*channel, self.out.pos);
            let mut b = Vec::with_capacity(6 + entries.len() * 16);
            b.extend_from_slice(&channel.to_le_bytes());
            b.extend_from_slice(&((entries.len() * 16) as u32).to_le_bytes());
            for (t, o) in entries {
                b.extend_from_slice(&t.to_le_bytes());
                b.extend_from_slice(&o.to_le_bytes());
            }
            self.out.record(op::MESSAGE_INDEX, &b)?;
        }
        let mut ci = Vec::new();
        ci.extend_from_slice(&start.to_le_bytes());
        ci.extend_from_slice(&end.to_le_bytes());
        ci.extend_from_slice(&chunk_at.to_le_bytes());
        ci.extend_from_slice(&chunk_len.to_le_bytes());
        put_id_map(&mut ci, &offsets);
        ci.extend_from_slice(&(self.out.pos - index_at).to_le_bytes());
        put_str(&mut ci, COMPRESSION);
        ci.extend_from_slice(&(self.compressed.len() as u64).to_le_bytes());
        ci.extend_from_slice(&(records.len() as u64).to_le_bytes());
        self.chunk_indexes.push(record(op::CHUNK_INDEX, &ci));

        // Keep the buffers for the next chunk.
        self.chunk.records = records;
        self.chunk.records.clear();
        self.chunk.index.values_mut().for_each(Vec::clear);
        self.chunk.span = None;
        Ok(())
    }

    /// Writes the open chunk and hands what is written to the file.
    pub(crate) fn flush(&mut self) -> io::Result<()> {
        self.finish_chunk()?;
        self.out.w.flush()
    }

    /// Writes a metadata record (after the open chunk: metadata is not chunked).
    pub(crate) fn metadata(
        &mut self,
        name: &str,
        map: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        self.finish_chunk()?;
        let mut body = Vec::new();
        put_str(&mut body, name);
        put_map(&mut body, map);
        let at = self.out.pos;
        self.out.record(op::METADATA, &body)?;
        let mut mi = Vec::new();
        mi.extend_from_slice(&at.to_le_bytes());
        mi.extend_from_slice(&(self.out.pos - at).to_le_bytes());
        put_str(&mut mi, name);
        self.metadata_indexes.push(record(op::METADATA_INDEX, &mi));
        Ok(())
    }

    /// Writes the last chunk, the data-end record, the summary, its offsets, the footer and
    /// the closing magic; returns the output.
    pub(crate) fn finish(mut self) -> io::Result<W> {
        self.finish_chunk()?;
        // The data section's CRC covers everything before the data-end record.
        let data_crc = self.out.take_crc();
        self.out.record(op::DATA_END, &data_crc.to_le_bytes())?;

        let summary_start = self.out.pos;
        let _ = self.out.take_crc();
        let mut stats = Vec::new();
        stats.extend_from_slice(&self.messages.to_le_bytes());
        stats.extend_from_slice(&(self.schemas.len() as u16).to_le_bytes());
        stats.extend_from_slice(&(self.channels.len() as u32).to_le_bytes());
        stats.extend_from_slice(&0u32.to_le_bytes()); // attachments
        stats.extend_from_slice(&(self.metadata_indexes.len() as u32).to_le_bytes());
        stats.extend_from_slice(&(self.chunk_indexes.len() as u32).to_le_bytes());
        let (first, last) = self.span.unwrap_or((0, 0));
        stats.extend_from_slice(&first.to_le_bytes());
        stats.extend_from_slice(&last.to_le_bytes());
        put_id_map(&mut stats, &self.counts);
        let stats = [record(op::STATISTICS, &stats)];
        let groups: [(u8, &[Vec<u8>]); 5] = [
            (op::SCHEMA, &self.schemas),
            (op::CHANNEL, &self.channels),
            (op::STATISTICS, &stats),
            (op::CHUNK_INDEX, &self.chunk_indexes),
            (op::METADATA_INDEX, &self.metadata_indexes),
        ];
        let mut offsets = Vec::new();
        for (opcode, records) in groups {
            if records.is_empty() {
                continue;
            }
            let at = self.out.pos;
            for r in records {
                self.out.put(r)?;
            }
            let mut b = vec![opcode];
            b.extend_from_slice(&at.to_le_bytes());
            b.extend_from_slice(&(self.out.pos - at).to_le_bytes());
            offsets.push(record(op::SUMMARY_OFFSET, &b));
        }
        let offsets_start = self.out.pos;
        for r in &offsets {
            self.out.put(r)?;
        }
        // The footer's CRC covers the summary and the footer up to the CRC itself.
        let mut footer = vec![op::FOOTER];
        footer.extend_from_slice(&20u64.to_le_bytes());
        footer.extend_from_slice(&summary_start.to_le_bytes());
        footer.extend_from_slice(&offsets_start.to_le_bytes());
        self.out.crc.update(&footer);
        let crc = self.out.take_crc();
        footer.extend_from_slice(&crc.to_le_bytes());
        self.out.w.write_all(&footer)?;
        self.out.w.write_all(MAGIC)?;
        self.out.w.flush()?;
        Ok(self.out.w)
    }
}
