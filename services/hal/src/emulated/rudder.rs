//! Emulated rudder servos.

use super::{command_servo, peek, SharedDevices};
use crate::{RudderAngles, RudderServos, SetRudderError};

/// Rudder servos that write [`super::EmulatedDevices::rudders`]; the position slews there.
#[derive(Debug, Clone)]
pub struct EmulatedRudders {
    shared: SharedDevices,
}

impl EmulatedRudders {
    /// Rudders on `shared`.
    pub fn new(shared: SharedDevices) -> Self {
        Self { shared }
    }
}

impl RudderServos for EmulatedRudders {
    fn set_angles(&mut self, angles: RudderAngles) -> Result<RudderAngles, SetRudderError> {
        let cmd = angles.clipped_command()?;
        command_servo(&self.shared, |d| &mut d.rudders, cmd).map_err(SetRudderError::Device)
    }

    fn commanded(&self) -> RudderAngles {
        peek(&self.shared, |d| d.rudders.commanded)
    }

    fn actual(&self) -> RudderAngles {
        peek(&self.shared, |d| d.rudders.actual)
    }
}
