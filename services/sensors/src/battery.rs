//! The 2S battery: open-circuit voltage falling linearly from `full_v` to
//! `empty_v` with the charge drawn, and sag under load through a series
//! resistance. The loads draw constant power, so the bus voltage solves
//! `V = OCV - R * P / V`.

use serde::{Deserialize, Serialize};

/// Battery coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// Open-circuit voltage when full, V.
    pub full_v: f64,
    /// Open-circuit voltage when the usable capacity is drawn, V.
    pub empty_v: f64,
    /// Charge that takes the open-circuit voltage from full to empty, mAh.
    pub usable_capacity_mah: f64,
    /// Internal plus wiring resistance (the shunt excluded), ohm.
    pub internal_resistance_ohm: f64,
    /// Charge already drawn at the start, mAh.
    pub initial_drawn_mah: f64,
}

/// Bus voltage and current for a constant-power load.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Operating {
    /// Voltage at the load, V.
    pub bus_v: f64,
    /// Current, A.
    pub current_a: f64,
}

impl Operating {
    /// Power delivered to the load, W.
    pub fn power_w(&self) -> f64 {
        self.bus_v * self.current_a
    }
}

/// Battery state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    p: BatteryParams,
    drawn_c: f64,
    energy_j: f64,
}

impl Battery {
    /// A battery with `initial_drawn_mah` already drawn.
    pub fn new(p: BatteryParams) -> Self {
        Self {
            drawn_c: p.initial_drawn_mah * 3.6,
            energy_j: 0.0,
            p,
        }
    }

    /// Charge drawn so far (including the initial charge), mAh.
    pub fn drawn_mah(&self) -> f64 {
        self.drawn_c / 3.6
    }

    /// Chemical energy taken since construction (load plus resistive loss), J.
    pub fn energy_drawn_j(&self) -> f64 {
        self.energy_j
    }

    /// Whether the usable capacity is used up (the voltage then stays at `empty_v`).
    pub fn is_empty(&self) -> bool {
        self.drawn_mah() >= self.p.usable_capacity_mah
    }

    /// Open-circuit voltage, V.
    pub fn ocv_v(&self) -> f64 {
        let frac = (self.drawn_mah() / self.p.usable_capacity_mah).clamp(0.0, 1.0);
        self.p.full_v - (self.p.full_v - self.p.empty_v) * frac
    }

    /// Operating point for a load of `power_w` behind an extra series
    /// resistance `extra_ohm` (the shunt). Beyond the battery's maximum power
    /// the voltage collapses to half the open-circuit voltage.
    pub fn operating(&self, power_w: f64, extra_ohm: f64) -> Operating {
        let ocv = self.ocv_v();
        let r = self.p.internal_resistance_ohm + extra_ohm;
        let power_w = power_w.max(0.0);
        if r == 0.0 {
            return Operating {
                bus_v: ocv,
                current_a: power_w / ocv,
            };
        }
        let disc = ocv * ocv - 4.0 * r * power_w;
        let bus_v = if disc >= 0.0 {
            0.5 * (ocv + disc.sqrt())
        } else {
            0.5 * ocv
        };
        Operating {
            bus_v,
            current_a: (ocv - bus_v) / r,
        }
    }

    /// Draws `current_a` for `dt_s` seconds.
    pub fn draw(&mut self, current_a: f64, dt_s: f64) {
        if dt_s > 0.0 && current_a > 0.0 {
            self.energy_j += self.ocv_v() * current_a * dt_s;
            self.drawn_c += current_a * dt_s;
        }
    }
}
