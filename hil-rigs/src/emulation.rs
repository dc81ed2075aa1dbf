use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use sailbench_boat::BoatSetup;
use sailbench_bus::lockstep::RunError;
use sailbench_bus::{Bus, BusError, Node, Service};
use sailbench_physics::Params;
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::registry::{ServiceKind, EMULATED_BENCH};
use crate::report::{ReportOptions, ReportService, RunRecord, SeriesRow};
use sailbench_bus::LinkLoss;
use sailbench_env::Blackout;
use sailbench_params::ShippedFile;
use sailbench_physics::GustEvent;

/// The services of a bench with their nodes, in stepping order.
pub type Members = Vec<(Node, Box<dyn Service>)>;

/// Everything the fully emulated rig is built from.
#[derive(Debug, Clone)]
pub struct EmulationSetup {
    /// Boat and pool physics.
    pub physics: Params,
    /// Compass and servos.
    pub sensors: SensorsParams,
    /// STAr cameras.
    pub star: StarParams,
    /// Electrical model, battery, INA219.
    pub electrical: ElectricalParams,
    /// Controller settings and the force map.
    pub boat: BoatSetup,
    /// Seed of every noise source (each service derives its own).
    pub seed: u64,
    /// Faults the environment injects (none by default).
    pub faults: Faults,
}

/// Where the shipped files that set the wind's direction live (what an absent file means).
pub const SHIPPED_POOL_FILE: &str = "services/physics/params/pool.toml";
/// See [`SHIPPED_POOL_FILE`].
pub const SHIPPED_CONTROLLER_FILE: &str = "services/control/params/controller.toml";

/// The wind's direction is set in two files: the pool file's `[wind] from_deg` (where the
/// physics blows from) and the controller file's `[course] wind_from_deg` (where the course
/// controller, and through it the sail service, assume it blows from). A run whose two
/// disagree sails a course laid out against the wrong wind, so a setup built from files is
/// refused unless both name the same direction (modulo 360 degrees); the error names both
/// files, keys and values.
pub fn check_wind_agrees(
    physics: &Params,
    pool_file: &str,
    controller: &sailbench_control::ControllerConfig,
    controller_file: &str,
) -> Result<(), sailbench_params::ParamsError> {
    let pool = physics.env.wind.from_deg;
    let course = controller.course.wind_from_deg;
    let apart = (pool - course).rem_euclid(360.0);
    if apart.min(360.0 - apart) <= 1e-9 {
        return Ok(());
    }
    Err(sailbench_params::ParamsError::Invalid {
        file: controller_file.to_string(),
        key: "course.wind_from_deg".into(),
        value: course.to_string(),
        expected: format!(
            "the direction {pool_file} sets in `wind.from_deg` = {pool} (the wind the \
             physics blows; both files must name the same direction)"
        ),
    })
}

/// Faults injected into a run (scenario files list them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Faults {
    /// Windows in which cameras deliver no fix.
    pub camera_blackouts: Vec<Blackout>,
    /// Scripted gusts on top of the random ones.
    pub gusts: Vec<GustEvent>,
    /// Message loss on a topic (by name), at every subscriber of it.
    pub losses: Vec<(String, LinkLoss)>,
    /// A service (by name) that stops stepping at a sim time, ns: killed.
    pub kills: Vec<(String, u64)>,
}

impl Faults {
    /// Loses messages on `bus` as the message-loss faults say, at every subscriber made on it
    /// from now on (each process of a rig calls it on its own bus, with the run's seed).
    pub fn inject_losses(&self, bus: &Bus, seed: u64) -> Result<(), SailError> {
        for (i, (topic, loss)) in self.losses.iter().enumerate() {
            if !bus.inject_loss(topic, *loss, seed ^ (0x1055 + i as u64)) {
                return Err(SailError::UnknownTopic(topic.clone()));
            }
        }
        Ok(())
    }
}

/// How one run goes: loops, limits, stop rules, series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunPlan {
    /// Loops to sail.
    pub loops: u32,
    /// Sim time limit, s.
    pub time_limit_s: f64,
    /// Stall and wall rules, series rate.
    pub report: ReportOptions,
}

impl RunPlan {
    /// `loops` loops within `time_limit_s`, the report's default rules, no series.
    pub fn new(loops: u32, time_limit_s: f64) -> Self {
        Self {
            loops,
            time_limit_s,
            report: ReportOptions::default(),
        }
    }

    /// The most steps of `dt_ns` the run may take: its time limit, rounded up to a whole
    /// step (both drivers stop there).
    pub fn max_steps(&self, dt_ns: u64) -> u64 {
        (self.time_limit_s * 1e9 / dt_ns as f64).ceil() as u64
    }
}

/// What one run leaves.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The record.
    pub record: RunRecord,
    /// The time series (empty unless the plan asks for one).
    pub series: Vec<SeriesRow>,
}

impl EmulationSetup {
    /// The paper's boat, pool, sensors and controller defaults at `theta_deg`, with the
    /// force map generated from the physics (what tests and quick runs sail with).
    pub fn generated(theta_deg: f64, seed: u64) -> Result<Self, sailbench_control::MapError> {
        let physics = Params::paper_defaults();
        let csv = sailbench_physics::force_map::generate(&physics).to_csv("generated");
        let mut controller = sailbench_control::ControllerConfig::shipped();
        controller.course.theta_deg = theta_deg;
        let map = sailbench_control::ForceMap::from_csv_str(&csv, "generated")?;
        Ok(Self {
            physics,
            sensors: SensorsParams::shipped(),
            star: StarParams::shipped(),
            electrical: ElectricalParams::shipped(),
            boat: BoatSetup {
                controller,
                sail: sailbench_control::SailChooser::new(map),
            },
            seed,
            faults: Faults::default(),
        })
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum SailError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A service failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A fault names a topic the schema does not have.
    #[error("unknown topic '{0}' in a message-loss fault: expected a topic of `sailbench topics`")]
    UnknownTopic(String),
    /// The recorder failed.
    #[error(transparent)]
    Record(#[from] sailbench_recorder::RecordError),
    /// The service name is unknown.
    #[error("unknown service '{0}': expected one of {list}", list = ServiceKind::names())]
    Unknown(String),
    /// The run cannot be set up as asked (a file, a layout, a process).
    #[error("{0}")]
    Setup(String),
    /// The rig file.
    #[error(transparent)]
    Rig(#[from] crate::rig::RigError),
    /// The live view.
    #[error(transparent)]
    Live(#[from] sailbench_recorder::live::LiveError),
}

/// Steps between two reads of the power module: 10 Hz, as on the boat.
pub(crate) fn power_read_every(setup: &EmulationSetup) -> u64 {
    ((0.1 / setup.physics.env.sim.dt_s).round() as u64).max(1)
}

/// Builds `kinds` on `bus`, one node each, in stepping order.
pub fn build_members(
    bus: &Bus,
    kinds: &[ServiceKind],
    setup: &EmulationSetup,
    plan: &RunPlan,
    opts: &crate::registry::BuildOptions,
) -> Result<Members, SailError> {
    let mut kinds = kinds.to_vec();
    kinds.sort_by_key(|k| k.rank());
    let mut members: Members = Vec::with_capacity(kinds.len());
    for kind in kinds {
        let node = Node::new(bus, kind.name())?;
        let svc = crate::registry::build(kind, &node, setup, plan, opts)?;
        members.push((node, svc));
    }
    Ok(members)
}

/// The report service of a run (a participant like the others when services run as
/// processes).
pub fn report_service(
    node: &Node,
    setup: &EmulationSetup,
    loops: u32,
    out: Option<PathBuf>,
) -> Result<ReportService, BusError> {
    ReportService::new(
        node,
        loops,
        setup.boat.controller.course.theta_deg,
        setup.seed,
        out,
    )
}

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
    let mut env = crate::RunEnv {
        mcap: record.map(|(p, _)| p.to_path_buf()),
        wall_clock_start_unix_ns: record.and_then(|(_, t)| t),
        ..crate::RunEnv::default()
    };
    crate::sail_run(&crate::Layout::in_process_of(kinds)?, setup, plan, &mut env)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_wind_directions_must_agree_and_the_error_names_both() {
        let physics = Params::paper_defaults();
        let mut controller = sailbench_control::ControllerConfig::shipped();
        let check = |p: &Params, c: &sailbench_control::ControllerConfig| {
            check_wind_agrees(p, "pool.toml", c, "controller.toml")
        };
        assert!(
            check(&physics, &controller).is_ok(),
            "the shipped files agree"
        );
        // The same direction written another way round the circle.
        let mut turned = physics;
        turned.env.wind.from_deg = 360.0;
        assert!(check(&turned, &controller).is_ok());
        controller.course.wind_from_deg = 30.0;
        let e = check(&physics, &controller).unwrap_err().to_string();
        assert_eq!(
            e,
            "controller.toml: key `course.wind_from_deg` = 30; expected the direction \
             pool.toml sets in `wind.from_deg` = 0 (the wind the physics blows; both files \
             must name the same direction)"
        );
    }
}
