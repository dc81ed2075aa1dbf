//! Rigs: which services make up a bench, and how they are wired.
//!
//! [`full_emulation`] builds every service of the Hybrid Sailboat-II bench (environment,
//! emulated sensors and actuators, boat services, course controller) on one bus, and
//! [`sail`] runs it in this process under the lockstep clock and reports each loop.

mod emulation;
mod report;

pub use emulation::{full_emulation, sail, EmulationSetup, SailError};
pub use report::{LoopRecord, RunRecord};
