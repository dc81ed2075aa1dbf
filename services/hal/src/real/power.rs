//! INA219 current-voltage module, through the `ina219` driver crate.

use embedded_hal::i2c::I2c;
use ina219::address::Address;
use ina219::calibration::{Calibration, IntCalibration};
use ina219::errors::{BusVoltageReadError, InitializationErrorReason};
use ina219::SyncIna219;

use super::Ina219InitError;
use crate::{DeviceFault, PowerMonitor, PowerReadError, PowerReading};

const DEVICE: &str = "INA219";

/// The INA219 of the real rig: default configuration (32 V bus range, 320 mV shunt
/// range, 12-bit continuous conversion), calibrated so the chip computes current and
/// power itself.
pub struct Ina219Power<I2C> {
    dev: SyncIna219<I2C, IntCalibration>,
    calib: IntCalibration,
}

impl<I2C: I2c> Ina219Power<I2C> {
    /// Resets the chip, waits (by polling, not sleeping) for the reset to finish, and
    /// writes the calibration register.
    pub fn init(i2c: I2C, address: u8, calib: IntCalibration) -> Result<Self, Ina219InitError> {
        let err = |fault| Ina219InitError { address, fault };
        let addr = Address::from_byte(address).map_err(|e| err(DeviceFault::driver(DEVICE, &e)))?;
        let dev = SyncIna219::new_calibrated(i2c, addr, calib).map_err(|e| {
            err(match e.reason {
                InitializationErrorReason::I2cError(ref i2c) => DeviceFault::i2c(DEVICE, i2c),
                ref other => DeviceFault::driver(DEVICE, other),
            })
        })?;
        Ok(Self { dev, calib })
    }

    /// Gives the bus back.
    pub fn destroy(self) -> I2C {
        self.dev.destroy()
    }
}

impl<I2C: I2c> PowerMonitor for Ina219Power<I2C> {
    /// Reads the bus voltage, current and power registers (in that order; reading
    /// power clears the conversion-ready flag).
    fn read_power(&mut self) -> Result<PowerReading, PowerReadError> {
        let dev_err = |e: &I2C::Error| PowerReadError::Device(DeviceFault::i2c(DEVICE, e));
        let bus = self.dev.bus_voltage().map_err(|e| match e {
            BusVoltageReadError::I2cError(ref i2c) => dev_err(i2c),
            ref other => PowerReadError::Device(DeviceFault::driver(DEVICE, other)),
        })?;
        if bus.has_math_overflowed() {
            return Err(PowerReadError::MathOverflow);
        }
        let current = self.dev.current_raw().map_err(|e| dev_err(&e))?;
        let power = self.dev.power_raw().map_err(|e| dev_err(&e))?;
        Ok(PowerReading {
            bus_voltage_v: f64::from(bus.voltage_mv()) / 1e3,
            current_a: self.calib.current_from_register(current).0 as f64 / 1e6,
            power_w: self.calib.power_from_register(power).0 as f64 / 1e6,
        })
    }
}
