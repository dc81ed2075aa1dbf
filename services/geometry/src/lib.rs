//! The words of sailing that every layer shares, in the frame of the top-level
//! `CONVENTIONS.md`: angles and their wrap ranges ([`angle`]), the close-hauled side
//! ([`Tack`]) and the range of the close-hauled angle θ ([`theta`]). One home for each, so the physics, the controller, the sensors and the drivers
//! wrap an angle the same way to the last bit.
//!
//! Pure functions of their arguments: no bus, no clock, no files.

pub mod angle;
mod tack;
pub mod theta;

pub use tack::Tack;
pub use theta::{theta_ok, THETA_EXPECTED, THETA_MAX_DEG, THETA_MIN_DEG};
