//! The current-voltage module on the boat, fed by the electrical model:
//! consumers ([`LoadModel`]) draw constant power from the [`Battery`]
//! through the shunt; the [`Ina219`] samples bus voltage and current at its
//! sample rate (sample `k` at `round(k * 1e9 / sample_rate_hz)` ns).

use crate::battery::{Battery, Operating};
use crate::electrical_params::ElectricalParams;
use crate::ina219::Ina219;
use crate::load::{ElectricalLoad, LoadModel, PowerBreakdown};
use serde::{Deserialize, Serialize};

/// One logged sample of the module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PowerReading {
    /// Sample time, sim ns.
    pub time_ns: u64,
    /// Quantised bus voltage, V.
    pub bus_voltage_v: f64,
    /// Quantised current, A.
    pub current_a: f64,
    /// Bus voltage * current as the module computes it, W.
    pub power_w: f64,
}

/// Battery, consumers and the module together. Starts at sim time 0.
#[derive(Debug, Clone)]
pub struct PowerModule {
    load: LoadModel,
    battery: Battery,
    ina: Ina219,
    shunt_ohm: f64,
    sample_rate_hz: f64,
    next_sample: u64,
    last_ns: u64,
    breakdown: PowerBreakdown,
    operating: Operating,
    /// The demanded power `operating` was solved for (NaN before the first solve): while
    /// the demand and the battery stay as they were, the operating point is the same.
    operating_w: f64,
    load_energy_j: f64,
}

impl PowerModule {
    /// A module from validated parameters and a noise seed.
    pub fn new(p: &ElectricalParams, seed: u64) -> Self {
        let battery = Battery::new(p.battery);
        Self {
            load: LoadModel::new(p.load),
            operating: Operating {
                bus_v: battery.ocv_v(),
                current_a: 0.0,
            },
            battery,
            ina: Ina219::new(p.ina219, seed),
            shunt_ohm: p.ina219.shunt_ohm,
            sample_rate_hz: p.ina219.sample_rate_hz,
            next_sample: 0,
            last_ns: 0,
            operating_w: f64::NAN,
            breakdown: PowerBreakdown::default(),
            load_energy_j: 0.0,
        }
    }

    /// Time of sample `k`, ns.
    pub fn sample_time_ns(&self, k: u64) -> u64 {
        (k as f64 * 1e9 / self.sample_rate_hz).round() as u64
    }

    /// Advances to `now_ns` with `load` held since the previous call and
    /// returns the samples taken in `(previous, now_ns]` (sample 0 at t = 0
    /// included on the first call). A `now_ns` not after the previous call
    /// only updates the operating point.
    pub fn step(&mut self, now_ns: u64, load: &ElectricalLoad) -> Vec<PowerReading> {
        let mut out = Vec::new();
        self.step_into(now_ns, load, &mut out);
        out
    }

    /// As [`PowerModule::step`], into `out` (cleared first): a caller that keeps `out`
    /// from step to step allocates nothing.
    pub fn step_into(&mut self, now_ns: u64, load: &ElectricalLoad, out: &mut Vec<PowerReading>) {
        out.clear();
        self.breakdown = self.load.power(load);
        loop {
            let ts = self.sample_time_ns(self.next_sample);
            if ts > now_ns {
                break;
            }
            self.advance_to(ts);
            let c = self
                .ina
                .convert(self.operating.bus_v, self.operating.current_a);
            out.push(PowerReading {
                time_ns: ts,
                bus_voltage_v: c.bus_voltage_v,
                current_a: c.current_a,
                power_w: c.power_w,
            });
            self.next_sample += 1;
        }
        self.advance_to(now_ns);
    }

    /// Integrates the battery from `last_ns` to `t_ns` with the current
    /// breakdown, then solves the operating point at `t_ns`.
    fn advance_to(&mut self, t_ns: u64) {
        let demand = self.breakdown.total_w;
        // The battery has not changed since `operating` was solved (only `draw` below
        // changes it, and the point is solved again after it): with the same demand it is
        // the same point, bit for bit, without a second solve each step.
        let op = if demand.to_bits() == self.operating_w.to_bits() {
            self.operating
        } else {
            self.battery.operating(demand, self.shunt_ohm)
        };
        if t_ns > self.last_ns {
            let dt = (t_ns - self.last_ns) as f64 * 1e-9;
            self.battery.draw(op.current_a, dt);
            self.load_energy_j += op.power_w() * dt;
            self.last_ns = t_ns;
        }
        self.operating = self.battery.operating(demand, self.shunt_ohm);
        self.operating_w = demand;
    }

    /// True power delivered to the consumers now, W.
    pub fn true_power_w(&self) -> f64 {
        self.operating.power_w()
    }

    /// True bus voltage at the load now, V.
    pub fn true_bus_voltage_v(&self) -> f64 {
        self.operating.bus_v
    }

    /// True current now, A.
    pub fn true_current_a(&self) -> f64 {
        self.operating.current_a
    }

    /// The demanded power split by consumer (may exceed
    /// [`PowerModule::true_power_w`] only if the battery collapses).
    pub fn breakdown(&self) -> PowerBreakdown {
        self.breakdown
    }

    /// Energy delivered to the consumers since t = 0, J.
    pub fn load_energy_j(&self) -> f64 {
        self.load_energy_j
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// The converter (for its LSBs).
    pub fn ina219(&self) -> &Ina219 {
        &self.ina
    }
}
