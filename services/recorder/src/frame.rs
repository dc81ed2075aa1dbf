//! MCAP records parsed from untrusted bytes: every length in the file is checked against the
//! bytes that are really there before anything is sliced, and nothing is allocated from a
//! length the file declares.
//!
//! Why this is written here instead of using `mcap::read` and `mcap::parse_record` (0.26),
//! which do the same parsing: a file is untrusted input and those readers trust lengths.
//! - `ChunkReader` runs its linear reader without a record length limit, so a damaged
//!   record length inside a decompressed chunk resizes a buffer to that length
//!   (`RwBuf::reserve_exact` in `sans_io/linear_reader.rs`): one flipped bit asked for
//!   3 211 689 073 470 743 162 bytes and the process aborted, which no caller can catch.
//!   With a limit set, it still reserves the chunk's declared uncompressed size up front.
//! - Schema, channel, header and metadata strings are `binrw` `count` fields, which reserve
//!   the declared u32 length (up to 4 GiB) before reading (`helpers::count`).
//! - Its linear reader does not check the closing magic when told to ignore it missing,
//!   nor the summary's CRC unless asked, so damage there read as a complete file.
//!
//! Here a chunk's buffer grows only with what zstd really writes, stopping one byte past the
//! declared size, and the declared sizes and CRC are then checked against it.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Read;

pub(crate) use mcap::records::op;
pub(crate) use mcap::MAGIC;

/// Opcode (1 byte) and body length (8 bytes) in front of every record.
pub(crate) const FRAME_LEN: usize = 9;

/// A little-endian reader over untrusted bytes: a read past the end is an error naming
/// `what`, never a panic.
pub(crate) struct Bytes<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    pub(crate) fn new(b: &'a [u8]) -> Self {
        Self { b, at: 0 }
    }

    /// Bytes not read yet.
    pub(crate) fn left(&self) -> usize {
        self.b.len() - self.at
    }

    /// Where the next read starts.
    pub(crate) fn at(&self) -> usize {
        self.at
    }

    /// The next `n` bytes; `n` is a length read from the file.
    pub(crate) fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.left();
        if n > left as u64 {
            return Err(format!(
                "{what}: {n} bytes declared, {left} left in the record"
            ));
        }
        let s = &self.b[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let s = self.take(N as u64, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    pub(crate) fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.array::<1>(what)?[0])
    }

    pub(crate) fn u16(&mut self, what: &str) -> Result<u16, String> {
        self.array(what).map(u16::from_le_bytes)
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, String> {
        self.array(what).map(u32::from_le_bytes)
    }

    pub(crate) fn u64(&mut self, what: &str) -> Result<u64, String> {
        self.array(what).map(u64::from_le_bytes)
    }

    /// A u32 length, then that many bytes.
    pub(crate) fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n.into(), what)
    }

    /// A u32 length, then that many bytes of UTF-8.
    pub(crate) fn string(&mut self, what: &str) -> Result<String, String> {
        let s = self.bytes32(what)?;
        String::from_utf8(s.to_vec()).map_err(|_| format!("{what}: not UTF-8"))
    }

    /// A u32 byte length, then string pairs filling exactly that many bytes.
    pub(crate) fn string_map(&mut self, what: &str) -> Result<BTreeMap<String, String>, String> {
        let mut inner = Bytes::new(self.bytes32(what)?);
        let mut map = BTreeMap::new();
        while inner.left() > 0 {
            let k = inner.string(what)?;
            let v = inner.string(what)?;
            if map.insert(k, v).is_some() {
                return Err(format!("{what}: a key appears twice"));
            }
        }
        Ok(map)
    }

    /// A u32 byte length, then fixed-size entries filling exactly that many bytes; each is
    /// read by `entry`.
    pub(crate) fn entries<T>(
        &mut self,
        what: &str,
        size: usize,
        mut entry: impl FnMut(&mut Bytes<'a>) -> Result<T, String>,
    ) -> Result<Vec<T>, String> {
        let mut inner = Bytes::new(self.bytes32(what)?);
        if !inner.left().is_multiple_of(size) {
            return Err(format!(
                "{what}: {} bytes is not a whole number of {size}-byte entries",
                inner.left()
            ));
        }
        // The count is bounded by the bytes that are there.
        let mut out = Vec::with_capacity(inner.left() / size);
        while inner.left() > 0 {
            out.push(entry(&mut inner)?);
        }
        Ok(out)
    }

    /// Fails unless every byte was read: records here are parsed whole, so a damaged length
    /// that leaves bytes over is found.
    pub(crate) fn end(&self, what: &str) -> Result<(), String> {
        match self.left() {
            0 => Ok(()),
            n => Err(format!("{what}: {n} bytes left over after its last field")),
        }
    }
}

/// One record: opcode and body, the body inside the bytes that hold it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame<'a> {
    pub(crate) op: u8,
    pub(crate) body: &'a [u8],
    /// Offset just past the record.
    pub(crate) end: usize,
}

/// Why no record could be framed at an offset.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FrameError {
    /// Fewer than the 9 bytes of opcode and length are left.
    Short { left: usize },
    /// The record's length runs past the end of the bytes.
    TooLong { op: u8, len: u64, left: usize },
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Short { left } => write!(f, "{left} bytes, too short for a record"),
            FrameError::TooLong { op, len, left } => write!(
                f,
                "a record (opcode 0x{op:02x}) of {len} bytes, only {left} bytes left"
            ),
        }
    }
}

/// The record starting at `at` in `b`.
pub(crate) fn frame(b: &[u8], at: usize) -> Result<Frame<'_>, FrameError> {
    let left = b.len().saturating_sub(at);
    if left < FRAME_LEN {
        return Err(FrameError::Short { left });
    }
    let mut c = Bytes::new(&b[at..]);
    let (Ok(op), Ok(len)) = (c.u8(""), c.u64("")) else {
        return Err(FrameError::Short { left });
    };
    let left = left - FRAME_LEN;
    if len > left as u64 {
        return Err(FrameError::TooLong { op, len, left });
    }
    let start = at + FRAME_LEN;
    let end = start + len as usize;
    Ok(Frame {
        op,
        body: &b[start..end],
        end,
    })
}

/// Opcodes the MCAP format reserves and no writer may use (0x80 and up are for
/// applications and are skipped): met at a record boundary, they mean damage.
pub(crate) fn reserved(op: u8) -> bool {
    op == 0 || (0x10..0x80).contains(&op)
}

/// A chunk record's header.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ChunkHeader {
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) uncompressed_size: u64,
    pub(crate) uncompressed_crc: u32,
    pub(crate) compression: String,
}

/// A chunk record's header and its compressed records.
#[derive(Debug)]
pub(crate) struct Chunk<'a> {
    pub(crate) header: ChunkHeader,
    pub(crate) data: &'a [u8],
    /// Offset in the bytes given to [`chunk`] just past `data`.
    pub(crate) data_end: usize,
}

/// Reads a chunk's header and data from `b`, which starts at the header: the chunk record's
/// body, or (when the record's length is damaged) everything from there to the end of the
/// file. Bytes after the data are the record's padding.
pub(crate) fn chunk(b: &[u8]) -> Result<Chunk<'_>, String> {
    let mut c = Bytes::new(b);
    let header = ChunkHeader {
        message_start_time: c.u64("chunk start time")?,
        message_end_time: c.u64("chunk end time")?,
        uncompressed_size: c.u64("chunk uncompressed size")?,
        uncompressed_crc: c.u32("chunk CRC")?,
        compression: c.string("chunk compression")?,
    };
    let size = c.u64("chunk compressed size")?;
    let data = c.take(size, "the chunk's compressed records")?;
    Ok(Chunk {
        header,
        data,
        data_end: c.at(),
    })
}

impl Chunk<'_> {
    /// The chunk's records, decompressed, their size and CRC checked.
    pub(crate) fn records(&self) -> Result<Cow<'_, [u8]>, String> {
        let h = &self.header;
        let records = match h.compression.as_str() {
            "" => Cow::Borrowed(self.data),
            "zstd" => Cow::Owned(unzstd(self.data, h.uncompressed_size)?),
            "lz4" => Cow::Owned(unlz4(self.data, h.uncompressed_size)?),
            other => return Err(format!("compression '{other}' is not supported")),
        };
        if records.len() as u64 != h.uncompressed_size {
            return Err(format!(
                "its records are {} bytes, its header says {}",
                records.len(),
                h.uncompressed_size
            ));
        }
        if h.uncompressed_crc != 0 {
            let crc = crc32fast::hash(&records);
            if crc != h.uncompressed_crc {
                return Err(format!(
                    "CRC {crc:08x} of its records, {:08x} recorded",
                    h.uncompressed_crc
                ));
            }
        }
        Ok(records)
    }
}

/// Decompresses `data`, at most one byte more than `declared`: the output grows with what
/// zstd writes, never with the declared (untrusted) size, so a damaged size costs no memory.
/// (zstd's own window buffer follows the frame header but is capped by its default window
/// limit, 128 MiB, and a failed allocation there is an error, not an abort.)
fn unzstd(data: &[u8], declared: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let dec = zstd::stream::read::Decoder::with_buffer(data).map_err(|e| format!("zstd: {e}"))?;
    dec.take(declared.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| format!("zstd: {e}"))?;
    Ok(out)
}

/// Decompresses an lz4 frame, at most one byte more than `declared` (as [`unzstd`]). The
/// frame must fill `data`: a compressed size damaged into a larger one would otherwise read
/// as the same chunk with the bytes after it taken for its own.
fn unlz4(data: &[u8], declared: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut rest = data;
    lz4_flex::frame::FrameDecoder::new(&mut rest)
        .take(declared.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| format!("lz4: {e}"))?;
    if out.len() as u64 <= declared && !rest.is_empty() {
        return Err(format!(
            "lz4: {} bytes after the frame's end, inside the chunk",
            rest.len()
        ));
    }
    Ok(out)
}

/// A schema: name, encoding, data.
pub(crate) type SchemaRec = (String, String, Vec<u8>);

/// A schema record: id and schema.
pub(crate) fn schema(body: &[u8]) -> Result<(u16, SchemaRec), String> {
    let mut c = Bytes::new(body);
    let id = c.u16("schema id")?;
    let name = c.string("schema name")?;
    let encoding = c.string("schema encoding")?;
    let data = c.bytes32("schema data")?.to_vec();
    c.end("schema record")?;
    Ok((id, (name, encoding, data)))
}

/// A channel record's fields that a recording keeps.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawChannel {
    pub(crate) schema_id: u16,
    pub(crate) topic: String,
    pub(crate) message_encoding: String,
}

/// A channel record: id and fields.
pub(crate) fn channel(body: &[u8]) -> Result<(u16, RawChannel), String> {
    let mut c = Bytes::new(body);
    let id = c.u16("channel id")?;
    let ch = RawChannel {
        schema_id: c.u16("channel schema id")?,
        topic: c.string("channel topic")?,
        message_encoding: c.string("channel message encoding")?,
    };
    c.string_map("channel metadata")?;
    c.end("channel record")?;
    Ok((id, ch))
}

/// A message record.
pub(crate) fn message(body: &[u8]) -> Result<crate::RecordedMessage, String> {
    let mut c = Bytes::new(body);
    Ok(crate::RecordedMessage {
        channel_id: c.u16("message channel")?,
        sequence: c.u32("message sequence")?,
        log_time: c.u64("message log time")?,
        publish_time: c.u64("message publish time")?,
        data: c.take(c.left() as u64, "message data")?.to_vec(),
    })
}

/// A metadata record: name and map.
pub(crate) fn metadata(body: &[u8]) -> Result<(String, BTreeMap<String, String>), String> {
    let mut c = Bytes::new(body);
    let name = c.string("metadata name")?;
    let map = c.string_map("metadata")?;
    c.end("metadata record")?;
    Ok((name, map))
}

/// A header record (profile and library); only its form is checked.
pub(crate) fn header(body: &[u8]) -> Result<(), String> {
    let mut c = Bytes::new(body);
    c.string("header profile")?;
    c.string("header library")?;
    c.end("header record")
}

/// A message index record: channel and (log time, offset in the chunk's records) entries.
pub(crate) fn message_index(body: &[u8]) -> Result<(u16, Vec<(u64, u64)>), String> {
    let mut c = Bytes::new(body);
    let channel = c.u16("message index channel")?;
    let entries = c.entries("message index", 16, |e| {
        Ok((e.u64("message index time")?, e.u64("message index offset")?))
    })?;
    c.end("message index record")?;
    Ok((channel, entries))
}

/// (u16, u64) pairs: a chunk index's message index offsets, the statistics' counts.
fn id_map(c: &mut Bytes<'_>, what: &str) -> Result<BTreeMap<u16, u64>, String> {
    let pairs = c.entries(what, 10, |e| Ok((e.u16(what)?, e.u64(what)?)))?;
    let n = pairs.len();
    let map: BTreeMap<u16, u64> = pairs.into_iter().collect();
    if map.len() != n {
        return Err(format!("{what}: an id appears twice"));
    }
    Ok(map)
}

/// A chunk index record: where its chunk record is and how long.
pub(crate) fn chunk_index(body: &[u8]) -> Result<(u64, u64), String> {
    let mut c = Bytes::new(body);
    c.u64("chunk index start time")?;
    c.u64("chunk index end time")?;
    let offset = c.u64("chunk index offset")?;
    let length = c.u64("chunk index length")?;
    id_map(&mut c, "chunk index message index offsets")?;
    c.u64("chunk index message index length")?;
    c.string("chunk index compression")?;
    c.u64("chunk index compressed size")?;
    c.u64("chunk index uncompressed size")?;
    c.end("chunk index record")?;
    Ok((offset, length))
}

/// The statistics record's counts that a reading can be checked against.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Statistics {
    pub(crate) message_count: u64,
    pub(crate) metadata_count: u32,
    pub(crate) chunk_count: u32,
    pub(crate) channel_message_counts: BTreeMap<u16, u64>,
}

/// A statistics record.
pub(crate) fn statistics(body: &[u8]) -> Result<Statistics, String> {
    let mut c = Bytes::new(body);
    let message_count = c.u64("statistics message count")?;
    c.u16("statistics schema count")?;
    c.u32("statistics channel count")?;
    c.u32("statistics attachment count")?;
    let metadata_count = c.u32("statistics metadata count")?;
    let chunk_count = c.u32("statistics chunk count")?;
    c.u64("statistics start time")?;
    c.u64("statistics end time")?;
    let channel_message_counts = id_map(&mut c, "statistics channel message counts")?;
    c.end("statistics record")?;
    Ok(Statistics {
        message_count,
        metadata_count,
        chunk_count,
        channel_message_counts,
    })
}

/// A footer record: summary start, summary offset start, summary CRC.
pub(crate) fn footer(body: &[u8]) -> Result<(u64, u64, u32), String> {
    let mut c = Bytes::new(body);
    let r = (
        c.u64("footer summary start")?,
        c.u64("footer summary offset start")?,
        c.u32("footer summary CRC")?,
    );
    c.end("footer record")?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_past_the_end_are_errors_not_allocations() {
        // A string that claims 4 GiB in a 6-byte record.
        let mut c = Bytes::new(&[0xff, 0xff, 0xff, 0xff, b'a', b'b']);
        assert!(c
            .string("s")
            .unwrap_err()
            .contains("4294967295 bytes declared"));
        // A record that claims 2^63 bytes.
        let mut b = vec![op::CHUNK];
        b.extend_from_slice(&(1u64 << 63).to_le_bytes());
        assert!(matches!(frame(&b, 0), Err(FrameError::TooLong { .. })));
        assert_eq!(frame(&b, 3), Err(FrameError::Short { left: 6 }));
        // A zstd chunk that claims an exabyte of records: decoding stops at what is there.
        let data = zstd::encode_all(&b"abc"[..], 1).unwrap();
        assert_eq!(unzstd(&data, u64::MAX).unwrap(), b"abc");
        assert_eq!(unzstd(&data, 1).unwrap(), b"ab");
        // The same for lz4; and a damaged lz4 frame is an error, not a panic.
        let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
        std::io::Write::write_all(&mut enc, b"abcabcabcabc").unwrap();
        let data = enc.finish().unwrap();
        assert_eq!(unlz4(&data, u64::MAX).unwrap(), b"abcabcabcabc");
        assert_eq!(unlz4(&data, 1).unwrap(), b"ab");
        for i in 0..data.len() {
            let mut bad = data.clone();
            bad[i] ^= 0x5a;
            let _ = unlz4(&bad, 12);
        }
        assert!(unlz4(&data[..data.len() / 2], 12).is_err());
        let mut longer = data.clone();
        longer.extend_from_slice(&[0x07, 0, 0]);
        assert!(unlz4(&longer, 12).unwrap_err().contains("after the frame"));
    }
}
