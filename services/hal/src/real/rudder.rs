//! Rudder servos on two PCA9685 channels.

use embedded_hal::i2c::I2c;

use super::PwmBoard;
use crate::pulse::ServoPulseMap;
use crate::{RudderAngles, RudderServos, SetRudderError};

/// The two rudder servos of the real rig.
pub struct Pca9685Rudders<I2C> {
    board: PwmBoard<I2C>,
    left: (u8, ServoPulseMap),
    right: (u8, ServoPulseMap),
    commanded: RudderAngles,
    actual: RudderAngles,
}

impl<I2C: I2c> Pca9685Rudders<I2C> {
    /// Rudders on `left` / `right` (channel, pulse map). Nothing is sent until the
    /// first command (the board's init left the channels off).
    pub fn new(
        board: PwmBoard<I2C>,
        left: (u8, ServoPulseMap),
        right: (u8, ServoPulseMap),
    ) -> Self {
        Self {
            board,
            left,
            right,
            commanded: RudderAngles::default(),
            actual: RudderAngles::default(),
        }
    }

    fn drive(&self, (ch, map): (u8, ServoPulseMap), deg: f64) -> Result<f64, SetRudderError> {
        let ticks = self
            .board
            .set_pulse_us(ch, map.pulse_us(deg))
            .map_err(SetRudderError::Device)?;
        Ok(map.angle_deg(self.board.timing().pulse_us(ticks)))
    }
}

impl<I2C: I2c> RudderServos for Pca9685Rudders<I2C> {
    fn set_angles(&mut self, angles: RudderAngles) -> Result<RudderAngles, SetRudderError> {
        let cmd = angles.clipped_command()?;
        self.commanded = cmd;
        self.actual.left_deg = self.drive(self.left, cmd.left_deg)?;
        self.actual.right_deg = self.drive(self.right, cmd.right_deg)?;
        Ok(cmd)
    }

    fn commanded(&self) -> RudderAngles {
        self.commanded
    }

    fn actual(&self) -> RudderAngles {
        self.actual
    }
}
