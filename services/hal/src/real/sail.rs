//! Sail servo on one PCA9685 channel.

use embedded_hal::i2c::I2c;

use super::PwmBoard;
use crate::pulse::ServoPulseMap;
use crate::{clipped_sail_command, SailServo, SetSailError};

/// The sail servo of the real rig.
pub struct Pca9685Sail<I2C> {
    board: PwmBoard<I2C>,
    channel: u8,
    map: ServoPulseMap,
    commanded: f64,
    actual: f64,
}

impl<I2C: I2c> Pca9685Sail<I2C> {
    /// The sail servo on `channel` with `map`; nothing is sent until the first command.
    pub fn new(board: PwmBoard<I2C>, channel: u8, map: ServoPulseMap) -> Self {
        Self {
            board,
            channel,
            map,
            commanded: 0.0,
            actual: 0.0,
        }
    }
}

impl<I2C: I2c> SailServo for Pca9685Sail<I2C> {
    fn set_angle(&mut self, deg: f64) -> Result<f64, SetSailError> {
        let cmd = clipped_sail_command(deg)?;
        self.commanded = cmd;
        let ticks = self
            .board
            .set_pulse_us(self.channel, self.map.pulse_us(cmd))
            .map_err(SetSailError::Device)?;
        self.actual = self.map.angle_deg(self.board.timing().pulse_us(ticks));
        Ok(cmd)
    }

    fn commanded(&self) -> f64 {
        self.commanded
    }

    fn actual(&self) -> f64 {
        self.actual
    }
}
