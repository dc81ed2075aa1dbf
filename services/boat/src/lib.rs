//! The boat-side services of the Hybrid Sailboat-II, and the PC's course controller, as bus
//! services: each is a thin adapter around a pure algorithm of `sailbench-control`. It
//! drains its inputs, steps the algorithm with the time the clock gave, publishes its output.
//!
//! | service | reads | writes |
//! |---|---|---|
//! | `course` | `star/fix`, `sensors/compass` | `nav/state`, `run/event` |
//! | `rudder` | `sensors/compass`, `nav/state` | `rudder/cmd` |
//! | `sail` | `sensors/compass` | `sail/cmd` |
//! | `motor` | `sensors/compass`, `nav/state` | `motor/cmd` |
//! | `power` | `power/sample`, `run/event` | `power/energy` |

mod codes;
mod course;
mod motor;
mod power;
mod rudder;
mod sail;

use std::path::Path;

pub use course::CourseService;
pub use motor::MotorService;
pub use power::PowerService;
pub use rudder::RudderService;
pub use sail::SailService;

use sailbench_bus::{BusError, Node, Service};
use sailbench_control::{ControllerConfig, SailChooser};

/// The boat-side services by name, in the order an in-process runner steps them.
pub const SERVICES: &[&str] = &["course", "rudder", "sail", "motor", "power"];

/// Why a boat service could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The bus refused a port.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The service name is unknown.
    #[error("unknown boat service '{0}': expected one of course, rudder, sail, motor, power")]
    Unknown(String),
}

/// What the boat services are configured with.
#[derive(Debug, Clone)]
pub struct BoatSetup {
    /// PID, motor and course settings.
    pub controller: ControllerConfig,
    /// The forward-force map the sail service reads.
    pub sail: SailChooser,
}

impl BoatSetup {
    /// Loads the controller file and the force map.
    pub fn load(
        controller: &Path,
        force_map: &Path,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        Ok(Self {
            controller: ControllerConfig::load(controller)?,
            sail: SailChooser::load(force_map)?,
        })
    }
}

/// Builds the named boat service on `node`.
pub fn build(name: &str, node: &Node, setup: &BoatSetup) -> Result<Box<dyn Service>, BuildError> {
    let c = &setup.controller;
    Ok(match name {
        "course" => Box::new(CourseService::new(node, c.course.clone())?),
        "rudder" => Box::new(RudderService::new(node, c.pid.clone())?),
        "sail" => Box::new(SailService::new(
            node,
            setup.sail.clone(),
            c.course.wind_from_deg,
        )?),
        "motor" => Box::new(MotorService::new(node, c.motor.clone())?),
        "power" => Box::new(PowerService::new(node, true)?),
        other => return Err(BuildError::Unknown(other.to_string())),
    })
}
