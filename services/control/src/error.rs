//! Error enums, one per operation. Every message names where the problem is (file, line or key),
//! the offending value and what was expected.

use std::path::{Path, PathBuf};

use thiserror::Error;

use sailbench_geometry::Tack;

/// Loading or validating a TOML parameter file failed.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema (unknown key, wrong type, missing key).
    #[error("{file}:{line}:{column}: key `{key}`: value `{value}`: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column of the offending text.
        column: usize,
        /// Dotted key path of the offending entry (best effort from the error position).
        key: String,
        /// The offending source text.
        value: String,
        /// The parser's message, which says what was expected.
        message: String,
    },
    /// A value parsed but is outside its allowed range (NaN and infinities included).
    #[error("{file}: key `{key}`: value {value}: expected {expected}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted key path, e.g. `pid.kp`.
        key: String,
        /// The offending value as written.
        value: String,
        /// The allowed range or relation.
        expected: String,
    },
}

/// Loading a forward-force map CSV failed.
#[derive(Debug, Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The first non-comment line is not the expected header.
    #[error("{file}:{line}: header `{found}`: expected `{expected}`")]
    Header {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What the line held.
        found: String,
        /// The required header.
        expected: &'static str,
    },
    /// A data row has the wrong number of fields.
    #[error("{file}:{line}: {found} fields in `{text}`: expected 4 (tack,theta_deg,phi_deg,f_forward_n)")]
    FieldCount {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// How many fields the row had.
        found: usize,
        /// The row.
        text: String,
    },
    /// One field of a data row is malformed or out of range.
    #[error("{file}:{line}: column {column} ({name}): value `{value}`: expected {expected}")]
    Field {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (field index).
        column: usize,
        /// Column name from the header.
        name: &'static str,
        /// The offending text.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The same (tack, theta, phi) cell appears twice.
    #[error("{file}:{line}: duplicate cell tack={tack} theta_deg={theta} phi_deg={phi}: expected each cell once (first at line {first_line})")]
    Duplicate {
        /// The file.
        file: PathBuf,
        /// 1-based line of the repeat.
        line: usize,
        /// 1-based line of the first occurrence.
        first_line: usize,
        /// Tack of the cell.
        tack: Tack,
        /// Theta of the cell.
        theta: f64,
        /// Phi of the cell.
        phi: f64,
    },
    /// A tack's rows do not form a full rectangular theta x phi grid.
    #[error("{file}: tack {tack}: no row for theta_deg={theta} phi_deg={phi}: expected a full rectangular grid ({n_theta} theta x {n_phi} phi values)")]
    MissingCell {
        /// The file.
        file: PathBuf,
        /// Tack of the grid.
        tack: Tack,
        /// Theta of the missing cell.
        theta: f64,
        /// Phi of the missing cell.
        phi: f64,
        /// Distinct theta values seen for this tack.
        n_theta: usize,
        /// Distinct phi values seen for this tack.
        n_phi: usize,
    },
    /// A map carried as bits ([`crate::force_map::MapBits`]) is not a valid grid.
    #[error("{file}: tack {tack}: {what}: expected {expected}")]
    Grid {
        /// The file.
        file: PathBuf,
        /// Tack of the grid.
        tack: Tack,
        /// What was wrong, with its value.
        what: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A tack has no rows at all.
    #[error("{file}: no rows for tack `{tack}`: expected rows for both `right` and `left`")]
    MissingTack {
        /// The file.
        file: PathBuf,
        /// The absent tack.
        tack: Tack,
    },
}

/// The sail chooser could not produce a sail angle.
#[derive(Debug, Error, PartialEq)]
pub enum SailError {
    /// `|theta|` is NaN, infinite or outside the theta range the map covers for this tack.
    #[error(
        "tack {tack}: |theta| {theta_deg} deg outside the map's theta range [{min}, {max}] deg"
    )]
    ThetaOutOfRange {
        /// The tack asked for.
        tack: Tack,
        /// The `|theta|` asked for.
        theta_deg: f64,
        /// Smallest theta in the map for this tack.
        min: f64,
        /// Largest theta in the map for this tack.
        max: f64,
    },
    /// Every Phi of the map gives a sail angle outside [-90, 90] at this theta.
    #[error("tack {tack}: |theta| {theta_deg} deg: no map cell has a reachable sail angle in [-90, 90] deg")]
    NoReachableCell {
        /// The tack asked for.
        tack: Tack,
        /// The `|theta|` asked for.
        theta_deg: f64,
    },
}

/// The energy integrator rejected a sample or boundary event (its state is left unchanged).
#[derive(Debug, Error, PartialEq)]
pub enum EnergyError {
    /// A timestamp is earlier than one already accounted for.
    #[error("timestamp {t_ns} ns is before the last accounted time {last_ns} ns: expected non-decreasing time")]
    TimeWentBackwards {
        /// The rejected timestamp.
        t_ns: u64,
        /// The last accounted time.
        last_ns: u64,
    },
    /// A power sample is NaN or infinite.
    #[error("power sample at {t_ns} ns is {watts} W: expected a finite number")]
    NonFinitePower {
        /// Its timestamp.
        t_ns: u64,
        /// The value.
        watts: f64,
    },
    /// An end event arrived with nothing open to close.
    #[error("{what} end at {t_ns} ns with no {what} open")]
    NothingOpen {
        /// `"loop"` or `"tack"`.
        what: &'static str,
        /// Its timestamp.
        t_ns: u64,
    },
}

/// Reads the text file `path` and gives the text to `parse`, with `path` for its messages;
/// a read error becomes `io`'s error for the path and the cause.
pub(crate) fn read_then<'p, T, E>(
    path: &'p Path,
    io: impl FnOnce(PathBuf, std::io::Error) -> E,
    parse: impl FnOnce(&str, &'p Path) -> Result<T, E>,
) -> Result<T, E> {
    let text =
        sailbench_params::read_text(path).map_err(|source| io(path.to_path_buf(), source))?;
    parse(&text, path)
}
