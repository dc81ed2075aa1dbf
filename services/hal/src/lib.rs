//! Hardware layer of the sailbench HIL bench for the Hybrid Sailboat-II.
//!
//! The boat's Raspberry Pi drives two rudder servos, a sail servo and two bow-motor ESCs
//! through a PCA9685 PWM board, and reads an INA219 current-voltage module and a BNO055
//! compass, all on one I2C bus. This crate offers:
//!
//! - one small trait per device kind ([`RudderServos`], [`SailServo`], [`Motors`],
//!   [`PowerMonitor`], [`Compass`]), with the sign conventions of the top-level
//!   `CONVENTIONS.md` (sections "Heading and yaw rate", "Sail angle and Phi", "Rudder",
//!   "Motors");
//! - [`real`] drivers, generic over [`embedded_hal::i2c::I2c`], so they run over
//!   `linux-embedded-hal`'s `I2cdev` on the Pi and over `embedded-hal-mock` in tests;
//! - [`emulated`] twins that read and write a shared in-memory [`emulated::EmulatedDevices`],
//!   for a bus adapter and an environment model to drive;
//! - the per-rig pin / address table ([`rig::PinTable`], `rigs/hybrid-sailboat-ii.toml`).
//!
//! Time is never read here: whatever evolves with time (servo slew) takes a `dt` from
//! the caller.

// The driver crates' device types carry no Debug, so the wrappers cannot derive it.
#![allow(missing_debug_implementations)]

pub mod angle;
pub mod emulated;
pub mod error;
pub mod pulse;
pub mod real;
pub mod rig;
mod traits;

#[cfg(feature = "linux")]
pub mod pi;

pub use error::{
    ArmError, DeviceFault, DisarmError, HeadingReadError, PowerReadError, SafeStateError,
    SetCompassOffsetError, SetDutyError, SetRudderError, SetSailError,
};
pub use traits::compass::{Compass, HeadingOffset};
pub use traits::motors::{clip_duty, MotorDuty, Motors, MOTOR_DUTY_RANGE};
pub use traits::power::{PowerMonitor, PowerReading};
pub use traits::rudder::{RudderAngles, RudderServos, RUDDER_LIMIT_DEG};
pub use traits::sail::{clipped_sail_command, SailServo, SAIL_LIMIT_DEG};
