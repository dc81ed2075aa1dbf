use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Carried first in every message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("sailbench::Header")]
#[repr(C)]
pub struct Header {
    /// Sim time of the step that produced the message, nanoseconds since the run started.
    pub time_ns: u64,
    /// Per-publisher sequence number, starting at 0.
    pub seq: u64,
    /// Id of the publishing node ([`crate::fnv1a64`] of its name, truncated to 32 bits).
    pub source: u32,
}

impl Header {
    /// A header stamped with `time_ns`; `seq` and `source` are filled in by the publisher.
    pub const fn at(time_ns: u64) -> Self {
        Self {
            time_ns,
            seq: 0,
            source: 0,
        }
    }
}
