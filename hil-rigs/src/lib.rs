//! The run assembler of the bench: which services exist ([`registry`]), where each runs
//! ([`layout`], from a [`rig`] file), and the one entry point that sails a run on any
//! layout ([`sail_run`]): every service in this process, or processes over iceoryx2 on one
//! machine and zenoh across two, started and stopped by `sailbench_supervisor`.

pub mod acl;
pub mod certs;
pub mod devices;
mod emulation;
pub mod layout;
pub mod node;
pub mod put;
mod recording;
pub mod registry;
mod report;
pub mod rig;
mod run;
pub mod zenoh_config;

pub use emulation::{
    build_members, check_wind_agrees, load_physics, report_service, run, run_recorded,
    run_services, sail, EmulationSetup, Faults, Members, RunOutput, RunPlan, SailError, SetupFiles,
    SHIPPED_CONTROLLER_FILE, SHIPPED_FORCE_MAP_FILE, SHIPPED_POOL_FILE,
};
pub use layout::{Layout, Placed, Process};
pub use recording::{kill_notes, recording_name, sail_recorded, AfterStep};
pub use registry::{ServiceKind, BOAT, EMULATED_BENCH};
pub use report::{LoopRecord, ReportOptions, ReportService, RunRecord, SeriesRow, StopReason};
pub use run::{
    drive_pc_side, sail_run, serve_side, MemberMaker, ProcessSettings, Progress, RunEnv, RunFile,
    RunnerBus, PC_PROCESS, PI_PROCESS, RECORD_FILE, SERIES_FILE,
};
