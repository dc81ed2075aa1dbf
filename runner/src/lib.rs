//! The one entry point of a run: [`sail_run`] sails one run of a scenario on a layout,
//! every service in this process (the in-thread driver) or the services as processes under
//! the supervisor (the process driver: iceoryx2 on one machine, zenoh across two), and
//! [`serve_side`] is the Pi side of a two-machine rig. Every command that sails goes
//! through here: campaigns on every rig, `sail` (recorded, live or not), `rig up`,
//! `bench record`, the optimiser and the studies. [`node::serve`] is one process of a rig.
//!
//! Below it: `sailbench_rigs` (the registry, rig files, layouts, security),
//! `sailbench_supervisor` (child processes), `sailbench_bus` (the transports and the
//! lockstep loop).

pub mod demo;
pub mod node;
pub mod pace;
pub mod processes;
mod recording;
mod run;
pub mod sweep;

use sailbench_rigs::{
    EmulationSetup, Layout, RunOutput, RunPlan, RunRecord, SailError, ServiceKind, EMULATED_BENCH,
};

pub use recording::{recording_name, sail_recorded, AfterStep};
pub use run::{
    drive_pc_side, sail_run, serve_side, MemberMaker, ProcessSettings, Progress, RunEnv, RunFile,
    RunnerBus,
};

/// Sails `loops` loops (at most `time_limit_s`) on the emulated bench in this process;
/// stops after the step in which the last loop ended.
pub fn sail(setup: &EmulationSetup, loops: u32, time_limit_s: f64) -> Result<RunRecord, SailError> {
    Ok(run(setup, &RunPlan::new(loops, time_limit_s))?.record)
}

/// Runs one plan on the emulated bench in this process with the setup's faults; stops after
/// the step in which the report's stop rule fired (loops done, stall, wall) or at the limit.
pub fn run(setup: &EmulationSetup, plan: &RunPlan) -> Result<RunOutput, SailError> {
    run_recorded(setup, plan, None)
}

/// As [`run`], with every topic recorded to the MCAP file at `record` (if any).
pub fn run_recorded(
    setup: &EmulationSetup,
    plan: &RunPlan,
    record: Option<&std::path::Path>,
) -> Result<RunOutput, SailError> {
    run_services(EMULATED_BENCH, setup, plan, record.map(|p| (p, None)))
}

/// As [`run_recorded`] with the services `kinds` in this process; `record` is the recording's
/// file and the run's wall-clock start (Unix ns) for its metadata.
pub fn run_services(
    kinds: &[ServiceKind],
    setup: &EmulationSetup,
    plan: &RunPlan,
    record: Option<(&std::path::Path, Option<u64>)>,
) -> Result<RunOutput, SailError> {
    let mut env = RunEnv {
        mcap: record.map(|(p, _)| p.to_path_buf()),
        wall_clock_start_unix_ns: record.and_then(|(_, t)| t),
        ..RunEnv::default()
    };
    sail_run(&Layout::in_process_of(kinds)?, setup, plan, &mut env)
}
