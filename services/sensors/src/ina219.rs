//! The INA219-like current-voltage module: bus voltage and shunt voltage
//! ADCs quantised to their LSBs (4 mV and 10 uV on the real chip) and
//! clipped to their ranges; current = shunt voltage / shunt resistance, and
//! power = bus voltage * current computed from the quantised values, as the
//! module does. Optional Gaussian ADC noise (seeded) before quantisation.

use crate::rng::Noise;
use serde::{Deserialize, Serialize};

/// Module configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ina219Params {
    /// Shunt resistance, ohm.
    pub shunt_ohm: f64,
    /// Shunt-voltage LSB, microvolts.
    pub shunt_lsb_uv: f64,
    /// Shunt-voltage full scale (PGA range), +- millivolts.
    pub shunt_range_mv: f64,
    /// Bus-voltage LSB, millivolts.
    pub bus_lsb_mv: f64,
    /// Bus-voltage full scale, volts.
    pub bus_range_v: f64,
    /// Sample (logging) rate, Hz.
    pub sample_rate_hz: f64,
    /// Std of the shunt-voltage noise before quantisation, microvolts.
    pub shunt_noise_std_uv: f64,
    /// Std of the bus-voltage noise before quantisation, millivolts.
    pub bus_noise_std_mv: f64,
}

/// One conversion, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Conversion {
    /// Quantised bus voltage, V.
    pub bus_voltage_v: f64,
    /// Current from the quantised shunt voltage, A.
    pub current_a: f64,
    /// Bus voltage * current of the quantised values, W.
    pub power_w: f64,
}

/// The converter.
#[derive(Debug, Clone)]
pub struct Ina219 {
    p: Ina219Params,
    noise: Noise,
}

impl Ina219 {
    /// A converter with its own noise stream.
    pub fn new(p: Ina219Params, seed: u64) -> Self {
        Self {
            p,
            noise: Noise::new(seed),
        }
    }

    /// The configuration.
    pub fn params(&self) -> &Ina219Params {
        &self.p
    }

    /// Bus-voltage LSB, V.
    pub fn bus_lsb_v(&self) -> f64 {
        self.p.bus_lsb_mv * 1e-3
    }

    /// Current LSB (shunt LSB / shunt resistance), A.
    pub fn current_lsb_a(&self) -> f64 {
        self.p.shunt_lsb_uv * 1e-6 / self.p.shunt_ohm
    }

    /// Converts the true bus voltage (V) and current (A).
    pub fn convert(&mut self, bus_v: f64, current_a: f64) -> Conversion {
        let bus_lsb = self.bus_lsb_v();
        let bus = bus_v + self.noise.normal(self.p.bus_noise_std_mv * 1e-3);
        let bus_max = (self.p.bus_range_v / bus_lsb).floor();
        let bus_reg = (bus / bus_lsb).round().clamp(0.0, bus_max);
        let sh_lsb = self.p.shunt_lsb_uv * 1e-6;
        let shunt =
            current_a * self.p.shunt_ohm + self.noise.normal(self.p.shunt_noise_std_uv * 1e-6);
        let sh_max = (self.p.shunt_range_mv * 1e-3 / sh_lsb).floor();
        let sh_reg = (shunt / sh_lsb).round().clamp(-sh_max, sh_max);
        let bus_voltage_v = bus_reg * bus_lsb;
        let current_a = sh_reg * sh_lsb / self.p.shunt_ohm;
        Conversion {
            bus_voltage_v,
            current_a,
            power_w: bus_voltage_v * current_a,
        }
    }
}
