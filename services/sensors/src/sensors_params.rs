//! Parameters of the onboard sensors (`params/sensors.toml`).

use crate::compass::CompassParams;
use crate::error::ParamsError;
use crate::servo::ServoParams;
use sailbench_params::{Check, ParamsFile};
use serde::{Deserialize, Serialize};

/// The shipped `sensors.toml`.
pub const SENSORS_TOML: &str = include_str!("../params/sensors.toml");

/// Everything in `sensors.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsParams {
    /// Heading sensor.
    pub compass: CompassParams,
    /// Left rudder servo.
    pub rudder_left: ServoParams,
    /// Right rudder servo.
    pub rudder_right: ServoParams,
    /// Sail winch servo (sail angle relative to the hull).
    pub sail: ServoParams,
}

impl ParamsFile for SensorsParams {
    /// Range checks.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        let m = &self.compass;
        c.closed("compass.noise_std_deg", m.noise_std_deg, 0.0, 45.0)?;
        c.closed("compass.bias_deg", m.bias_deg, -180.0, 180.0)?;
        c.closed("compass.bias_step_deg", m.bias_step_deg, -180.0, 180.0)?;
        c.closed("compass.bias_step_at_s", m.bias_step_at_s, 0.0, 1e7)?;
        servo(&c, "rudder_left", &self.rudder_left, 40.0)?;
        servo(&c, "rudder_right", &self.rudder_right, 40.0)?;
        servo(&c, "sail", &self.sail, 90.0)
    }
}

// The shipped `sensors.toml`, also the default.
sailbench_params::shipped_file!(SensorsParams, SENSORS_TOML, "params/sensors.toml");

/// A servo's stops must lie within `+-limit` (the mechanism) and bracket
/// its initial angle.
fn servo(c: &Check<'_>, name: &str, s: &ServoParams, limit: f64) -> Result<(), ParamsError> {
    let k = |f: &str| format!("{name}.{f}");
    c.closed(&k("min_deg"), s.min_deg, -limit, 0.0)?;
    c.closed(&k("max_deg"), s.max_deg, 0.0, limit)?;
    c.open(&k("max_rate_deg_s"), s.max_rate_deg_s, 0.0, 10_000.0)?;
    c.closed(&k("initial_deg"), s.initial_deg, s.min_deg, s.max_deg)
}
