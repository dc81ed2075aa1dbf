//! Errors of loading a pin / address table.

/// Loading or validating a rig's pin / address table failed.
#[derive(Debug, thiserror::Error)]
pub enum RigTableError {
    /// The file could not be read.
    #[error("{file}: cannot read the pin table")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML for a pin table (syntax, type, unknown or missing key;
    /// the TOML error names the key and its line).
    #[error("{file}: {source}")]
    Parse {
        /// The file.
        file: String,
        /// The TOML error.
        #[source]
        source: toml::de::Error,
    },
    /// A value parsed but is out of range or inconsistent with another.
    #[error("{file}: key `{key}` = {value}: expected {expected}")]
    Invalid {
        /// The file.
        file: String,
        /// Dotted key path, e.g. `pca9685.left_rudder.channel`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What would have been accepted.
        expected: String,
    },
}
