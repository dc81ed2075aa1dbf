//! The parameter-file error.

use thiserror::Error;

/// Why a parameter file could not be loaded. Every variant names the file;
/// those about one value also name its dotted key, the value as written and
/// what was expected.
#[derive(Debug, Error)]
pub enum ParamsError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {source}")]
    Read {
        /// File path or name.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{file}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// File path or name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Parser message.
        message: String,
    },
    /// A key the schema does not know (typo or stale key).
    #[error("{file}: unknown key `{key}` = {value}; expected {expected}")]
    UnknownKey {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// The value as written.
        value: String,
        /// The keys allowed there.
        expected: String,
    },
    /// A value of the wrong TOML type.
    #[error("{file}: key `{key}` = {value} has the wrong type; expected {expected}")]
    WrongType {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// The value as written.
        value: String,
        /// The type expected.
        expected: String,
    },
    /// A required key is absent.
    #[error("{file}: missing key `{key}`; expected {expected}")]
    MissingKey {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// What should be there.
        expected: String,
    },
    /// NaN or an infinity.
    #[error("{file}: key `{key}` = {value} is not a finite number; expected {expected}")]
    NotFinite {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// The value.
        value: f64,
        /// The allowed range.
        expected: String,
    },
    /// A finite value outside its allowed range.
    #[error("{file}: key `{key}` = {value} is out of range; expected {expected}")]
    OutOfRange {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// The value.
        value: f64,
        /// The allowed range.
        expected: String,
    },
    /// Any other deserialisation failure (kept verbatim).
    #[error("{file}: {message}")]
    Other {
        /// File path or name.
        file: String,
        /// The deserialiser's message.
        message: String,
    },
    /// The cameras, as configured, leave part of the pool unseen.
    #[error("{file}: key `{key}`: {value}; expected {expected}")]
    Coverage {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// What is wrong.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A value of the right type that means nothing here (an unknown topic or service, an
    /// empty list, a window that ends before it starts).
    #[error("{file}: key `{key}` = {value}; expected {expected}")]
    Invalid {
        /// File path or name.
        file: String,
        /// Dotted key.
        key: String,
        /// The value as written.
        value: String,
        /// What was expected.
        expected: String,
    },
}
