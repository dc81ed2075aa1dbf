//! Shared loading and range-check helpers for the parameter files.

use crate::{deserialize_error, ParamsError};
use serde::de::DeserializeOwned;
use std::path::Path;

/// Reads a file into a string, naming it in the error.
pub fn read(path: &Path) -> Result<String, ParamsError> {
    std::fs::read_to_string(path).map_err(|source| ParamsError::Read {
        file: path.display().to_string(),
        source,
    })
}

/// Deserialises `text` (named `file` in errors) with the schema's
/// `deny_unknown_fields`; no range checks yet.
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ParamsError> {
    toml::from_str(text).map_err(|e| deserialize_error(text, file, &e))
}

/// Range checks that name the file in every error.
#[derive(Debug, Clone, Copy)]
pub struct Check<'a> {
    /// File path or name.
    pub file: &'a str,
}

impl Check<'_> {
    /// A finite value, or `NotFinite` naming the key.
    pub fn finite(&self, key: &str, v: f64, expected: &str) -> Result<(), ParamsError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(ParamsError::NotFinite {
                file: self.file.to_owned(),
                key: key.to_owned(),
                value: v,
                expected: expected.to_owned(),
            })
        }
    }

    /// An out-of-range error for `key`.
    pub fn out(&self, key: &str, v: f64, expected: String) -> ParamsError {
        ParamsError::OutOfRange {
            file: self.file.to_owned(),
            key: key.to_owned(),
            value: v,
            expected,
        }
    }

    /// `lo <= v <= hi`.
    pub fn closed(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in [{lo}, {hi}]");
        self.finite(key, v, &expected)?;
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.out(key, v, expected))
        }
    }

    /// `lo < v <= hi`.
    pub fn open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in ({lo}, {hi}]");
        self.finite(key, v, &expected)?;
        if v > lo && v <= hi {
            Ok(())
        } else {
            Err(self.out(key, v, expected))
        }
    }

    /// `lo <= v < hi` (a probability that must leave some frames, say).
    pub fn half_open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in [{lo}, {hi})");
        self.finite(key, v, &expected)?;
        if v >= lo && v < hi {
            Ok(())
        } else {
            Err(self.out(key, v, expected))
        }
    }

    /// An integer in `[lo, hi]`.
    pub fn int(&self, key: &str, v: u32, lo: u32, hi: u32) -> Result<(), ParamsError> {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.out(key, f64::from(v), format!("an integer in [{lo}, {hi}]")))
        }
    }
}
