//! Recordings of bench runs: every bus topic to an MCAP file that Foxglove opens, reading
//! and recovering such files, putting them back on the bus, and a live Foxglove view.
//!
//! - [`RecorderService`] subscribes to every topic of the schema and writes one MCAP channel
//!   per topic, JSON-encoded with a JSON schema per channel (Foxglove decodes it without
//!   plugins), sim time as log time, in small zstd chunks flushed every simulated second so a
//!   killed recorder leaves every finished chunk readable.
//! - [`read_recording`] walks a file chunk by chunk, checks every CRC, index and pointer,
//!   keeps every chunk that reads whole and reports the first damage
//!   ([`Recording::damage`]), never allocating from a length the file declares;
//!   [`write_recording`] writes what was read to a clean file.
//! - [`Replayer`] publishes recorded messages back on the bus with their original headers,
//!   each in the lockstep step it was published in.
//! - [`live`] streams pose, commands, power and energy to Foxglove over WebSocket.

mod csv;
mod frame;
pub mod live;
mod read;
mod record;
mod replay;
mod schema;

pub use csv::{export_csv, ExportError};
pub use read::{
    read_file, read_recording, write_recording, Channel, Damage, ReadError, RecordedMessage,
    Recording,
};
pub use record::{RecordError, RecorderOptions, RecorderService, RecordingStats};
pub use replay::{ReplayError, ReplayFilter, Replayer};
pub use schema::{json_schema, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// Name of the metadata record that describes the run (step length, schema fingerprint).
pub const RUN_METADATA: &str = "sailbench.run";
