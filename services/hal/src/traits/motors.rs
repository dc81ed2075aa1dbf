//! The two bow motors behind their ESCs.

use std::ops::RangeInclusive;

use crate::error::{ArmError, DisarmError, SafeStateError, SetDutyError};

/// The range of a motor's duty: 0 stopped, 1 full throttle (the ESC's stop and full pulse,
/// [`crate::pulse::EscPulseMap`]); commands beyond it are clipped.
pub const MOTOR_DUTY_RANGE: RangeInclusive<f64> = 0.0..=1.0;

/// Duty of the two bow motors, each in [0, 1]. The RIGHT motor alone turns the bow to
/// port, the LEFT motor alone to starboard.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorDuty {
    /// Left motor duty, [0, 1].
    pub left: f64,
    /// Right motor duty, [0, 1].
    pub right: f64,
}

impl MotorDuty {
    /// Both motors stopped.
    pub const ZERO: Self = Self {
        left: 0.0,
        right: 0.0,
    };

    /// Both duties clipped to [`MOTOR_DUTY_RANGE`].
    pub fn clipped(self) -> Self {
        Self {
            left: clip_duty(self.left),
            right: clip_duty(self.right),
        }
    }

    /// The duty [`Motors::set_duty`] applies while armed: [`MotorDuty::clipped`]; a NaN or
    /// infinite duty is an error.
    pub fn clipped_command(self) -> Result<Self, SetDutyError> {
        for (which, value) in [("left", self.left), ("right", self.right)] {
            if !value.is_finite() {
                return Err(SetDutyError::NotFinite { which, value });
            }
        }
        Ok(self.clipped())
    }
}

/// A duty clipped to [`MOTOR_DUTY_RANGE`].
pub fn clip_duty(duty: f64) -> f64 {
    duty.clamp(*MOTOR_DUTY_RANGE.start(), *MOTOR_DUTY_RANGE.end())
}

/// Two ESC-driven motors with an arming interlock.
///
/// Disarmed motors ignore duty commands: [`Motors::set_duty`] then succeeds, sends
/// nothing and returns [`MotorDuty::ZERO`]. Arming starts at duty 0; the caller holds
/// it there for the ESC's own arming time (time is the caller's, not this crate's).
pub trait Motors {
    /// Arms the ESCs at duty 0.
    fn arm(&mut self) -> Result<(), ArmError>;

    /// Disarms: duty 0 and, on the real rig, no more pulses to the ESCs.
    fn disarm(&mut self) -> Result<(), DisarmError>;

    /// Whether the motors are armed.
    fn is_armed(&self) -> bool;

    /// Sets both duties, each clipped to [0, 1]; returns the applied duty
    /// ([`MotorDuty::ZERO`] while disarmed). NaN or infinite duty is rejected.
    fn set_duty(&mut self, duty: MotorDuty) -> Result<MotorDuty, SetDutyError>;

    /// The applied duty (zero while disarmed).
    fn duty(&self) -> MotorDuty;

    /// Sets duty 0 on both motors whatever the state; arming is left as it was.
    fn safe_state(&mut self) -> Result<(), SafeStateError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_is_clipped_and_non_finite_named() {
        let d = MotorDuty {
            left: 1.5,
            right: -0.2,
        };
        assert_eq!(
            d.clipped_command(),
            Ok(MotorDuty {
                left: 1.0,
                right: 0.0
            })
        );
        let bad = MotorDuty {
            left: f64::NAN,
            right: 0.0,
        };
        assert!(matches!(
            bad.clipped_command(),
            Err(SetDutyError::NotFinite { which: "left", .. })
        ));
    }
}
