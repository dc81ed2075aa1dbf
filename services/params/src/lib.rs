//! Shared by every crate that loads a parameter file: [`ParamsError`], whose every variant
//! names the file and, for one value, the dotted key, the value as written and what was
//! expected; [`deserialize_error`], which finds that key and value for a `toml` error;
//! [`read`], [`parse`] and [`Check`], the loading and range checks every file goes through;
//! and [`provenance`], each value's unit, source and plausible range.

mod check;
mod error;
mod file;
pub mod provenance;
#[doc(hidden)]
pub mod testing;
mod toml_keys;

pub use check::{
    content_lines, parse, read, read_bytes, read_bytes_up_to, read_text, read_text_up_to, Check,
    MAX_FILE_BYTES,
};
pub use error::ParamsError;
pub use file::{ParamsFile, ShippedFile};
pub use toml_keys::deserialize_error;
