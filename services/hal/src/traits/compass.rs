//! The compass.

use crate::error::{HeadingReadError, SetCompassOffsetError};

/// A compass giving the boat's heading: degrees, 0 = the pool's +y (upwind), positive
/// clockwise seen from above, wrapped to (-180, 180].
///
/// heading = wrap180(sensor heading + calibration offset); the offset maps the sensor's
/// (magnetic) frame onto the pool frame.
pub trait Compass {
    /// Reads the calibrated, wrapped heading.
    fn heading_deg(&mut self) -> Result<f64, HeadingReadError>;

    /// Sets the calibration offset (degrees, any finite value; stored wrapped).
    fn set_offset_deg(&mut self, offset_deg: f64) -> Result<(), SetCompassOffsetError>;

    /// The calibration offset in use (degrees, (-180, 180]).
    fn offset_deg(&self) -> f64;
}
