//! The shared in-memory state of the emulated devices.

use std::sync::{Arc, Mutex};

use super::rate_limit::slew_toward;
use crate::{MotorDuty, RudderAngles};

/// The state every emulated driver shares.
pub type SharedDevices = Arc<Mutex<EmulatedDevices>>;

/// A servo's commanded and slewing position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServoState<T> {
    /// Last accepted command.
    pub commanded: T,
    /// Where the servo is now.
    pub actual: T,
}

/// The ESCs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    /// Armed?
    pub armed: bool,
    /// Applied duty (zero while disarmed).
    pub duty: MotorDuty,
}

/// What the environment says the battery is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerTruth {
    /// Bus voltage, volts.
    pub bus_voltage_v: f64,
    /// Current, amperes.
    pub current_a: f64,
}

impl Default for PowerTruth {
    /// A charged 2S pack at idle.
    fn default() -> Self {
        Self {
            bus_voltage_v: 8.4,
            current_a: 0.0,
        }
    }
}

/// Servo slew rates, degrees per second (infinite = no limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewRates {
    /// Rudder servos.
    pub rudder_deg_per_s: f64,
    /// Sail servo.
    pub sail_deg_per_s: f64,
}

impl Default for SlewRates {
    /// A hobby servo: about 0.12 s per 60 degrees, so 500 deg/s.
    fn default() -> Self {
        Self {
            rudder_deg_per_s: 500.0,
            sail_deg_per_s: 500.0,
        }
    }
}

/// Commanded actuator values and environment-fed sensor values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EmulatedDevices {
    /// Rudder servos.
    pub rudders: ServoState<RudderAngles>,
    /// Sail servo.
    pub sail: ServoState<f64>,
    /// Bow motors.
    pub motors: MotorState,
    /// Battery truth, fed by the environment.
    pub power: PowerTruth,
    /// Sensor heading (degrees, before the compass offset), fed by the environment.
    pub compass_raw_deg: f64,
    /// Servo slew limits applied by [`EmulatedDevices::advance`].
    pub slew: SlewRates,
    /// Fault injection: the power monitor fails to read.
    pub power_offline: bool,
    /// Fault injection: the compass fails to read.
    pub compass_offline: bool,
}

impl EmulatedDevices {
    /// A fresh state in an `Arc<Mutex<_>>`.
    pub fn shared() -> SharedDevices {
        Arc::new(Mutex::new(Self::default()))
    }

    /// Advances the servos toward their commands by `dt_s` seconds of the caller's time.
    pub fn advance(&mut self, dt_s: f64) {
        let r = self.slew.rudder_deg_per_s;
        let rud = &mut self.rudders;
        rud.actual.left_deg = slew_toward(rud.actual.left_deg, rud.commanded.left_deg, r, dt_s);
        rud.actual.right_deg = slew_toward(rud.actual.right_deg, rud.commanded.right_deg, r, dt_s);
        let s = &mut self.sail;
        s.actual = slew_toward(s.actual, s.commanded, self.slew.sail_deg_per_s, dt_s);
    }
}
