//! What the Raspberry Pi of Hybrid Sailboat-II runs: [`DeviceService`] takes the rudder, sail
//! and motor commands off the bus, drives the hardware traits of `sailbench-hal`, and puts
//! the servo, motor, compass and power readings back on the bus. The same service runs over
//! the real drivers (PCA9685, INA219, BNO055 on `/dev/i2c-1`) or over their emulated twins,
//! which [`EmulatedFeed`] keeps in step with the environment.

mod device;
pub mod failsafe;
mod feed;

pub use device::{
    CommandSources, DeviceService, Devices, EmulatedDevices, DEFAULT_COMMAND_TIMEOUT_NS,
    SAIL_EASED_DEG,
};
pub use failsafe::{Failsafe, FailsafeAction, FailsafeState, TripReason};
pub use feed::EmulatedFeed;
