//! One harness per (trait, implementation).

pub mod emulated;
pub mod real;
