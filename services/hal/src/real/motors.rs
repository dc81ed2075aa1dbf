//! The two bow-motor ESCs on PCA9685 channels.

use embedded_hal::i2c::I2c;

use super::PwmBoard;
use crate::pulse::EscPulseMap;
use crate::{ArmError, DeviceFault, DisarmError, MotorDuty, Motors, SafeStateError, SetDutyError};

/// The bow motors of the real rig.
///
/// Disarmed, the ESC channels carry no pulses at all (ESCs read a lost signal as stop);
/// armed, they carry `stop_us` .. `full_us` pulses.
pub struct Pca9685Motors<I2C> {
    board: PwmBoard<I2C>,
    left: (u8, EscPulseMap),
    right: (u8, EscPulseMap),
    armed: bool,
    duty: MotorDuty,
}

impl<I2C: I2c> Pca9685Motors<I2C> {
    /// ESCs on `left` / `right` (channel, pulse map), disarmed.
    pub fn new(board: PwmBoard<I2C>, left: (u8, EscPulseMap), right: (u8, EscPulseMap)) -> Self {
        Self {
            board,
            left,
            right,
            armed: false,
            duty: MotorDuty::ZERO,
        }
    }

    /// Writes `duty` as pulses.
    fn output(&self, duty: MotorDuty) -> Result<(), DeviceFault> {
        for ((ch, map), d) in [(self.left, duty.left), (self.right, duty.right)] {
            self.board.set_pulse_us(ch, map.pulse_us(d))?;
        }
        Ok(())
    }

    fn outputs_off(&self) -> Result<(), DeviceFault> {
        self.board.set_off(self.left.0)?;
        self.board.set_off(self.right.0)
    }
}

impl<I2C: I2c> Motors for Pca9685Motors<I2C> {
    fn arm(&mut self) -> Result<(), ArmError> {
        self.output(MotorDuty::ZERO).map_err(ArmError)?;
        self.duty = MotorDuty::ZERO;
        self.armed = true;
        Ok(())
    }

    fn disarm(&mut self) -> Result<(), DisarmError> {
        self.armed = false;
        self.duty = MotorDuty::ZERO;
        self.outputs_off().map_err(DisarmError)
    }

    fn is_armed(&self) -> bool {
        self.armed
    }

    fn set_duty(&mut self, duty: MotorDuty) -> Result<MotorDuty, SetDutyError> {
        let clipped = duty.clipped_command()?;
        if !self.armed {
            return Ok(MotorDuty::ZERO);
        }
        self.output(clipped).map_err(SetDutyError::Device)?;
        self.duty = clipped;
        Ok(clipped)
    }

    fn duty(&self) -> MotorDuty {
        self.duty
    }

    fn safe_state(&mut self) -> Result<(), SafeStateError> {
        self.duty = MotorDuty::ZERO;
        if self.armed {
            self.output(MotorDuty::ZERO).map_err(SafeStateError)
        } else {
            self.outputs_off().map_err(SafeStateError)
        }
    }
}
