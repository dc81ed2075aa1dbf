//! Parameters of the onboard sensors (`params/sensors.toml`).

use crate::compass::CompassParams;
use crate::error::ParamsError;
use crate::servo::ServoParams;
use sailbench_params::{parse, read, Check};
use serde::{Deserialize, Serialize};
use std::path::Path;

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

impl Default for SensorsParams {
    /// Same as [`SensorsParams::paper_defaults`].
    fn default() -> Self {
        Self::paper_defaults()
    }
}

impl SensorsParams {
    /// The shipped `sensors.toml`.
    ///
    /// # Panics
    /// Only if the embedded file is invalid, which the test
    /// `every_shipped_params_file_parses` rules out.
    pub fn paper_defaults() -> Self {
        match Self::from_toml_str(SENSORS_TOML, "params/sensors.toml") {
            Ok(p) => p,
            Err(e) => panic!("shipped sensors.toml is invalid: {e}"),
        }
    }

    /// Parses and validates a `sensors.toml` text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ParamsError> {
        let p: Self = parse(text, file)?;
        p.validate(file)?;
        Ok(p)
    }

    /// Reads, parses and validates a `sensors.toml` file.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        Self::from_toml_str(&read(path)?, &path.display().to_string())
    }

    /// Range checks.
    pub fn validate(&self, file: &str) -> Result<(), ParamsError> {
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

/// A servo's stops must lie within `+-limit` (the mechanism) and bracket
/// its initial angle.
fn servo(c: &Check<'_>, name: &str, s: &ServoParams, limit: f64) -> Result<(), ParamsError> {
    let k = |f: &str| format!("{name}.{f}");
    c.closed(&k("min_deg"), s.min_deg, -limit, 0.0)?;
    c.closed(&k("max_deg"), s.max_deg, 0.0, limit)?;
    c.open(&k("max_rate_deg_s"), s.max_rate_deg_s, 0.0, 10_000.0)?;
    c.closed(&k("initial_deg"), s.initial_deg, s.min_deg, s.max_deg)
}
