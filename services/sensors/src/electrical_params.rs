//! Parameters of the electrical model and the current-voltage module
//! (`params/electrical.toml`).

use crate::battery::BatteryParams;
use crate::error::ParamsError;
use crate::ina219::Ina219Params;
use crate::load::LoadParams;
use sailbench_params::{Check, ParamsFile};
use serde::{Deserialize, Serialize};

/// The shipped `electrical.toml`.
pub const ELECTRICAL_TOML: &str = include_str!("../params/electrical.toml");

/// Everything in `electrical.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElectricalParams {
    /// Consumers.
    pub load: LoadParams,
    /// Battery.
    pub battery: BatteryParams,
    /// Current-voltage module.
    pub ina219: Ina219Params,
}

impl ParamsFile for ElectricalParams {
    /// Range checks.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        let l = &self.load;
        c.closed("load.electronics_w", l.electronics_w, 0.0, 100.0)?;
        c.closed("load.rudder_idle_w", l.rudder_idle_w, 0.0, 10.0)?;
        c.closed("load.rudder_w_per_deg_s", l.rudder_w_per_deg_s, 0.0, 1.0)?;
        c.closed("load.sail_idle_w", l.sail_idle_w, 0.0, 10.0)?;
        c.closed("load.sail_w_per_deg_s", l.sail_w_per_deg_s, 0.0, 1.0)?;
        c.closed("load.motor_full_duty_w", l.motor_full_duty_w, 0.0, 500.0)?;
        c.open("load.motor_exponent", l.motor_exponent, 0.0, 5.0)?;
        let b = &self.battery;
        c.open("battery.full_v", b.full_v, 0.0, 60.0)?;
        c.half_open("battery.empty_v", b.empty_v, 0.0, b.full_v)?;
        c.open(
            "battery.usable_capacity_mah",
            b.usable_capacity_mah,
            0.0,
            1e6,
        )?;
        c.closed(
            "battery.internal_resistance_ohm",
            b.internal_resistance_ohm,
            0.0,
            10.0,
        )?;
        c.closed(
            "battery.initial_drawn_mah",
            b.initial_drawn_mah,
            0.0,
            b.usable_capacity_mah,
        )?;
        let i = &self.ina219;
        c.open("ina219.shunt_ohm", i.shunt_ohm, 0.0, 10.0)?;
        c.open("ina219.shunt_lsb_uv", i.shunt_lsb_uv, 0.0, 1000.0)?;
        c.open(
            "ina219.shunt_range_mv",
            i.shunt_range_mv,
            i.shunt_lsb_uv * 1e-3,
            1000.0,
        )?;
        c.open("ina219.bus_lsb_mv", i.bus_lsb_mv, 0.0, 1000.0)?;
        c.closed("ina219.bus_range_v", i.bus_range_v, b.full_v, 100.0)?;
        c.open("ina219.sample_rate_hz", i.sample_rate_hz, 0.0, 10_000.0)?;
        c.closed(
            "ina219.shunt_noise_std_uv",
            i.shunt_noise_std_uv,
            0.0,
            10_000.0,
        )?;
        c.closed("ina219.bus_noise_std_mv", i.bus_noise_std_mv, 0.0, 1000.0)
    }
}

// The shipped `electrical.toml` (2S battery kept within 7.8-8.4 V), also the default.
sailbench_params::shipped_file!(ElectricalParams, ELECTRICAL_TOML, "params/electrical.toml");
