//! Environment services: the pool's physics, the boat's emulated actuators and its emulated
//! sensors, on the bus. Each wraps a pure model of `sailbench-physics` or `sailbench-sensors`.
//!
//! | service | reads | writes |
//! |---|---|---|
//! | `physics` | `rudder/state`, `sail/state`, `motor/state` | `env/pose`, `env/wind`, `sensors/sail_force`, `run/event` |
//! | `actuators` | `rudder/cmd`, `sail/cmd`, `motor/cmd` | `rudder/state`, `sail/state`, `motor/state` |
//! | `compass` | `env/pose` | `sensors/compass` |
//! | `star` | `env/pose` | `star/fix` |
//! | `power-module` | `rudder/state`, `sail/state`, `motor/state` | `power/sample` |
//!
//! The real STAr PC replaces the `star` service through [`star_link`] (`sailbench star-link`).

mod actuators;
mod emulated;
mod feedback;
mod onboard;
mod physics;
pub mod star_link;
mod wind_vane;

pub use actuators::ActuatorService;
pub use emulated::{sensor, BuildSensor, EmulatedSensor, SensorSetup, SENSORS};
pub use onboard::{Blackout, CompassService, PowerModuleService, StarService};
pub use physics::PhysicsService;
pub use wind_vane::WindVaneService;
