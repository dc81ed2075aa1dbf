//! The sail (boom) servo.

use crate::error::SetSailError;

/// Servo range of the sail angle relative to the hull (degrees), +- this value.
pub const SAIL_LIMIT_DEG: f64 = 90.0;

/// The sail servo. The angle is the boom direction from the stern-ward centre line,
/// positive = boom out to starboard, negative = to port, range [-90, 90].
pub trait SailServo {
    /// Commands the sail angle (degrees), clipped to +-[`SAIL_LIMIT_DEG`]; returns the
    /// clipped command. NaN or infinite angles are rejected and nothing is sent.
    fn set_angle(&mut self, deg: f64) -> Result<f64, SetSailError>;

    /// The last accepted (clipped) command; zero before the first command.
    fn commanded(&self) -> f64;

    /// The angle the boom is at, as far as this implementation knows (see
    /// [`crate::RudderServos::actual`]).
    fn actual(&self) -> f64;
}
