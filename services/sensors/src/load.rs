//! Electrical power drawn by the boat's consumers: the electronics (Raspberry
//! Pi, compass, radio, current-voltage module), the three servos (idle plus a
//! part proportional to slew speed) and the two bow motors (`P = k * duty^n`).
//! All powers are at the battery bus (regulator and ESC losses included).

use serde::{Deserialize, Serialize};

/// Coefficients of the load model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadParams {
    /// Constant power of the electronics, W.
    pub electronics_w: f64,
    /// Idle power of each rudder servo, W.
    pub rudder_idle_w: f64,
    /// Extra power of each rudder servo per deg/s of slew, W/(deg/s).
    pub rudder_w_per_deg_s: f64,
    /// Idle power of the sail servo, W.
    pub sail_idle_w: f64,
    /// Extra power of the sail servo per deg/s of slew, W/(deg/s).
    pub sail_w_per_deg_s: f64,
    /// Power of one motor at full duty, W (`k` of `P = k * duty^n`).
    pub motor_full_duty_w: f64,
    /// Exponent `n` of `P = k * duty^n`.
    pub motor_exponent: f64,
}

/// What the consumers are doing right now.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ElectricalLoad {
    /// Left rudder slew rate, deg/s (sign ignored).
    pub rudder_left_rate_deg_s: f64,
    /// Right rudder slew rate, deg/s (sign ignored).
    pub rudder_right_rate_deg_s: f64,
    /// Sail servo slew rate, deg/s (sign ignored).
    pub sail_rate_deg_s: f64,
    /// Left motor duty, 0..1 (clipped).
    pub motor_left_duty: f64,
    /// Right motor duty, 0..1 (clipped).
    pub motor_right_duty: f64,
}

/// Power split by consumer, W.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PowerBreakdown {
    /// Electronics, W.
    pub electronics_w: f64,
    /// All three servos, W.
    pub servos_w: f64,
    /// Both motors, W.
    pub motors_w: f64,
    /// Sum, W.
    pub total_w: f64,
}

/// The load model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadModel {
    p: LoadParams,
}

impl LoadModel {
    /// A model from validated coefficients.
    pub fn new(p: LoadParams) -> Self {
        Self { p }
    }

    /// Power drawn for `load`. Non-finite inputs count as zero activity.
    pub fn power(&self, load: &ElectricalLoad) -> PowerBreakdown {
        let rate = |r: f64| if r.is_finite() { r.abs() } else { 0.0 };
        let duty = |d: f64| {
            if d.is_finite() {
                d.clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let p = &self.p;
        let servos_w = 2.0 * p.rudder_idle_w
            + p.rudder_w_per_deg_s
                * (rate(load.rudder_left_rate_deg_s) + rate(load.rudder_right_rate_deg_s))
            + p.sail_idle_w
            + p.sail_w_per_deg_s * rate(load.sail_rate_deg_s);
        let motor = |d: f64| p.motor_full_duty_w * duty(d).powf(p.motor_exponent);
        let motors_w = motor(load.motor_left_duty) + motor(load.motor_right_duty);
        PowerBreakdown {
            electronics_w: p.electronics_w,
            servos_w,
            motors_w,
            total_w: p.electronics_w + servos_w + motors_w,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_power_follows_duty_to_the_exponent() {
        let m = LoadModel::new(LoadParams {
            electronics_w: 3.0,
            rudder_idle_w: 0.1,
            rudder_w_per_deg_s: 0.01,
            sail_idle_w: 0.2,
            sail_w_per_deg_s: 0.02,
            motor_full_duty_w: 8.0,
            motor_exponent: 1.5,
        });
        let b = m.power(&ElectricalLoad {
            rudder_left_rate_deg_s: -100.0,
            sail_rate_deg_s: 50.0,
            motor_right_duty: 0.25,
            motor_left_duty: 2.0, // clipped to 1
            ..ElectricalLoad::default()
        });
        assert!((b.motors_w - (8.0 * 0.125 + 8.0)).abs() < 1e-12);
        assert!((b.servos_w - (0.2 + 1.0 + 0.2 + 1.0)).abs() < 1e-12);
        assert!((b.total_w - (3.0 + b.servos_w + b.motors_w)).abs() < 1e-12);
    }
}
