//! The serde shape of a pin / address table.

use std::path::Path;

use serde::Deserialize;

use super::validate::validate;
use crate::pulse::{Direction, EscPulseMap, PwmTiming, ServoPulseMap};
use sailbench_params::{ParamsError, ParamsFile};

/// A rig's complete pin / address table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinTable {
    /// The I2C bus.
    pub i2c: I2cTable,
    /// The PWM board and its five used channels.
    pub pca9685: Pca9685Table,
    /// The current-voltage module.
    pub ina219: Ina219Table,
    /// The compass.
    pub compass: CompassTable,
}

/// The I2C bus all chips share.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct I2cTable {
    /// Linux device path, e.g. `/dev/i2c-1` on a Raspberry Pi.
    pub bus: String,
}

/// The PCA9685 PWM board.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pca9685Table {
    /// 7-bit I2C address (0x40..=0x7F, not the all-call 0x70).
    pub address: u8,
    /// Oscillator frequency, Hz (25 MHz internal; trim it after measuring the period).
    pub oscillator_hz: f64,
    /// PWM frequency, Hz (50 for servos and ESCs).
    pub frequency_hz: f64,
    /// Left rudder servo.
    pub left_rudder: ServoChannel,
    /// Right rudder servo.
    pub right_rudder: ServoChannel,
    /// Sail servo.
    pub sail: ServoChannel,
    /// Left bow motor ESC.
    pub left_esc: EscChannel,
    /// Right bow motor ESC.
    pub right_esc: EscChannel,
}

/// One servo output.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoChannel {
    /// PCA9685 channel, 0..=15.
    pub channel: u8,
    /// Pulse at `-travel_deg`, microseconds.
    pub min_pulse_us: f64,
    /// Pulse at `+travel_deg`, microseconds.
    pub max_pulse_us: f64,
    /// Half the angle range that `min..max` spans, degrees.
    pub travel_deg: f64,
    /// Mechanical zero correction added to every command, degrees.
    pub trim_deg: f64,
    /// Mounting direction.
    pub direction: Direction,
}

/// One ESC output.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EscChannel {
    /// PCA9685 channel, 0..=15.
    pub channel: u8,
    /// Pulse for stop (duty 0), microseconds.
    pub stop_pulse_us: f64,
    /// Pulse for full throttle (duty 1), microseconds.
    pub full_pulse_us: f64,
}

/// The INA219 current-voltage module.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ina219Table {
    /// 7-bit I2C address (0x40..=0x4F).
    pub address: u8,
    /// Shunt resistance, ohms (0.1 on the common breakout).
    pub shunt_ohms: f64,
    /// Largest current to measure, amperes; sets the current LSB (datasheet 8.5.1).
    pub max_expected_current_a: f64,
}

/// Supported compass chips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CompassKind {
    /// Bosch BNO055 in NDOF fusion mode (tilt-compensated heading).
    Bno055,
}

/// The compass.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompassTable {
    /// Chip.
    pub kind: CompassKind,
    /// 7-bit I2C address (BNO055: 0x28 or 0x29).
    pub address: u8,
    /// Initial calibration offset, degrees (sensor heading + offset = pool heading).
    pub offset_deg: f64,
}

impl PinTable {
    /// The shipped table of the Hybrid Sailboat-II, `rigs/hybrid-sailboat-ii.toml`.
    pub const HYBRID_SAILBOAT_II_TOML: &'static str =
        include_str!("../../rigs/hybrid-sailboat-ii.toml");

    /// Reads (bounded), parses and validates a table file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ParamsError> {
        <Self as ParamsFile>::load(path.as_ref())
    }

    /// Parses and validates table text; `file` names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, ParamsError> {
        Self::from_toml_str(text, file)
    }

    /// The shipped Hybrid Sailboat-II table, parsed and validated.
    pub fn hybrid_sailboat_ii() -> Result<Self, ParamsError> {
        Self::parse(
            Self::HYBRID_SAILBOAT_II_TOML,
            "rigs/hybrid-sailboat-ii.toml",
        )
    }
}

impl Pca9685Table {
    /// Prescaler and tick length for the configured oscillator and frequency.
    pub fn timing(&self) -> PwmTiming {
        PwmTiming::new(self.oscillator_hz, self.frequency_hz)
    }
}

impl ServoChannel {
    /// The angle to pulse map of this output.
    pub fn pulse_map(&self) -> ServoPulseMap {
        ServoPulseMap {
            min_us: self.min_pulse_us,
            max_us: self.max_pulse_us,
            travel_deg: self.travel_deg,
            trim_deg: self.trim_deg,
            direction: self.direction,
        }
    }
}

impl EscChannel {
    /// The duty to pulse map of this output.
    pub fn pulse_map(&self) -> EscPulseMap {
        EscPulseMap {
            stop_us: self.stop_pulse_us,
            full_us: self.full_pulse_us,
        }
    }
}

impl Ina219Table {
    /// Current LSB in microamperes: `ceil(max_expected_current / 2^15)` (datasheet eq. 2,
    /// rounded up to a whole microampere).
    pub fn current_lsb_ua(&self) -> i64 {
        (self.max_expected_current_a * 1e6 / 32768.0).ceil() as i64
    }

    /// Shunt resistance in micro-ohms.
    pub fn shunt_uohm(&self) -> u32 {
        (self.shunt_ohms * 1e6).round() as u32
    }

    /// The driver crate's calibration, `None` if the pair is outside its range
    /// (validation rejects such tables).
    pub fn calibration(&self) -> Option<ina219::calibration::IntCalibration> {
        ina219::calibration::IntCalibration::new(
            ina219::calibration::MicroAmpere(self.current_lsb_ua()),
            self.shunt_uohm(),
        )
    }
}

impl ParamsFile for PinTable {
    /// The checks serde cannot make: channels, addresses, pulses and trims.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        validate(self, file)
    }
}
