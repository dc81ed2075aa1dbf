//! Emulated bow motors.

use super::{lock, peek, SharedDevices};
use crate::{ArmError, DisarmError, MotorDuty, Motors, SafeStateError, SetDutyError};

/// Motors that write [`super::EmulatedDevices::motors`]. Duty applies at once (an ESC
/// follows its pulse within a frame; the motor's spin-up belongs to the physics).
#[derive(Debug, Clone)]
pub struct EmulatedMotors {
    shared: SharedDevices,
}

impl EmulatedMotors {
    /// Motors on `shared`.
    pub fn new(shared: SharedDevices) -> Self {
        Self { shared }
    }
}

impl Motors for EmulatedMotors {
    fn arm(&mut self) -> Result<(), ArmError> {
        let mut d = lock(&self.shared).map_err(ArmError)?;
        d.motors.armed = true;
        d.motors.duty = MotorDuty::ZERO;
        Ok(())
    }

    fn disarm(&mut self) -> Result<(), DisarmError> {
        let mut d = lock(&self.shared).map_err(DisarmError)?;
        d.motors.armed = false;
        d.motors.duty = MotorDuty::ZERO;
        Ok(())
    }

    fn is_armed(&self) -> bool {
        peek(&self.shared, |d| d.motors.armed)
    }

    fn set_duty(&mut self, duty: MotorDuty) -> Result<MotorDuty, SetDutyError> {
        let clipped = duty.clipped_command()?;
        let mut d = lock(&self.shared).map_err(SetDutyError::Device)?;
        if !d.motors.armed {
            return Ok(MotorDuty::ZERO);
        }
        d.motors.duty = clipped;
        Ok(clipped)
    }

    fn duty(&self) -> MotorDuty {
        peek(&self.shared, |d| d.motors.duty)
    }

    fn safe_state(&mut self) -> Result<(), SafeStateError> {
        // Safety first: even a poisoned lock gets its duty zeroed.
        let mut d = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        d.motors.duty = MotorDuty::ZERO;
        Ok(())
    }
}
