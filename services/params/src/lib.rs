//! Shared by every crate that loads a parameter file: [`ParamsError`], whose every variant
//! names the file and, for one value, the dotted key, the value as written and what was
//! expected; and [`deserialize_error`], which finds that key and value for a `toml` error.

mod error;
mod toml_keys;

pub use error::ParamsError;
pub use toml_keys::deserialize_error;
