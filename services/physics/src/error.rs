//! Error types of the crate.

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
}

/// Why a forward-force map could not be read.
#[derive(Debug, Error, PartialEq)]
pub enum MapError {
    /// The header line `tack,theta_deg,phi_deg,f_forward_n` is missing or wrong.
    #[error(
        "line {line}: expected the header `tack,theta_deg,phi_deg,f_forward_n`, found `{found}`"
    )]
    Header {
        /// 1-based line.
        line: usize,
        /// The line found.
        found: String,
    },
    /// A data row with the wrong number of fields.
    #[error("line {line}: expected 4 comma-separated fields, found {found}")]
    FieldCount {
        /// 1-based line.
        line: usize,
        /// Number of fields found.
        found: usize,
    },
    /// The tack is neither `right` nor `left`.
    #[error("line {line}: tack `{found}` is neither `right` nor `left`")]
    Tack {
        /// 1-based line.
        line: usize,
        /// The text found.
        found: String,
    },
    /// A number that does not parse, is not finite or is out of range.
    #[error("line {line}: {column} = `{found}`; expected {expected}")]
    Value {
        /// 1-based line.
        line: usize,
        /// Column name.
        column: &'static str,
        /// The text found.
        found: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The same (tack, theta, phi) cell appears twice.
    #[error("line {line}: duplicate cell {tack} theta={theta_deg} phi={phi_deg}")]
    Duplicate {
        /// 1-based line.
        line: usize,
        /// Tack.
        tack: &'static str,
        /// Theta, degrees.
        theta_deg: f64,
        /// Phi, degrees.
        phi_deg: f64,
    },
    /// A tack's cells do not form a full theta x phi grid.
    #[error("{tack} tack: {cells} cells do not fill the {thetas} x {phis} grid")]
    NotRectangular {
        /// Tack.
        tack: &'static str,
        /// Cells present.
        cells: usize,
        /// Distinct theta values.
        thetas: usize,
        /// Distinct phi values.
        phis: usize,
    },
    /// A tack has no rows at all.
    #[error("{tack} tack has no rows")]
    EmptyTack {
        /// Tack.
        tack: &'static str,
    },
}
