//! Emulated sail servo.

use super::{lock, SharedDevices};
use crate::angle::clip_symmetric;
use crate::{SailServo, SetSailError, SAIL_LIMIT_DEG};

/// A sail servo that writes [`super::EmulatedDevices::sail`]; the position slews there.
#[derive(Debug, Clone)]
pub struct EmulatedSail {
    shared: SharedDevices,
}

impl EmulatedSail {
    /// Sail servo on `shared`.
    pub fn new(shared: SharedDevices) -> Self {
        Self { shared }
    }
}

impl SailServo for EmulatedSail {
    fn set_angle(&mut self, deg: f64) -> Result<f64, SetSailError> {
        if !deg.is_finite() {
            return Err(SetSailError::NotFinite { value: deg });
        }
        let cmd = clip_symmetric(deg, SAIL_LIMIT_DEG);
        lock(&self.shared)
            .map_err(SetSailError::Device)?
            .sail
            .commanded = cmd;
        Ok(cmd)
    }

    fn commanded(&self) -> f64 {
        self.shared
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .sail
            .commanded
    }

    fn actual(&self) -> f64 {
        self.shared
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .sail
            .actual
    }
}
