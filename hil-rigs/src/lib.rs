//! The rigs of the bench: which services exist ([`registry`]) and how each is built for a
//! run's setup, where each runs ([`layout`], from a [`rig`] file), and who may say what on
//! the bus ([`acl`], [`certs`], [`zenoh_config`]). Sailing a run on a layout is the runner's
//! (`sailbench_runner::sail_run`), one layer up.

pub mod acl;
mod bring_up;
pub mod certs;
pub mod devices;
mod emulation;
pub mod layout;
mod logbook;
pub mod put;
pub mod registry;
mod report;
pub mod rig;
pub mod zenoh_config;

pub use emulation::{
    build_members, check_wind_agrees, load_physics, report_service, EmulationSetup, Faults, KillAt,
    Members, RunOutput, RunPlan, SailError, SHIPPED_CONTROLLER_FILE, SHIPPED_FORCE_MAP_FILE,
    SHIPPED_POOL_FILE,
};
pub use layout::{layout_peers, Layout, Placed, Process, PC_PROCESS, PI_PROCESS, RUN_OFFER};
pub use logbook::{
    loop_log, LegRecord, LogbookOptions, LoopLog, Side, TackRecord, TurnKind, LEGS_FILE, TACKS_FILE,
};
pub use registry::{ServiceKind, BOAT, EMULATED_BENCH};
pub use report::{
    LoopRecord, ReportOptions, ReportService, RunRecord, SeriesRow, StopReason, RECORD_FILE,
    SERIES_FILE,
};
