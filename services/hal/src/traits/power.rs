//! The current-voltage module.

use crate::error::PowerReadError;

/// One power sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PowerReading {
    /// Bus (battery) voltage, volts.
    pub bus_voltage_v: f64,
    /// Current drawn from the battery, amperes (negative while charging).
    pub current_a: f64,
    /// Power, watts; equals voltage times current up to the sensor's quantisation.
    pub power_w: f64,
}

/// A bus voltage / current / power sensor.
pub trait PowerMonitor {
    /// Reads one sample; every field is finite.
    fn read_power(&mut self) -> Result<PowerReading, PowerReadError>;
}
