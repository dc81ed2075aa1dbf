//! Recordings of bench runs: every bus topic to an MCAP file that Foxglove opens, reading
//! and recovering such files, putting them back on the bus, and a live Foxglove view.
//!
//! - [`RecorderService`] subscribes to every topic of the schema and writes one MCAP channel
//!   per topic, CDR-encoded with a ros2msg schema per channel ([`cdr`]; Foxglove decodes it
//!   without plugins), sim time as log time, in small lz4 chunks flushed every simulated second so a
//!   killed recorder leaves every finished chunk readable. The run's wall-clock start, when
//!   the command that started the run passes it in, goes to the run metadata
//!   ([`RUN_METADATA`], [`WALL_CLOCK_START_UNIX_NS`]); nothing else depends on it.
//! - [`read_recording`] walks a file chunk by chunk, checks every CRC, index and pointer,
//!   keeps every chunk that reads whole and reports the first damage
//!   ([`Recording::damage`]), never allocating from a length the file declares;
//!   [`write_recording`] writes what was read to a clean file.
//! - [`Replayer`] publishes recorded messages back on the bus with their original headers,
//!   each in the lockstep step it was published in.
//! - [`live`] streams pose, commands, power and energy to Foxglove over WebSocket, with the
//!   run's sim time as the server's time.

pub mod cdr;
mod csv;
mod frame;
pub mod live;
mod read;
mod record;
mod replay;
mod schema;
mod write;

pub use cdr::{
    payload_json, ros2msg_schema, schema_name, JSON_MESSAGE_ENCODING, MESSAGE_ENCODING,
    SCHEMA_ENCODING,
};
pub use csv::{export_csv, ExportError};
pub use read::{
    read_file, read_recording, write_recording, Channel, Damage, ReadError, RecordedMessage,
    Recording,
};
pub use record::{RecordError, RecorderOptions, RecorderService, RecordingStats};
pub use replay::{ReplayError, ReplayFilter, Replayer};
pub use schema::{json_schema, JSON_SCHEMA_ENCODING};

/// Name of the metadata record that describes the run (step length, schema fingerprint, the
/// wall-clock start).
pub const RUN_METADATA: &str = "sailbench.run";
/// Run metadata key: when the run started by the wall clock, ns since the Unix epoch (UTC).
/// Messages are stamped with sim time from 0; wall time of a message = this + its log time.
pub const WALL_CLOCK_START_UNIX_NS: &str = "wall_clock_start_unix_ns";
/// Run metadata key: the same instant in RFC 3339 (UTC), for people.
pub const WALL_CLOCK_START_RFC3339: &str = "wall_clock_start_rfc3339";

/// The run metadata entries for a wall-clock start of `unix_ns`.
pub fn wall_clock_entries(unix_ns: u64) -> [(String, String); 2] {
    [
        (WALL_CLOCK_START_UNIX_NS.to_string(), unix_ns.to_string()),
        (WALL_CLOCK_START_RFC3339.to_string(), rfc3339(unix_ns)),
    ]
}

/// `unix_ns` as an RFC 3339 UTC time, e.g. `2026-12-19T18:57:56.5Z`.
pub fn rfc3339(unix_ns: u64) -> String {
    use time::format_description::well_known::Rfc3339;
    time::OffsetDateTime::from_unix_timestamp_nanos(i128::from(unix_ns))
        .ok()
        .and_then(|t| t.format(&Rfc3339).ok())
        // Past year 9999 RFC 3339 has no form; the Unix ns key still says it.
        .unwrap_or_else(|| format!("(not representable: {unix_ns} ns)"))
}
