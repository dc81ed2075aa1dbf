//! Emulated devices: the five traits over one shared in-memory [`EmulatedDevices`].
//!
//! Drivers write commands into it and read sensor values from it; an environment model
//! (the physics) feeds the sensor values and calls [`EmulatedDevices::advance`] with its
//! own `dt` so the servos slew at a finite rate. A bus adapter can publish the commands
//! from the same state.

mod compass;
mod devices;
mod motors;
mod power;
mod rate_limit;
mod rig;
mod rudder;
mod sail;

pub use compass::EmulatedCompass;
pub use devices::{EmulatedDevices, MotorState, PowerTruth, ServoState, SharedDevices, SlewRates};
pub use motors::EmulatedMotors;
pub use power::EmulatedPower;
pub use rate_limit::slew_toward;
pub use rig::EmulatedRig;
pub use rudder::EmulatedRudders;
pub use sail::EmulatedSail;

use crate::DeviceFault;

/// Locks the shared state, mapping poisoning to a [`DeviceFault`].
fn lock(shared: &SharedDevices) -> Result<std::sync::MutexGuard<'_, EmulatedDevices>, DeviceFault> {
    shared.lock().map_err(|_| DeviceFault::Poisoned {
        what: "emulated devices",
    })
}
