//! Error types of the crate.

use thiserror::Error;

pub use sailbench_params::ParamsError;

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
