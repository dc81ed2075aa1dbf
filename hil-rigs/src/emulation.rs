use std::path::PathBuf;

use sailbench_boat::BoatSetup;
use sailbench_bus::lockstep::RunError;
use sailbench_bus::{Bus, BusError, Node, Service};
use sailbench_env::{
    ActuatorService, CompassService, PhysicsService, PowerModuleService, StarService,
};
use sailbench_physics::{BoatState, Params};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::report::{ReportOptions, ReportService, RunRecord, SeriesRow};
use sailbench_bus::LinkLoss;
use sailbench_env::Blackout;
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

/// Faults injected into a run (scenario files list them).
#[derive(Debug, Clone, Default, PartialEq)]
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

/// How one run goes: loops, limits, stop rules, series, where the devices sit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPlan {
    /// Loops to sail.
    pub loops: u32,
    /// Sim time limit, s.
    pub time_limit_s: f64,
    /// Stall and wall rules, series rate.
    pub report: ReportOptions,
    /// The boat's devices behind the hardware traits ([`hal_emulation`]).
    pub hal: bool,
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
            sensors: SensorsParams::paper_defaults(),
            star: StarParams::paper_defaults(),
            electrical: ElectricalParams::paper_defaults(),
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
    /// A boat service could not be built.
    #[error(transparent)]
    Build(#[from] sailbench_boat::BuildError),
    /// A fault names a topic the schema does not have.
    #[error("unknown topic '{0}' in a message-loss fault: expected a topic of `sailbench topics`")]
    UnknownTopic(String),
    /// The recorder failed.
    #[error(transparent)]
    Record(#[from] sailbench_recorder::RecordError),
    /// The service name is unknown.
    #[error("unknown service '{0}': expected one of {list}", list = RIG_SERVICES.join(", "))]
    Unknown(String),
}

/// Every service of the emulated bench, in the order an in-process runner steps them
/// (any order gives the same run: steps see only earlier steps' messages).
pub const RIG_SERVICES: &[&str] = &[
    "physics",
    "actuators",
    "compass",
    "star",
    "power-module",
    "course",
    "rudder",
    "sail",
    "motor",
    "power",
];

/// Builds one service of the emulated bench on `node`.
pub fn build_service(
    name: &str,
    node: &Node,
    setup: &EmulationSetup,
) -> Result<Box<dyn Service>, SailError> {
    let s = setup.seed;
    Ok(match name {
        "physics" => {
            let c = &setup.boat.controller.course;
            let start = BoatState::at_rest(c.start_x_m, c.start_y_m, c.wind_from_deg + 90.0);
            Box::new(
                PhysicsService::new(node, setup.physics, s, start)?
                    .with_gusts(setup.faults.gusts.clone()),
            )
        }
        "actuators" => Box::new(ActuatorService::new(node, &setup.sensors)?),
        "compass" => Box::new(CompassService::new(
            node,
            setup.sensors.compass,
            s.wrapping_add(1),
        )?),
        "star" => Box::new(
            StarService::new(node, setup.star.clone(), s.wrapping_add(2))?
                .with_blackouts(setup.faults.camera_blackouts.clone()),
        ),
        "power-module" => Box::new(PowerModuleService::new(
            node,
            &setup.electrical,
            s.wrapping_add(3),
        )?),
        "devices" => Box::new(crate::devices::emulated_devices(
            node,
            setup,
            sailbench_devices::DEFAULT_COMMAND_TIMEOUT_NS,
        )?),
        n if sailbench_boat::SERVICES.contains(&n) => sailbench_boat::build(n, node, &setup.boat)?,
        other => return Err(SailError::Unknown(other.to_string())),
    })
}

/// Steps between two reads of the power module: 10 Hz, as on the boat.
pub(crate) fn power_read_every(setup: &EmulationSetup) -> u64 {
    ((0.1 / setup.physics.env.sim.dt_s).round() as u64).max(1)
}

/// The bench with the boat's devices behind the hardware traits: the Pi's device service
/// over the emulated twins of the real drivers, fed by the environment, in place of the
/// actuator, compass and power-module emulators.
pub fn hal_emulation(bus: &Bus, setup: &EmulationSetup) -> Result<Members, SailError> {
    use sailbench_devices::{DeviceService, Devices, EmulatedFeed};
    use sailbench_hal::emulated::EmulatedRig;
    let rig = EmulatedRig::new();
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    let node = Node::new(bus, "physics")?;
    let svc = build_service("physics", &node, setup)?;
    members.push((node, svc));
    let node = Node::new(bus, "device-feed")?;
    let feed = EmulatedFeed::new(&node, rig.shared.clone(), &setup.electrical)?;
    members.push((node, Box::new(feed)));
    let node = Node::new(bus, "devices")?;
    let svc = DeviceService::new(&node, Devices::from(rig), power_read_every(setup))?;
    members.push((node, Box::new(svc)));
    for name in ["star", "course", "rudder", "sail", "motor", "power"] {
        let node = Node::new(bus, name)?;
        let svc = build_service(name, &node, setup)?;
        members.push((node, svc));
    }
    Ok(members)
}

/// Every service of the bench on `bus`.
pub fn full_emulation(bus: &Bus, setup: &EmulationSetup) -> Result<Members, SailError> {
    let mut members = Vec::new();
    for name in RIG_SERVICES {
        let node = Node::new(bus, name)?;
        let svc = build_service(name, &node, setup)?;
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

/// Sails `loops` loops (at most `time_limit_s`) fully emulated in this process; stops after
/// the step in which the last loop ended.
pub fn sail(setup: &EmulationSetup, loops: u32, time_limit_s: f64) -> Result<RunRecord, SailError> {
    sail_with(setup, loops, time_limit_s, false)
}

/// As [`sail`]; with `hal` the boat's devices sit behind the hardware traits
/// ([`hal_emulation`]).
pub fn sail_with(
    setup: &EmulationSetup,
    loops: u32,
    time_limit_s: f64,
    hal: bool,
) -> Result<RunRecord, SailError> {
    let plan = RunPlan {
        loops,
        time_limit_s,
        report: ReportOptions::default(),
        hal,
    };
    Ok(run(setup, &plan)?.record)
}

/// Runs one plan fully emulated in this process with the setup's faults; stops after the
/// step in which the report's stop rule fired (loops done, stall, wall) or at the limit.
pub fn run(setup: &EmulationSetup, plan: &RunPlan) -> Result<RunOutput, SailError> {
    run_recorded(setup, plan, None)
}

/// As [`run`], with every topic recorded to the MCAP file at `record` (if any).
pub fn run_recorded(
    setup: &EmulationSetup,
    plan: &RunPlan,
    record: Option<&std::path::Path>,
) -> Result<RunOutput, SailError> {
    let bus = Bus::in_process();
    let mut members = Vec::new();
    if let Some(path) = record {
        members.push(crate::recorder_member(
            &bus,
            path,
            sailbench_recorder::RecorderOptions::default(),
        )?);
    }
    let extras = crate::RunExtras {
        hal: plan.hal,
        report: plan.report,
        members,
        ..crate::RunExtras::default()
    };
    let o = crate::sail_on(&bus, setup, plan.loops, plan.time_limit_s, extras)?;
    Ok(RunOutput {
        record: o.record,
        series: o.series,
    })
}

/// As [`sail`] with the services `names` (rig-file names; `devices` is the Pi's device
/// service over the emulated twins, with its failsafe) in this process, in that order.
pub fn sail_named(
    setup: &EmulationSetup,
    names: &[&str],
    loops: u32,
    time_limit_s: f64,
) -> Result<RunRecord, SailError> {
    let bus = Bus::in_process();
    let mut members: Members = Vec::new();
    for name in names {
        let node = Node::new(&bus, name)?;
        let svc = build_service(name, &node, setup)?;
        members.push((node, svc));
    }
    let extras = crate::RunExtras {
        bench: Some(members),
        ..crate::RunExtras::default()
    };
    Ok(crate::sail_on(&bus, setup, loops, time_limit_s, extras)?.record)
}
