//! One conformance suite per device trait, run against the emulated devices and the
//! real drivers (over embedded-hal-mock I2C with the exact expected bytes).

mod wire;
#[macro_use]
mod suite;
mod emulated_only;
mod harness;
mod real_only;

use harness::{emulated, real};

instantiate_rudder_conformance!(rudder_emulated, crate::emulated::Rudders);
instantiate_rudder_conformance!(rudder_real_pca9685, crate::real::Rudders);
instantiate_sail_conformance!(sail_emulated, crate::emulated::Sail);
instantiate_sail_conformance!(sail_real_pca9685, crate::real::Sail);
instantiate_motor_conformance!(motors_emulated, crate::emulated::Motors);
instantiate_motor_conformance!(motors_real_pca9685, crate::real::Motors);
instantiate_power_conformance!(power_emulated, crate::emulated::Power);
instantiate_power_conformance!(power_real_ina219, crate::real::Power);
instantiate_compass_conformance!(compass_emulated, crate::emulated::Compass);
instantiate_compass_conformance!(compass_real_bno055, crate::real::Compass);
