//! BNO055 compass, through the `bno055` driver crate.
//!
//! Why a BNO055: a small sailboat heels and pitches, so a bare magnetometer
//! (HMC5883L / QMC5883L) needs tilt compensation from a separate accelerometer; the
//! BNO055 fuses magnetometer, accelerometer and gyro on chip and outputs a
//! tilt-compensated heading register, and it is a common Raspberry Pi breakout. Its
//! `bno055` crate (0.4) implements embedded-hal 1.0 (the LIS3MDL crate is still on
//! embedded-hal 0.2). Caveat for the Pi: the BNO055 stretches the I2C clock, which
//! the Pi's I2C block handles badly; run the bus at 10-50 kHz
//! (`dtparam=i2c_arm_baudrate=...`) or use the `i2c-gpio` overlay.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;

use bno055::{BNO055OperationMode, Bno055};

use super::CompassInitError;
use crate::{Compass, DeviceFault, HeadingOffset, HeadingReadError, SetCompassOffsetError};

const DEVICE: &str = "BNO055";

fn fault<E: embedded_hal::i2c::Error>(e: bno055::Error<E>) -> DeviceFault {
    match e {
        bno055::Error::I2c(e) => DeviceFault::i2c(DEVICE, &e),
        other => DeviceFault::driver(DEVICE, &other),
    }
}

/// The BNO055 of the real rig in NDOF fusion mode.
///
/// Its Euler heading register counts 1/16 degree, 0..360 clockwise seen from above
/// (chip flat, default axis map); heading = wrap180(register / 16 + offset).
pub struct Bno055Compass<I2C> {
    dev: Bno055<I2C>,
    offset: HeadingOffset,
}

impl<I2C: I2c> Bno055Compass<I2C> {
    /// Checks the chip id, soft-resets it, sets normal power, and switches to NDOF.
    /// `delay` waits the datasheet's 650 ms reset and 19 ms mode-switch times; it is
    /// the caller's (a no-op in tests).
    pub fn init(
        i2c: I2C,
        address: u8,
        offset_deg: f64,
        delay: &mut impl DelayNs,
    ) -> Result<Self, CompassInitError> {
        let err = |fault| CompassInitError { address, fault };
        // The crate calls 0x29 its default and 0x28 its alternative address.
        let mut dev = match address {
            0x29 => Bno055::new(i2c),
            0x28 => Bno055::new(i2c).with_alternative_address(),
            other => {
                return Err(err(DeviceFault::Driver {
                    device: DEVICE,
                    detail: format!("address {other:#04x} is neither 0x28 nor 0x29"),
                }))
            }
        };
        dev.init(delay).map_err(|e| err(fault(e)))?;
        dev.set_mode(BNO055OperationMode::NDOF, delay)
            .map_err(|e| err(fault(e)))?;
        let mut compass = Self {
            dev,
            offset: HeadingOffset::default(),
        };
        compass.set_offset_deg(offset_deg).map_err(|e| {
            err(DeviceFault::Driver {
                device: DEVICE,
                detail: e.to_string(),
            })
        })?;
        Ok(compass)
    }

    /// Gives the bus back.
    pub fn destroy(self) -> I2C {
        self.dev.destroy()
    }
}

impl<I2C: I2c> Compass for Bno055Compass<I2C> {
    fn heading_deg(&mut self) -> Result<f64, HeadingReadError> {
        let e = self
            .dev
            .euler_angles()
            .map_err(|e| HeadingReadError::Device(fault(e)))?;
        // mint::EulerAngles from [roll, pitch, heading]: c is the heading.
        let raw = f64::from(e.c);
        Ok(self.offset.apply(raw))
    }

    fn set_offset_deg(&mut self, offset_deg: f64) -> Result<(), SetCompassOffsetError> {
        self.offset.set(offset_deg)
    }

    fn offset_deg(&self) -> f64 {
        self.offset.deg()
    }
}
