//! Emulated sail servo.

use super::{command_servo, peek, SharedDevices};
use crate::{clipped_sail_command, SailServo, SetSailError};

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
        let cmd = clipped_sail_command(deg)?;
        command_servo(&self.shared, |d| &mut d.sail, cmd).map_err(SetSailError::Device)
    }

    fn commanded(&self) -> f64 {
        peek(&self.shared, |d| d.sail.commanded)
    }

    fn actual(&self) -> f64 {
        peek(&self.shared, |d| d.sail.actual)
    }
}
