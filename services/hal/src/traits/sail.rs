//! The sail (boom) servo.

use crate::angle::clip_symmetric;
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

/// The command [`SailServo::set_angle`] applies: `deg` clipped to +-[`SAIL_LIMIT_DEG`]; a
/// NaN or infinite angle is an error.
pub fn clipped_sail_command(deg: f64) -> Result<f64, SetSailError> {
    if !deg.is_finite() {
        return Err(SetSailError::NotFinite { value: deg });
    }
    Ok(clip_symmetric(deg, SAIL_LIMIT_DEG))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_is_clipped_and_non_finite_rejected() {
        assert_eq!(clipped_sail_command(-91.0), Ok(-90.0));
        assert_eq!(clipped_sail_command(45.0), Ok(45.0));
        assert!(matches!(
            clipped_sail_command(f64::INFINITY),
            Err(SetSailError::NotFinite { .. })
        ));
    }
}
