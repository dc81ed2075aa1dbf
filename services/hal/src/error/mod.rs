//! Errors: one enum per operation, each keeping its cause as a [`DeviceFault`].

mod actuator;
mod fault;
mod sensor;

pub use actuator::{
    ArmError, DisarmError, SafeStateError, SetDutyError, SetRudderError, SetSailError,
};
pub use fault::DeviceFault;
pub use sensor::{HeadingReadError, PowerReadError, SetCompassOffsetError};
