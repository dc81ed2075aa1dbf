//! Emulated compass.

use super::{online, SharedDevices};
use crate::{Compass, HeadingOffset, HeadingReadError, SetCompassOffsetError};

/// A compass reading [`super::EmulatedDevices::compass_raw_deg`] plus its offset.
#[derive(Debug, Clone)]
pub struct EmulatedCompass {
    shared: SharedDevices,
    offset: HeadingOffset,
}

impl EmulatedCompass {
    /// Compass on `shared` with offset 0.
    pub fn new(shared: SharedDevices) -> Self {
        Self {
            shared,
            offset: HeadingOffset::default(),
        }
    }
}

impl Compass for EmulatedCompass {
    fn heading_deg(&mut self) -> Result<f64, HeadingReadError> {
        let d = online(&self.shared, "emulated compass", |d| d.compass_offline)
            .map_err(HeadingReadError::Device)?;
        let raw = d.compass_raw_deg;
        if !raw.is_finite() {
            return Err(HeadingReadError::NotFinite { value: raw });
        }
        Ok(self.offset.apply(raw))
    }

    fn set_offset_deg(&mut self, offset_deg: f64) -> Result<(), SetCompassOffsetError> {
        self.offset.set(offset_deg)
    }

    fn offset_deg(&self) -> f64 {
        self.offset.deg()
    }
}
