//! All five emulated devices on one shared state.

use super::{
    EmulatedCompass, EmulatedDevices, EmulatedMotors, EmulatedPower, EmulatedRudders, EmulatedSail,
    SharedDevices,
};

/// The emulated counterpart of [`crate::real::RealRig`].
#[derive(Debug, Clone)]
pub struct EmulatedRig {
    /// The state all devices share (hand a clone to the environment / bus adapter).
    pub shared: SharedDevices,
    /// Rudder servos.
    pub rudders: EmulatedRudders,
    /// Sail servo.
    pub sail: EmulatedSail,
    /// Bow motors (disarmed).
    pub motors: EmulatedMotors,
    /// Power monitor.
    pub power: EmulatedPower,
    /// Compass.
    pub compass: EmulatedCompass,
}

impl EmulatedRig {
    /// Devices on a fresh default state.
    pub fn new() -> Self {
        Self::on(EmulatedDevices::shared())
    }

    /// Devices on an existing state.
    pub fn on(shared: SharedDevices) -> Self {
        Self {
            rudders: EmulatedRudders::new(shared.clone()),
            sail: EmulatedSail::new(shared.clone()),
            motors: EmulatedMotors::new(shared.clone()),
            power: EmulatedPower::new(shared.clone()),
            compass: EmulatedCompass::new(shared.clone()),
            shared,
        }
    }
}

impl Default for EmulatedRig {
    fn default() -> Self {
        Self::new()
    }
}
