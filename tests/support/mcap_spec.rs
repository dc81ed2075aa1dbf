//! A minimal MCAP reader written from the MCAP specification (records, chunks, zstd, lz4), for
//! the tests: it shares no code with the `mcap` crate the recorder writes with, so a file
//! it reads is MCAP by the spec and not just by that crate's reading of it.
#![allow(dead_code)]

use std::collections::BTreeMap;

pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

#[derive(Debug, Clone)]
pub struct Schema {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone)]
pub struct Channel {
    pub schema_id: u16,
    pub topic: String,
    pub encoding: String,
}

#[derive(Debug, Clone)]
pub struct Message {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Default)]
pub struct File {
    pub schemas: BTreeMap<u16, Schema>,
    pub channels: BTreeMap<u16, Channel>,
    pub messages: Vec<Message>,
    /// (offset of the chunk record, its length including opcode and length fields).
    pub chunks: Vec<(usize, usize)>,
    /// Messages in each chunk.
    pub chunk_messages: Vec<usize>,
    /// Message count per channel from the statistics record, if any.
    pub stats_counts: Option<BTreeMap<u16, u64>>,
    pub footer: bool,
    /// Why reading stopped before the end magic, if it did.
    pub stopped: Option<String>,
}

struct Cur<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.b.len() - self.at < n {
            return Err(format!(
                "need {n} bytes at {}, have {}",
                self.at,
                self.b.len() - self.at
            ));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().unwrap()))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|e| e.to_string())
    }
    fn bytes32(&mut self) -> Result<Vec<u8>, String> {
        let n = self.u32()? as usize;
        Ok(self.take(n)?.to_vec())
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.at..];
        self.at = self.b.len();
        s
    }
}

/// Walks records of `b` (no magic), calling `f(opcode, body, offset)`.
fn records(
    b: &[u8],
    mut f: impl FnMut(u8, &[u8], usize) -> Result<bool, String>,
) -> Result<(), String> {
    let mut c = Cur { b, at: 0 };
    while c.at < b.len() {
        let start = c.at;
        if b.len() - c.at >= 8 && &b[c.at..c.at + 8] == MAGIC {
            return Ok(());
        }
        let op = c.take(1)?[0];
        let len = c.u64()? as usize;
        let body = c.take(len)?;
        if !f(op, body, start)? {
            return Ok(());
        }
    }
    Ok(())
}

fn take_record(file: &mut File, op: u8, body: &[u8], out: &mut Vec<Message>) -> Result<(), String> {
    let mut c = Cur { b: body, at: 0 };
    match op {
        0x03 => {
            let id = c.u16()?;
            let name = c.string()?;
            let encoding = c.string()?;
            let data = c.bytes32()?;
            file.schemas.insert(
                id,
                Schema {
                    name,
                    encoding,
                    data,
                },
            );
        }
        0x04 => {
            let id = c.u16()?;
            let schema_id = c.u16()?;
            let topic = c.string()?;
            let encoding = c.string()?;
            file.channels.insert(
                id,
                Channel {
                    schema_id,
                    topic,
                    encoding,
                },
            );
        }
        0x05 => {
            let channel_id = c.u16()?;
            let sequence = c.u32()?;
            let log_time = c.u64()?;
            let _publish = c.u64()?;
            out.push(Message {
                channel_id,
                sequence,
                log_time,
                data: c.rest().to_vec(),
            });
        }
        _ => {}
    }
    Ok(())
}

/// Reads `bytes`; stops (with `stopped` set) at the first record that is cut short or a
/// chunk that does not decompress to its stated size and CRC.
pub fn read(bytes: &[u8]) -> Result<File, String> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err("no MCAP magic".into());
    }
    let mut file = File::default();
    let body = &bytes[8..];
    let mut stats = None;
    let mut footer = false;
    let r = records(body, |op, rec, off| {
        match op {
            0x06 => {
                let mut c = Cur { b: rec, at: 0 };
                let _start = c.u64()?;
                let _end = c.u64()?;
                let size = c.u64()? as usize;
                let crc = c.u32()?;
                let compression = c.string()?;
                let n = c.u64()? as usize;
                let data = c.take(n)?;
                let plain = match compression.as_str() {
                    "" => data.to_vec(),
                    "zstd" => zstd::bulk::decompress(data, size)
                        .map_err(|e| format!("chunk at {off}: zstd: {e}"))?,
                    "lz4" => {
                        let mut out = Vec::new();
                        std::io::Read::read_to_end(
                            &mut std::io::Read::take(
                                lz4_flex::frame::FrameDecoder::new(data),
                                size as u64 + 1,
                            ),
                            &mut out,
                        )
                        .map_err(|e| format!("chunk at {off}: lz4: {e}"))?;
                        out
                    }
                    other => return Err(format!("compression {other}")),
                };
                if plain.len() != size {
                    return Err(format!(
                        "chunk at {off}: {} bytes, header says {size}",
                        plain.len()
                    ));
                }
                if crc != 0 && crc32(&plain) != crc {
                    return Err(format!("chunk at {off}: CRC mismatch"));
                }
                let mut msgs = Vec::new();
                let mut inner = File {
                    schemas: file.schemas.clone(),
                    channels: file.channels.clone(),
                    ..File::default()
                };
                records(&plain, |op, b, _| {
                    take_record(&mut inner, op, b, &mut msgs)?;
                    Ok(true)
                })?;
                file.schemas = inner.schemas;
                file.channels = inner.channels;
                file.chunk_messages.push(msgs.len());
                file.messages.extend(msgs);
                file.chunks.push((off + 8, 9 + rec.len()));
            }
            0x0B => {
                let mut c = Cur { b: rec, at: 0 };
                let _messages = c.u64()?;
                let _schemas = c.u16()?;
                let _channels = c.u32()?;
                let _attachments = c.u32()?;
                let _metadata = c.u32()?;
                let _chunks = c.u32()?;
                let _t0 = c.u64()?;
                let _t1 = c.u64()?;
                let map_len = c.u32()? as usize;
                let mut m = Cur {
                    b: c.take(map_len)?,
                    at: 0,
                };
                let mut counts = BTreeMap::new();
                while m.at < map_len {
                    let id = m.u16()?;
                    counts.insert(id, m.u64()?);
                }
                stats = Some(counts);
            }
            0x02 => footer = true,
            op => {
                let mut none = Vec::new();
                take_record(&mut file, op, rec, &mut none)?;
                file.messages.extend(none);
            }
        }
        Ok(true)
    });
    if let Err(e) = r {
        file.stopped = Some(e);
    }
    file.stats_counts = stats;
    file.footer = footer;
    Ok(file)
}

/// CRC-32 (IEEE, reflected, as zlib), bit by bit: slow and obviously right.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}
