//! Pure control algorithms of the sailbench hardware-in-the-loop bench for the Hybrid
//! Sailboat-II (Zhang et al., "Energy Optimization of Automatic Hybrid Sailboat").
//!
//! Every algorithm is a plain struct stepped by its caller with the time passed in; there is no
//! clock, no bus and no I/O beyond loading parameter and map files:
//!
//! | concept | type | step |
//! |---|---|---|
//! | rudder PID (eq. 1-2) | [`RudderPid`] | `step(&mut self, &PidInput, dt_s) -> PidOutput` |
//! | sail chooser (Fig. 4 map) | [`SailChooser`] | `choose(&self, Tack, theta_deg) -> Result<SailChoice, _>` |
//! | tack-assist motors | [`TackAssist`] | `step(&self, &MotorInput) -> MotorOutput` |
//! | energy per loop / tack | [`EnergyIntegrator`] | `push_sample(t_ns, watts)`, `mark(t_ns, Boundary)` |
//! | course (section III) | [`CourseController`] | `step(&mut self, &CourseInput) -> CourseOutput` |
//!
//! Frames and signs follow the top-level `CONVENTIONS.md` (sections "Heading and yaw rate",
//! "Rudder", "Motors"): heading 0 = +y (upwind), clockwise positive, rudder positive turns
//! the bow to port, the right motor turns the bow to port.
//!
//! ```
//! use sailbench_control::{ControllerConfig, CourseController, CourseInput, Fix, PidInput, RudderPid};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let cfg = ControllerConfig::from_toml_str(
//!     include_str!("../params/controller.toml"),
//!     "params/controller.toml",
//! )?;
//! let mut course = CourseController::new(cfg.course.clone());
//! let mut pid = RudderPid::new(cfg.pid.clone());
//! let out = course.step(&CourseInput {
//!     fix: Some(Fix { x_m: 2.0, y_m: 2.0 }),
//!     heading_deg: Some(90.0),
//! });
//! let rudder = pid.step(&PidInput::following(&out, 90.0), 0.05);
//! assert_eq!(rudder.rudder_deg, 0.0);
//! # Ok(())
//! # }
//! ```

pub mod bar;
pub mod config;
pub mod course;
pub mod energy;
pub mod error;
pub mod force_map;
pub mod motor;
pub mod pid;
pub mod sail;
mod validate;

pub use config::{ControllerConfig, CourseConfig, MotorConfig, PidConfig};
pub use course::{CourseController, CourseEvent, CourseInput, CourseOutput, Fix, Leg, LoopEnd};
pub use energy::{Boundary, EnergyIntegrator, Segment};
pub use error::{ConfigError, EnergyError, MapError, SailError};
pub use force_map::{ForceMap, GridBits, MapBits, TackGrid};
pub use motor::{MotorInput, MotorOutput, MotorSide, TackAssist};
pub use pid::{PidInput, PidOutput, RudderBase, RudderPid};
pub use sail::{SailChoice, SailChooser};
pub use sailbench_geometry::Tack;
