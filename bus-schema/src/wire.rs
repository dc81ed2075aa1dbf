//! The byte format of a message on zenoh (and in any other byte transport).
//!
//! ```text
//! offset 0   8 bytes  schema fingerprint, u64 little-endian (must equal SCHEMA_FINGERPRINT)
//! offset 8   ...      the message, postcard encoded
//! ```
//!
//! postcard writes struct fields in declaration order without names or padding: unsigned
//! integers (u16/u32/u64) as LEB128 varints, signed integers zig-zag then varint, `u8`/`i8`
//! and `bool` as one byte, `f32`/`f64` as 4/8 bytes little-endian, fixed arrays as their
//! elements one after the other. `docs/wire-format.md` lists every field of every topic.

use crate::{Message, SCHEMA_FINGERPRINT};

/// Length of the envelope prefix.
pub const PREFIX_LEN: usize = 8;

/// Why a payload could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DecodeError {
    /// Shorter than the 8-byte prefix.
    TooShort {
        /// Bytes received.
        len: usize,
    },
    /// Built from another schema.
    Fingerprint {
        /// Fingerprint found in the payload.
        theirs: u64,
    },
    /// The postcard body does not decode as the topic's message type.
    Body {
        /// postcard's reason.
        reason: String,
    },
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooShort { len } => {
                write!(f, "payload of {len} bytes is shorter than the {PREFIX_LEN}-byte schema prefix")
            }
            Self::Fingerprint { theirs } => write!(
                f,
                "peer built from schema {theirs:016x}, this build uses {SCHEMA_FINGERPRINT:016x}: rebuild both from the same bus-schema"
            ),
            Self::Body { reason } => write!(f, "body does not decode: {reason}"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// Appends the envelope of `msg` to `out` (cleared first).
pub fn encode_into<M: Message>(msg: &M, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&SCHEMA_FINGERPRINT.to_le_bytes());
    let buf = core::mem::take(out);
    // Serialising a plain fixed-size struct into a Vec cannot fail.
    if let Ok(v) = postcard::to_extend(msg, buf) {
        *out = v;
    }
}

/// The envelope of `msg` as a new vector.
pub fn encode<M: Message>(msg: &M) -> Vec<u8> {
    let mut out = Vec::with_capacity(PREFIX_LEN + core::mem::size_of::<M>());
    encode_into(msg, &mut out);
    out
}

/// Decodes an envelope, checking the fingerprint. Trailing bytes are an error.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    let Some((prefix, body)) = bytes.split_first_chunk::<PREFIX_LEN>() else {
        return Err(DecodeError::TooShort { len: bytes.len() });
    };
    let theirs = u64::from_le_bytes(*prefix);
    if theirs != SCHEMA_FINGERPRINT {
        return Err(DecodeError::Fingerprint { theirs });
    }
    match postcard::take_from_bytes::<M>(body) {
        Ok((msg, [])) => Ok(msg),
        Ok((_, rest)) => Err(DecodeError::Body {
            reason: format!("{} trailing bytes", rest.len()),
        }),
        Err(e) => Err(DecodeError::Body {
            reason: e.to_string(),
        }),
    }
}
