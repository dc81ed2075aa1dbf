//! Errors of the actuator operations.

use super::DeviceFault;

/// [`crate::RudderServos::set_angles`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetRudderError {
    /// A commanded angle was NaN or infinite; nothing was sent.
    #[error("rudder command {which} = {value} is not finite")]
    NotFinite {
        /// "left_deg" or "right_deg".
        which: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The device could not be commanded.
    #[error("setting the rudder angles failed")]
    Device(#[source] DeviceFault),
}

/// [`crate::SailServo::set_angle`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetSailError {
    /// The commanded angle was NaN or infinite; nothing was sent.
    #[error("sail command {value} is not finite")]
    NotFinite {
        /// The rejected value.
        value: f64,
    },
    /// The device could not be commanded.
    #[error("setting the sail angle failed")]
    Device(#[source] DeviceFault),
}

/// [`crate::Motors::set_duty`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetDutyError {
    /// A duty was NaN or infinite; nothing was sent.
    #[error("motor duty {which} = {value} is not finite")]
    NotFinite {
        /// "left" or "right".
        which: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The ESCs could not be commanded.
    #[error("setting the motor duty failed")]
    Device(#[source] DeviceFault),
}

/// [`crate::Motors::arm`] failed; the motors stay disarmed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("arming the motors failed")]
pub struct ArmError(#[source] pub DeviceFault);

/// [`crate::Motors::disarm`] failed; treat the motors as live.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("disarming the motors failed")]
pub struct DisarmError(#[source] pub DeviceFault);

/// [`crate::Motors::safe_state`] failed; treat the motors as live.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("putting the motors in the safe state failed")]
pub struct SafeStateError(#[source] pub DeviceFault);
