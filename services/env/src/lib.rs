//! Environment services: the pool's physics and the boat's emulated actuators on the bus.
//!
//! | service | reads | writes |
//! |---|---|---|
//! | `physics` | `rudder/state`, `sail/state`, `motor/state` | `env/pose`, `env/wind`, `run/event` |
//! | `actuators` | `rudder/cmd`, `sail/cmd`, `motor/cmd` | `rudder/state`, `sail/state`, `motor/state` |

mod actuators;
mod physics;

pub use actuators::{ActuatorLimits, ActuatorService};
pub use physics::PhysicsService;
