//! Emulated compass.

use super::{lock, SharedDevices};
use crate::{Compass, DeviceFault, HeadingReadError, SetCompassOffsetError};
use sailbench_geometry::angle::wrap180;

/// A compass reading [`super::EmulatedDevices::compass_raw_deg`] plus its offset.
#[derive(Debug, Clone)]
pub struct EmulatedCompass {
    shared: SharedDevices,
    offset_deg: f64,
}

impl EmulatedCompass {
    /// Compass on `shared` with offset 0.
    pub fn new(shared: SharedDevices) -> Self {
        Self {
            shared,
            offset_deg: 0.0,
        }
    }
}

impl Compass for EmulatedCompass {
    fn heading_deg(&mut self) -> Result<f64, HeadingReadError> {
        let d = lock(&self.shared).map_err(HeadingReadError::Device)?;
        if d.compass_offline {
            return Err(HeadingReadError::Device(DeviceFault::Offline {
                device: "emulated compass",
            }));
        }
        let raw = d.compass_raw_deg;
        if !raw.is_finite() {
            return Err(HeadingReadError::NotFinite { value: raw });
        }
        Ok(wrap180(raw + self.offset_deg))
    }

    fn set_offset_deg(&mut self, offset_deg: f64) -> Result<(), SetCompassOffsetError> {
        if !offset_deg.is_finite() {
            return Err(SetCompassOffsetError::NotFinite { value: offset_deg });
        }
        self.offset_deg = wrap180(offset_deg);
        Ok(())
    }

    fn offset_deg(&self) -> f64 {
        self.offset_deg
    }
}
