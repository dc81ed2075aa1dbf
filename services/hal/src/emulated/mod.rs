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

/// Records `cmd` as the command of the servo `servo` picks from the shared state (the
/// rudders', the sail's), where [`EmulatedDevices::advance`] slews it; gives `cmd` back.
fn command_servo<T>(
    shared: &SharedDevices,
    servo: impl FnOnce(&mut EmulatedDevices) -> &mut ServoState<T>,
    cmd: T,
) -> Result<T, DeviceFault>
where
    T: Copy,
{
    servo(&mut *lock(shared)?).commanded = cmd;
    Ok(cmd)
}

/// Reads the shared state through `f`. A poisoned lock still holds the last written
/// state; reading it is harmless.
fn peek<T>(shared: &SharedDevices, f: impl FnOnce(&EmulatedDevices) -> T) -> T {
    f(&shared.lock().unwrap_or_else(|p| p.into_inner()))
}

/// Locks the shared state for a sensor read: poisoning, or the sensor switched offline
/// (`offline` says which flag), is a [`DeviceFault`] naming `device`.
fn online<'a>(
    shared: &'a SharedDevices,
    device: &'static str,
    offline: impl FnOnce(&EmulatedDevices) -> bool,
) -> Result<std::sync::MutexGuard<'a, EmulatedDevices>, DeviceFault> {
    let d = lock(shared)?;
    if offline(&d) {
        return Err(DeviceFault::Offline { device });
    }
    Ok(d)
}

/// Locks the shared state, mapping poisoning to a [`DeviceFault`].
fn lock(shared: &SharedDevices) -> Result<std::sync::MutexGuard<'_, EmulatedDevices>, DeviceFault> {
    shared.lock().map_err(|_| DeviceFault::Poisoned {
        what: "emulated devices",
    })
}
