//! The compass.

use sailbench_geometry::angle::wrap180;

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

/// A compass's calibration offset, kept wrapped to (-180, 180]: the one rule of
/// [`Compass::set_offset_deg`] and of heading = wrap180(sensor heading + offset).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingOffset {
    deg: f64,
}

impl HeadingOffset {
    /// Stores `offset_deg` wrapped; a NaN or infinite offset is refused and the old one kept.
    pub fn set(&mut self, offset_deg: f64) -> Result<(), SetCompassOffsetError> {
        if !offset_deg.is_finite() {
            return Err(SetCompassOffsetError::NotFinite { value: offset_deg });
        }
        self.deg = wrap180(offset_deg);
        Ok(())
    }

    /// The offset, degrees in (-180, 180].
    pub fn deg(&self) -> f64 {
        self.deg
    }

    /// The calibrated heading of a sensor heading `raw_deg`, wrapped.
    pub fn apply(&self, raw_deg: f64) -> f64 {
        wrap180(raw_deg + self.deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_is_stored_wrapped_and_applied_then_wrapped() {
        let mut o = HeadingOffset::default();
        o.set(540.0).unwrap();
        assert_eq!(o.deg(), 180.0);
        assert_eq!(o.apply(10.0), -170.0);
        assert!(o.set(f64::NAN).is_err());
        assert_eq!(o.deg(), 180.0);
    }
}
