//! The words of sailing that every layer shares, in the frame of the top-level
//! `CONVENTIONS.md`: angles and their wrap ranges ([`angle`]) and the close-hauled side
//! ([`Tack`]). One home for each, so the physics, the controller, the sensors and the drivers
//! wrap an angle the same way to the last bit.
//!
//! Pure functions of their arguments: no bus, no clock, no files.

pub mod angle;
mod tack;

pub use tack::Tack;
