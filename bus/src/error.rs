use thiserror::Error;

/// Errors of the bus: opening a backend, creating ports, sending and receiving.
#[derive(Debug, Error)]
pub enum BusError {
    /// The backend could not be started.
    #[error("cannot start the {backend} backend: {reason}")]
    Backend {
        /// Backend name.
        backend: &'static str,
        /// What went wrong, with the cause.
        reason: String,
    },
    /// A port (publisher or subscriber) could not be created.
    #[error("cannot create a {port} on topic '{topic}' ({backend}): {reason}")]
    Port {
        /// "publisher" or "subscriber".
        port: &'static str,
        /// Topic name.
        topic: &'static str,
        /// Backend name.
        backend: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// A peer opened the same topic with another schema.
    #[error("topic '{topic}': peer was built from another bus schema ({detail}); this build uses {ours:016x}")]
    SchemaMismatch {
        /// Topic name.
        topic: &'static str,
        /// This build's fingerprint.
        ours: u64,
        /// What the backend reported.
        detail: String,
    },
    /// Sending failed.
    #[error("cannot send on topic '{topic}': {reason}")]
    Send {
        /// Topic name.
        topic: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// Receiving failed (the transport, not a bad payload: bad payloads are counted and dropped).
    #[error("cannot receive on topic '{topic}': {reason}")]
    Receive {
        /// Topic name.
        topic: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// A wait ran out of time.
    #[error("timed out after {waited_ms} ms waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        waited_ms: u64,
    },
    /// A configuration value is invalid.
    #[error("bus config: key '{key}' = {value:?}: expected {expected}")]
    Config {
        /// Dotted key.
        key: String,
        /// Value given.
        value: String,
        /// What would be accepted.
        expected: String,
    },
    /// A participant was retired (its process ended) before the run's first tick.
    #[error("participant {name} ended before the run started")]
    RetiredBeforeStart {
        /// Its name (or node id).
        name: String,
    },
    /// The process got a termination signal.
    #[error("interrupted")]
    Interrupted,
}

impl BusError {
    pub(crate) fn backend(backend: &'static str, reason: impl std::fmt::Display) -> Self {
        Self::Backend {
            backend,
            reason: reason.to_string(),
        }
    }
}
