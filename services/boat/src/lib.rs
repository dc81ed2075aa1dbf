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
mod held;
mod helm;
mod motor;
mod power;
mod rudder;
mod sail;

use std::path::Path;

pub use course::CourseService;
pub use helm::{HelmRule, HelmService};
pub use motor::MotorService;
pub use power::PowerService;
pub use rudder::RudderService;
pub use sail::SailService;

use sailbench_control::{ControllerConfig, SailChooser};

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
