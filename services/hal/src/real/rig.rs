//! A whole real rig built from a pin table.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;

use super::{
    Bno055Compass, Ina219Power, Pca9685Motors, Pca9685Rudders, Pca9685Sail, PwmBoard,
    RealRigInitError,
};
use crate::rig::{CompassKind, PinTable};

/// One I2C handle per chip (on the Pi: three `I2cdev`s on the same bus file).
pub struct RigBuses<I2C> {
    /// For the PCA9685.
    pub pwm: I2C,
    /// For the INA219.
    pub power: I2C,
    /// For the compass.
    pub compass: I2C,
}

/// All five devices of a real rig.
pub struct RealRig<I2C> {
    /// Rudder servos.
    pub rudders: Pca9685Rudders<I2C>,
    /// Sail servo.
    pub sail: Pca9685Sail<I2C>,
    /// Bow motors (disarmed).
    pub motors: Pca9685Motors<I2C>,
    /// Power monitor.
    pub power: Ina219Power<I2C>,
    /// Compass.
    pub compass: Bno055Compass<I2C>,
}

impl<I2C: I2c> RealRig<I2C> {
    /// Brings up the chips in the order PCA9685 (all five outputs off), INA219, compass.
    pub fn init(
        buses: RigBuses<I2C>,
        table: &PinTable,
        delay: &mut impl DelayNs,
    ) -> Result<Self, RealRigInitError> {
        let p = &table.pca9685;
        let channels = [
            p.left_rudder.channel,
            p.right_rudder.channel,
            p.sail.channel,
            p.left_esc.channel,
            p.right_esc.channel,
        ];
        let board = PwmBoard::init(buses.pwm, p.address, p.timing(), &channels)?;
        let rudders = Pca9685Rudders::new(
            board.clone(),
            (p.left_rudder.channel, p.left_rudder.pulse_map()),
            (p.right_rudder.channel, p.right_rudder.pulse_map()),
        );
        let sail = Pca9685Sail::new(board.clone(), p.sail.channel, p.sail.pulse_map());
        let motors = Pca9685Motors::new(
            board,
            (p.left_esc.channel, p.left_esc.pulse_map()),
            (p.right_esc.channel, p.right_esc.pulse_map()),
        );
        let calib = table
            .ina219
            .calibration()
            .ok_or(RealRigInitError::Calibration)?;
        let power = Ina219Power::init(buses.power, table.ina219.address, calib)?;
        let compass = match table.compass.kind {
            CompassKind::Bno055 => Bno055Compass::init(
                buses.compass,
                table.compass.address,
                table.compass.offset_deg,
                delay,
            )?,
        };
        Ok(Self {
            rudders,
            sail,
            motors,
            power,
            compass,
        })
    }
}
