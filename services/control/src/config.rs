//! Typed parameters of the PID, the tack-assist motor rule and the course controller, loaded
//! from TOML (`#[serde(deny_unknown_fields)]`, every key required) and then validated.
//!
//! The shipped `params/controller.toml` holds the defaults below, one comment per key.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{read_then, ConfigError};
use crate::validate::{parse_error, validate_course, validate_motor, validate_pid, Check};

/// Pool extent (top-level `CONVENTIONS.md`, section "Pool and course"), metres: x in [0, 8].
pub const POOL_X_M: f64 = 8.0;
/// Pool extent (top-level `CONVENTIONS.md`, section "Pool and course"), metres: y in [0, 12].
pub const POOL_Y_M: f64 = 12.0;
/// Mechanical rudder limit, degrees.
pub const RUDDER_LIMIT_DEG: f64 = 40.0;

/// Rudder PID parameters (paper eq. 1-2). See [`crate::pid::RudderPid`] for how they are used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidConfig {
    /// Proportional gain on the heading error (deg -> u). Paper: 0.2.
    pub kp: f64,
    /// Integral gain (deg*s -> u). Paper: 0.1.
    pub ki: f64,
    /// Derivative gain (deg/s -> u). Paper: 0.01.
    pub kd: f64,
    /// The paper's "pid proportion": rudder = base - pid_proportion * amplification * u.
    pub pid_proportion: f64,
    /// Linear amplification of u before clipping, so that large errors drive the rudder to
    /// `max_rudder_deg` (with the defaults, |error| >= 50 deg saturates on P alone).
    pub amplification: f64,
    /// Clip limit of the rudder command, degrees, at most the mechanical 40.
    pub max_rudder_deg: f64,
    /// Base used during right tacking (heading +theta), degrees.
    pub left_base_deg: f64,
    /// Base used outside the close-hauled legs, degrees.
    pub middle_base_deg: f64,
    /// Base used during left tacking (heading -theta), degrees.
    pub right_base_deg: f64,
    /// A setpoint jump larger than this (degrees) clears the integral.
    pub setpoint_reset_deg: f64,
    /// The integral accumulates only while the error is not closing faster than this (deg/s).
    pub integral_rate_deg_s: f64,
    /// Time constant of the first-order low-pass on the derivative, seconds (0 = unfiltered).
    pub derivative_filter_s: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            kp: 0.2,
            ki: 0.1,
            kd: 0.01,
            pid_proportion: 1.0,
            amplification: 4.0,
            max_rudder_deg: RUDDER_LIMIT_DEG,
            left_base_deg: -5.0,
            middle_base_deg: 0.0,
            right_base_deg: 5.0,
            setpoint_reset_deg: 20.0,
            integral_rate_deg_s: 2.0,
            derivative_filter_s: 0.1,
        }
    }
}

/// Tack-assist motor rule parameters. See [`crate::motor::TackAssist`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConfig {
    /// Duty of the assisting motor while it runs, (0, 1].
    pub assist_duty: f64,
    /// The motor runs while |heading error| > this bound (degrees). Paper: 30.
    pub bound_deg: f64,
    /// A heading older than this (seconds) counts as missing.
    pub stale_after_s: f64,
}

impl Default for MotorConfig {
    fn default() -> Self {
        Self {
            assist_duty: 0.6,
            bound_deg: 30.0,
            stale_after_s: 0.5,
        }
    }
}

/// Course geometry and sequencing parameters (paper section III). See
/// [`crate::course::CourseController`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CourseConfig {
    /// Left bar: the line x = this, metres.
    pub left_bar_x_m: f64,
    /// Middle bar: the line x = this, metres; the left end of the tacking region.
    pub middle_bar_x_m: f64,
    /// Right bar: the line x = this, metres; the right end of the tacking region.
    pub right_bar_x_m: f64,
    /// Upper bar: the line y = this, metres.
    pub upper_bar_y_m: f64,
    /// Lower bar: the line y = this, metres.
    pub lower_bar_y_m: f64,
    /// Start point x, metres.
    pub start_x_m: f64,
    /// Start point y, metres.
    pub start_y_m: f64,
    /// The start point counts as reached within this distance, metres.
    pub start_radius_m: f64,
    /// Close-hauled heading off the wind, degrees (paper: 35..55, best 40).
    pub theta_deg: f64,
    /// Compass direction the wind blows FROM, degrees (conventions: 0 = from +y).
    pub wind_from_deg: f64,
    /// Hysteresis on bar crossings, metres: after a bar has triggered, the boat must come back
    /// this far inside it before that bar can trigger again.
    pub bar_hysteresis_m: f64,
    /// A tack ends once |setpoint - heading| is below this, degrees. Paper: 30.
    pub tack_end_error_deg: f64,
}

impl Default for CourseConfig {
    fn default() -> Self {
        Self {
            left_bar_x_m: 1.3,
            middle_bar_x_m: 4.5,
            right_bar_x_m: 6.8,
            upper_bar_y_m: 10.5,
            lower_bar_y_m: 1.0,
            start_x_m: 2.5,
            start_y_m: 1.5,
            start_radius_m: 0.5,
            theta_deg: 40.0,
            wind_from_deg: 0.0,
            bar_hysteresis_m: 0.2,
            tack_end_error_deg: 30.0,
        }
    }
}

/// The whole controller parameter file: `[pid]`, `[motor]`, `[course]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Rudder PID.
    pub pid: PidConfig,
    /// Tack-assist motor rule.
    pub motor: MotorConfig,
    /// Course controller.
    pub course: CourseConfig,
}

/// The shipped `params/controller.toml`.
pub const CONTROLLER_TOML: &str = include_str!("../params/controller.toml");

impl ControllerConfig {
    /// The shipped `params/controller.toml`.
    ///
    /// # Panics
    /// Only if the embedded file is invalid, which the test `every_shipped_params_file_parses` rules out.
    pub fn shipped() -> Self {
        match Self::from_toml_str(CONTROLLER_TOML, "params/controller.toml") {
            Ok(c) => c,
            Err(e) => panic!("the shipped controller file is invalid: {e}"),
        }
    }

    /// Reads, parses and validates a parameter file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let io = |file, source| ConfigError::Io { file, source };
        read_then(path.as_ref(), io, Self::from_toml_str)
    }

    /// Parses and validates TOML text; `file` only labels error messages.
    pub fn from_toml_str(text: &str, file: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let file = file.as_ref();
        let cfg: Self = toml::from_str(text).map_err(|e| parse_error(text, file, &e))?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    /// Semantic validation of all sections; `file` only labels error messages.
    pub fn validate(&self, file: impl AsRef<Path>) -> Result<(), ConfigError> {
        let c = Check {
            file: file.as_ref(),
        };
        validate_pid(&c, &self.pid)?;
        validate_motor(&c, &self.motor)?;
        validate_course(&c, &self.course)
    }
}

impl PidConfig {
    /// Validates this section alone (keys reported as `pid.*`).
    pub fn validate(&self, file: impl AsRef<Path>) -> Result<(), ConfigError> {
        validate_pid(
            &Check {
                file: file.as_ref(),
            },
            self,
        )
    }
}

impl MotorConfig {
    /// Validates this section alone (keys reported as `motor.*`).
    pub fn validate(&self, file: impl AsRef<Path>) -> Result<(), ConfigError> {
        validate_motor(
            &Check {
                file: file.as_ref(),
            },
            self,
        )
    }
}

impl CourseConfig {
    /// Validates this section alone (keys reported as `course.*`).
    pub fn validate(&self, file: impl AsRef<Path>) -> Result<(), ConfigError> {
        validate_course(
            &Check {
                file: file.as_ref(),
            },
            self,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate() {
        ControllerConfig::default().validate("defaults").unwrap();
    }
}
