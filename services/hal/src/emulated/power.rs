//! Emulated power monitor.

use super::{online, SharedDevices};
use crate::{PowerMonitor, PowerReadError, PowerReading};

/// A power monitor reading [`super::EmulatedDevices::power`]; power = voltage x current.
#[derive(Debug, Clone)]
pub struct EmulatedPower {
    shared: SharedDevices,
}

impl EmulatedPower {
    /// Power monitor on `shared`.
    pub fn new(shared: SharedDevices) -> Self {
        Self { shared }
    }
}

impl PowerMonitor for EmulatedPower {
    fn read_power(&mut self) -> Result<PowerReading, PowerReadError> {
        let d = online(&self.shared, "emulated power monitor", |d| d.power_offline)
            .map_err(PowerReadError::Device)?;
        let t = d.power;
        let reading = PowerReading {
            bus_voltage_v: t.bus_voltage_v,
            current_a: t.current_a,
            power_w: t.bus_voltage_v * t.current_a,
        };
        for (quantity, value) in [
            ("bus_voltage_v", reading.bus_voltage_v),
            ("current_a", reading.current_a),
            ("power_w", reading.power_w),
        ] {
            if !value.is_finite() {
                return Err(PowerReadError::NotFinite { quantity, value });
            }
        }
        Ok(reading)
    }
}
