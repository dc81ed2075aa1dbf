//! Rigs: which services make up a bench, and how they are wired.
//!
//! [`full_emulation`] builds every service of the Hybrid Sailboat-II bench (environment,
//! emulated sensors and actuators, boat services, course controller) on one bus, and
//! [`sail`] runs it in this process under the lockstep clock and reports each loop. The same
//! services run one per process with [`build_service`] (`sailbench node`).

pub mod devices;
mod emulation;
mod recording;
mod report;
pub mod rig;

pub use emulation::{
    build_service, full_emulation, hal_emulation, report_service, run, run_recorded, sail,
    sail_named, sail_with, EmulationSetup, Faults, Members, RunOutput, RunPlan, SailError,
    RIG_SERVICES,
};
pub use recording::{
    recorder_member, recording_name, sail_on, sail_recorded, AfterStep, RunExtras, RunOutcome,
};
pub use report::{LoopRecord, ReportOptions, ReportService, RunRecord, SeriesRow, StopReason};
